"""Baking for render farms (addon/bake.py): skinlab.bake.bake_pc2 and the Bake to PC2 operator.

A small animated rig is skinned with Skinlab and baked to PC2. Then a second Blender process (the same binary, with
--factory-startup and the add-on not enabled) opens the saved file and renders a frame; its pixels must equal the live
render of that frame with Skinlab active, and differ from the rest pose's render (so the comparison can fail).
The PC2 header and the file size are checked against the format.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import math  # noqa: E402
import struct  # noqa: E402
import subprocess  # noqa: E402
import unittest  # noqa: E402
from array import array  # noqa: E402

import bpy  # noqa: E402

skinlab = common.enable_addon()
from skinlab import bake  # noqa: E402

OUT = os.path.join(common.SCRATCH, "bake")
os.makedirs(OUT, exist_ok=True)
FRAMES = (1, 12)
CHECK_FRAMES = (7, 12)  # rendered live and on the "farm"
RINGS, SIDES = 16, 12

# Runs in the farm process before its command-line render (-o ... -f ...): it only reports what is loaded.
FARM_SCRIPT = r'''
import sys, bpy
obj = bpy.data.objects["Tube"]
mc = [m for m in obj.modifiers if m.type == 'MESH_CACHE']
enabled = [m.module for m in bpy.context.preferences.addons]
print("FARM skinlab_loaded=%s enabled=%s mesh_cache=%d" % (
    any("skinlab" in k for k in sys.modules), enabled, len(mc)))
'''


def build_rig():
    """A Z-up tube of RINGS x SIDES vertices, two bones along it, weights blending across the middle; the upper
    bone bends 80 degrees over the frame range, the lower one twists a little."""
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = FRAMES
    verts, faces = [], []
    for r in range(RINGS):
        z = 2.0 * r / (RINGS - 1)
        for s in range(SIDES):
            a = 2.0 * math.pi * s / SIDES
            verts.append((0.3 * math.cos(a), 0.3 * math.sin(a), z))
    for r in range(RINGS - 1):
        for s in range(SIDES):
            a, b = r * SIDES + s, r * SIDES + (s + 1) % SIDES
            faces.append((a, b, b + SIDES, a + SIDES))
    me = bpy.data.meshes.new("Tube")
    me.from_pydata(verts, [], faces)
    me.update()
    obj = bpy.data.objects.new("Tube", me)
    arm = bpy.data.objects.new("Rig", bpy.data.armatures.new("Rig"))
    scene.collection.objects.link(arm)
    scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode='EDIT')
    lower = arm.data.edit_bones.new("lower")
    lower.head, lower.tail = (0, 0, 0), (0, 0, 1)
    upper = arm.data.edit_bones.new("upper")
    upper.head, upper.tail = (0, 0, 1), (0, 0, 2)
    upper.parent, upper.use_connect = lower, True
    bpy.ops.object.mode_set(mode='OBJECT')
    g_lower, g_upper = obj.vertex_groups.new(name="lower"), obj.vertex_groups.new(name="upper")
    for i, (_, _, z) in enumerate(verts):
        t = min(max((z - 0.7) / 0.6, 0.0), 1.0)
        if t < 1.0:
            g_lower.add([i], 1.0 - t, 'REPLACE')
        if t > 0.0:
            g_upper.add([i], t, 'REPLACE')
    mod = obj.modifiers.new("Armature", 'ARMATURE')
    mod.object = arm
    obj.parent = arm
    for name, axis, angle in (("upper", 0, 80.0), ("lower", 2, 25.0)):
        pb = arm.pose.bones[name]
        pb.rotation_mode = 'XYZ'
        pb.rotation_euler = (0, 0, 0)
        pb.keyframe_insert("rotation_euler", frame=FRAMES[0])
        e = [0.0, 0.0, 0.0]
        e[axis] = math.radians(angle)
        pb.rotation_euler = e
        pb.keyframe_insert("rotation_euler", frame=FRAMES[1])

    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(cam)
    cam.location = (6.0, -6.0, 2.5)
    cam.rotation_euler = (math.radians(82.0), 0.0, math.radians(45.0))
    scene.camera = cam
    scene.render.engine = 'BLENDER_WORKBENCH'
    scene.render.resolution_x, scene.render.resolution_y = 160, 120
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = 'PNG'
    scene.render.image_settings.color_mode = 'RGB'
    scene.render.film_transparent = False
    return obj, arm


def render(path):
    bpy.context.scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    return load_pixels(path)


def load_pixels(path):
    img = bpy.data.images.load(path, check_existing=False)
    try:
        px = array('f', bytes(4 * len(img.pixels)))
        img.pixels.foreach_get(px)
        return px
    finally:
        bpy.data.images.remove(img)


def max_diff(a, b):
    assert len(a) == len(b), (len(a), len(b))
    return max(abs(x - y) for x, y in zip(a, b))


def changed_fraction(a, b, tol=0.05):
    pixels = len(a) // 4
    return sum(1 for p in range(pixels) if max(abs(a[4 * p + c] - b[4 * p + c]) for c in range(3)) > tol) / pixels


class BakeAndRenderWithoutAddon(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.obj, cls.arm = build_rig()
        skinlab.add(cls.obj, method='DQS', armature=cls.arm)
        scene = bpy.context.scene
        scene.frame_set(FRAMES[0])  # rotations are 0 there: the rest pose
        cls.rest_px = render(os.path.join(OUT, "rest.png"))
        cls.live_px, cls.live_pos = {}, {}
        for f in CHECK_FRAMES:
            scene.frame_set(f)
            cls.live_pos[f] = skinlab.deform(cls.obj)
            cls.live_px[f] = render(os.path.join(OUT, "live_%d.png" % f))
        scene.frame_set(3)
        cls.blend = os.path.join(OUT, "farm.blend")
        bpy.ops.wm.save_as_mainfile(filepath=cls.blend)
        cls.pc2 = os.path.join(OUT, "tube.pc2")
        if os.path.exists(cls.pc2):
            os.remove(cls.pc2)
        cls.written = bake.bake_pc2(cls.obj, "//tube.pc2")  # relative to the saved .blend, as a farm wants
        bpy.ops.wm.save_as_mainfile(filepath=cls.blend)
        cls.frame_after = scene.frame_current

        # A farm renders from the command line: blender -b FILE -o PATTERN -f FRAMES, nothing else installed.
        cls.farm_png = {}
        for f in CHECK_FRAMES:
            cls.farm_png[f] = os.path.join(OUT, "farm_%04d.png" % f)
            if os.path.exists(cls.farm_png[f]):
                os.remove(cls.farm_png[f])
        script = os.path.join(OUT, "farm_report.py")
        with open(script, "w") as fh:
            fh.write(FARM_SCRIPT)
        env = {k: v for k, v in os.environ.items() if not k.startswith("BLENDER_USER")}
        cls.farm = subprocess.run(
            [bpy.app.binary_path, "--background", "--factory-startup", "--python-exit-code", "1", cls.blend,
             "--python", script, "-o", os.path.join(OUT, "farm_####"), "-f", ",".join(map(str, CHECK_FRAMES))],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True, timeout=300, env=env)

    def test_pc2_header_and_size(self):
        self.assertEqual(self.written, self.pc2)
        n = len(self.obj.data.vertices)
        self.assertEqual(n, RINGS * SIDES)
        samples = FRAMES[1] - FRAMES[0] + 1
        with open(self.pc2, "rb") as f:
            head = f.read(32)
        magic, version, points, start, rate, count = struct.unpack("<12siiffi", head)
        self.assertEqual(magic, b"POINTCACHE2\0")
        self.assertEqual((version, points, start, rate, count), (1, n, float(FRAMES[0]), 1.0, samples))
        self.assertEqual(os.path.getsize(self.pc2), 32 + samples * n * 12)
        self.assertEqual(bake.read_pc2_header(self.pc2)["samples"], samples)

    def test_pc2_samples_are_the_live_positions(self):
        n = len(self.obj.data.vertices)
        for f in CHECK_FRAMES:
            with open(self.pc2, "rb") as fh:
                fh.seek(32 + (f - FRAMES[0]) * n * 12)
                sample = array('f')
                sample.fromfile(fh, 3 * n)
            if sys.byteorder != "little":
                sample.byteswap()
            self.assertLess(max_diff(sample, self.live_pos[f]), 1e-6, "frame %d" % f)
        # And the animation really moves the tube: the last frame is far from the rest.
        rest = array('f', [c for v in self.obj.data.vertices for c in v.co])
        self.assertGreater(max_diff(self.live_pos[CHECK_FRAMES[-1]], rest), 0.5)

    def test_modifiers_switched_to_mesh_cache(self):
        mods = self.obj.modifiers
        mc = bake.find_bake_modifier(self.obj)
        self.assertIsNotNone(mc)
        self.assertEqual((mc.cache_format, mc.time_mode, mc.play_mode), ('PC2', 'FRAME', 'SCENE'))
        self.assertEqual(mc.frame_start, bpy.context.scene.frame_start)
        self.assertEqual(mc.filepath, "//tube.pc2")
        self.assertTrue(mc.show_viewport and mc.show_render)
        for m in mods:
            if m.type == 'ARMATURE' or (m.type == 'NODES' and m.name.startswith("Skinlab")):
                self.assertFalse(m.show_viewport or m.show_render, m.name)
        self.assertEqual(self.frame_after, 3)  # the bake put the scene's frame back

    def test_farm_render_matches_live_render(self):
        self.assertEqual(self.farm.returncode, 0, self.farm.stdout[-3000:])
        line = [l for l in self.farm.stdout.splitlines() if l.startswith("FARM ")]
        self.assertEqual(len(line), 1, self.farm.stdout[-3000:])
        self.assertIn("skinlab_loaded=False", line[0])
        self.assertNotIn("skinlab", line[0].split("enabled=")[1].split(" mesh_cache")[0])
        self.assertIn("mesh_cache=1", line[0])
        for f in CHECK_FRAMES:
            self.assertTrue(os.path.exists(self.farm_png[f]), self.farm.stdout[-3000:])
            farm_px = load_pixels(self.farm_png[f])
            self.assertLessEqual(max_diff(farm_px, self.live_px[f]), 1.5 / 255.0, "frame %d" % f)
            # The posed frame does not look like the rest pose: this comparison could fail.
            self.assertGreater(changed_fraction(self.live_px[f], self.rest_px), 0.01, "frame %d" % f)


class BakeOperatorAndErrors(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.obj, cls.arm = build_rig()
        sub = cls.obj.modifiers.new("Subdivision", 'SUBSURF')
        sub.levels = sub.render_levels = 1
        skinlab.add(cls.obj, method='LBS', armature=cls.arm)

    def test_operator_bakes_a_range_before_the_subdivision(self):
        path = os.path.join(OUT, "operator.pc2")
        bpy.context.view_layer.objects.active = self.obj
        result = bpy.ops.skinlab.bake_pc2(filepath=path, use_scene_range=False, frame_start=4, frame_end=9,
                                          method='DQS', relative_path=False)
        self.assertEqual(result, {'FINISHED'})
        hdr = bake.read_pc2_header(path)
        self.assertEqual((hdr["samples"], hdr["start"]), (6, 4.0))
        self.assertEqual(os.path.getsize(path), 32 + 6 * len(self.obj.data.vertices) * 12)
        names = [m.type for m in self.obj.modifiers]
        self.assertLess(names.index('MESH_CACHE'), names.index('SUBSURF'))
        mc = bake.find_bake_modifier(self.obj)
        self.assertEqual(mc.frame_start, 4)  # sample 0 is frame 4
        # Frame 9 through the Mesh Cache equals Skinlab's own DQS at frame 9 (before the Subdivision).
        scene = bpy.context.scene
        scene.frame_set(9)
        want = skinlab.deform(self.obj, method='DQS')
        sub = self.obj.modifiers["Subdivision"]
        sub.show_viewport = False
        try:
            dg = bpy.context.evaluated_depsgraph_get()
            me = self.obj.evaluated_get(dg).to_mesh()
            got = array('f', bytes(12 * len(me.vertices)))
            me.vertices.foreach_get("co", got)
            self.obj.evaluated_get(dg).to_mesh_clear()
        finally:
            sub.show_viewport = True
        self.assertLess(max_diff(got, want), 1e-5)
        # A re-bake reuses the one Mesh Cache modifier and rewrites the file.
        result = bpy.ops.skinlab.bake_pc2(filepath=path, use_scene_range=True, relative_path=False)
        self.assertEqual(result, {'FINISHED'})
        self.assertEqual([m.type for m in self.obj.modifiers].count('MESH_CACHE'), 1)
        self.assertEqual(bake.read_pc2_header(path)["samples"], FRAMES[1] - FRAMES[0] + 1)
        self.assertEqual(bake.find_bake_modifier(self.obj).frame_start, FRAMES[0])
        # Back to live skinning.
        self.assertEqual(bpy.ops.skinlab.unbake(), {'FINISHED'})
        self.assertIsNone(bake.find_bake_modifier(self.obj))

    def test_empty_range_is_refused_and_changes_nothing(self):
        path = os.path.join(OUT, "empty.pc2")
        if os.path.exists(path):
            os.remove(path)
        before = [(m.name, m.show_viewport, m.show_render) for m in self.obj.modifiers]
        bpy.context.view_layer.objects.active = self.obj
        with self.assertRaises(RuntimeError) as ctx:
            bpy.ops.skinlab.bake_pc2(filepath=path, use_scene_range=False, frame_start=9, frame_end=4)
        self.assertIn("empty", str(ctx.exception))
        self.assertFalse(os.path.exists(path))
        self.assertEqual([(m.name, m.show_viewport, m.show_render) for m in self.obj.modifiers], before)

    def test_object_without_skinlab_or_bad_method_is_refused(self):
        plain = bpy.data.objects.new("Plain", self.obj.data.copy())
        bpy.context.scene.collection.objects.link(plain)
        try:
            with self.assertRaises(skinlab.SkinlabError) as ctx:
                bake.bake_pc2(plain, os.path.join(OUT, "plain.pc2"))
            self.assertIn("no Skinlab modifier", str(ctx.exception))
            self.assertFalse(os.path.exists(os.path.join(OUT, "plain.pc2")))
        finally:
            bpy.data.objects.remove(plain)
        with self.assertRaises(skinlab.SkinlabError) as ctx:
            bake.bake_pc2(self.obj, os.path.join(OUT, "bad_method.pc2"), method='CoR')
        self.assertIn("unknown method", str(ctx.exception))
        self.assertTrue(hasattr(bpy.types, "OBJECT_PT_skinlab_bake"))  # the panel under Skinlab's

    def test_undo_and_redo(self):
        self.assertIn('UNDO', bake.SKINLAB_OT_bake_pc2.bl_options)
        bpy.context.view_layer.objects.active = self.obj
        bpy.ops.ed.undo_push(message="before bake")
        path = os.path.join(OUT, "undo.pc2")
        self.assertEqual(bpy.ops.skinlab.bake_pc2(filepath=path, relative_path=False), {'FINISHED'})
        bpy.ops.ed.undo_push(message="Bake to PC2")  # what the UI does after an UNDO operator
        bpy.ops.ed.undo()
        obj = bpy.data.objects["Tube"]
        self.assertIsNone(bake.find_bake_modifier(obj))
        self.assertTrue(skinlab.skin.output.find_modifier(obj).show_render)
        bpy.ops.ed.redo()
        obj = bpy.data.objects["Tube"]
        self.assertIsNotNone(bake.find_bake_modifier(obj))
        self.assertFalse(skinlab.skin.output.find_modifier(obj).show_render)
        self.assertTrue(os.path.exists(path))  # the file is not undone: it is outside the .blend
        bake.unbake(obj)
        type(self).obj = obj

    def test_missing_folder_is_refused(self):
        with self.assertRaises(skinlab.SkinlabError) as ctx:
            bake.bake_pc2(self.obj, os.path.join(OUT, "no", "such", "folder", "x.pc2"))
        self.assertIn("does not exist", str(ctx.exception))
        self.assertIsNone(bake.find_bake_modifier(self.obj))


if __name__ == "__main__":
    common.main()
