"""What stands before Skinlab in the modifier stack, and the Armature modifier's options, as a user changes them
around a skinned object: what Blender can do Skinlab follows on the next update (test_stack_deformers.py and
test_armature_options.py hold each set-up to Blender's result on every frame); what changes the vertex count or the
weights before it is refused with a SkinlabError that names the cause (object left as it was), or reported on the
next update (last pose kept)."""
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
        skinlab.add(self.obj, method='LBS')
        self.assertMatches('LBS', "a Cast before")
        cast.show_viewport = cast.show_render = False  # turned off after Add: the rest comes in again
        bpy.context.view_layer.update()
        self.assertMatches('LBS', "a disabled Cast before")
        cast.show_viewport = True  # on again, and a new pose
        self.arm.pose.bones["upper"].rotation_quaternion = Quaternion((0, 1, 0), 0.5)
        bpy.context.view_layer.update()
        self.assertFalse(skinlab.status(self.obj)["error"], skinlab.status(self.obj)["status"])
        self.assertMatches('LBS', "a Cast before, turned on again")
        cast.factor = 0.3  # the deformer alone changes (no pose change): the result follows it
        bpy.context.view_layer.update()
        self.assertMatches('LBS', "a Cast before, its factor changed")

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

    def test_armature_modifier_options(self):
        arm_mod = self.obj.modifiers["Armature"]
        # Neither vertex groups nor envelopes: Blender's modifier deforms nothing, nor does Skinlab.
        arm_mod.use_vertex_groups = False
        skinlab.add(self.obj, method='DQS')
        self.assertMatches('DQS', "neither vertex groups nor envelopes")
        self.assertEqual(rig.evaluated(self.obj), self.rest)
        skinlab.remove(self.obj)
        arm_mod.use_vertex_groups = True
        skinlab.add(self.obj, method='DQS')
        self.assertMatches('DQS', "plain options")
        # Each option changed while Skinlab stands in: the next update follows it.
        for attr, value in (("vertex_group", "lower"), ("invert_vertex_group", True), ("use_bone_envelopes", True),
                            ("use_multi_modifier", True), ("use_vertex_groups", False)):
            setattr(arm_mod, attr, value)
            self.arm.pose.bones["upper"].rotation_quaternion = Quaternion((0, 1, 0), 0.2 + 0.1 * len(attr))
            bpy.context.view_layer.update()
            st = skinlab.status(self.obj)
            self.assertFalse(st["error"], "%s: %s" % (attr, st["status"]))
            self.assertMatches('DQS', "%s = %r" % (attr, value))
        arm_mod.use_bone_envelopes = False  # neither, from here: the mesh stays where it comes in
        self.arm.pose.bones["upper"].rotation_quaternion = Quaternion((0, 1, 0), 0.5)
        bpy.context.view_layer.update()
        self.assertFalse(skinlab.status(self.obj)["error"])
        self.assertMatches('DQS', "neither, after Add")

    def test_second_armature_modifier_before(self):
        # Another armature's modifier before the one Skinlab stands in for deforms the mesh first: Blender skins
        # that result, and so does Skinlab.
        arm2 = self.arm.copy()
        arm2.data = self.arm.data.copy()
        bpy.context.scene.collection.objects.link(arm2)
        arm2.pose.bones["lower"].rotation_mode = 'QUATERNION'
        arm2.pose.bones["lower"].rotation_quaternion = Quaternion((1, 0, 0), 0.4)
        other = self.obj.modifiers.new("Other", 'ARMATURE')
        other.object = arm2
        move_first(self.obj, other)
        skinlab.add(self.obj, armature=self.arm, method='LBS')
        self.assertMatches('LBS', "another rig's Armature modifier before")
        arm2.pose.bones["lower"].rotation_quaternion = Quaternion((1, 0, 0), -0.3)  # only the other rig moves
        bpy.context.view_layer.update()
        self.assertMatches('LBS', "the other rig posed")

    def test_vertex_count_changer_before(self):
        sub = self.obj.modifiers.new("Subdivision", 'SUBSURF')
        move_first(self.obj, sub)
        with self.assertRaisesRegex(SkinlabError, "'Subdivision' .*may change the vertex count"):
            skinlab.add(self.obj)
        self.assertUntouched()


if __name__ == "__main__":
    common.main()
