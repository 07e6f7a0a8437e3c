"""The edits a user makes to a skinned character, each against Blender's own result: a bone renamed (the vertex
group follows, as Blender renames it), Skinlab's modifier applied (the mesh keeps what it showed, and the object is
what applying the Armature modifier leaves), the Armature modifier renamed (Remove still gives it back), the rest
moved by a script or in Sculpt Mode (shown on the next frame without Rebind, with no read of the mesh on frames
without an edit), and a file saved with Skinlab opened where the add-on is not installed (Blender's own skinning
shows it, animated)."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
import test_addon_rig as rig  # noqa: E402

import subprocess  # noqa: E402
import unittest  # noqa: E402

import bpy  # noqa: E402

skinlab = common.enable_addon()
output = skinlab.skin.output


class EditTest(unittest.TestCase):
    def setUp(self):
        rig.clear_scene()
        self.obj, self.arm = rig.build_rig()
        rig.pose_rig(self.arm)
        self.rest = rig.rest(self.obj)
        self.diag = rig.diagonal(self.rest)

    def assertMatches(self, method, what):
        st = skinlab.status(self.obj)
        self.assertFalse(st["error"], st["status"])
        ref = rig.blender_reference(self.obj, method)
        err = rig.max_error(rig.evaluated(self.obj), ref) / self.diag
        self.assertLessEqual(err, rig.TOL[method], "%s: %.3g of the diagonal off Blender's" % (what, err))

    def test_bone_rename_follows_to_the_vertex_group(self):
        skinlab.add(self.obj, method='LBS')
        self.assertIsNone(self.obj.modifiers["Armature"].object)  # detached: Blender would not rename the group
        self.arm.data.bones["upper"].name = "forearm"
        bpy.context.view_layer.update()
        self.assertIn("forearm", self.obj.vertex_groups)
        self.assertNotIn("upper", self.obj.vertex_groups)
        self.assertMatches('LBS', "after the rename")
        skinlab.remove(self.obj)
        ref = rig.blender_reference(self.obj, 'LBS')  # Blender's modifier again: the renamed group deforms
        moved = rig.max_error(ref, self.rest) / self.diag
        self.assertGreater(moved, 0.1)
        self.assertLess(rig.max_error(rig.evaluated(self.obj), ref), 1e-6)

    def twin(self):
        """The same mesh and rig under Blender's own Armature modifier, attached: Blender renames its groups."""
        twin = self.obj.copy()
        twin.data = self.obj.data.copy()
        bpy.context.scene.collection.objects.link(twin)
        return twin

    def test_bone_rename_to_a_group_name_as_blender(self):
        # The new name is a vertex group's already: Blender 3.4 and 4.3 rename the bone's group to it as well (two
        # groups of one name, both the bone's), 5.2 leaves the groups; Skinlab's detached modifier does as Blender's
        # (soak: tests/soak/found/bone_rename_to_group_name.py).
        stray = self.obj.vertex_groups.new(name="stray")
        stray.add(list(range(0, len(self.obj.data.vertices), 5)), 0.7, 'REPLACE')
        self.obj.modifiers["Armature"].use_deform_preserve_volume = True  # DQS on both sides, and after Remove
        twin = self.twin()
        skinlab.add(self.obj, method='DQS')
        n_armatures, n_objects = len(bpy.data.armatures), len(bpy.data.objects)
        self.arm.data.bones["upper"].name = "stray"
        bpy.context.view_layer.update()
        self.assertEqual([g.name for g in self.obj.vertex_groups], [g.name for g in twin.vertex_groups])
        self.assertEqual((len(bpy.data.armatures), len(bpy.data.objects)), (n_armatures, n_objects))
        self.assertIsNone(self.obj.modifiers["Armature"].object)  # still detached
        err = rig.max_error(rig.evaluated(self.obj), rig.evaluated(twin)) / self.diag
        self.assertLessEqual(err, rig.TOL['DQS'], "after the rename: %.3g of the diagonal off the twin" % err)
        self.assertGreater(rig.max_error(rig.evaluated(twin), self.rest) / self.diag, 0.1)
        skinlab.remove(self.obj)
        bpy.context.view_layer.update()
        self.assertLess(rig.max_error(rig.evaluated(self.obj), rig.evaluated(twin)) / self.diag, 1e-6)

    def test_bone_rename_in_an_error_state_then_remove(self):
        # A skin in an error state (a weight-editing modifier before it) still follows a bone rename, so that Remove
        # gives Blender's modifier groups that name the bones (soak: remove_after_modifier_add_bone_rename.py).
        twin = self.twin()
        skinlab.add(self.obj, method='LBS')
        for o in (self.obj, twin):
            m = o.modifiers.new("Weights", 'VERTEX_WEIGHT_EDIT')
            m.vertex_group = "lower"
            m.use_add = True
            m.add_threshold = 0.2
            while o.modifiers[0] != m:
                bpy.context.view_layer.objects.active = o
                bpy.ops.object.modifier_move_up(modifier=m.name)
        bpy.context.view_layer.update()
        self.assertTrue(skinlab.status(self.obj)["error"], skinlab.status(self.obj)["status"])
        self.arm.data.bones["upper"].name = "forearm"
        bpy.context.view_layer.update()
        self.assertEqual([g.name for g in self.obj.vertex_groups], [g.name for g in twin.vertex_groups])
        skinlab.remove(self.obj)
        bpy.context.view_layer.update()
        self.assertGreater(rig.max_error(rig.evaluated(twin), self.rest) / self.diag, 0.1)
        self.assertLess(rig.max_error(rig.evaluated(self.obj), rig.evaluated(twin)) / self.diag, 1e-6)

    def test_apply_leaves_what_it_showed(self):
        # The twin: the same rig with Blender's Armature modifier applied.
        twin = self.obj.copy()
        twin.data = self.obj.data.copy()
        bpy.context.scene.collection.objects.link(twin)
        skinlab.add(self.obj, method='DQS')
        shown = rig.evaluated(self.obj)
        bpy.context.view_layer.objects.active = self.obj
        bpy.ops.object.modifier_apply(modifier=output.find_modifier(self.obj).name)
        bpy.context.view_layer.update()
        self.assertEqual(rig.rest(self.obj), shown)  # the coordinates hold what it showed
        self.assertNotIn("Armature", self.obj.modifiers)  # as applying the Armature modifier leaves it
        self.assertNotIn("skinlab_position", self.obj.data.attributes)
        self.assertEqual(rig.evaluated(self.obj), shown)  # shown once, not deformed twice
        twin.modifiers["Armature"].use_deform_preserve_volume = True
        bpy.context.view_layer.objects.active = twin
        bpy.ops.object.modifier_apply(modifier="Armature")
        self.assertLessEqual(rig.max_error(rig.rest(twin), shown) / self.diag, rig.TOL['DQS'])
        self.assertEqual([m.type for m in self.obj.modifiers], [m.type for m in twin.modifiers])

    def test_deleting_the_modifier_gives_the_armature_back(self):
        skinlab.add(self.obj, method='LBS')
        self.obj.modifiers.remove(output.find_modifier(self.obj))
        bpy.context.view_layer.update()
        self.assertTrue(self.obj.modifiers["Armature"].show_viewport)
        self.assertEqual(self.obj.modifiers["Armature"].object, self.arm)
        self.assertLess(rig.max_error(rig.evaluated(self.obj), rig.blender_reference(self.obj, 'LBS')), 1e-6)

    def test_renamed_armature_modifier_keeps_its_link(self):
        skinlab.add(self.obj, method='DQS')
        ref = rig.blender_reference(self.obj, 'DQS')
        self.obj.modifiers["Armature"].name = "Body Rig"
        bpy.context.view_layer.update()
        st = skinlab.status(self.obj)
        self.assertFalse(st["error"], st["status"])
        self.assertLessEqual(rig.max_error(rig.evaluated(self.obj), ref) / self.diag, rig.TOL['DQS'])
        self.assertTrue(skinlab.remove(self.obj))
        mod = self.obj.modifiers["Body Rig"]
        self.assertTrue(mod.show_viewport and mod.show_render)
        self.assertEqual(mod.object, self.arm)
        rig.pose_rig(self.arm, 0.5)
        self.assertGreater(rig.max_error(rig.evaluated(self.obj), self.rest) / self.diag, 0.05)

    def test_armature_modifier_moved_and_renamed_keeps_its_link(self):
        # A modifier added before the Armature modifier moves it down the stack; renamed after that (with an update
        # between, and without), Remove still finds it and gives it back (Blender 3.4 has no modifier ids: the
        # place is what finds it; soak: a weight-editing modifier added first, the Armature modifier renamed).
        for look in (True, False):
            rig.clear_scene()
            self.obj, self.arm = rig.build_rig()
            rig.pose_rig(self.arm)
            skinlab.add(self.obj, method='LBS')
            m = self.obj.modifiers.new("Weights", 'VERTEX_WEIGHT_EDIT')
            m.vertex_group = "lower"
            bpy.context.view_layer.objects.active = self.obj
            while self.obj.modifiers[0] != m:
                bpy.ops.object.modifier_move_up(modifier=m.name)
            if look:
                bpy.context.view_layer.update()
            self.obj.modifiers["Armature"].name = "Body Rig"
            bpy.context.view_layer.update()
            self.assertTrue(skinlab.remove(self.obj))
            mod = self.obj.modifiers["Body Rig"]
            self.assertTrue(mod.show_viewport and mod.show_render, "update between: %s" % look)
            self.assertEqual(mod.object, self.arm)
            self.assertGreater(rig.max_error(rig.evaluated(self.obj), self.rest) / self.diag, 0.05)

    def test_rest_edit_by_script_shows_next_frame(self):
        rig.key_poses(self.arm, ((1, 0.2), (10, 1.0)))
        skinlab.add(self.obj, method='LBS')
        bpy.context.view_layer.update()  # Add's own write comes back once, checked as an edit (driver.py)
        binds = skinlab.status(self.obj)["bind_count"]
        reads = []
        inputs = skinlab.skin.inputs
        real = inputs.rest_positions

        def counted(mesh):
            reads.append(mesh.name)
            return real(mesh)
        inputs.rest_positions = counted
        try:
            for f in (2, 3, 4):  # frames without an edit read nothing of the mesh
                bpy.context.scene.frame_set(f)
            self.assertEqual(reads, [])
            self.obj.data.vertices[5].co.x += 0.3  # one vertex, through its property
            bpy.context.scene.frame_set(5)
            self.assertEqual(len(reads), 1)
            self.assertMatches('LBS', "after a .co edit")
            self.assertEqual(skinlab.status(self.obj)["bind_count"], binds + 1)  # bound again once, no Rebind
            co = rig.rest(self.obj)
            for i in range(2, len(co), 3):
                co[i] *= 1.1
            self.obj.data.vertices.foreach_set("co", co)  # all of them, in bulk, then tagged as scripts must
            self.obj.data.update()
            bpy.context.scene.frame_set(6)
            self.assertMatches('LBS', "after foreach_set")
            n = len(reads)
            for f in (7, 8):
                bpy.context.scene.frame_set(f)
            self.assertEqual(len(reads), n)
        finally:
            inputs.rest_positions = real

    def test_sculpt_mode_round_trip(self):
        skinlab.add(self.obj, method='DQS')
        bpy.context.view_layer.objects.active = self.obj
        bpy.ops.object.mode_set(mode='SCULPT')
        co = rig.rest(self.obj)
        for i in range(0, len(co), 3):
            co[i] *= 1.2
        self.obj.data.vertices.foreach_set("co", co)
        bpy.ops.object.mode_set(mode='OBJECT')
        self.assertMatches('DQS', "after Sculpt Mode")


