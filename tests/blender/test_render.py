"""Command-line renders (`blender -b FILE.blend -f N` and `-a`) with Skinlab against the Armature modifier's.

This process builds the scene (CesiumMan walking, orthographic camera, Workbench, 96x128, single colour) and saves
  ref_LBS.blend / ref_DQS.blend   Armature modifier, Preserve Volume off / on
  skin_LBS.blend / skin_DQS.blend Skinlab (skinlab.add) standing in for it
  rest.blend                      Armature modifier off: the rest pose
then renders each in a fresh Blender of the same version. The Skinlab ones get the add-on enabled on the command
line after the file is loaded (--python-expr, then -f), as a render farm would. The rendered PNGs are read back
here with bpy.data.images.load. Pass: each Skinlab frame equals the Armature modifier's within a tiny tolerance,
and the frames differ from the rest pose and from each other, and the Skinlab file rendered without the add-on
differs (so the test can fail).
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import shutil  # noqa: E402
import subprocess  # noqa: E402
import unittest  # noqa: E402
from array import array  # noqa: E402

import bpy  # noqa: E402
from mathutils import Vector  # noqa: E402

import reference as ref  # noqa: E402

# One folder a process: a second run of this file (another engineer's) must not delete this one's frames.
OUT = os.path.join(common.SCRATCH, "render-%d" % os.getpid())
FRAME = 17                 # the -f frame: mid-stride
RANGE = (6, 9)             # the -a range
SIZE = (96, 128)
# Positions agree to 1e-5 of the diagonal (test_reference_gltf), about 1e-3 of a pixel here: with anti-aliasing off
# a pixel flips only where an edge passes within that of its centre, so allow a handful of pixels.
MAX_DIFF_PIXELS = 0.001    # fraction of pixels that may differ by more than 1.5/255


def enable_expr():
    # Enable the built add-on in the render process, as common.enable_addon does here.
    return ("import sys, addon_utils; sys.path.insert(0, %r); "
            "m = addon_utils.enable('skinlab', default_set=True, handle_error=None); "
            "assert m is not None, 'skinlab add-on did not enable'" % common.BUILD)


def build_scene(skinlab):
    meshes, arm = ref.import_gltf("CesiumMan.glb")
    obj = meshes[0]
    scene = bpy.context.scene
    frames = ref.play_clip(arm, ref.clips(arm)[0])
    scene.frame_start, scene.frame_end = frames[0], frames[-1]
    # Frame the walk: the world bounding box over the clip.
    lo, hi = Vector((1e9,) * 3), Vector((-1e9,) * 3)
    for f in frames[::4]:
        scene.frame_set(f)
        pos = ref.evaluated_positions(obj)
        mw = obj.matrix_world
        for i in range(0, len(pos), 3 * 7):
            p = mw @ Vector(pos[i:i + 3])
            lo = Vector(map(min, lo, p))
            hi = Vector(map(max, hi, p))
    centre, size = (lo + hi) / 2, hi - lo
    cam_data = bpy.data.cameras.new("Cam")
    cam_data.type = 'ORTHO'
    cam_data.ortho_scale = 1.1 * max(size.x, size.z) if max(size.x, size.z) > 0 else 1.0
    cam = bpy.data.objects.new("Cam", cam_data)
    scene.collection.objects.link(cam)
    # Looking along +Y, slightly from the side so that both legs show.
    cam.location = centre + Vector((0.3, -3.0, 0.0)) * max(size) * 2
    cam.rotation_euler = (Vector(centre) - cam.location).to_track_quat('-Z', 'Y').to_euler()
    cam_data.clip_end = 100 * max(size)
    scene.camera = cam
    r = scene.render
    r.engine = 'BLENDER_WORKBENCH'
    r.resolution_x, r.resolution_y, r.resolution_percentage = SIZE[0], SIZE[1], 100
    r.image_settings.file_format = 'PNG'
    r.image_settings.color_mode = 'RGBA'
    r.image_settings.color_depth = '8'
    r.film_transparent = True
    r.use_file_extension = True
    scene.view_settings.view_transform = 'Standard'
    scene.display.shading.light = 'STUDIO'
    scene.display.shading.color_type = 'SINGLE'
    scene.display.render_aa = 'OFF'  # no sample jitter: a pixel is in or out
    return obj, arm


def save_variants(skinlab, obj, arm):
    """Save the five .blend files; returns {name: path}."""
    mod = ref.armature_modifier(obj)
    paths = {}

    def save(name):
        p = os.path.join(OUT, name + ".blend")
        bpy.ops.wm.save_as_mainfile(filepath=p, copy=True, compress=False)
        paths[name] = p

    for method in ('LBS', 'DQS'):
        mod.use_deform_preserve_volume = (method == 'DQS')
        save("ref_" + method)
    mod.use_deform_preserve_volume = False
    mod.show_render = mod.show_viewport = False
    save("rest")
    mod.show_render = mod.show_viewport = True
    for method in ('LBS', 'DQS'):
        skinlab.add(obj, method=method, armature=arm)
        # Save on another frame than the one rendered: the file must not carry the right pose by chance.
        bpy.context.scene.frame_set(RANGE[1] + 20)
        save("skin_" + method)
        skinlab.remove(obj)
    return paths


def render(blend, name, frames, with_addon):
    """Render BLEND in a fresh Blender (this one's binary); returns {frame: png path}."""
    out = os.path.join(OUT, name + "_")
    for f in frames:
        p = "%s%04d.png" % (out, f)
        if os.path.exists(p):
            os.remove(p)
    cmd = [bpy.app.binary_path, "--background", "--factory-startup", blend, "--python-exit-code", "1"]
    if with_addon:
        cmd += ["--python-expr", enable_expr()]
    cmd += ["-o", out + "####", "-F", "PNG", "-x", "1"]
    if len(frames) == 1:
        cmd += ["-f", str(frames[0])]
    else:
        cmd += ["-s", str(frames[0]), "-e", str(frames[-1]), "-a"]
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=300)
    log = proc.stdout.decode("utf-8", "replace")
    with open(os.path.join(OUT, name + ".log"), "w") as fh:
        fh.write(" ".join(cmd) + "\n" + log)
    if proc.returncode != 0:
        raise AssertionError("render of %s exited %d:\n%s" % (name, proc.returncode, log[-3000:]))
    if "Traceback" in log or "Error:" in log:
        # A handler's exception during a render exits 0 with the frame saved: the log is the only trace.
        raise AssertionError("render of %s printed an error:\n%s" % (name, log[-3000:]))
    result = {}
    for f in frames:
        p = "%s%04d.png" % (out, f)
        if not os.path.exists(p):
            raise AssertionError("render of %s wrote no %s:\n%s" % (name, p, log[-2000:]))
        result[f] = p
    return result


