# skinlab-blender: >=4.3
"""Skinlab DQS against Blender's Preserve Volume on rigs posed with non-uniform bone scale (Blender 4.3+ only).

Blender 3.4 handles scale in Preserve Volume differently by design (it blends the scale matrices before the dual
quaternion; later versions fold scale into the translation at the vertex, fixes for #32022, #43188, #100373);
Skinlab follows the newer behaviour, so 3.4 is not a reference here (tests/blender/run.sh lists it as n/a).
The same rigs and poses as test_reference_scaled.py; tolerance 1e-4 of the rest mesh's bounding-box diagonal.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import unittest  # noqa: E402

import bpy  # noqa: E402

import reference as ref  # noqa: E402
import scaledrigs  # noqa: E402

skinlab = None


class ScaledDqsReference(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        global skinlab
        if bpy.app.version < (4, 3, 0):
            raise AssertionError("this file applies to Blender 4.3+ only; run.sh should not have run it here")
        skinlab = common.enable_addon()

    def check(self, rig):
        obj, arm, frames = scaledrigs.load(rig, scale=True)
        report, over = ref.compare_frames(skinlab, obj, arm, frames, ('LBS', 'DQS'), rig + " scaled")
        print("\n" + "\n".join("  " + l for l in report))
        self.assertEqual(over, [], "over tolerance:\n" + "\n".join(over))


def _make(rig):
    def test(self):
        self.check(rig)
    return test


for _rig in scaledrigs.RIGS:
    setattr(ScaledDqsReference, "test_%s_scaled_dqs" % _rig.lower(), _make(_rig))

if __name__ == "__main__":
    common.main()
