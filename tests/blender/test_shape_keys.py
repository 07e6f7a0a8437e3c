"""Shape keys under Skinlab, against Blender's own stack (the keys, then the Armature modifier) on the same frames:
relative keys with animated and driven values, vertex-group masks, Relative To another key, mute, the slider range,
the pinned key, edits to a key in Edit and Sculpt Mode, keys added after Add, and absolute keys (refused)."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
import test_addon_rig as rig  # noqa: E402

import unittest  # noqa: E402
from array import array  # noqa: E402

import bpy  # noqa: E402

skinlab = common.enable_addon()
SkinlabError = skinlab.SkinlabError
FRAMES = (1, 7, 13, 20)


def add_keys(obj):
    """Basis plus four keys, each moving part of the mesh: "bulge" (a ring band outwards, masked by vertex group
    "mask"), "lift" (every third vertex up), "relative" (Relative To "lift"), "corrective" (driven by the upper
    bone's bend). Returns the Key."""
    obj.shape_key_add(name="Basis", from_mix=False)
    n = len(obj.data.vertices)
    co = array('f', bytes(12 * n))
    obj.data.vertices.foreach_get("co", co)
    mask = obj.vertex_groups.new(name="mask")
    for i in range(n):
        if co[3 * i + 2] > 0.8:
            mask.add([i], min(1.0, (co[3 * i + 2] - 0.8) * 2.0), 'REPLACE')

    def key(name, move, relative=None, group=""):
        kb = obj.shape_key_add(name=name, from_mix=False)
        d = array('f', co)
        for i in range(n):
            dx, dy, dz = move(i, co[3 * i], co[3 * i + 1], co[3 * i + 2])
            d[3 * i] += dx
            d[3 * i + 1] += dy
            d[3 * i + 2] += dz
        kb.data.foreach_set("co", d)
        if relative is not None:
            kb.relative_key = obj.data.shape_keys.key_blocks[relative]
        kb.vertex_group = group
        return kb

    key("bulge", lambda i, x, y, z: (0.4 * x, 0.4 * y, 0.0) if 0.6 < z < 1.5 else (0, 0, 0), group="mask")
    key("lift", lambda i, x, y, z: (0.0, 0.0, 0.15) if i % 3 == 0 else (0, 0, 0))
    key("relative", lambda i, x, y, z: ((0.1, 0.0, 0.15) if i % 3 == 0 else (0.1, 0, 0)) if z < 0.5 else (0, 0, 0),
        relative="lift")
    key("corrective", lambda i, x, y, z: (0.0, -0.2 * z, 0.0) if z > 0.9 else (0, 0, 0))
    obj.data.update()
    return obj.data.shape_keys


def animate(key, arm):
    kbs = key.key_blocks
    for frame, value in ((1, 0.0), (10, 1.0), (20, 0.3)):
        kbs["bulge"].value = value
        kbs["bulge"].keyframe_insert("value", frame=frame)
    for frame, value in ((1, 0.8), (13, -0.5), (20, 1.0)):
        kbs["lift"].value = value
        kbs["lift"].keyframe_insert("value", frame=frame)
    kbs["relative"].value = 0.6
    # The corrective follows the upper bone's bend (a driver reading the bone's X rotation).
    fc = kbs["corrective"].driver_add("value")
    drv = fc.driver
    drv.type = 'AVERAGE'
    var = drv.variables.new()
    var.type = 'TRANSFORMS'
    var.targets[0].id = arm
    var.targets[0].bone_target = "upper"
    var.targets[0].transform_type = 'ROT_X'
    var.targets[0].rotation_mode = 'AUTO'
    var.targets[0].transform_space = 'LOCAL_SPACE'
    rig.key_poses(arm, ((1, 0.0), (10, 1.2), (20, 0.4)))


class ShapeKeyTest(unittest.TestCase):
    def setUp(self):
        rig.clear_scene()
        self.obj, self.arm = rig.build_rig()
        self.key = add_keys(self.obj)
        animate(self.key, self.arm)
        bpy.context.scene.frame_set(1)
        self.diag = rig.diagonal(rig.rest(self.obj))

    def assertMatches(self, method, what):
        ref = rig.blender_reference(self.obj, method)
        got = rig.evaluated(self.obj)
        st = skinlab.status(self.obj)
        self.assertFalse(st["error"], st["status"])
        err = rig.max_error(got, ref) / self.diag
        self.assertLessEqual(err, rig.TOL[method], "%s (%s): %.3g of the diagonal off Blender's" % (what, method, err))
        return got, ref

    def keyed_frames(self, method):
        skinlab.add(self.obj, method=method)
        self.assertEqual(skinlab.skin.skins.peek(self.obj).input, 'SHAPES')
        seen = []
        for f in FRAMES:
            bpy.context.scene.frame_set(f)
            got, ref = self.assertMatches(method, "frame %d" % f)
            seen.append(got)
        # The keys do move the mesh between frames (else the comparison proves little).
        self.assertGreater(rig.max_error(seen[0], seen[1]) / self.diag, 0.05)
        # Without the keys Blender gives another shape: Skinlab is not matching a keyless mesh by accident.
        self.key.key_blocks["lift"].mute = True
        bpy.context.view_layer.update()
        muted, _ = self.assertMatches(method, "lift muted")
        self.assertGreater(rig.max_error(muted, seen[-1]) / self.diag, 1e-3)

    def test_keys_lbs(self):
        self.keyed_frames('LBS')

    def test_keys_dqs(self):
        self.keyed_frames('DQS')

    def test_driven_corrective_follows_the_bone(self):
        skinlab.add(self.obj, method='DQS')
        kb = self.key.key_blocks["corrective"]
        values = []
        for f in (1, 10):
            bpy.context.scene.frame_set(f)
            values.append(kb.value)
            self.assertMatches('DQS', "frame %d" % f)
        self.assertGreater(abs(values[1] - values[0]), 0.5)  # the driver did move it

    def test_slider_range_clamps_as_blender_does(self):
        kb = self.key.key_blocks["relative"]
        kb.slider_max = 0.4  # the value 0.6 is clamped to 0.4 by Blender
        bpy.context.view_layer.update()
        skinlab.add(self.obj, method='LBS')
        self.assertMatches('LBS', "slider_max below the value")
        kb.slider_min = -2.0
        kb.value = -1.5
        bpy.context.view_layer.update()
        self.assertMatches('LBS', "a negative value")

    def test_pinned_key(self):
        skinlab.add(self.obj, method='DQS')
        self.obj.show_only_shape_key = True
        for name in ("bulge", "lift", "relative"):  # "bulge" through its vertex group
            self.obj.active_shape_key_index = self.key.key_blocks.find(name)
            bpy.context.view_layer.update()
            self.assertMatches('DQS', "pinned %s" % name)
        self.key.key_blocks["relative"].mute = True  # a muted pinned key shows the Basis
        bpy.context.view_layer.update()
        self.assertMatches('DQS', "pinned muted")
        self.obj.show_only_shape_key = False
        bpy.context.view_layer.update()
        self.assertMatches('DQS', "unpinned")

    def test_key_setting_changes(self):
        skinlab.add(self.obj, method='LBS')
        bpy.context.scene.frame_set(13)
        kbs = self.key.key_blocks
        kbs["relative"].relative_key = kbs["Basis"]
        bpy.context.view_layer.update()
        self.assertMatches('LBS', "Relative To changed")
        kbs["lift"].vertex_group = "mask"
        bpy.context.view_layer.update()
        self.assertMatches('LBS', "a vertex group given")
        self.obj.shape_key_add(name="new", from_mix=True).value = 0.5  # a key added after Add
        bpy.context.view_layer.update()
        self.assertMatches('LBS', "a key added")

    def test_edit_mode_edit_of_a_key(self):
        skinlab.add(self.obj, method='DQS')
        bpy.context.scene.frame_set(10)
        before = rig.evaluated(self.obj)
        self.obj.active_shape_key_index = self.key.key_blocks.find("bulge")
        bpy.context.view_layer.objects.active = self.obj
        bpy.ops.object.mode_set(mode='EDIT')
        bpy.ops.mesh.select_all(action='SELECT')
        bpy.ops.transform.translate(value=(0.0, 0.0, 0.3))
        bpy.ops.object.mode_set(mode='OBJECT')
        got, _ = self.assertMatches('DQS', "after an Edit Mode edit of the key")
        self.assertGreater(rig.max_error(got, before) / self.diag, 1e-3)

    def test_sculpt_mode_round_trip(self):
        skinlab.add(self.obj, method='LBS')
        bpy.context.scene.frame_set(10)
        before = rig.evaluated(self.obj)
        bpy.context.view_layer.objects.active = self.obj
        bpy.ops.object.mode_set(mode='SCULPT')
        kb = self.key.key_blocks["bulge"]  # what a stroke on the active key does to its data
        co = array('f', bytes(12 * len(kb.data)))
        kb.data.foreach_get("co", co)
        for i in range(0, len(co), 3):
            co[i] *= 1.3
        kb.data.foreach_set("co", co)
        bpy.ops.object.mode_set(mode='OBJECT')
        got, _ = self.assertMatches('LBS', "after a Sculpt Mode round trip")
        self.assertGreater(rig.max_error(got, before) / self.diag, 1e-3)

    def test_a_new_bind_skins_the_keys_at_once(self):
        # A bone renamed binds again within the update it comes with; that update's write skins the key mix too,
        # not the rest (soak: tests/soak/found/bone_rename_new_name.py). Keys that no animation moves: nothing
        # else updates the mesh after that write.
        self.key.animation_data_clear()
        skinlab.add(self.obj, method='DQS')
        bpy.context.scene.frame_set(10)
        binds = skinlab.status(self.obj)["bind_count"]
        self.arm.data.bones["lower"].name = "shin"
        bpy.context.view_layer.update()
        self.assertIn("shin", self.obj.vertex_groups)
        self.assertGreater(skinlab.status(self.obj)["bind_count"], binds)
        got = rig.evaluated(self.obj)  # before the reference, whose modifier toggles update the skin again
        err = rig.max_error(got, rig.blender_reference(self.obj, 'DQS')) / self.diag
        self.assertLessEqual(err, rig.TOL['DQS'], "after a bone rename: %.3g of the diagonal off Blender's" % err)
        self.assertMatches('DQS', "after a bone rename")

    def test_scaled_dqs_pose_binds_again_with_the_keys(self):
        # A scaled bone under DQS binds again with its rest frames before the deform (Skin._ready): the keys stay
        # (soak: tests/soak/found/object_transform_after_bone_add.py raised an AttributeError in the handler).
        skinlab.add(self.obj, method='DQS')
        bpy.context.scene.frame_set(10)
        self.arm.pose.bones["lower"].scale = (1.2, 0.9, 1.3)
        self.obj.location.x += 0.4
        bpy.context.view_layer.update()
        got = rig.evaluated(self.obj)
        st = skinlab.status(self.obj)
        self.assertFalse(st["error"], st["status"])
        # What shows is the skin of the key mix, as a skin bound afresh computes it ...
        skinlab.skin.skins.drop(self.obj)
        fresh = skinlab.deform(self.obj)
        self.assertLessEqual(rig.max_error(got, fresh) / self.diag, 1e-6)
        # ... and Blender's (3.4 splits a scaled bone in Preserve Volume another way: test_reference_scaled_dqs.py)
        if bpy.app.version >= (4, 3, 0):
            self.assertMatches('DQS', "a scaled bone, the object moved")

    def test_absolute_keys_are_refused(self):
        self.key.use_relative = False
        with self.assertRaisesRegex(SkinlabError, "absolute shape keys .*turn Relative on"):
            skinlab.add(self.obj)
        self.assertIsNone(skinlab.skin.output.find_modifier(self.obj))
        self.assertTrue(self.obj.modifiers["Armature"].show_viewport)

    def test_a_fresh_bind_writes_the_keys_at_once(self):
        # Rebind (as a file opened or the add-on enabled again) binds and writes in one update: that first write
        # skins the key mix already, not the shape of the rest. Read before anything updates the scene again.
        skinlab.add(self.obj, method='DQS')
        bpy.context.scene.frame_set(13)
        skinlab.rebind(self.obj)
        self.assertEqual(skinlab.skin.skins.peek(self.obj).input, 'SHAPES')
        written = array('f', bytes(12 * len(self.obj.data.vertices)))
        self.obj.data.attributes[skinlab.skin.output.ATTRIBUTE].data.foreach_get("vector", written)
        ref = rig.blender_reference(self.obj, 'DQS')
        err = rig.max_error(written, ref) / self.diag
        self.assertLessEqual(err, rig.TOL['DQS'], "the write of Rebind: %.3g of the diagonal off Blender's" % err)

    def test_deform_reads_the_frame(self):
        # skinlab.deform (scripts, the bake) skins the same mix the modifier shows.
        skinlab.add(self.obj, method='LBS')
        bpy.context.scene.frame_set(13)
        got = skinlab.deform(self.obj)
        self.assertLessEqual(rig.max_error(got, rig.evaluated(self.obj)) / self.diag, 1e-7)


if __name__ == "__main__":
    common.main()