# Run in a Blender that has no Skinlab: prints the evaluated mesh's top ring, frame by frame.
NO_ADDON = r'''
import bpy, sys
obj = bpy.data.objects["Rig"]
print("ADDON", "skinlab" in bpy.context.preferences.addons)
for f in (1, 10):
    bpy.context.scene.frame_set(f)
    ob = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
    me = ob.to_mesh()
    v = me.vertices[len(me.vertices) - 1].co
    print("FRAME %d %.5f %.5f %.5f" % (f, v.x, v.y, v.z))
    ob.to_mesh_clear()
print("MODS", [(m.name, m.type, m.show_viewport, m.object.name if getattr(m, "object", None) else None)
               for m in obj.modifiers])
'''


class FileTest(unittest.TestCase):
    def test_opened_without_the_addon_is_animated(self):
        rig.clear_scene()
        obj, arm = rig.build_rig()
        rig.key_poses(arm, ((1, 0.0), (10, 1.4)))
        skinlab.add(obj, method='LBS')
        path = os.path.join(common.SCRATCH, "edit_no_addon.blend")
        bpy.ops.wm.save_as_mainfile(filepath=path)
        # The session goes on as before the save: Skinlab shows, the Armature modifier is off and detached.
        self.assertTrue(output.find_modifier(obj).show_viewport)
        self.assertFalse(obj.modifiers["Armature"].show_viewport)
        self.assertIsNone(obj.modifiers["Armature"].object)
        self.assertFalse(obj.skinlab.handed_over)
        want = {}
        for f in (1, 10):
            bpy.context.scene.frame_set(f)
            top = rig.evaluated(obj)[-3:]
            want[f] = top
        script = os.path.join(common.SCRATCH, "edit_no_addon.py")
        with open(script, "w") as fh:
            fh.write(NO_ADDON)
        p = subprocess.run([bpy.app.binary_path, "-b", "--factory-startup", path, "--python-exit-code", "1",
                            "--python", script], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           universal_newlines=True, timeout=300)
        self.assertEqual(p.returncode, 0, p.stdout)
        self.assertIn("ADDON False", p.stdout)
        got = {}
        for line in p.stdout.splitlines():
            if line.startswith("FRAME "):
                f, x, y, z = line.split()[1:]
                got[int(f)] = (float(x), float(y), float(z))
        for f in (1, 10):  # animated, as Skinlab showed it (LBS is what Blender's modifier computes)
            self.assertEqual(len(got.get(f, ())), 3, p.stdout)
            for a, b in zip(got[f], want[f]):
                self.assertAlmostEqual(a, b, delta=1e-4 * rig.diagonal(rig.rest(obj)))
        self.assertGreater(abs(got[10][1] - got[1][1]) + abs(got[10][2] - got[1][2]), 0.1)
        self.assertIn("('Armature', 'ARMATURE', True, 'RigArmature')", p.stdout)
        # Opened again with the add-on: Skinlab takes over, and says so from the start.
        bpy.ops.wm.open_mainfile(filepath=path)
        obj = bpy.data.objects["Rig"]
        self.assertTrue(output.find_modifier(obj).show_viewport)
        self.assertFalse(obj.modifiers["Armature"].show_viewport)
        st = skinlab.status(obj)
        self.assertIn("Skinning", st["status"])
        bpy.context.scene.frame_set(10)
        self.assertLessEqual(rig.max_error(rig.evaluated(obj), rig.blender_reference(obj, 'LBS')), 1e-5)

    def test_disable_and_enable_the_addon(self):
        import addon_utils
        rig.clear_scene()
        obj, arm = rig.build_rig()
        skinlab.add(obj, method='DQS')
        addon_utils.disable(skinlab.__name__, default_set=True)
        try:
            rig.pose_rig(arm, 1.1)  # posed while Skinlab is off: Blender's modifier shows it
            self.assertTrue(obj.modifiers["Armature"].show_viewport)
            ref = rig.evaluated(obj)
            self.assertGreater(rig.max_error(ref, rig.rest(obj)), 0.1)
        finally:
            mod = common.enable_addon()
        # Enabled: Skinlab takes the object back at the first chance (the interface's next timer tick; in a
        # background session, as here, the next update).
        rig.pose_rig(arm, 0.8)
        st = mod.status(obj)
        self.assertIn("Skinning", st["status"])
        self.assertFalse(obj.modifiers["Armature"].show_viewport)
        self.assertLessEqual(rig.max_error(rig.evaluated(obj), rig.blender_reference(obj, 'DQS')) /
                             rig.diagonal(rig.rest(obj)), rig.TOL['DQS'])


if __name__ == "__main__":
    common.main()
