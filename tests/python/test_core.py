#!/usr/bin/env python3
"""The add-on's core modules beside the binding (addon/core/mathutil.py, addon/core/pc2.py) from a plain python3."""
import importlib
import math
import os
import struct
import sys
import tempfile
import types
import unittest
from array import array

HERE = os.path.dirname(os.path.abspath(__file__))
ADDON = os.path.join(os.path.dirname(os.path.dirname(HERE)), "addon")
sys.dont_write_bytecode = True
# The package's __init__ needs Blender; a bare package object lets core's relative imports work without it.
if "skinlab" not in sys.modules:
    pkg = types.ModuleType("skinlab")
    pkg.__path__ = [ADDON]
    sys.modules["skinlab"] = pkg
mathutil = importlib.import_module("skinlab.core.mathutil")
pc2 = importlib.import_module("skinlab.core.pc2")
native = importlib.import_module("skinlab.core.native")


def rot_z(a, s=1.0):
    c, n = math.cos(a) * s, math.sin(a) * s
    return [[c, -n, 0.0, 1.0], [n, c, 0.0, 2.0], [0.0, 0.0, s, 3.0], [0.0, 0.0, 0.0, 1.0]]


class MathTest(unittest.TestCase):
    def test_matrix34_is_row_major_top_three_rows(self):
        m = [[float(4 * i + j) for j in range(4)] for i in range(4)]
        self.assertEqual(list(mathutil.matrix34(m)), [float(k) for k in range(12)])

    def test_similarity(self):
        self.assertTrue(mathutil.is_similarity(rot_z(0.7)))
        self.assertTrue(mathutil.is_similarity(rot_z(0.7, 2.5)))  # uniform scale
        stretched = rot_z(0.7)
        stretched[2][2] = 2.0
        self.assertFalse(mathutil.is_similarity(stretched))
        sheared = rot_z(0.0)
        sheared[0][1] = 0.3
        self.assertFalse(mathutil.is_similarity(sheared))
        self.assertFalse(mathutil.is_similarity([[0.0] * 4 for _ in range(4)]))

    def test_any_scaled(self):
        self.assertFalse(mathutil.any_scaled(mathutil.matrix34(rot_z(1.1))))
        two = array('f', list(mathutil.matrix34(rot_z(0.2))) + list(mathutil.matrix34(rot_z(0.3, 1.01))))
        self.assertTrue(mathutil.any_scaled(two))
        mirror = rot_z(0.0)
        mirror[0][0] = -1.0  # a reflection is no rotation either
        self.assertTrue(mathutil.any_scaled(mathutil.matrix34(mirror)))

    def test_unit_columns(self):
        m = rot_z(0.4, 3.0)
        mathutil.unit_columns(m)
        for j in range(3):
            self.assertAlmostEqual(sum(m[i][j] ** 2 for i in range(3)), 1.0, places=12)
        self.assertEqual(m[0][3], 1.0)  # the translation stays


class Pc2Test(unittest.TestCase):
    def setUp(self):
        fd, self.path = tempfile.mkstemp(suffix=".pc2")
        os.close(fd)
        self.addCleanup(os.remove, self.path)

    def test_round_trip(self):
        with open(self.path, "wb") as f:
            pc2.write_header(f, 2, 5, 3)
            for k in range(3):
                pc2.write_sample(f, array('f', [k, 1, 2, 3, 4, 5]))
            pc2.write_sample(f, [0.5] * 6)  # a plain list is converted
        self.assertEqual(pc2.read_header(self.path), {"version": 1, "points": 2, "start": 5.0, "rate": 1.0,
                                                      "samples": 3})
        with open(self.path, "rb") as f:
            raw = f.read()
        self.assertEqual(len(raw), 32 + 4 * 6 * 4)  # 4 samples of 6 floats
        self.assertEqual(struct.unpack_from("<6f", raw, 32 + 24), (1.0, 1.0, 2.0, 3.0, 4.0, 5.0))

    def test_not_a_pc2(self):
        with open(self.path, "wb") as f:
            f.write(b"short")
        with self.assertRaisesRegex(native.SkinlabError, "too short"):
            pc2.read_header(self.path)
        with open(self.path, "wb") as f:
            f.write(b"X" * 40)
        with self.assertRaisesRegex(native.SkinlabError, "not a PC2 file"):
            pc2.read_header(self.path)


if __name__ == "__main__":
    unittest.main()
