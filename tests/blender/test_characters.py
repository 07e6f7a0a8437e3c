"""Whole characters and Blender's settings: Add, Remove and Rebind act on every selected mesh, and from the armature
on every mesh it deforms; each mesh's state is true from the moment a file opens; never more threads than
Blender's own setting (Render > Performance > Threads, blender -t); Remove gives back the Lock Interface that Add
set."""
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


def character():
    """A body, a shirt (a copy of the body's mesh, scaled out) and eyes (not deformed by the rig): three meshes, one
    armature."""
    body, arm = rig.build_rig(name="Body")
    shirt = body.copy()
    shirt.data = body.data.copy()
    shirt.name = "Shirt"
    shirt.scale = (1.2, 1.2, 1.0)
    bpy.context.scene.collection.objects.link(shirt)
    eyes, _ = rig.build_rig(name="Eyes")  # its own armature
    rig.pose_rig(arm)
    return arm, [body, shirt], eyes


def select(objs, active):
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    for o in objs:
        o.select_set(True)
    bpy.context.view_layer.objects.active = active


class CharacterTest(unittest.TestCase):
    def setUp(self):
        rig.clear_scene()
        self.arm, self.meshes, self.eyes = character()

    def skinned(self, obj):
        return output.find_modifier(obj) is not None

    def assertMatches(self, obj, method):
        st = skinlab.status(obj)
        self.assertFalse(st["error"], st["status"])
        ref = rig.blender_reference(obj, method)
        diag = rig.diagonal(rig.rest(obj))
        self.assertLessEqual(rig.max_error(rig.evaluated(obj), ref) / diag, rig.TOL[method], obj.name)

    def test_from_the_armature(self):
        select([self.arm], self.arm)
        self.assertEqual(bpy.ops.skinlab.add(), {'FINISHED'})
        for obj in self.meshes:
            self.assertTrue(self.skinned(obj), obj.name)
            self.assertMatches(obj, 'DQS')
        self.assertFalse(self.skinned(self.eyes))  # another rig's mesh
        self.assertEqual(bpy.ops.skinlab.rebind(), {'FINISHED'})
        before = [skinlab.status(o)["bind_count"] for o in self.meshes]
        self.assertTrue(all(b >= 1 for b in before))
        self.assertEqual(bpy.ops.skinlab.remove(), {'FINISHED'})
        for obj in self.meshes:
            self.assertFalse(self.skinned(obj))
            self.assertTrue(obj.modifiers["Armature"].show_viewport)

    def test_poll_follows_the_targets(self):
        # The buttons' poll: from the armature, Add while a mesh it deforms has no Skinlab, Remove and Rebind
        # once one has it; nothing selected, none of them.
        select([], None)
        self.assertFalse(bpy.ops.skinlab.add.poll())
        select([self.arm], self.arm)
        self.assertTrue(bpy.ops.skinlab.add.poll())
        self.assertFalse(bpy.ops.skinlab.remove.poll())
        self.assertFalse(bpy.ops.skinlab.rebind.poll())
        select([self.meshes[1]], self.meshes[1])
        bpy.ops.skinlab.add()
        select([self.arm], self.arm)
        self.assertTrue(bpy.ops.skinlab.remove.poll())
        self.assertTrue(bpy.ops.skinlab.rebind.poll())
        select([self.eyes], self.eyes)  # another rig's mesh, not skinned
        self.assertFalse(bpy.ops.skinlab.remove.poll())

    def test_selected_meshes(self):
        body, shirt = self.meshes
        select([body, shirt, self.eyes], body)
        self.assertEqual(bpy.ops.skinlab.add(), {'FINISHED'})
        for obj in (body, shirt, self.eyes):
            self.assertTrue(self.skinned(obj), obj.name)
        select([shirt], shirt)
        self.assertEqual(bpy.ops.skinlab.remove(), {'FINISHED'})
        self.assertFalse(self.skinned(shirt))
        self.assertTrue(self.skinned(body))

    def test_one_failure_names_its_mesh_and_the_others_go_ahead(self):
        body, shirt = self.meshes
        shirt.vertex_groups.clear()
        select([self.arm], self.arm)
        with self.assertRaisesRegex(RuntimeError, "Shirt: .*no vertex groups"):
            bpy.ops.skinlab.add()
        self.assertTrue(self.skinned(body))
        self.assertFalse(self.skinned(shirt))

    def test_state_is_true_when_the_file_opens(self):
        select([self.arm], self.arm)
        bpy.ops.skinlab.add()
        rig.key_poses(self.arm, ((1, 0.2), (10, 1.3)))
        bpy.context.scene.frame_set(10)
        path = os.path.join(common.SCRATCH, "characters_state.blend")
        bpy.ops.wm.save_as_mainfile(filepath=path)
        bpy.ops.wm.open_mainfile(filepath=path)
        for name in ("Body", "Shirt"):
            obj = bpy.data.objects[name]
            st = skinlab.status(obj)
            self.assertTrue(st["status"].startswith("Skinning"), st["status"])
            self.assertEqual(obj.skinlab.status, st["status"])
            self.assertMatches(obj, 'DQS')  # the frame the file opens on, before any change

    def test_panel_lines(self):
        # What the panel shows on the armature: one line a mesh it deforms, with its state.
        select([self.arm], self.arm)
        bpy.ops.skinlab.add()
        panel = sys.modules[skinlab.__name__ + ".ui.panel"]
        lines = {o.name: panel.state(o) for o in skinlab.skin.inputs.deformed_meshes(bpy.context.scene, self.arm)}
        self.assertEqual(sorted(lines), ["Body", "Shirt"])
        self.assertEqual(lines["Body"][0], "Skinlab DQS")
        self.arm.pose.bones["upper"].rotation_quaternion = (float('nan'), 0.0, 0.0, 1.0)
        bpy.context.view_layer.update()
        self.assertTrue(panel.state(self.meshes[1])[2])  # an error is shown as one
        # Its long lines are broken to the panel's width, never cut (test_ui_panel.py looks at the real UI on 3.4).
        text = self.meshes[1].skinlab.status
        for width in (240, 320, 600):
            lines = panel.lines(text, width)
            self.assertEqual(" ".join(lines).split(), text.split())
            room = width - panel.MARGIN * panel.ui_scale()
            for line in lines:
                self.assertTrue(panel.text_width(line) <= room or " " not in line, (width, line))
            if width == 240:
                self.assertGreater(len(lines), 2)


