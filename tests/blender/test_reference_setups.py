"""Skinlab against the Armature modifier on rig set-ups found in real files (CesiumMan walking, every fourth frame).

Must match (LBS 1e-5, DQS 1e-4 of the rest diagonal): an animated armature object with the mesh not parented to it,
the armature in Rest Position, and a bone constraint (Damped Track to an animated empty) for LBS.
The Damped Track turns one bone far from its neighbours, so a vertex's bone quaternions can be more than 90 degrees
apart. There the two DQS sign rules part: Blender picks each quaternion's sign against the running sum in
vertex-group order (so its result depends on that order), the strongest-influence rule (ABI 2's, now
SKL_DQ_SIGN_STRONGEST) against the vertex's strongest influence. Skinlab takes Blender's rule by default (ABI 3).
The DQS test checks both rules with a reference written here: Blender's rule must give Blender's result, the rules
must part somewhere on this set-up, and Skinlab must match Blender on every vertex.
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


def skins_module():
    from skinlab.skin import skins as module
    return module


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
        self.match(obj, arm, frames, "Damped Track on " + pb.name, methods=('LBS',))
        self.dqs_sign_rules(obj, arm, frames, "Damped Track on " + pb.name)

    def dqs_sign_rules(self, obj, arm, frames, label):
        diag = ref.bbox_diagonal(ref.rest_positions(obj))
        blender = ref.armature_frames(obj, frames, ('DQS',))['DQS']
        # Bound with the constraint muted (a pose where no vertex needs its own group order), so that the vertices
        # the constraint's poses need are asked for on the frame changes (the batch's path).
        muted = [c for pb in arm.pose.bones for c in pb.constraints if not c.mute]
        for c in muted:
            c.mute = True
        bpy.context.view_layer.update()
        skinlab.add(obj, method='DQS', armature=arm)  # groups read in bulk: each vertex's order read on demand
        for c in muted:
            c.mute = False
        skin = skins_module().peek(obj)
        self.assertFalse(skin.inputs.ordered)
        self.assertTrue(skin.bind.lazy_order)
        try:
            worst = {"blender rule vs Blender": 0.0, "Skinlab vs Blender": 0.0,
                     "Skinlab vs Blender, same signs": 0.0, "shown vs Blender": 0.0}
            parted = batch_ordered = batched = 0
            # Frame changes alone first: what they show (from the second frame on, the batch's deform; where a
            # pose needs a vertex's own group order the batch reads it and deforms that skin again)
            for f, theirs in zip(frames, blender):
                bpy.context.scene.frame_set(f)
                st = skinlab.frame_stats()
                batch_ordered += st["ordered"]
                batched += st["fast"]
                worst["shown vs Blender"] = max(worst["shown vs Blender"],
                                                ref.max_distance(ref.evaluated_positions(obj), theirs)[0] / diag)
            for f, theirs in zip(frames, blender):
                bpy.context.scene.frame_set(f)
                ours = skinlab.deform(obj, method='DQS')
                by_sum, by_strongest, same = dqs_reference(obj, arm)
                for i in range(len(same)):
                    j = 3 * i
                    d = lambda a, b: sum((a[j + k] - b[j + k]) ** 2 for k in range(3)) ** 0.5 / diag
                    worst["blender rule vs Blender"] = max(worst["blender rule vs Blender"], d(by_sum, theirs))
                    worst["Skinlab vs Blender"] = max(worst["Skinlab vs Blender"], d(ours, theirs))
                    if same[i]:
                        worst["Skinlab vs Blender, same signs"] = max(worst["Skinlab vs Blender, same signs"],
                                                                      d(ours, theirs))
                    elif d(by_sum, by_strongest) > ref.TOL['DQS']:
                        parted += 1
            reads = skin.status.order_reads
        finally:
            skinlab.remove(obj)
        print("\n  %s DQS: %d vertex-frames where the sign rules part by more than the tolerance; %s; %d of %d "
              "vertices' group order read (%d of %d batched frames read some)" % (
                  label, parted, ", ".join("%s %.3g" % kv for kv in worst.items()), reads, len(obj.data.vertices),
                  batch_ordered, batched))
        # Only where a pose needed it: some vertices (the rules part here), far from all of them.
        self.assertGreater(reads, 0)
        self.assertLess(reads, len(obj.data.vertices) // 2)
        self.assertGreater(batch_ordered, 0)  # the batch met such a pose too, and deformed that skin again
        self.assertLessEqual(worst["shown vs Blender"], ref.TOL['DQS'])
        # The set-up must exercise the case, or the test could not tell the rules apart.
        self.assertGreater(parted, 0)
        self.assertLessEqual(worst["blender rule vs Blender"], 1e-5)
        self.assertLessEqual(worst["Skinlab vs Blender"], ref.TOL['DQS'])
        self.assertLessEqual(worst["Skinlab vs Blender, same signs"], ref.TOL['DQS'])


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


def dqs_reference(obj, arm):
    """Dual quaternion skinning of OBJ's rest mesh by the current pose, in Python, under both sign rules.

    Returns (running-sum rule in vertex-group order, strongest-influence rule, per vertex whether the two rules
    chose the same signs), positions mesh-local as flat lists. Rigid bones only (CesiumMan's are)."""
    from mathutils import Quaternion, Vector
    to_arm = arm.matrix_world.inverted() @ obj.matrix_world
    to_mesh = to_arm.inverted()
    names = {g.index: g.name for g in obj.vertex_groups}
    dq = {}
    for pb in arm.pose.bones:
        if pb.bone.use_deform:
            m = pb.matrix @ pb.bone.matrix_local.inverted()
            q = m.to_quaternion()
            t = m.translation
            dual = Quaternion((0.0, t.x, t.y, t.z)) @ q
            dq[pb.name] = (q, Quaternion([0.5 * c for c in dual]))
    by_sum, by_strongest, same = [], [], []
    for v in obj.data.vertices:
        infl = [(dq[names[g.group]], g.weight) for g in v.groups
                if names.get(g.group) in dq and g.weight > 0.0]
        p = to_arm @ v.co
        if sum(w for _, w in infl) <= 1e-4:
            for out in (by_sum, by_strongest):
                out.extend(v.co)
            same.append(True)
            continue
        strongest = max(infl, key=lambda x: x[1])[0][0]
        signs = {}
        for rule in ("sum", "strongest"):
            real = Quaternion((0.0, 0.0, 0.0, 0.0))
            dual = Quaternion((0.0, 0.0, 0.0, 0.0))
            chosen = []
            for (q, e), w in infl:
                against = real if rule == "sum" else strongest
                s = -1.0 if q.dot(against) < 0.0 else 1.0
                chosen.append(s)
                real = Quaternion([a + s * w * b for a, b in zip(real, q)])
                dual = Quaternion([a + s * w * b for a, b in zip(dual, e)])
            n = real.magnitude
            real = Quaternion([c / n for c in real])
            dual = Quaternion([c / n for c in dual])
            t = dual @ real.conjugated()
            moved = real @ p + 2.0 * Vector((t.x, t.y, t.z))
            (by_sum if rule == "sum" else by_strongest).extend(to_mesh @ moved)
            signs[rule] = chosen
        same.append(signs["sum"] == signs["strongest"])
    return by_sum, by_strongest, same


if __name__ == "__main__":
    common.main()
