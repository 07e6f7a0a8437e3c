"""The comparison renderer (skinlab.compare) through tools/turntable.py: what the sheets show, and that it is honest.

Small runs of the procedural arm (tools/comparison/arm.py) at small tile sizes, in this process:
- an orbit (forearm twisted 180 degrees; Skinlab LBS, Skinlab DQS, heat): frames, contact sheet, H.264 video;
  no empty region; the title strip and the legend are there; no label under 12 px;
- a twist sweep 0..180: one heat scale for every frame (and --heat-per-frame changes that);
- a close-up of the bent elbow: the methods, where the joint is, the cross-section's four outlines;
- the difference modifier's colours follow the distance; farm splits; bad input.
The checks read the pixels of the written PNGs. A sheet's info says where it put its title strip, body and legend
(frames/frame_NNNN.json); the checks then look at those pixels themselves.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import json  # noqa: E402
import shutil  # noqa: E402
import unittest  # noqa: E402

import bpy  # noqa: E402

sys.path.insert(0, os.path.join(common.REPO, 'tools'))
import turntable  # noqa: E402
from comparison import arm, load, methods  # noqa: E402

W, H = 150, 90  # one tile (wide enough for a two-line heat header at full size)
FRAMES = 3


def compare():
    import importlib
    return importlib.import_module(methods.load_skinlab(required=True).__name__ + '.compare')


def run(name, args):
    out = os.path.join(common.SCRATCH, name)
    if os.path.isdir(out):
        shutil.rmtree(out)
    turntable.main(['--input', 'arm', '--out', out, '--resolution', '%dx%d' % (W, H)] + args)
    return out


def load_png(path):
    return compare().images.load(path)


def meta(out, i):
    with open(os.path.join(out, 'frames', 'frame_%04d.json' % i), encoding='utf-8') as f:
        return json.load(f)


def info(out):
    with open(os.path.join(out, 'info.json'), encoding='utf-8') as f:
        return json.load(f)


def pixel(im, x, y_top):
    k = 4 * (im.w * (im.h - 1 - y_top) + x)
    return tuple(im.px[k:k + 3])


def rows(im, y0, y1):
    """RGB tuples of rows y0..y1 (from the top), row by row."""
    out = []
    for y in range(y0, y1):
        r = im.row(y)
        out.append([tuple(r[4 * x:4 * x + 3]) for x in range(im.w)])
    return out


def near(a, b, tol=2.5 / 255):
    return all(abs(p - q) <= tol for p, q in zip(a, b))


def empty_columns(im, body_rows, window=12):
    """Where a row of the sheet's body holds nothing: (x, row top) of each window of `window` pixel columns
    whose pixels, over the whole row, are all the sheet's background or black. Tiles are 4 pixels apart and
    every tile has its band above it, so a full row has none; a missing tile makes a run of them."""
    lab = compare().labels
    blank = (lab.BAND_BG[:3], lab.TITLE_BG[:3], (0.0, 0.0, 0.0))
    bad = []
    for y0, y1 in body_rows:
        px = rows(im, y0, y1)
        for x0 in range(0, im.w - window + 1, window):
            if all(any(near(p, b) for b in blank) for r in px for p in r[x0:x0 + window]):
                bad.append((x0, y0))
    return bad


def text_height(im, y0, y1):
    """Rows, in y0..y1, that hold bright (text) pixels: the height of the text's ink."""
    ys = [y for y, r in enumerate(rows(im, y0, y1)) if any(min(p) > 0.75 for p in r)]
    return (max(ys) - min(ys) + 1) if ys else 0


def legend_bar(im, y0, y1):
    """(x of the dark-blue end, x of the red end) of the colour bar in rows y0..y1, or None."""
    cm = compare().colormap
    lo = tuple(cm.srgb(c) for c in cm.STOPS[0][1])
    hi = tuple(cm.srgb(c) for c in cm.STOPS[-1][1])
    for r in rows(im, y0, y1):
        xs_lo = [x for x, p in enumerate(r) if near(p, lo, 4 / 255)]
        xs_hi = [x for x, p in enumerate(r) if near(p, hi, 4 / 255)]
        if xs_lo and xs_hi:
            return min(xs_lo), max(xs_hi)
    return None


