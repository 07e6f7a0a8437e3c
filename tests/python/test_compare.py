#!/usr/bin/env python3
"""The comparison's pure parts from a plain python3 (no Blender): the heat colours and scale
(addon/compare/colormap.py) and the report's bulge measure (tools/comparison/measure.py)."""
import importlib.util
import math
import os
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.dont_write_bytecode = True


def load(path, name):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


colormap = load(os.path.join(REPO, "addon", "compare", "colormap.py"), "skinlab_colormap")
measure = load(os.path.join(REPO, "tools", "comparison", "measure.py"), "comparison_measure")


class Colormap(unittest.TestCase):
    def test_stops_and_clamping(self):
        for t, rgb in colormap.STOPS:
            for a, b in zip(colormap.color(t), rgb):
                self.assertAlmostEqual(a, b)
        for t, want in ((-1.0, colormap.STOPS[0][1]), (7.0, colormap.STOPS[-1][1])):
            for a, b in zip(colormap.color(t), want):
                self.assertAlmostEqual(a, b)
        mid = colormap.color(0.125)  # halfway between the first two stops
        for a, b, m in zip(colormap.STOPS[0][1], colormap.STOPS[1][1], mid):
            self.assertAlmostEqual(m, 0.5 * (a + b))

    def test_srgb(self):
        self.assertEqual(colormap.srgb(0.0), 0.0)
        self.assertAlmostEqual(colormap.srgb(1.0), 1.0)
        self.assertAlmostEqual(colormap.srgb(0.2140), 0.5, places=3)

    def test_legend_row_runs_from_blue_to_red(self):
        row = colormap.legend_row(64)
        self.assertEqual(len(row), 4 * 64)
        first, last = row[0:3], row[-4:-1]
        for got, stop in ((first, colormap.STOPS[0][1]), (last, colormap.STOPS[-1][1])):
            for a, b in zip(got, stop):
                self.assertAlmostEqual(a, colormap.srgb(b))

    def test_heat_scale(self):
        s = colormap.HeatScale('5%', 2.0)
        self.assertAlmostEqual(s.value, 0.1)
        self.assertAlmostEqual(s.percent, 5.0)
        self.assertEqual(s.for_frame(0.7), 0.1)  # one scale, whatever the frame's largest distance
        a = colormap.HeatScale('0.02', 4.0)
        self.assertAlmostEqual(a.percent, 0.5)
        pf = colormap.HeatScale('5%', 2.0, per_frame=True)
        self.assertEqual(pf.for_frame(0.7), 0.7)
        for bad in ('0%', '-1', 'x'):
            with self.assertRaises(ValueError):
                colormap.parse_spec(bad)


class Bulge(unittest.TestCase):
    def test_segment_distance(self):
        self.assertAlmostEqual(measure.segment_distance((0.5, 2.0, 0.0), (0, 0, 0), (1, 0, 0)), 2.0)
        self.assertAlmostEqual(measure.segment_distance((3.0, 0.0, 4.0), (0, 0, 0), (0, 0, 0)), 5.0)
        self.assertAlmostEqual(measure.segment_distance((-3.0, 4.0, 0.0), (0, 0, 0), (1, 0, 0)), 5.0)

    def test_bulge_of_a_ring(self):
        # A ring of radius 1 about a bone along x; posed, half of it moves out to 1.3, the rest in to 0.8.
        rest, posed = [], []
        for k in range(8):
            a = 2 * math.pi * k / 8
            rest += (0.5, math.cos(a), math.sin(a))
            r = 1.3 if k < 4 else 0.8
            posed += (0.5, r * math.cos(a), r * math.sin(a))
        bones = [((0, 0, 0), (1, 0, 0))]
        self.assertAlmostEqual(measure.bulge(rest, posed, range(8), bones, bones), 0.3)
        self.assertAlmostEqual(measure.bulge(rest, posed, range(4, 8), bones, bones), -0.2)
        # The same ring carried by a moved bone is no bulge.
        moved = [((0, 0, 5), (1, 0, 5))]
        shifted = [c + (5.0 if i % 3 == 2 else 0.0) for i, c in enumerate(rest)]
        self.assertAlmostEqual(measure.bulge(rest, shifted, range(8), bones, moved), 0.0)


if __name__ == "__main__":
    unittest.main()
