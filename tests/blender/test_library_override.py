"""A character linked from a library file and given a library override, its mesh still linked: Skinlab keeps its
result on a local helper object, skins it as Blender's own stack does on every frame, and keeps doing so after a
save and reopen and after a library resync. A linked object without an override is refused with what to do. The
test makes its own library file."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
import test_addon_rig as rig  # noqa: E402

import unittest  # noqa: E402

import bpy  # noqa: E402

skinlab = common.enable_addon()
SkinlabError = skinlab.SkinlabError
LIB = os.path.join(common.SCRATCH, "override_library.blend")
SHOT = os.path.join(common.SCRATCH, "override_shot.blend")


def empty_file():
    rig.clear_scene()
    for c in list(bpy.data.collections):
        bpy.data.collections.remove(c)
    for lib in list(bpy.data.libraries):
        bpy.data.libraries.remove(lib)


def write_library(extra=False, skinned=None):
    """The rig in a collection "Character", saved as LIB (extra: with one more object in it, for a resync;
    skinned: a method, to save it with Skinlab added in the library file)."""
    empty_file()
    obj, arm = rig.build_rig()
    if skinned:
        skinlab.add(obj, method=skinned)
    coll = bpy.data.collections.new("Character")
    bpy.context.scene.collection.children.link(coll)
    for o in (obj, arm):
        bpy.context.scene.collection.objects.unlink(o)
        coll.objects.link(o)
    if extra:
        prop = bpy.data.objects.new("Prop", bpy.data.meshes.new("Prop"))
        coll.objects.link(prop)
    bpy.ops.wm.save_as_mainfile(filepath=LIB, copy=True)
    empty_file()


def link_character(override=True):
    """Link "Character" from LIB into an empty file; with override, make a library override of it. Returns the
    scene's (mesh object, armature object)."""
    with bpy.data.libraries.load(LIB, link=True) as (src, dst):
        dst.collections = ["Character"]
    coll = dst.collections[0]
    inst = bpy.data.objects.new("CharacterInstance", None)
    inst.instance_type = 'COLLECTION'
    inst.instance_collection = coll
    bpy.context.scene.collection.objects.link(inst)
    if not override:
        return coll.objects["Rig"], coll.objects["RigArmature"]
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    inst.select_set(True)
    bpy.context.view_layer.objects.active = inst
    assert bpy.ops.object.make_override_library() == {'FINISHED'}
    return scene_character()


def scene_character():
    objs = bpy.context.scene.objects
    mesh = next(o for o in objs if o.type == 'MESH' and o.name.startswith("Rig") and "(Skinlab)" not in o.name)
    arm = next(o for o in objs if o.type == 'ARMATURE')
    return mesh, arm


