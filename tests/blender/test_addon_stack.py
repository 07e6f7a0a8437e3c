"""What stands before Skinlab in the modifier stack, and Armature modifier options Skinlab does not have: refused
with a SkinlabError that names the cause (object left as it was), or reported on the next update (last pose kept)."""
import os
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


class StackTest(unittest.TestCase):
    def setUp(self):
        rig.clear_scene()
        self.obj, self.arm = rig.build_rig()
        rig.pose_rig(self.arm)
        self.rest = rig.rest(self.obj)
        self.diag = rig.diagonal(self.rest)

    def assertUntouched(self):
        self.assertIsNone(skinlab.skin.output.find_modifier(self.obj))
        self.assertTrue(self.obj.modifiers["Armature"].show_viewport)
        self.assertEqual(self.obj.modifiers["Armature"].object, self.arm)
        self.assertNotIn("skinlab_position", self.obj.data.attributes)

    def assertMatches(self, method, what):
        ref = rig.blender_reference(self.obj, method)
        err = rig.max_error(rig.evaluated(self.obj), ref) / self.diag
        self.assertLessEqual(err, rig.TOL[method], "%s: %.3g off Blender's" % (what, err))

    def test_deforming_modifier_before(self):
        cast = self.obj.modifiers.new("Cast", 'CAST')
        cast.factor = 0.8
        move_first(self.obj, cast)
        with self.assertRaisesRegex(SkinlabError, "'Cast' .*moves vertices"):
            skinlab.add(self.obj)
        self.assertUntouched()
        cast.show_viewport = cast.show_render = False  # disabled: no matter
        skinlab.add(self.obj, method='LBS')
        self.assertMatches('LBS', "a disabled Cast before")
        cast.show_viewport = True  # enabled again: reported, the last pose stays
        last = rig.evaluated(self.obj)
        self.arm.pose.bones["upper"].rotation_quaternion = Quaternion((0, 1, 0), 0.5)
        bpy.context.view_layer.update()
        st = skinlab.status(self.obj)
        self.assertTrue(st["error"])
        self.assertIn("moves vertices", st["status"])
        self.assertEqual(rig.evaluated(self.obj), last)

    def test_weight_editing_modifier_before(self):
        vw = self.obj.modifiers.new("Weights", 'VERTEX_WEIGHT_EDIT')
        vw.vertex_group = "upper"
        move_first(self.obj, vw)
        with self.assertRaisesRegex(SkinlabError, "'Weights' .*edits weights"):
            skinlab.add(self.obj)
        self.assertUntouched()

    def test_modifiers_that_touch_no_position_are_fine(self):
        uv = self.obj.modifiers.new("UVWarp", 'UV_WARP')
        move_first(self.obj, uv)
        skinlab.add(self.obj, method='DQS')
        self.assertMatches('DQS', "a UV Warp before")

    def test_armature_modifier_options_skinlab_lacks(self):
        arm_mod = self.obj.modifiers["Armature"]
        for attr, value, words in (("vertex_group", "lower", "masks"), ("use_bone_envelopes", True, "envelopes"),
                                   ("use_vertex_groups", False, "vertex groups"),
                                   ("use_multi_modifier", True, "Multi Modifier")):
            old = getattr(arm_mod, attr)
            setattr(arm_mod, attr, value)
            with self.assertRaisesRegex(SkinlabError, words):
                skinlab.add(self.obj)
            self.assertUntouched()
            setattr(arm_mod, attr, old)
        skinlab.add(self.obj, method='LBS')
        self.assertMatches('LBS', "plain options")
        arm_mod.use_bone_envelopes = True  # changed afterwards: reported, the last pose stays
        last = rig.evaluated(self.obj)
        self.arm.pose.bones["upper"].rotation_quaternion = Quaternion((0, 1, 0), 0.5)
        bpy.context.view_layer.update()
        st = skinlab.status(self.obj)
        self.assertTrue(st["error"])
        self.assertIn("envelopes", st["status"])
        self.assertEqual(rig.evaluated(self.obj), last)

    def test_second_armature_modifier_before(self):
        # Another armature's modifier before the one Skinlab stands in for deforms the mesh first: Blender skins
        # that result, Skinlab would overwrite it.
        arm2 = self.arm.copy()
        bpy.context.scene.collection.objects.link(arm2)
        other = self.obj.modifiers.new("Other", 'ARMATURE')
        other.object = arm2
        move_first(self.obj, other)
        with self.assertRaisesRegex(SkinlabError, "'Other' .*moves vertices"):
            skinlab.add(self.obj, armature=self.arm)
        self.assertUntouched()


if __name__ == "__main__":
    common.main()
