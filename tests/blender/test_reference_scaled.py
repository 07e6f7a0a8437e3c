"""Skinlab against Blender's Armature modifier on rigs posed with non-uniform bone scale (every Blender).

Rigs: a tube built here (4-bone chain, unnormalised weights, groups out of bone order, a non-deform bone's group)
and the imported CesiumMan and Fox, each keyframed with a pseudo-random pose a frame: rotations, a root offset, and
non-uniform scale on every bone (children inherit it, so their matrices shear).
Checked everywhere: LBS with scale (1e-5 of the diagonal), and DQS on the same poses without scale (1e-4).
DQS with scale is compared in test_reference_scaled_dqs.py, on 4.3+ only: Blender 3.4 blends the scale matrices
before the dual quaternion by design and later versions fold scale in at the vertex; measured here, 3.4 differs from
5.2 by up to 0.05 on the 4-unit tube, while 4.3 agrees with 5.2 to about 1e-7. Skinlab follows 5.2.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import unittest  # noqa: E402

import reference as ref  # noqa: E402
import scaledrigs  # noqa: E402

skinlab = None


class ScaledReference(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        global skinlab
        skinlab = common.enable_addon()

    def check(self, rig, scale, methods):
        obj, arm, frames = scaledrigs.load(rig, scale=scale)
        label = "%s %s" % (rig, "scaled" if scale else "unscaled")
        report, over = ref.compare_frames(skinlab, obj, arm, frames, methods, label)
        print("\n" + "\n".join("  " + l for l in report))
        self.assertEqual(over, [], "over tolerance:\n" + "\n".join(over))


def _make(rig, scale, methods):
    def test(self):
        self.check(rig, scale, methods)
    return test


for _rig in scaledrigs.RIGS:
    setattr(ScaledReference, "test_%s_scaled_lbs" % _rig.lower(), _make(_rig, True, ('LBS',)))
    setattr(ScaledReference, "test_%s_unscaled_lbs_dqs" % _rig.lower(), _make(_rig, False, ('LBS', 'DQS')))

if __name__ == "__main__":
    common.main()