class OverrideTest(unittest.TestCase):
    def setUp(self):
        write_library()
        self.obj, self.arm = link_character()
        self.assertIsNotNone(self.obj.override_library)
        self.assertIsNotNone(self.obj.data.library, "the mesh of an override stays linked")
        self.diag = rig.diagonal(rig.rest(self.obj))

    def assertMatches(self, method, what):
        st = skinlab.status(self.obj)
        self.assertFalse(st["error"], st["status"])
        self.assertTrue(st["active"])
        ref = rig.blender_reference(self.obj, method)
        got = rig.evaluated(self.obj)
        self.assertGreater(rig.max_error(got, rig.rest(self.obj)) / self.diag, 0.05, "%s: not posed" % what)
        err = rig.max_error(got, ref) / self.diag
        self.assertLessEqual(err, rig.TOL[method], "%s: %.3g of the diagonal off Blender's" % (what, err))

    def test_override_skins_as_blender(self):
        for method in ('LBS', 'DQS'):
            skinlab.add(self.obj, method=method)
            helper = self.obj.skinlab.helper
            self.assertIsNotNone(helper)
            self.assertIsNone(helper.library)
            for angle in (0.4, 1.1):
                rig.pose_rig(self.arm, angle)
                self.assertMatches(method, "%s at %.1f" % (method, angle))
        name = helper.name
        self.assertTrue(skinlab.remove(self.obj))
        self.assertNotIn(name, bpy.data.objects)
        self.assertTrue(self.obj.modifiers["Armature"].show_viewport)
        self.assertEqual(self.obj.modifiers["Armature"].object, self.arm)
        rig.pose_rig(self.arm, 0.7)
        ref = rig.blender_reference(self.obj, 'LBS')
        self.assertLess(rig.max_error(rig.evaluated(self.obj), ref), 1e-6)

    def test_animation_frames(self):
        rig.key_poses(self.arm, ((1, 0.0), (10, 1.3), (20, 0.5)))
        skinlab.add(self.obj, method='DQS')
        for f in (4, 10, 17):
            bpy.context.scene.frame_set(f)
            self.assertMatches('DQS', "frame %d" % f)

    def test_survives_save_reopen_and_resync(self):
        skinlab.add(self.obj, method='DQS')
        rig.pose_rig(self.arm, 0.9)
        self.assertMatches('DQS', "before saving")
        bpy.ops.wm.save_as_mainfile(filepath=SHOT)
        bpy.ops.wm.open_mainfile(filepath=SHOT)
        self.obj, self.arm = scene_character()
        self.assertEqual(self.obj.skinlab.method, 'DQS')
        self.assertIsNotNone(self.obj.skinlab.helper)
        rig.pose_rig(self.arm, 1.2)
        self.assertMatches('DQS', "reopened")
        # The library changes (one more object in the collection): opening the shot resyncs the override.
        write_library(extra=True)
        bpy.ops.wm.open_mainfile(filepath=SHOT)
        self.assertIn("Prop", [o.name.split(".")[0] for o in bpy.context.scene.objects], "no resync happened")
        self.obj, self.arm = scene_character()
        rig.pose_rig(self.arm, 0.6)
        self.assertMatches('DQS', "after a resync")

    def test_skinlab_added_in_the_library(self):
        # Skinlab was added in the library file: its modifier comes with the character. An override cannot delete
        # a modifier of its library (the file would open with its stack mangled), so Remove turns it off and
        # gives the Armature modifier back; Add turns the same modifier on again.
        write_library(skinned='DQS')
        self.obj, self.arm = link_character()
        library_stack = [m.name for m in self.obj.modifiers]
        self.assertIn("Skinlab", library_stack)
        rig.pose_rig(self.arm, 0.8)
        self.assertTrue(skinlab.remove(self.obj))
        st = skinlab.status(self.obj)
        self.assertFalse(st["active"], st)
        self.assertEqual([m.name for m in self.obj.modifiers], library_stack)
        sk = self.obj.modifiers["Skinlab"]
        self.assertFalse(sk.show_viewport or sk.show_render)
        arm_mod = self.obj.modifiers["Armature"]
        self.assertTrue(arm_mod.show_viewport and arm_mod.show_render)
        self.assertEqual(arm_mod.object, self.arm)
        self.assertIsNone(self.obj.skinlab.helper)
        # Blender's modifier with its own setting (Preserve Volume off, as build_rig makes it).
        self.assertLess(rig.max_error(rig.evaluated(self.obj), rig.blender_reference(self.obj, 'LBS')), 1e-6)
        self.assertFalse(skinlab.remove(self.obj), "removed twice")
        skinlab.add(self.obj, method='LBS')
        self.assertEqual([m.name for m in self.obj.modifiers], library_stack, "Add made another modifier")
        self.assertTrue(sk.show_viewport and sk.show_render)
        self.assertFalse(arm_mod.show_viewport)
        rig.pose_rig(self.arm, 1.1)
        self.assertMatches('LBS', "added again")
        self.assertTrue(skinlab.remove(self.obj))
        bpy.ops.wm.save_as_mainfile(filepath=SHOT)
        bpy.ops.wm.open_mainfile(filepath=SHOT)
        self.obj, self.arm = scene_character()
        self.assertEqual([m.name for m in self.obj.modifiers], library_stack, "the stack after reopening")
        self.assertFalse(skinlab.status(self.obj)["active"])
        arm_mod = self.obj.modifiers["Armature"]
        self.assertTrue(arm_mod.show_viewport and arm_mod.show_render)
        self.assertEqual(arm_mod.object, self.arm)
        rig.pose_rig(self.arm, 0.5)
        got = rig.evaluated(self.obj)
        self.assertGreater(rig.max_error(got, rig.rest(self.obj)) / self.diag, 0.05, "not posed")
        self.assertLess(rig.max_error(got, rig.blender_reference(self.obj, 'LBS')), 1e-6)

    def test_skinned_in_the_library_opens_skinned(self):
        # The library file was saved with Skinlab (handed over to Blender's modifier in the file, as every save
        # does): the shot that overrides it opens with Skinlab skinning it, on a local helper.
        write_library(skinned='DQS')
        self.obj, self.arm = link_character()
        bpy.ops.wm.save_as_mainfile(filepath=SHOT)
        bpy.ops.wm.open_mainfile(filepath=SHOT)
        self.obj, self.arm = scene_character()
        self.assertFalse(self.obj.skinlab.handed_over)
        self.assertTrue(self.obj.modifiers["Skinlab"].show_viewport)
        self.assertFalse(self.obj.modifiers["Armature"].show_viewport)
        rig.pose_rig(self.arm, 0.9)
        helper = self.obj.skinlab.helper
        self.assertTrue(helper is not None and helper.library is None, helper)
        self.assertMatches('DQS', "opened")

    def test_linked_without_override_is_refused(self):
        empty_file()
        obj, arm = link_character(override=False)
        self.assertIsNotNone(obj.library)
        with self.assertRaisesRegex(SkinlabError, "linked from the library .*make a library override"):
            skinlab.add(obj)
        bpy.context.view_layer.objects.active = None
        with bpy.context.temp_override(object=obj, active_object=obj, selected_objects=[obj]):
            with self.assertRaisesRegex(RuntimeError, "library override"):
                bpy.ops.skinlab.add()


if __name__ == "__main__":
    common.main()