def pixels(path):
    img = bpy.data.images.load(path, check_existing=False)
    try:
        w, h = img.size
        buf = array('f', bytes(4 * 4 * w * h))
        img.pixels.foreach_get(buf)
    finally:
        bpy.data.images.remove(img)
    return (w, h), buf


def diff(a, b):
    """(largest channel difference, fraction of pixels off by more than 1/255, fraction of covered pixels)."""
    (sa, pa), (sb, pb) = a, b
    if sa != sb:
        raise AssertionError("image sizes differ: %s vs %s" % (sa, sb))
    worst, off, covered = 0.0, 0, 0
    n = sa[0] * sa[1]
    for i in range(0, 4 * n, 4):
        d = max(abs(pa[i + c] - pb[i + c]) for c in range(4))
        worst = max(worst, d)
        if d > 1.5 / 255.0:
            off += 1
        if pa[i + 3] > 0.5 or pb[i + 3] > 0.5:
            covered += 1
    return worst, off / n, covered / n


class RenderTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        skinlab = common.enable_addon()
        shutil.rmtree(OUT, ignore_errors=True)
        os.makedirs(OUT)
        obj, arm = build_scene(skinlab)
        cls.paths = save_variants(skinlab, obj, arm)
        cls.rest = pixels(render(cls.paths["rest"], "rest", [FRAME], False)[FRAME])
        cls.unfinished = 0

    @classmethod
    def tearDownClass(cls):
        # Keep the frames of a failed run for a look; otherwise leave nothing behind.
        if cls.unfinished == 0:
            shutil.rmtree(OUT, ignore_errors=True)
        else:
            print("render test: frames kept in %s" % OUT)

    def check(self, method, frames):
        type(self).unfinished += 1
        tag = "%s_%s" % (method, "f" if len(frames) == 1 else "a")
        want = render(self.paths["ref_" + method], "ref_" + tag, frames, False)
        got = render(self.paths["skin_" + method], "skin_" + tag, frames, True)
        other = None
        if len(frames) == 1:
            # The other method's reference must look different, or a swapped method would pass.
            other = render(self.paths["ref_" + ('DQS' if method == 'LBS' else 'LBS')], "other_" + tag, frames, False)
        prev = None
        for f in frames:
            r, g = pixels(want[f]), pixels(got[f])
            worst, off, covered = diff(r, g)
            rest_off = diff(r, self.rest)[1]
            print("  render %s frame %d: max channel diff %.4f, %.4f of pixels off; %.3f covered; "
                  "%.3f of pixels differ from the rest pose" % (method, f, worst, off, covered, rest_off))
            self.assertGreater(covered, 0.05, "frame %d: the character is not in the picture" % f)
            self.assertGreater(rest_off, 0.01, "frame %d: the reference looks like the rest pose" % f)
            if prev is not None:
                self.assertGreater(diff(prev, r)[1], 0.0005, "frames %d and %d render alike" % (f - 1, f))
            prev = r
            if other is not None:
                swapped = diff(pixels(other[f]), g)[1]
                print("  render %s frame %d: %.4f of pixels differ from the other method's reference"
                      % (method, f, swapped))
                self.assertGreater(swapped, 10 * MAX_DIFF_PIXELS, "frame %d: LBS and DQS render alike" % f)
            self.assertLessEqual(off, MAX_DIFF_PIXELS, "%s frame %d: %.4f of pixels differ (max channel diff %.3f)"
                                 % (method, f, off, worst))
        type(self).unfinished -= 1

    def test_frame_lbs(self):
        self.check('LBS', [FRAME])

    def test_frame_dqs(self):
        self.check('DQS', [FRAME])

    def test_without_addon_is_wrong(self):
        # The control: the Skinlab file rendered without the add-on shows the pose it was saved with (another
        # frame), so the matches above are the add-on's work in the render process.
        type(self).unfinished += 1
        want = pixels(render(self.paths["ref_DQS"], "ref_DQS_f", [FRAME], False)[FRAME])
        stale = pixels(render(self.paths["skin_DQS"], "noaddon_DQS_f", [FRAME], False)[FRAME])
        off = diff(want, stale)[1]
        print("  render without the add-on: %.4f of pixels differ from the reference" % off)
        self.assertGreater(off, 10 * MAX_DIFF_PIXELS, "the saved file renders right without the add-on")
        type(self).unfinished -= 1

    def test_animation_dqs(self):
        self.check('DQS', list(range(RANGE[0], RANGE[1] + 1)))

    def test_animation_lbs(self):
        self.check('LBS', list(range(RANGE[0], RANGE[1] + 1)))


if __name__ == "__main__":
    common.main()
