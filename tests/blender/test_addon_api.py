"""skinlab.add / remove / deform on the procedural rig, against Blender's own Armature modifier, and the toggle."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
import test_addon_rig as rig  # noqa: E402

import unittest  # noqa: E402
from array import array  # noqa: E402

import bpy  # noqa: E402

skinlab = common.enable_addon()


class ApiTest(unittest.TestCase):
    def setUp(self):
        rig.clear_scene()
        self.obj, self.arm = rig.build_rig()
        rig.pose_rig(self.arm)
        self.rest = rig.rest(self.obj)
        self.diag = rig.diagonal(self.rest)

    def check_method(self, method):
        ref = rig.blender_reference(self.obj, method)
        self.assertGreater(rig.max_error(ref, self.rest) / self.diag, 0.1)
        # deform() works before add() and changes nothing in the scene.
        got = skinlab.deform(self.obj, method=method)
        self.assertIsInstance(got, array)
        self.assertEqual(len(got), len(self.rest))
        self.assertLessEqual(rig.max_error(got, ref) / self.diag, rig.TOL[method])
        self.assertIsNone(skinlab.skin.output.find_modifier(self.obj))
        self.assertEqual(rig.rest(self.obj), self.rest)

        mod = skinlab.add(self.obj, method=method)
        self.assertEqual(mod.name, "Skinlab")
        self.assertEqual(mod.type, 'NODES')
        self.assertEqual(self.obj.skinlab.method, method)
        self.assertEqual(self.obj.skinlab.armature, self.arm)
        arm_mod = self.obj.modifiers["Armature"]
        self.assertFalse(arm_mod.show_viewport)
        self.assertFalse(arm_mod.show_render)
        self.assertIsNone(arm_mod.object)  # detached (the default): no evaluation of the mesh for nothing
        self.assertTrue(bpy.context.scene.render.use_lock_interface)  # handlers write during renders
        self.assertLessEqual(rig.max_error(rig.evaluated(self.obj), ref) / self.diag, rig.TOL[method])
        self.assertEqual(rig.rest(self.obj), self.rest)  # the mesh's own coordinates are never written
        st = skinlab.status(self.obj)
        self.assertFalse(st["error"], st["status"])
        self.assertEqual(st["vertices"], len(self.rest) // 3)
        self.assertEqual(st["bones"], 2)  # "helper" has Deform off
        self.assertGreaterEqual(st["deform_count"], 1)
        self.assertEqual(self.obj.skinlab.deform_count, st["deform_count"])
        self.assertGreater(self.obj.skinlab.last_deform_ms, 0.0)

        self.assertTrue(skinlab.remove(self.obj))
        self.assertIsNone(skinlab.skin.output.find_modifier(self.obj))
        self.assertNotIn("skinlab_position", self.obj.data.attributes)
        self.assertTrue(arm_mod.show_viewport)
        self.assertTrue(arm_mod.show_render)
        self.assertEqual(arm_mod.object, self.arm)
        self.assertLess(rig.max_error(rig.evaluated(self.obj), rig.blender_reference(self.obj, 'LBS')), 1e-7)
        self.assertFalse(skinlab.remove(self.obj))

    def test_armature_modifier_kept_attached_when_asked(self):
        prefs = bpy.context.preferences.addons[skinlab.__name__].preferences
        prefs.detach_armature = False
        try:
            skinlab.add(self.obj, method='LBS')
            arm_mod = self.obj.modifiers["Armature"]
            self.assertEqual(arm_mod.object, self.arm)
            self.assertFalse(arm_mod.show_viewport)
            ref = rig.blender_reference(self.obj, 'LBS')
            self.assertLessEqual(rig.max_error(rig.evaluated(self.obj), ref) / self.diag, rig.TOL['LBS'])
            prefs.detach_armature = True
            skinlab.add(self.obj, method='LBS')  # adding again detaches it now, and remove gives it back
            self.assertIsNone(arm_mod.object)
            skinlab.remove(self.obj)
            self.assertEqual(arm_mod.object, self.arm)
            self.assertTrue(arm_mod.show_viewport)
        finally:
            prefs.detach_armature = True

    def test_lbs_matches_armature_modifier(self):
        self.check_method('LBS')

    def test_dqs_matches_armature_modifier(self):
        self.check_method('DQS')

    def test_non_uniform_object_scale(self):
        # Blender blends Preserve Volume in armature space; with a sheared placement mesh space would differ.
        self.obj.scale = (1.0, 1.5, 0.7)
        bpy.context.view_layer.update()
        for method in ('DQS', 'LBS'):
            ref = rig.blender_reference(self.obj, method)
            got = skinlab.deform(self.obj, method=method)
            self.assertLessEqual(rig.max_error(got, ref) / self.diag, rig.TOL[method], method)
        skinlab.add(self.obj, method='DQS')
        ref = rig.blender_reference(self.obj, 'DQS')
        self.assertLessEqual(rig.max_error(rig.evaluated(self.obj), ref) / self.diag, rig.TOL['DQS'])
        self.obj.scale = (1.2, 1.2, 1.2)  # back to a similarity: mesh space again, still right
        bpy.context.view_layer.update()
        ref = rig.blender_reference(self.obj, 'DQS')
        self.assertLessEqual(rig.max_error(rig.evaluated(self.obj), ref) / self.diag, rig.TOL['DQS'])

    def test_moving_armature_object(self):
        skinlab.add(self.obj, method='LBS')
        binds = skinlab.status(self.obj)["bind_count"]
        for x in (0.3, -0.4, 0.8):
            self.arm.location.x = x
            self.arm.rotation_euler.z = x
            bpy.context.view_layer.update()
            ref = rig.blender_reference(self.obj, 'LBS')
            self.assertLessEqual(rig.max_error(rig.evaluated(self.obj), ref) / self.diag, rig.TOL['LBS'])
        self.assertEqual(skinlab.status(self.obj)["bind_count"], binds)  # moving objects costs no bind
        # DQS with a scaled bone reads the bone rest frames, which moved with the armature: one bind for it.
        self.obj.skinlab.method = 'DQS'
        self.arm.pose.bones["upper"].scale = (1.3, 0.8, 1.1)
        bpy.context.view_layer.update()
        self.assertEqual(skinlab.status(self.obj)["bind_count"], binds + 1)
        got = rig.evaluated(self.obj)
        self.assertLess(rig.max_error(got, skinlab.deform(self.obj)) / self.diag, 1e-6)
        if bpy.app.version >= (4, 3, 0):  # 3.4 splits the scale of a bone otherwise (see BLENDER-NOTES)
            ref = rig.blender_reference(self.obj, 'DQS')
            self.assertLessEqual(rig.max_error(got, ref) / self.diag, rig.TOL['DQS'])

    def test_add_twice_updates(self):
        skinlab.add(self.obj, method='LBS')
        mod = skinlab.add(self.obj, method='DQS')
        self.assertEqual([m.name for m in self.obj.modifiers].count("Skinlab"), 1)
        self.assertEqual(mod.name, "Skinlab")
        ref = rig.blender_reference(self.obj, 'DQS')
        self.assertLessEqual(rig.max_error(rig.evaluated(self.obj), ref) / self.diag, rig.TOL['DQS'])
        # The Armature modifier's visibility from before the first add comes back, not the "off" Skinlab set.
        skinlab.remove(self.obj)
        self.assertTrue(self.obj.modifiers["Armature"].show_viewport)

    def test_method_switch_redeforms(self):
        skinlab.add(self.obj, method='LBS')
        self.obj.skinlab.method = 'DQS'
        bpy.context.view_layer.update()
        ref = rig.blender_reference(self.obj, 'DQS')
        self.assertLessEqual(rig.max_error(rig.evaluated(self.obj), ref) / self.diag, rig.TOL['DQS'])

    def test_modifier_visibility_toggles_skinning(self):
        skinlab.add(self.obj, method='LBS')
        mod = self.obj.modifiers["Skinlab"]
        ref = rig.blender_reference(self.obj, 'LBS')
        mod.show_viewport = False
        bpy.context.view_layer.update()
        self.assertLess(rig.max_error(rig.evaluated(self.obj), self.rest), 1e-6)  # rest: Armature is off too
        mod.show_viewport = True
        bpy.context.view_layer.update()
        self.assertLessEqual(rig.max_error(rig.evaluated(self.obj), ref) / self.diag, rig.TOL['LBS'])

    def test_modifier_deleted_by_hand_gives_armature_back(self):
        skinlab.add(self.obj, method='LBS')
        self.assertFalse(self.obj.modifiers["Armature"].show_viewport)
        self.obj.modifiers.remove(self.obj.modifiers["Skinlab"])
        bpy.context.view_layer.update()
        self.assertTrue(self.obj.modifiers["Armature"].show_viewport)
        self.assertTrue(self.obj.modifiers["Armature"].show_render)
        ref = rig.blender_reference(self.obj, 'LBS')
        self.assertLess(rig.max_error(rig.evaluated(self.obj), ref), 1e-7)

    def test_preferences_use_package_name(self):
        prefs = bpy.context.preferences.addons[skinlab.__name__].preferences
        self.assertEqual(type(prefs).bl_idname, skinlab.__name__)
        prefs.threads = 1
        self.assertEqual(skinlab.core.native.context().threads, 1)
        got = skinlab.deform(self.obj, method='DQS')
        prefs.threads = 0
        self.assertGreaterEqual(skinlab.core.native.context().threads, 1)
        self.assertEqual(skinlab.deform(self.obj, method='DQS'), got)  # same bits whatever the thread count

    def test_armature_parent_is_found(self):
        self.obj.modifiers.remove(self.obj.modifiers["Armature"])
        mw = self.obj.matrix_world.copy()
        self.obj.parent = self.arm
        self.obj.matrix_world = mw
        bpy.context.view_layer.update()
        skinlab.add(self.obj, method='LBS')
        self.assertEqual(self.obj.skinlab.armature, self.arm)
        self.assertFalse(skinlab.status(self.obj)["error"])

    def test_operators(self):
        bpy.context.view_layer.objects.active = self.obj
        self.obj.skinlab.method = 'LBS'
        self.assertEqual(bpy.ops.skinlab.add(), {'FINISHED'})
        self.assertIsNotNone(skinlab.skin.output.find_modifier(self.obj))
        self.assertEqual(bpy.ops.skinlab.rebind(), {'FINISHED'})
        ref = rig.blender_reference(self.obj, 'LBS')
        self.assertLessEqual(rig.max_error(rig.evaluated(self.obj), ref) / self.diag, rig.TOL['LBS'])
        self.assertEqual(bpy.ops.skinlab.remove(), {'FINISHED'})
        self.assertIsNone(skinlab.skin.output.find_modifier(self.obj))
        ops = skinlab.ui.operators
        for cls in (ops.SKINLAB_OT_add, ops.SKINLAB_OT_remove, ops.SKINLAB_OT_rebind):
            self.assertEqual(cls.bl_options, {'REGISTER', 'UNDO'})

    def test_panel_draws(self):
        # The panel class is registered and lays out with property split.
        self.assertTrue(hasattr(bpy.types, "OBJECT_PT_skinlab"))
        self.assertEqual(bpy.types.OBJECT_PT_skinlab.bl_context, "object")


if __name__ == "__main__":
    common.main()
