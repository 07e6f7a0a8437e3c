"""Skinlab against the Armature modifier when the stack or the rig holds more than plain bones (CesiumMan, a tube).

- a deform-only modifier before the Armature modifier (Cast): Blender skins the cast positions;
- a Subdivision Surface after it: Blender subdivides the skinned mesh, so Skinlab must sit before the Subdivision;
- shape keys: Blender skins the shape-keyed positions;
- B-Bones with 4 segments (the tube rig): Blender bends each bone along a curve.
Skinlab may refuse a set-up it cannot match (skinlab.add raises SkinlabError, and the object is left as it was), but
whatever it accepts must match: LBS within 1e-5, DQS within 1e-4 of the rest mesh's bounding-box diagonal, on every
third frame of the clip, comparing the evaluated meshes (the whole stack). A silently wrong result fails.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import unittest  # noqa: E402

import bpy  # noqa: E402

import reference as ref  # noqa: E402

skinlab = None


def move_to_top(obj, mod):
    if hasattr(obj.modifiers, "move"):  # 4.0+
        obj.modifiers.move(list(obj.modifiers).index(mod), 0)
    else:  # 3.4: only the operator, with the object in the context
        bpy.ops.object.modifier_move_to_index({"object": obj}, modifier=mod.name, index=0)


class StackReference(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        global skinlab
        skinlab = common.enable_addon()

    def check(self, setup, label, rig=None):
        if rig is None:
            meshes, arm = ref.import_gltf("CesiumMan.glb")
            obj = meshes[0]
            frames = ref.play_clip(arm, ref.clips(arm)[0])[::3]  # every third frame: the stack costs more per frame
        else:
            obj, arm, frames = rig()
        setup(obj)
        bpy.context.view_layer.update()
        ref.refuse_or_match(self, skinlab, obj, arm, frames, label)

    def test_cast_before_armature(self):
        def setup(obj):
            m = obj.modifiers.new("Cast", 'CAST')
            m.factor = 0.3
            move_to_top(obj, m)
            self.assertEqual(obj.modifiers[0].type, 'CAST')
        self.check(setup, "Cast before Armature")

    def test_subdivision_after_armature(self):
        def setup(obj):
            obj.modifiers.new("Subdivision", 'SUBSURF').levels = 1
        self.check(setup, "Subdivision after Armature")

    def test_shape_keys(self):
        def setup(obj):
            obj.shape_key_add(name="Basis")
            key = obj.shape_key_add(name="Wide")
            co = ref.rest_positions(obj)
            for i in range(0, len(co), 3):
                co[i] *= 1.2  # wider along x
            key.data.foreach_set("co", co)
            key.value = 0.7
        self.check(setup, "shape key 0.7")

    def test_bbones(self):
        # B-Bones with segments bend along a curve in Blender's Armature modifier (Rigify's deform bones use them).
        def rig():
            bpy.ops.wm.read_homefile(use_empty=True)
            obj, arm = ref.build_tube_rig()
            frames = list(range(1, 9))
            ref.keyframe_random_poses(arm, frames, seed=11, scale=False)
            # Curve each bone (3.x names the second axis y, 4.x z), so that the segments bend.
            for pb in arm.pose.bones:
                for name, value in (("bbone_curveinx", 0.3), ("bbone_curveoutx", -0.4), ("bbone_curveiny", 0.2),
                                    ("bbone_curveinz", 0.2), ("bbone_curveoutz", 0.3)):
                    if hasattr(pb, name):
                        setattr(pb, name, value)
            straight = ref.armature_frames(obj, frames[:2], ('LBS',))['LBS']
            for b in arm.data.bones:
                b.bbone_segments = 4
            bent = ref.armature_frames(obj, frames[:2], ('LBS',))['LBS']
            diag = ref.bbox_diagonal(ref.rest_positions(obj))
            bend = max(ref.max_distance(a, b)[0] for a, b in zip(straight, bent)) / diag
            print("\n  B-Bones move the reference by %.3g of the diagonal" % bend)
            self.assertGreater(bend, 1e-3, "the B-Bone segments do not change Blender's deformation")
            return obj, arm, frames
        self.check(lambda obj: None, "B-Bones, 4 segments", rig)

if __name__ == "__main__":
    common.main()
