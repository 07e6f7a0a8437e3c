"""The comparison tools: a small turntable run, its pixels, the heat map and the arm's twist radius ratio.

One small run of tools/turntable.py (the procedural arm, forearm twisted 180 degrees, 3 orbit frames at 64x48,
columns Skinlab LBS, Skinlab DQS and the heat map) in this process; then checks on what it wrote and on the numbers
behind it, computed again here with skinlab.deform.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import shutil  # noqa: E402
import unittest  # noqa: E402

import bpy  # noqa: E402

sys.path.insert(0, os.path.join(common.REPO, 'tools'))
import turntable  # noqa: E402
from comparison import arm, images, load, measure, methods  # noqa: E402

OUT = os.path.join(common.SCRATCH, 'turntable')
W, H = 64, 48
FRAMES = 3


def run_small_turntable():
    if os.path.isdir(OUT):
        shutil.rmtree(OUT)
    turntable.main(['--input', 'arm', '--twist', '180', '--methods', 'lbs,dqs,heat', '--out', OUT,
                    '--orbit-frames', str(FRAMES), '--resolution', '%dx%d' % (W, H), '--backend', 'skinlab'])


def window(buf, w, x0, x1, y0, y1):
    """RGB floats of the pixels in [x0, x1) x [y0, y1)."""
    out = []
    for y in range(y0, y1):
        for x in range(x0, x1):
            k = 4 * (y * w + x)
            out.append(tuple(buf[k:k + 3]))
    return out


class TurntableOutputs(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        common.enable_addon()
        run_small_turntable()

    def test_frames_sheet_video(self):
        for i in range(1, FRAMES + 1):
            w, h, _ = images.load(os.path.join(OUT, 'frames', 'frame_%04d.png' % i))
            self.assertEqual((w, h), (3 * W + 2 * 2, H), 'three columns with 2-pixel gaps')
        sw, sh, _ = images.load(os.path.join(OUT, 'contact_sheet.png'))
        self.assertGreaterEqual(sw, 3 * W)
        self.assertGreaterEqual(sh, H)
        vid = os.path.join(OUT, 'turntable.mp4')
        self.assertTrue(os.path.isfile(vid), 'no video written')
        with open(vid, 'rb') as f:
            head = f.read(12)
        self.assertEqual(head[4:8], b'ftyp', 'not an MP4 file')
        self.assertGreater(os.path.getsize(vid), 1000)
        probe = shutil.which('ffprobe')  # on the host; the chroots may lack it
        if probe:
            import subprocess
            info = subprocess.run([probe, '-v', 'error', '-select_streams', 'v:0', '-count_frames', '-show_entries',
                                   'stream=codec_name,width,height,nb_read_frames', '-of', 'default=nw=1', vid],
                                  capture_output=True, text=True, check=True).stdout
            self.assertIn('codec_name=h264', info)
            self.assertIn('width=%d' % (3 * W + 2 * 2), info)
            self.assertIn('nb_read_frames=%d' % FRAMES, info)
        with open(os.path.join(OUT, 'info.txt'), encoding='utf-8') as f:
            self.assertIn('backend skinlab', f.read())

    def test_columns_differ_at_twisted_joint(self):
        # Orbit frame 1 looks at the front of the arm: the elbow is the middle of the tile.
        _, _, lbs = images.load(os.path.join(OUT, 'tiles', 'lbs_0001.png'))
        _, _, dqs = images.load(os.path.join(OUT, 'tiles', 'dqs_0001.png'))
        mid_l = window(lbs, W, W // 2 - 4, W // 2 + 4, H // 2 - 6, H // 2 + 6)
        mid_d = window(dqs, W, W // 2 - 4, W // 2 + 4, H // 2 - 6, H // 2 + 6)
        diff = [max(abs(a - b) for a, b in zip(p, q)) for p, q in zip(mid_l, mid_d)]
        self.assertGreater(sum(1 for d in diff if d > 0.1), len(diff) // 10,
                           'LBS and DQS look the same at the twisted elbow')
        # Away from the joint (the forearm, a quarter tile to the right, arm height) they agree closely.
        far_l = window(lbs, W, W - 14, W - 8, H // 2 - 2, H // 2 + 2)
        far_d = window(dqs, W, W - 14, W - 8, H // 2 - 2, H // 2 + 2)
        far = [max(abs(a - b) for a, b in zip(p, q)) for p, q in zip(far_l, far_d)]
        self.assertLess(max(far), 0.05)
        bg = window(lbs, W, 0, 2, 0, 2)[0]
        self.assertTrue(any(max(abs(a - b) for a, b in zip(p, bg)) > 0.2 for p in far_l), 'the arm is not in view')

    def test_heat_tile_red_at_joint_blue_far(self):
        _, _, heat = images.load(os.path.join(OUT, 'tiles', 'heat_0001.png'))
        mid = window(heat, W, W // 2 - 1, W // 2 + 1, H // 2 - 1, H // 2 + 1)
        far = window(heat, W, W - 12, W - 10, H // 2 - 1, H // 2 + 1)
        self.assertTrue(all(p[0] > p[2] + 0.3 for p in mid), 'joint not red: %r' % mid)
        self.assertTrue(all(p[2] > p[0] + 0.1 for p in far), 'forearm not blue: %r' % far)


class ArmNumbers(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        sk = common.enable_addon()
        meshes, cls.rig = load.load('arm')
        cls.ob = meshes[0]
        common.enable_addon()  # the factory reset in load() turned it off
        cls.sk = methods.load_skinlab(required=True)
        cls.sk.add(cls.ob, method='DQS', armature=cls.rig)
        cls.rest = methods.rest_positions(cls.ob)
        del sk

    def deform(self, method):
        return self.sk.deform(self.ob, depsgraph=bpy.context.evaluated_depsgraph_get(), method=method)

    def test_mesh_closed(self):
        self.assertTrue(measure.is_closed(self.rest, [tuple(p.vertices) for p in self.ob.data.polygons]))

    def test_heat_nonzero_at_joint_zero_far(self):
        arm.twist(self.rig, 180.0)
        d = measure.distances(self.deform('LBS'), self.deform('DQS'))
        xs = self.rest[0::3]
        joint = [d[i] for i, x in enumerate(xs) if abs(x) < 0.03]
        far = [d[i] for i, x in enumerate(xs) if abs(x) > arm.BLEND + 0.05]
        self.assertTrue(joint and far)
        self.assertGreater(min(joint), 0.5 * arm.RADIUS)
        self.assertLess(max(far), 1e-4)
        colors = measure.heat_colors(d, max(d))
        i_joint = min(range(len(xs)), key=lambda i: abs(xs[i]))
        i_far = min(range(len(xs)), key=lambda i: abs(xs[i] - 1.0))
        self.assertGreater(colors[4 * i_joint], 0.9)       # red
        self.assertLess(colors[4 * i_far], 0.1)            # dark blue

    def test_twist_radius_ratio(self):
        ring = [i for i in range(len(self.rest) // 3) if abs(self.rest[3 * i]) <= arm.BLEND]
        arm.twist(self.rig, 180.0)
        lbs = measure.radius_ratio(self.rest, self.deform('LBS'), ring, (0, 0, 0), (1, 0, 0))
        dqs = measure.radius_ratio(self.rest, self.deform('DQS'), ring, (0, 0, 0), (1, 0, 0))
        self.assertLess(lbs, 0.1)
        self.assertGreater(dqs, 0.95)
        arm.twist(self.rig, 90.0)
        lbs90 = measure.radius_ratio(self.rest, self.deform('LBS'), ring, (0, 0, 0), (1, 0, 0))
        self.assertAlmostEqual(lbs90, 0.7071, delta=0.02)  # cos(45 degrees): half the twist at the mid ring

    def test_volume(self):
        tris = measure.triangles([tuple(p.vertices) for p in self.ob.data.polygons])
        v0 = measure.signed_volume(self.rest, tris)
        self.assertGreater(v0, 0.0, 'faces wound inward')
        arm.twist(self.rig, 180.0)
        lbs = measure.signed_volume(self.deform('LBS'), tris) / v0 - 1.0
        dqs = measure.signed_volume(self.deform('DQS'), tris) / v0 - 1.0
        self.assertLess(lbs, -0.05)
        self.assertLess(abs(dqs), 0.01)


class FarmSplit(unittest.TestCase):
    """--frames START:END renders part of the orbit; the call that completes it writes the sheet and video."""

    def test_split(self):
        out = os.path.join(common.SCRATCH, 'turntable_split')
        if os.path.isdir(out):
            shutil.rmtree(out)
        common.enable_addon()
        args = ['--input', 'arm', '--methods', 'lbs,dqs', '--out', out, '--orbit-frames', '3', '--resolution', '32x24']
        turntable.main(args + ['--frames', '2:3'])
        self.assertEqual(sorted(os.listdir(os.path.join(out, 'frames'))), ['frame_0002.png', 'frame_0003.png'])
        self.assertFalse(os.path.exists(os.path.join(out, 'contact_sheet.png')))
        self.assertFalse(os.path.exists(os.path.join(out, 'turntable.mp4')))
        turntable.main(args + ['--frames', '1:1'])
        self.assertTrue(os.path.isfile(os.path.join(out, 'contact_sheet.png')))
        self.assertTrue(os.path.isfile(os.path.join(out, 'turntable.mp4')))
        # The two jobs saw the same orbit: frame 2 of a whole run equals frame 2 of the split one.
        whole = os.path.join(common.SCRATCH, 'turntable_whole')
        turntable.main(args[:5] + [whole] + args[6:] + ['--no-video'])
        _, _, a = images.load(os.path.join(out, 'frames', 'frame_0002.png'))
        _, _, b = images.load(os.path.join(whole, 'frames', 'frame_0002.png'))
        self.assertLess(max(abs(x - y) for x, y in zip(a, b)), 1.5 / 255)


class Sweep(unittest.TestCase):
    """--sweep twist: each frame re-poses the joint and Skinlab re-deforms every column before it renders."""

    def test_twist_sweep(self):
        out = os.path.join(common.SCRATCH, 'turntable_sweep')
        if os.path.isdir(out):
            shutil.rmtree(out)
        common.enable_addon()
        turntable.main(['--input', 'arm', '--sweep', 'twist', '--twist', '180', '--methods', 'lbs,dqs', '--out', out,
                        '--orbit-frames', '3', '--resolution', '%dx%d' % (W, H), '--backend', 'skinlab'])
        self.assertTrue(os.path.isfile(os.path.join(out, 'sweep.mp4')))
        tile = lambda k, i: images.load(os.path.join(out, 'tiles', '%s_%04d.png' % (k, i)))[2]  # noqa: E731
        box = (W // 2 - 4, W // 2 + 4, H // 2 - 6, H // 2 + 6)

        def change(k):
            a, b = window(tile(k, 1), W, *box), window(tile(k, 3), W, *box)
            return max(max(abs(x - y) for x, y in zip(p, q)) for p, q in zip(a, b))
        # LBS pinches as the twist grows; DQS turns a round arm about its own axis, which looks the same.
        self.assertGreater(change('lbs'), 0.2)
        self.assertLess(change('dqs'), 0.1)


class BadInput(unittest.TestCase):
    def test_messages(self):
        with self.assertRaises(load.InputError):
            load.load('/nonexistent/file.glb')
        with self.assertRaises(load.InputError):
            load.parse_pose('forearm=1,2')
        with self.assertRaises(SystemExit):
            turntable.parse_args(['--input', 'arm', '--out', OUT, '--frames', '5:2', '--orbit-frames', '4'])
        with self.assertRaises(SystemExit):
            turntable.parse_args(['--input', 'arm', '--out', OUT, '--methods', 'lbs,foo'])


if __name__ == '__main__':
    common.main()
