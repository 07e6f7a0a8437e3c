"""Shape keys together with the stack around the skinning: the Armature modifier skins what comes into it, which is
the shape-key mix (then every modifier before it), so the mask mixes the key mix with its skin, Multi Modifier skins
the key mix of the chain's first input, and envelope weights, "Multiply Vertex Group by Envelope" and the B-Bone split
are measured from the key mix (Skinlab reads that back from its own modifier's evaluated result, as it does for a
deformer before). Blender's own stack on the same frames is the reference (stackref.check: LBS within 1e-5, DQS
within 1e-4 of the diagonal, every frame), after showing that the shape key changes Blender's result. The key's value
is animated on every frame, the held ones included.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import unittest  # noqa: E402

import bpy  # noqa: E402

import stackref  # noqa: E402
from stackref import displace, envelopes, mask_group, other_rig, ramp, setter  # noqa: E402

skinlab = None


def bulge(obj, lo=0.2, hi=1.0):
    """A relative key that widens the tube and pushes its top half up (so positions along the bones move too),
    its value animated from lo to hi over the frames."""
    obj.shape_key_add(name="Basis", from_mix=False)
    kb = obj.shape_key_add(name="Bulge", from_mix=False)
    zs = [v.co.z for v in obj.data.vertices]
    top = max(zs)
    for i, v in enumerate(obj.data.vertices):
        x, y, z = v.co
        k = z / top if top else 0.0
        kb.data[i].co = (x * (1.0 + 0.5 * k), y * (1.0 + 0.5 * k), z + 0.35 * k * k)
    stackref.key_values(kb, "value", ramp(lo, hi))
    return kb


class StackWithShapeKeys(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        global skinlab
        skinlab = common.enable_addon()

    def test_mask(self):
        obj, arm = stackref.tube()
        mask_group(obj)
        obj.modifiers["Armature"].vertex_group = "Mask"
        kb = bulge(obj)
        stackref.check(self, skinlab, obj, arm, "shape key, mask group", setter(kb, "mute", True))

    def test_multi_modifier(self):
        obj, arm = stackref.tube()
        mask_group(obj)
        other_rig(obj, arm)
        mod = obj.modifiers["Armature"]
        mod.use_multi_modifier = True
        mod.vertex_group = "Mask"
        kb = bulge(obj)
        stackref.check(self, skinlab, obj, arm, "shape key, Multi Modifier, mask", setter(kb, "mute", True))

    def test_deformer_before(self):
        obj, arm = stackref.tube()
        d = displace(obj)
        kb = bulge(obj)
        stackref.check(self, skinlab, obj, arm, "shape key, Displace before", setter(kb, "mute", True))
        self.assertTrue(d.show_viewport)

    def test_envelopes(self):
        obj, arm = stackref.tube()
        envelopes(arm)
        mod = obj.modifiers["Armature"]
        mod.use_vertex_groups = False
        mod.use_bone_envelopes = True
        kb = bulge(obj)
        stackref.check(self, skinlab, obj, arm, "shape key, envelopes", setter(kb, "mute", True))

    def test_envelope_multiply(self):
        obj, arm = stackref.tube()
        envelopes(arm, head=0.2, tail=0.2, dist=0.3)
        for name in ("B1", "B2"):
            arm.data.bones[name].use_envelope_multiply = True
        kb = bulge(obj)
        stackref.check(self, skinlab, obj, arm, "shape key, Multiply Vertex Group by Envelope",
                       setter(kb, "mute", True))

    def test_bbones(self):
        obj, arm = stackref.tube()
        for b in arm.data.bones:
            b.bbone_segments = 4
        for pb in arm.pose.bones:
            for name, value in (("bbone_curveinx", 0.3), ("bbone_curveoutx", -0.4), ("bbone_curveinz", 0.2)):
                if hasattr(pb, name):
                    setattr(pb, name, value)
        kb = bulge(obj)
        stackref.check(self, skinlab, obj, arm, "shape key, B-Bones", setter(kb, "mute", True))

    def test_bbones_subdivision_after_refused(self):
        # The B-Bone split is measured from the key mix, which Skinlab reads back from its own result: a modifier
        # after it that changes the vertices makes that impossible, and Skinlab says so.
        obj, arm = stackref.tube()
        for b in arm.data.bones:
            b.bbone_segments = 4
        bulge(obj)
        obj.modifiers.new("Subdivision", 'SUBSURF')
        with self.assertRaises(skinlab.SkinlabError) as cm:
            skinlab.add(obj, armature=arm)
        self.assertIn("shape keys", str(cm.exception))
        self.assertIn("'Subdivision'", str(cm.exception))
        self.assertIsNone(obj.modifiers.get("Skinlab"))

    def test_shared_mesh_with_a_deformer_before(self):
        # A mesh shared by two objects keeps each object's result on a helper object: the affine maps a deformer
        # before needs live there too (stack.py), read through Object Info and Sample Index.
        obj, arm = stackref.tube()
        twin = obj.copy()
        bpy.context.scene.collection.objects.link(twin)
        displace(obj)
        kb = bulge(obj)
        self.assertEqual(twin.data, obj.data)
        stackref.check(self, skinlab, obj, arm, "shape key, Displace before, mesh shared", setter(kb, "mute", True))


if __name__ == "__main__":
    common.main()
