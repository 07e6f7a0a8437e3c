# skinlab-blender: >=4.0
"""B-Bones in the Curved vertex mapping (bone.bbone_mapping_mode, new in Blender 4.x): test_bbone.py's rig with B1
curved at rest and mapped by Blender's curved search; LBS within 1e-5, DQS within 1e-4 of the rest diagonal."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import unittest  # noqa: E402

import test_bbone as tb  # noqa: E402


class CurvedMapping(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        tb.skinlab = common.enable_addon()

    def test_curved_mapping(self):
        obj, arm, frames = tb.build_rig(curved=True, seed=9)
        self.assertEqual(arm.data.bones["B1"].bbone_mapping_mode, 'CURVED')
        tb.BBoneReference.match(self, obj, arm, frames, "B-Bones, B1 Curved mapping")


if __name__ == "__main__":
    common.main()
