"""Bad input gets a clear SkinlabError or status / report, never a crash, and loses nothing."""
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
import test_addon_rig as rig  # noqa: E402

import unittest  # noqa: E402

import bpy  # noqa: E402
from mathutils import Quaternion  # noqa: E402

skinlab = common.enable_addon()
SkinlabError = skinlab.SkinlabError


def move_first(obj, mod):
    if hasattr(obj.modifiers, "move"):  # 4.0+
        obj.modifiers.move(list(obj.modifiers).index(mod), 0)
    else:
        with bpy.context.temp_override(object=obj):
            bpy.ops.object.modifier_move_to_index(modifier=mod.name, index=0)


class ErrorTest(unittest.TestCase):
    def setUp(self):
        rig.clear_scene()
        self.obj, self.arm = rig.build_rig()
        rig.pose_rig(self.arm)
        self.rest = rig.rest(self.obj)
        self.diag = rig.diagonal(self.rest)

    def assertUntouched(self, obj=None):
        """A refused add() left the object as it was: no Skinlab, the Armature modifier on, the mesh's own data."""
        obj = obj or self.obj
        self.assertIsNone(skinlab.skin.output.find_modifier(obj))
        self.assertTrue(obj.modifiers["Armature"].show_viewport)
        self.assertNotIn("skinlab_position", obj.data.attributes)
        self.assertEqual(rig.rest(obj), self.rest)

    def assertStatusError(self, words):
        st = skinlab.status(self.obj)
        self.assertTrue(st["error"], "no error status: %r" % st["status"])
        self.assertIn(words, st["status"])
        self.assertTrue(self.obj.skinlab.status_error)
        self.assertEqual(self.obj.skinlab.status, st["status"])

    def assertMatches(self, method, what=""):
        ref = rig.blender_reference(self.obj, method)
        err = rig.max_error(rig.evaluated(self.obj), ref) / self.diag
        self.assertLessEqual(err, rig.TOL[method], "%s: %.3g off Blender's" % (what, err))

    def test_missing_library_is_reported(self):
        # The real condition, not a stand-in: the binding pointed at a library folder with nothing in it.
        native = skinlab.core.native
        saved = native.LIB_DIR, native._lib, native._context
        nowhere = os.path.join(common.SCRATCH, "nowhere")
        missing = native.library_path(native.platform_tag(), nowhere)
        native.LIB_DIR, native._lib, native._context = nowhere, None, None
        try:
            with self.assertRaisesRegex(SkinlabError, r"C library is missing \(%s\)" % re.escape(missing)):
                skinlab.add(self.obj)
            self.assertUntouched()
            bpy.context.view_layer.objects.active = self.obj
            with self.assertRaisesRegex(RuntimeError, re.escape(missing)):  # the operator's report names the file
                bpy.ops.skinlab.add()
            self.assertUntouched()
        finally:
            native.LIB_DIR, native._lib, native._context = saved

    def test_no_vertex_groups(self):
        self.obj.vertex_groups.clear()
        with self.assertRaisesRegex(SkinlabError, "no vertex groups"):
            skinlab.add(self.obj)
        with self.assertRaisesRegex(SkinlabError, "no vertex groups"):
            skinlab.deform(self.obj)
        self.assertUntouched()

    def test_operator_reports_instead_of_raising(self):
        self.obj.vertex_groups.clear()
        bpy.context.view_layer.objects.active = self.obj
        # In the background a CANCELLED operator with an ERROR report surfaces as RuntimeError carrying the report.
        with self.assertRaisesRegex(RuntimeError, "no vertex groups"):
            bpy.ops.skinlab.add()
        self.assertUntouched()

    def test_groups_name_no_deform_bone(self):
        for vg in self.obj.vertex_groups:
            vg.name = "x_" + vg.name
        with self.assertRaisesRegex(SkinlabError, "names a deform bone"):
            skinlab.add(self.obj)
        self.assertUntouched()

    def test_not_a_mesh_and_bad_arguments(self):
        with self.assertRaisesRegex(SkinlabError, "not a mesh"):
            skinlab.add(self.arm)
        with self.assertRaisesRegex(SkinlabError, "unknown method"):
            skinlab.add(self.obj, method='XYZ')
        with self.assertRaisesRegex(SkinlabError, "armature"):
            skinlab.add(self.obj, armature=self.obj)
        with self.assertRaises(SkinlabError):
            skinlab.deform("Rig")
        self.assertUntouched()

    def test_no_armature(self):
        self.obj.modifiers["Armature"].object = None
        with self.assertRaisesRegex(SkinlabError, "no armature"):
            skinlab.add(self.obj)

    def test_armature_deleted_then_renamed(self):
        skinlab.add(self.obj, method='LBS')
        self.arm.name = "Renamed"  # a rename keeps working
        self.arm.pose.bones["upper"].rotation_quaternion = Quaternion((0, 1, 0), 0.5)
        bpy.context.view_layer.update()
        self.assertFalse(skinlab.status(self.obj)["error"], skinlab.status(self.obj)["status"])
        self.assertMatches('LBS', "after renaming the armature")
        last = rig.evaluated(self.obj)
        bpy.data.objects.remove(self.arm)
        bpy.context.view_layer.update()
        bpy.context.scene.frame_set(5)
        self.assertStatusError("armature")
        self.assertEqual(rig.evaluated(self.obj), last)  # the last pose stays
        with self.assertRaisesRegex(SkinlabError, "armature"):
            skinlab.deform(self.obj)
        skinlab.remove(self.obj)  # still removable
        self.assertIsNone(skinlab.skin.output.find_modifier(self.obj))

    def test_geometry_changing_modifier_before(self):
        sub = self.obj.modifiers.new("Subdivision", 'SUBSURF')
        move_first(self.obj, sub)
        self.assertEqual(self.obj.modifiers[0].name, "Subdivision")
        with self.assertRaisesRegex(SkinlabError, "Subdivision"):
            skinlab.add(self.obj)
        self.assertUntouched()
        # After Skinlab it is fine: it subdivides the skinned mesh.
        self.obj.modifiers.remove(sub)
        skinlab.add(self.obj, method='LBS')
        sub = self.obj.modifiers.new("Subdivision", 'SUBSURF')
        bpy.context.view_layer.update()
        self.assertFalse(skinlab.status(self.obj)["error"])
        # Moved first, it is reported on the next update and the last pose stays.
        move_first(self.obj, sub)
        self.arm.pose.bones["upper"].rotation_quaternion = Quaternion((0, 1, 0), 0.5)
        bpy.context.view_layer.update()
        self.assertStatusError("Subdivision")

    def test_unnormalised_and_zero_weights(self):
        # Scale every weight down and zero one ring: Blender normalises on the fly and leaves the zero ring at rest.
        lower, upper = self.obj.vertex_groups["lower"], self.obj.vertex_groups["upper"]
        for v in self.obj.data.vertices:
            for g in v.groups:
                if g.group in (lower.index, upper.index):
                    g.weight *= 0.3
        for i in range(16 * 5, 16 * 6):
            lower.add([i], 0.0, 'REPLACE')
            upper.remove([i])
        bpy.context.view_layer.update()
        for method in ('LBS', 'DQS'):
            skinlab.add(self.obj, method=method)
            self.assertMatches(method, "scaled and zero weights")
            got = rig.evaluated(self.obj)
            self.assertEqual(got[3 * 16 * 5:3 * 16 * 6], self.rest[3 * 16 * 5:3 * 16 * 6])

    def test_nan_pose(self):
        self.arm.pose.bones["upper"].rotation_quaternion = (float('nan'),) * 4
        bpy.context.view_layer.update()
        with self.assertRaisesRegex(SkinlabError, "NaN"):
            skinlab.add(self.obj, method='DQS')
        self.assertUntouched()
        rig.pose_rig(self.arm)
        skinlab.add(self.obj, method='DQS')
        last = rig.evaluated(self.obj)
        self.arm.pose.bones["upper"].rotation_quaternion = (float('nan'),) * 4
        bpy.context.view_layer.update()
        self.assertStatusError("NaN")
        with self.assertRaisesRegex(SkinlabError, "NaN"):
            skinlab.deform(self.obj)
        self.assertEqual(rig.evaluated(self.obj), last)  # nothing written
        self.arm.pose.bones["upper"].rotation_quaternion = (1.0, 0.0, 0.0, 0.0)
        bpy.context.view_layer.update()
        self.assertFalse(skinlab.status(self.obj)["error"])
        self.assertMatches('DQS', "after the NaN went away")

    def test_absolute_shape_keys(self):
        # Relative keys are skinned (test_shape_keys.py); absolute ones (Relative off) are refused, before and
        # after Add.
        self.obj.shape_key_add(name="Basis")
        self.obj.shape_key_add(name="Key 1")
        self.obj.data.shape_keys.use_relative = False
        with self.assertRaisesRegex(SkinlabError, "absolute shape keys"):
            skinlab.add(self.obj)
        self.assertIsNone(skinlab.skin.output.find_modifier(self.obj))
        self.obj.data.shape_keys.use_relative = True
        skinlab.add(self.obj)
        self.obj.data.shape_keys.use_relative = False
        bpy.context.scene.frame_set(3)
        self.assertStatusError("absolute shape keys")

    def test_linked_duplicates(self):
        # Objects sharing a mesh are posed each as its own object, as Blender's modifiers do it: each keeps its
        # result on a helper object of its own.
        twin = self.obj.copy()  # shares the mesh
        bpy.context.scene.collection.objects.link(twin)
        skinlab.add(self.obj, method='LBS')
        skinlab.add(twin, method='DQS')
        twin.location.x += 1.0
        bpy.context.view_layer.update()
        self.assertNotEqual(self.obj.skinlab.helper, twin.skinlab.helper)
        self.assertMatches('LBS', "shared mesh, first user")
        st = skinlab.status(twin)
        self.assertFalse(st["error"], st["status"])
        ref = rig.blender_reference(twin, 'DQS')
        self.assertLessEqual(rig.max_error(rig.evaluated(twin), ref) / self.diag, rig.TOL['DQS'])
        # A copy of a skinned object (Duplicate Linked after Add) makes its own helper too.
        third = twin.copy()
        bpy.context.scene.collection.objects.link(third)
        third.location.y += 1.0
        bpy.context.view_layer.update()
        self.assertNotEqual(third.skinlab.helper, twin.skinlab.helper)
        ref = rig.blender_reference(third, 'DQS')
        self.assertLessEqual(rig.max_error(rig.evaluated(third), ref) / self.diag, rig.TOL['DQS'])

    def test_bbone_segments_are_skinned_by_segment(self):
        # B-Bones deform by segment now (bbone.py; test_bbone*.py compare them with Blender): no warning, and the
        # bind holds one slot a segment joint.
        self.arm.data.bones["upper"].bbone_segments = 4
        skinlab.add(self.obj, method='LBS')
        st = skinlab.status(self.obj)
        self.assertFalse(st["error"])
        self.assertNotIn("plain bones", st["status"])
        self.assertEqual(st["bones"], len([b for b in self.arm.data.bones if b.use_deform]) + 4)

    def test_vertex_count_change_rebinds(self):
        skinlab.add(self.obj, method='LBS')
        count = skinlab.status(self.obj)["bind_count"]
        me = self.obj.data
        me.vertices.add(4)  # new vertices at the origin, with no weight: they stay put
        me.update()
        self.rest = rig.rest(self.obj)
        bpy.context.scene.frame_set(2)
        bpy.context.view_layer.update()
        st = skinlab.status(self.obj)
        self.assertFalse(st["error"], st["status"])
        self.assertEqual(st["vertices"], len(me.vertices))
        self.assertGreater(st["bind_count"], count)
        self.assertMatches('LBS', "after adding vertices")

    def test_edit_mode(self):
        bpy.context.view_layer.objects.active = self.obj
        bpy.ops.object.mode_set(mode='EDIT')
        try:
            with self.assertRaisesRegex(SkinlabError, "Edit Mode"):
                skinlab.add(self.obj)
        finally:
            bpy.ops.object.mode_set(mode='OBJECT')
        skinlab.add(self.obj, method='LBS')
        bpy.ops.object.mode_set(mode='EDIT')
        bpy.context.view_layer.update()
        bpy.ops.object.mode_set(mode='OBJECT')
        bpy.context.view_layer.update()
        self.assertFalse(skinlab.status(self.obj)["error"], skinlab.status(self.obj)["status"])
        self.assertMatches('LBS', "after leaving Edit Mode")

    def test_weights_changed_in_weight_paint_mode(self):
        skinlab.add(self.obj, method='LBS')
        count = skinlab.status(self.obj)["bind_count"]
        bpy.context.view_layer.objects.active = self.obj
        bpy.ops.object.mode_set(mode='WEIGHT_PAINT')
        try:
            upper = self.obj.vertex_groups["upper"]
            upper.add(list(range(16 * 3, 16 * 5)), 1.0, 'REPLACE')  # stands in for a brush stroke
            self.obj.data.update()
            bpy.context.view_layer.update()
        finally:
            bpy.ops.object.mode_set(mode='OBJECT')
        bpy.context.view_layer.update()
        self.assertGreater(skinlab.status(self.obj)["bind_count"], count)
        self.assertMatches('LBS', "after new weights")


if __name__ == "__main__":
    common.main()