class SettingsTest(unittest.TestCase):
    def setUp(self):
        rig.clear_scene()
        self.obj, self.arm = rig.build_rig()
        rig.pose_rig(self.arm)

    def test_blender_thread_setting_caps_the_pool(self):
        r = bpy.context.scene.render
        r.threads_mode = 'FIXED'
        r.threads = 1
        try:
            skinlab.add(self.obj)
            self.assertEqual(skinlab.core.native.context().threads, 1)
            r.threads_mode = 'AUTO'
            rig.pose_rig(self.arm, 0.3)
            self.assertEqual(skinlab.core.native.context().threads, r.threads)
        finally:
            r.threads_mode = 'AUTO'

    def test_blender_t_caps_the_pool(self):
        script = os.path.join(common.SCRATCH, "characters_threads.py")
        with open(script, "w") as f:
            f.write("import sys; sys.path.insert(0, %r)\n" % common.TESTS)
            f.write("import common, test_addon_rig as rig\nsk = common.enable_addon()\nobj, arm = rig.build_rig()\n"
                    "rig.pose_rig(arm)\nsk.add(obj)\n"
                    "print('THREADS', sk.core.native.context().threads)\n")
        p = subprocess.run([bpy.app.binary_path, "-b", "--factory-startup", "-t", "1", "--python-exit-code", "1",
                            "--python", script], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           universal_newlines=True, timeout=300)
        self.assertEqual(p.returncode, 0, p.stdout)
        self.assertIn("THREADS 1", p.stdout)

    def test_remove_gives_back_lock_interface(self):
        scene = bpy.context.scene
        scene.render.use_lock_interface = False
        skinlab.add(self.obj)
        self.assertTrue(scene.render.use_lock_interface)  # render-time handlers write the mesh
        skinlab.remove(self.obj)
        self.assertFalse(scene.render.use_lock_interface)
        scene.render.use_lock_interface = True  # was on before: stays on
        skinlab.add(self.obj)
        skinlab.remove(self.obj)
        self.assertTrue(scene.render.use_lock_interface)


if __name__ == "__main__":
    common.main()
