"""Skinlab against the Armature modifier on rig set-ups found in real files (CesiumMan walking, every fourth frame).

Must match (LBS 1e-5, DQS 1e-4 of the rest diagonal): a bone constraint (Damped Track to an animated empty, which
turns one bone far from its neighbours, so a vertex's bone quaternions can be more than 90 degrees apart: Blender
picks each one's sign against the running sum in vertex-group order), an animated armature object with the mesh
not parented to it, the armature in Rest Position.
Refuse or match (skinlab.add may raise SkinlabError, but must not deform wrongly): the Armature modifier's vertex
group mask, the inverted mask, bone envelopes for vertices in no group.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import unittest  # noqa: E402

import bpy  # noqa: E402

import reference as ref  # noqa: E402

skinlab = None


def load():
    meshes, arm = ref.import_gltf("CesiumMan.glb")
    frames = ref.play_clip(arm, ref.clips(arm)[0])[::4]
    return meshes[0], arm, frames


def add_mask(obj, invert=False):
    g = obj.vertex_groups.new(name="Mask")
    g.add(list(range(0, len(obj.data.vertices), 2)), 1.0, 'REPLACE')
    g.add(list(range(1, len(obj.data.vertices), 4)), 0.5, 'REPLACE')
    mod = ref.armature_modifier(obj)
    mod.vertex_group = "Mask"
    mod.invert_vertex_group = invert


class SetupReference(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        global skinlab
        skinlab = common.enable_addon()

    def match(self, obj, arm, frames, label, methods=('LBS', 'DQS'), min_motion=1e-2):
        report, over = ref.compare_frames(skinlab, obj, arm, frames, methods, label, min_motion=min_motion)
        print("\n" + "\n".join("  " + l for l in report))
        self.assertEqual(over, [], "over tolerance:\n" + "\n".join(over))

    def test_bone_constraint(self):
        obj, arm, frames = load()
        target = bpy.data.objects.new("Target", None)
        bpy.context.scene.collection.objects.link(target)
        for f in frames:
            target.location = (0.5 * (f % 3), 1.0, 0.03 * f)
            target.keyframe_insert("location", frame=f)
        pb = arm.pose.bones[len(arm.pose.bones) // 2]
        pb.constraints.new('DAMPED_TRACK').target = target
        self.match(obj, arm, frames, "Damped Track on " + pb.name)

    def test_animated_armature_object(self):
        obj, arm, frames = load()
        mw = obj.matrix_world.copy()
        obj.parent = None
        obj.matrix_world = mw
        top = arm
        while top.parent is not None:
            top = top.parent
        for f in frames:
            top.location = (0.1 * f, 0.0, 0.02 * f)
            top.rotation_euler = (0.0, 0.03 * f, 0.05 * f)
            top.keyframe_insert("location", frame=f)
            top.keyframe_insert("rotation_euler", frame=f)
        self.match(obj, arm, frames, "animated armature object")

    def test_rest_position(self):
        obj, arm, frames = load()
        posed = ref.armature_frames(obj, frames[1:2], ('LBS',))['LBS'][0]
        arm.data.pose_position = 'REST'
        at_rest = ref.armature_frames(obj, frames[1:2], ('LBS',))['LBS'][0]
        # Rest Position must change Blender's result, or the test could not fail.
        self.assertGreater(ref.max_distance(posed, at_rest)[0], 1e-2 * ref.bbox_diagonal(at_rest))
        # Both methods give the rest here, so they cannot be told apart: compare each alone, no motion needed.
        for method in ('LBS', 'DQS'):
            self.match(obj, arm, frames, "Rest Position", methods=(method,), min_motion=-1.0)

    def test_vertex_group_mask(self):
        obj, arm, frames = load()
        add_mask(obj)
        ref.refuse_or_match(self, skinlab, obj, arm, frames, "modifier vertex group mask")

    def test_inverted_vertex_group_mask(self):
        obj, arm, frames = load()
        add_mask(obj, invert=True)
        ref.refuse_or_match(self, skinlab, obj, arm, frames, "inverted vertex group mask")

    def test_envelopes_for_ungrouped_vertices(self):
        obj, arm, frames = load()
        ungrouped = list(range(0, len(obj.data.vertices), 9))
        for g in obj.vertex_groups:
            g.remove(ungrouped)
        mod = ref.armature_modifier(obj)
        moved_before = ref.armature_frames(obj, frames[1:2], ('LBS',))['LBS'][0]
        mod.use_bone_envelopes = True
        moved_after = ref.armature_frames(obj, frames[1:2], ('LBS',))['LBS'][0]
        # Envelopes must move some of the ungrouped vertices, or the test could not fail.
        self.assertGreater(ref.max_distance(moved_before, moved_after)[0], 0.0)
        ref.refuse_or_match(self, skinlab, obj, arm, frames, "envelopes for ungrouped vertices")


if __name__ == "__main__":
    common.main()