class Orbit(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        common.enable_addon()
        cls.out = run('compare_orbit', ['--twist', '180', '--methods', 'lbs,dqs,heat', '--orbit-frames', str(FRAMES)])

    def test_frames_sheet_video(self):
        sizes = {load_png(os.path.join(self.out, 'frames', 'frame_%04d.png' % i)).w for i in range(1, FRAMES + 1)}
        self.assertEqual(len(sizes), 1, 'frames of one orbit differ in size')
        fw = sizes.pop()
        self.assertGreaterEqual(fw, 3 * W)
        vid = os.path.join(self.out, 'turntable.mp4')
        with open(vid, 'rb') as f:
            self.assertEqual(f.read(12)[4:8], b'ftyp', 'not an MP4 file')
        probe = shutil.which('ffprobe')  # on the host; the chroots may lack it
        if probe:
            import subprocess
            got = subprocess.run([probe, '-v', 'error', '-select_streams', 'v:0', '-count_frames', '-show_entries',
                                  'stream=codec_name,width,nb_read_frames,r_frame_rate', '-of', 'default=nw=1', vid],
                                 capture_output=True, text=True, check=True).stdout
            self.assertIn('codec_name=h264', got)
            self.assertIn('width=%d' % fw, got)
            self.assertIn('nb_read_frames=%d' % FRAMES, got)
            self.assertIn('r_frame_rate=24/1', got)
        i = info(self.out)
        self.assertEqual([c['key'] for c in i['columns']], ['lbs', 'dqs', 'heat'])
        self.assertEqual([c['label'] for c in i['columns']][:2], ['Skinlab LBS', 'Skinlab DQS'])

    def check_sheet(self, path, regions):
        im = load_png(path)
        t0, t1 = regions['title']
        b0, b1 = regions['body']
        l0, l1 = regions['legend']
        self.assertTrue(0 == t0 < t1 < b0 < b1 < l0 < l1 <= im.h <= l1 + 1, regions)  # +1: an even size
        self.assertEqual(empty_columns(im, regions['rows']), [], '%s has empty regions' % path)
        # The title strip and the legend hold text; no label is under 12 pixels.
        self.assertGreaterEqual(text_height(im, t0, min(t1, t0 + 40)), 12, 'no title text of 12 px in %s' % path)
        bar = legend_bar(im, l0, l1)
        self.assertIsNotNone(bar, 'no colour bar in the legend of %s' % path)
        self.assertLess(bar[0], bar[1], 'the colour bar runs from blue (0) on the left to red')
        self.assertGreaterEqual(text_height(im, l0, l0 + 60), 12)
        return im

    def test_frames_have_no_empty_region_title_and_legend(self):
        for i in range(1, FRAMES + 1):
            self.check_sheet(os.path.join(self.out, 'frames', 'frame_%04d.png' % i), meta(self.out, i)['regions'])

    def test_contact_sheet_full_and_fits_review(self):
        with open(os.path.join(self.out, 'contact_sheet.json'), encoding='utf-8') as f:
            sheet = json.load(f)
        self.assertEqual(sheet['grid'][0] * sheet['grid'][1], len(sheet['frames']), 'a grid cell without a frame')
        im = self.check_sheet(os.path.join(self.out, 'contact_sheet.png'), sheet['regions'])
        self.assertLessEqual(im.w, 1920)
        self.assertLessEqual(im.h, 1080)

    def test_headers_outside_the_render(self):
        # Each tile sits under its band: the band's top rows are the band's colour all along (the render starts
        # below), its text is at least 12 px, and the row below the band is the render's background.
        im = load_png(os.path.join(self.out, 'frames', 'frame_0001.png'))
        b0, b1 = meta(self.out, 1)['regions']['body']
        lab, lay = compare().labels, compare().layout
        for r in rows(im, b0, b0 + 3):
            self.assertTrue(all(near(p, lab.BAND_BG[:3]) for p in r), 'render pixels inside a header band')
        grey = tuple(compare().colormap.srgb(c) for c in compare().stage.WORLD_GREY)
        column = [r[2] for r in rows(im, b0, b1)]  # a column at the left edge of the first tile
        first = next(k for k, p in enumerate(column) if not near(p, lab.BAND_BG[:3]))
        self.assertGreaterEqual(first, lay.HEADER_H, 'the band is lower than its height')
        self.assertTrue(near(column[first], grey, 3 / 255), 'no render under the band: %r' % (column[first],))
        self.assertEqual(b1 - b0 - first, H, 'the render is not whole under its band')
        self.assertGreaterEqual(text_height(im, b0, b0 + first), 12)
        # Every tile of the row starts on the same row, whatever its header's lines.
        for k in range(3):
            col_k = [r[k * (W + compare().layout.GAP) + W // 2] for r in rows(im, b0, b1)]
            self.assertTrue(near(col_k[first], grey, 3 / 255) and near(col_k[first - 1], lab.BAND_BG[:3]),
                            'tile %d does not start where the first does' % k)

    def test_columns_differ_at_twisted_joint(self):
        tiles = os.path.join(self.out, 'tiles')
        lbs, dqs = load_png(os.path.join(tiles, 'lbs_0001.png')), load_png(os.path.join(tiles, 'dqs_0001.png'))
        box = [(x, y) for y in range(H // 2 - 6, H // 2 + 6) for x in range(W // 2 - 4, W // 2 + 4)]
        diff = [max(abs(a - b) for a, b in zip(pixel(lbs, x, y), pixel(dqs, x, y))) for x, y in box]
        self.assertGreater(sum(1 for d in diff if d > 0.1), len(diff) // 10, 'LBS and DQS look alike at the joint')


class Sweep(unittest.TestCase):
    """A twist sweep 0, 90, 180 degrees: red is 5% of the arm's length (2.9 * 0.05 = 0.145) in every frame."""

    @classmethod
    def setUpClass(cls):
        common.enable_addon()
        cls.fixed = run('compare_sweep', ['--sweep', 'twist', '--twist', '180', '--methods', 'lbs,dqs,heat',
                                          '--orbit-frames', '3', '--no-video'])
        cls.per_frame = run('compare_sweep_pf', ['--sweep', 'twist', '--twist', '180', '--methods', 'lbs,dqs,heat',
                                                 '--orbit-frames', '3', '--no-video', '--heat-per-frame'])

    def joint_colour(self, out, i):
        im = load_png(os.path.join(out, 'tiles', 'heat_%04d.png' % i))
        return [pixel(im, x, H // 2) for x in range(W // 2 - 1, W // 2 + 2)]

    def test_one_scale_every_frame(self):
        i = info(self.fixed)
        height = i['heat']['height']
        self.assertAlmostEqual(height, 2 * arm.RADIUS + arm.UPPER + arm.FORE, places=4)
        self.assertAlmostEqual(i['heat']['scale'], 0.05 * height, places=6)
        self.assertEqual({f['scale'] for f in i['frames']}, {i['heat']['scale']})
        # The largest distance grows with the twist, the colours' scale does not.
        largest = [f['largest'] for f in i['frames']]
        self.assertLess(largest[0], 1e-5)
        self.assertAlmostEqual(largest[2], arm.RADIUS, delta=0.01)  # LBS's mid ring collapses onto the axis
        self.assertLess(largest[1], largest[2])

    def test_legend_identical_across_frames(self):
        strips = []
        for k in (1, 2, 3):
            im = load_png(os.path.join(self.fixed, 'frames', 'frame_%04d.png' % k))
            l0, l1 = meta(self.fixed, k)['regions']['legend']
            strips.append(im.px[:4 * im.w * (l1 - l0)])  # the bottom rows come first in the buffer
        self.assertEqual(strips[0], strips[1])
        self.assertEqual(strips[1], strips[2])

    def test_colours_follow_the_fixed_scale(self):
        # 90 degrees: the joint differs by 0.0732, half the scale: green. 180: 0.25, past the scale: red.
        for p in self.joint_colour(self.fixed, 2):
            self.assertTrue(p[1] > p[0] and p[1] > p[2], 'joint at 90 degrees not green: %r' % (p,))
        for p in self.joint_colour(self.fixed, 3):
            self.assertTrue(p[0] > 0.6 and p[0] > 2 * p[1], 'joint at 180 degrees not red: %r' % (p,))

    def test_per_frame_flag(self):
        i = info(self.per_frame)
        self.assertTrue(i['heat']['per_frame'])
        scales = [f['scale'] for f in i['frames']]
        self.assertAlmostEqual(scales[1], i['frames'][1]['largest'], places=6)
        self.assertNotAlmostEqual(scales[1], scales[2], places=3)
        # Its own largest distance is red: at 90 degrees the joint turns from green (fixed scale) to red.
        for p, q in zip(self.joint_colour(self.per_frame, 2), self.joint_colour(self.fixed, 2)):
            self.assertTrue(p[0] > p[1] + 0.25 and p[0] > p[2] + 0.4, 'per-frame joint at 90 degrees not red: %r'
                            % (p,))
            self.assertGreater(p[0] - q[0], 0.3)


class Closeup(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        common.enable_addon()
        out = os.path.join(common.SCRATCH, 'compare_closeup')
        if os.path.isdir(out):
            shutil.rmtree(out)
        turntable.main(['--input', 'arm', '--out', out, '--preview', '--bend', '120', '--closeup', 'auto',
                        '--methods', 'lbs,dqs,cor,heat'])
        cls.out = out

    def test_sheet(self):
        m = meta(self.out, 1)
        im = load_png(os.path.join(self.out, 'contact_sheet.png'))
        b0, b1 = m['regions']['body']
        self.assertEqual(empty_columns(im, m['regions']['rows']), [])
        self.assertIsNotNone(legend_bar(im, *m['regions']['legend']))
        # The cross-section draws the four outlines in their colours, counted below its key (the names in those
        # colours) and above its scale bar; the inset rings the joint.
        sec = compare().section
        r0, r1 = m['regions']['rows'][1]
        figure = [p for r in rows(im, r0 + compare().layout.HEADER_H + 50, r1 - 40) for p in r]
        for name in ('rest', 'LBS', 'DQS', 'COR'):
            c = sec.COLORS[name]
            self.assertGreater(sum(1 for p in figure if near(p, c, 8 / 255)), 60, 'no %s outline' % name)
        body = [p for r in rows(im, b0, b1) for p in r]
        # The inset rings the joint in orange (shaded by Workbench's studio light).
        self.assertTrue(any(p[0] > 0.7 and 0.45 < p[1] < 0.95 and p[2] < 0.25 for p in body), 'no ring in the inset')
        self.assertLessEqual(im.w, 1920)
        self.assertLessEqual(im.h, 1080)
        i = info(self.out)
        self.assertEqual(i['kind'], 'closeup')
        self.assertEqual(i['pose'], 'rest pose; forearm bent 120\u00b0')


class DifferenceColours(unittest.TestCase):
    """The difference modifier: per point |A - B| in world units, and the heat colour of |A - B| / scale."""

    def test_colours_follow_the_distance(self):
        cmp = compare()
        common.enable_addon()
        bpy.ops.wm.read_homefile(use_empty=True)
        sk = methods.load_skinlab(required=True)
        mesh, rig = arm.build()
        rig.scale = (2.0, 2.0, 2.0)  # world units: the distances double
        arm.twist(rig, 180.0)  # updates the view layer: the mesh's world matrix has the scale
        sk.add(mesh, method='DQS', armature=rig)
        scale = 0.3
        cmp.difference.add_modifier(mesh, scale)
        dg = bpy.context.evaluated_depsgraph_get()
        lbs, dqs = sk.deform(mesh, depsgraph=dg, method='LBS'), sk.deform(mesh, depsgraph=dg, method='DQS')
        cmp.difference.write_compare(mesh, lbs)
        bpy.context.view_layer.update()
        dg = bpy.context.evaluated_depsgraph_get()
        d = cmp.difference.distances(mesh, dg)
        me = mesh.evaluated_get(dg).data
        from array import array
        col = array('f', bytes(16 * len(me.vertices)))
        me.color_attributes[cmp.difference.HEAT_ATTR].data.foreach_get('color', col)
        worst_d = worst_c = 0.0
        for i in range(len(d)):
            want = 2.0 * sum((dqs[3 * i + k] - lbs[3 * i + k]) ** 2 for k in range(3)) ** 0.5
            worst_d = max(worst_d, abs(d[i] - want))
            c = cmp.colormap.color(want / scale)
            worst_c = max(worst_c, max(abs(col[4 * i + k] - c[k]) for k in range(3)))
        self.assertGreater(max(d), scale, 'the test pose must reach past the scale')
        self.assertLess(worst_d, 1e-5)
        self.assertLess(worst_c, 2e-3)
        cmp.difference.remove(mesh)
        self.assertIsNone(cmp.difference.find_modifier(mesh))


class Layout(unittest.TestCase):
    def test_grids_are_full_and_fit(self):
        lay = compare().layout
        for n in (1, 2, 3, 5, 7, 12, 24, 120):
            for cols, tw, th in ((3, 428, 560), (4, 320, 448), (3, 636, 300)):
                k, r, c, s = lay.pick_grid(n, cols, tw, th)
                self.assertEqual(k, r * c)
                self.assertLessEqual(k, n)
                w = c * (cols * int(tw * s) + (cols - 1) * lay.GAP) + (c - 1) * lay.GAP
                self.assertLessEqual(w, lay.REVIEW_W, (n, cols))
                self.assertLessEqual(lay.sheet_height(r, int(th * s)), lay.REVIEW_H, (n, cols))
                p = lay.picks(n, k, True)
                self.assertEqual(len(p), k)
                if n > 1 and k > 1:
                    self.assertEqual((p[0], p[-1]), (0, n - 1))


class FarmSplit(unittest.TestCase):
    """--frames START:END renders part of the frames; the run that completes them writes the sheet and video."""

    def test_split(self):
        common.enable_addon()
        args = ['--methods', 'lbs,dqs', '--orbit-frames', '3']
        out = run('compare_split', args + ['--frames', '2:3'])
        self.assertEqual(sorted(f for f in os.listdir(os.path.join(out, 'frames')) if f.endswith('.png')),
                         ['frame_0002.png', 'frame_0003.png'])
        self.assertFalse(os.path.exists(os.path.join(out, 'contact_sheet.png')))
        turntable.main(['--input', 'arm', '--out', out, '--resolution', '%dx%d' % (W, H)] + args + ['--frames', '1:1'])
        self.assertTrue(os.path.isfile(os.path.join(out, 'contact_sheet.png')))
        self.assertTrue(os.path.isfile(os.path.join(out, 'turntable.mp4')))
        whole = run('compare_whole', args + ['--no-video'])
        a = load_png(os.path.join(out, 'frames', 'frame_0002.png'))
        b = load_png(os.path.join(whole, 'frames', 'frame_0002.png'))
        self.assertEqual((a.w, a.h), (b.w, b.h))
        self.assertLess(max(abs(x - y) for x, y in zip(a.px, b.px)), 1.5 / 255)


class BadInput(unittest.TestCase):
    def test_messages(self):
        with self.assertRaises(load.InputError):
            load.load('/nonexistent/file.glb')
        with self.assertRaises(load.InputError):
            load.parse_pose('forearm=1,2')
        for bad in (['--frames', '5:2', '--orbit-frames', '4'], ['--methods', 'lbs,foo'], ['--heat', 'dqs'],
                    ['--heat-scale', '-3%'], ['--sweep', 'twist'], ['--clip', '--sweep', 'bend', '--bend', '9']):
            with self.assertRaises(SystemExit, msg=bad):
                turntable.parse_args(['--input', 'arm', '--out', common.SCRATCH] + bad)


if __name__ == '__main__':
    common.main()
