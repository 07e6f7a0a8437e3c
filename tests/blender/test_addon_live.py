"""The handlers: frame change, pose change + depsgraph update, save and reload, undo, a file opened without the
add-on. Every check compares the Skinlab modifier's evaluated mesh with Blender's own Armature modifier."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
import test_addon_rig as rig  # noqa: E402

import unittest  # noqa: E402

import addon_utils  # noqa: E402
import bpy  # noqa: E402
from mathutils import Quaternion  # noqa: E402

skinlab = common.enable_addon()
FRAMES = ((1, 0.0), (10, 1.2), (20, -0.8))


def objects():
    """The rig's objects, fetched afresh (undo and file loads replace the Python objects)."""
    return bpy.data.objects["Rig"], bpy.data.objects["RigArmature"]


class LiveTest(unittest.TestCase):
    def setUp(self):
        rig.clear_scene()
        obj, arm = rig.build_rig()
        rig.key_poses(arm, FRAMES)
        bpy.context.scene.frame_set(1)
        self.rest = rig.rest(obj)
        self.diag = rig.diagonal(self.rest)

    def assertMatches(self, method, what):
        obj, _ = objects()
        ref = rig.blender_reference(obj, method)
        got = rig.evaluated(obj)
        err = rig.max_error(got, ref) / self.diag
        self.assertLessEqual(err, rig.TOL[method], "%s: %.3g of the diagonal off Blender's" % (what, err))
        return ref

    def test_frame_change(self):
        obj, _ = objects()
        skinlab.add(obj, method='DQS')
        seen = []
        for frame in (10, 20, 15, 1):  # each frame a new pose (frame 1 is the current one)
            count = obj.skinlab.deform_count
            bpy.context.scene.frame_set(frame)
            self.assertGreater(obj.skinlab.deform_count, count, "frame %d: the handler did not run" % frame)
            seen.append(self.assertMatches('DQS', "frame %d" % frame))
        self.assertGreater(rig.max_error(seen[0], seen[3]) / self.diag, 0.1)  # the frames do move the mesh

    def test_pose_change_then_depsgraph_update(self):
        obj, arm = objects()
        skinlab.add(obj, method='LBS')
        before = rig.evaluated(obj)
        arm.pose.bones["upper"].rotation_quaternion = Quaternion((0, 1, 0), 0.7)
        bpy.context.view_layer.update()
        ref = self.assertMatches('LBS', "after a pose change")
        self.assertGreater(rig.max_error(ref, before) / self.diag, 0.05)
        # Moving the mesh object relative to the armature changes the deformation too.
        obj.location.x += 0.5
        bpy.context.view_layer.update()
        self.assertMatches('LBS', "after moving the mesh object")
        # Our own write must not start a loop: one more update with nothing changed deforms nothing.
        count = obj.skinlab.deform_count
        bpy.context.view_layer.update()
        bpy.context.view_layer.update()
        self.assertEqual(obj.skinlab.deform_count, count)

    def test_save_and_reload(self):
        obj, _ = objects()
        skinlab.add(obj, method='DQS')
        bpy.context.scene.frame_set(10)
        self.assertMatches('DQS', "before saving")
        path = os.path.join(common.SCRATCH, "addon_live_reload_%d.blend" % os.getpid())
        bpy.ops.wm.save_as_mainfile(filepath=path)
        self.addCleanup(os.remove, path)
        bpy.ops.wm.open_mainfile(filepath=path)
        obj, _ = objects()
        self.assertIsNotNone(skinlab.skin.output.find_modifier(obj))
        self.assertMatches('DQS', "just opened (the attribute holds frame 10)")
        bpy.context.scene.frame_set(20)
        self.assertMatches('DQS', "frame 20 after reload")
        self.assertFalse(skinlab.status(obj)["error"], skinlab.status(obj)["status"])

    def test_undo(self):
        obj, arm = objects()
        skinlab.add(obj, method='LBS')
        bpy.context.scene.frame_set(10)
        bpy.ops.ed.undo_push(message="frame 10")
        arm.pose.bones["lower"].rotation_quaternion = Quaternion((1, 0, 0), 0.6)
        bpy.context.view_layer.update()
        moved = self.assertMatches('LBS', "posed")
        bpy.ops.ed.undo_push(message="posed")
        bpy.ops.ed.undo()
        obj, arm = objects()
        back = self.assertMatches('LBS', "after undo")
        self.assertGreater(rig.max_error(back, moved) / self.diag, 0.05)  # undo did change the pose
        bpy.ops.ed.redo()
        self.assertMatches('LBS', "after redo")
        bpy.context.scene.frame_set(20)
        self.assertMatches('LBS', "frame 20 after undo and redo")

    def test_undo_of_the_add_operator(self):
        obj, arm = objects()
        bpy.context.view_layer.objects.active = obj
        bpy.context.scene.frame_set(10)
        bpy.ops.ed.undo_push(message="before add")
        obj.skinlab.method = 'LBS'
        self.assertEqual(bpy.ops.skinlab.add(), {'FINISHED'})
        # Operators called from Python push no undo step (one run from a button does): push it as the UI would.
        bpy.ops.ed.undo_push(message="Add Skinlab")
        self.assertMatches('LBS', "after the operator")
        bpy.ops.ed.undo()
        obj, arm = objects()
        self.assertIsNone(skinlab.skin.output.find_modifier(obj))
        arm_mod = obj.modifiers["Armature"]
        self.assertTrue(arm_mod.show_viewport)
        self.assertEqual(arm_mod.object, arm)
        ref = rig.blender_reference(obj, 'LBS')
        self.assertLess(rig.max_error(rig.evaluated(obj), ref), 1e-7)  # Blender's own modifier again
        bpy.ops.ed.redo()
        obj, arm = objects()
        self.assertIsNotNone(skinlab.skin.output.find_modifier(obj))
        self.assertIsNone(obj.modifiers["Armature"].object)
        bpy.context.scene.frame_set(20)
        self.assertMatches('LBS', "frame 20 after redo")

    def test_opens_in_a_blender_that_never_had_it(self):
        # A fresh Blender with factory settings (no Skinlab anywhere) opens the file: no traceback, and the file,
        # written with Blender's own Armature modifier showing (output.hand_over), is skinned by it, animated.
        import json
        import subprocess
        obj, _ = objects()
        skinlab.add(obj, method='DQS')
        bpy.context.scene.frame_set(10)
        self.assertMatches('DQS', "before saving")
        bpy.context.scene.frame_set(20)
        want = rig.blender_reference(obj, 'LBS')  # the Armature modifier as set: Preserve Volume off
        bpy.context.scene.frame_set(10)
        path = os.path.join(common.SCRATCH, "addon_live_fresh_%d.blend" % os.getpid())
        bpy.ops.wm.save_as_mainfile(filepath=path)
        self.addCleanup(os.remove, path)
        probe = ("import bpy, json, addon_utils\n"
                 "print('SKINLAB_LOADED', any(m.__name__.endswith('skinlab') for m in addon_utils.modules()"
                 " if addon_utils.check(m.__name__)[1]))\n"
                 "bpy.context.scene.frame_set(20)\n"
                 "ob = bpy.data.objects['Rig'].evaluated_get(bpy.context.evaluated_depsgraph_get())\n"
                 "print('POSITIONS', json.dumps([c for v in ob.data.vertices for c in v.co]))\n")
        p = subprocess.run([bpy.app.binary_path, "-b", "--factory-startup", path, "--python-expr", probe],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True, timeout=120)
        self.assertEqual(p.returncode, 0, p.stdout)
        self.assertNotIn("Traceback", p.stdout)
        self.assertIn("SKINLAB_LOADED False", p.stdout)
        line = [l for l in p.stdout.splitlines() if l.startswith("POSITIONS ")][0]
        got = json.loads(line[len("POSITIONS "):])
        self.assertLess(rig.max_error(got, want) / self.diag, 1e-6)  # frame 20 as Blender's modifier skins it
        self.assertGreater(rig.max_error(got, self.rest) / self.diag, 0.05)

    def test_opens_without_the_addon(self):
        obj, _ = objects()
        skinlab.add(obj, method='DQS')
        bpy.context.scene.frame_set(20)
        self.assertMatches('DQS', "before saving")
        path = os.path.join(common.SCRATCH, "addon_live_no_addon_%d.blend" % os.getpid())
        bpy.ops.wm.save_as_mainfile(filepath=path)
        self.addCleanup(os.remove, path)
        addon_utils.disable("skinlab", default_set=True)
        try:
            self.assertFalse(hasattr(bpy.types.Object, "skinlab"))
            bpy.ops.wm.open_mainfile(filepath=path)
            obj, _ = objects()
            # Written with Blender's own Armature modifier showing (output.hand_over): it skins the file, animated,
            # with its own settings (Preserve Volume off here), and Skinlab's modifier is off.
            self.assertFalse(obj.modifiers["Skinlab"].show_viewport)
            got = rig.evaluated(obj)
            self.assertLess(rig.max_error(got, rig.blender_reference(obj, 'LBS')) / self.diag, 1e-6)
            self.assertGreater(rig.max_error(got, self.rest) / self.diag, 0.05)
            self.assertEqual(rig.rest(obj), self.rest)  # the mesh's own coordinates are untouched
            bpy.context.scene.frame_set(10)  # no handler, no traceback: Blender's modifier follows the frame
            at10 = rig.evaluated(obj)
            self.assertLess(rig.max_error(at10, rig.blender_reference(obj, 'LBS')) / self.diag, 1e-6)
            self.assertGreater(rig.max_error(at10, got) / self.diag, 0.05)
        finally:
            common.enable_addon()
        # With the add-on back, the next frame change deforms again.
        bpy.context.scene.frame_set(1)
        self.assertMatches('DQS', "add-on enabled again")

    def test_eyes_set_right_after_enabling(self):
        """Enabling registers with Blender's data out of reach (addon_utils.enable, from a script too), so what the
        disable handed over to Blender's Armature modifier is taken back late: the eye the user set since, on
        either modifier, is the one the skinning keeps; one turned off never shows again."""
        obj, _ = objects()
        skinlab.add(obj, method='DQS')
        bpy.context.scene.frame_set(10)
        self.assertMatches('DQS', "added")
        skinned = rig.evaluated(obj)

        def cycle(while_off=None):
            addon_utils.disable("skinlab", default_set=True)
            try:
                if while_off is not None:
                    while_off(bpy.data.objects["Rig"])
            finally:
                sl = common.enable_addon()
            return sl, bpy.data.objects["Rig"]

        # 1) A script asks status right after enabling: Skinlab's (taken back), and the eye it turns off then stays
        # off (it went to the hidden Skinlab modifier, and the take-back gave it the Armature modifier's: on).
        sl, obj = cycle()
        self.assertTrue(sl.status(obj)["active"])
        obj.modifiers["Skinlab"].show_viewport = False
        bpy.context.view_layer.update()
        bpy.context.scene.frame_set(10)
        self.assertFalse(obj.modifiers["Skinlab"].show_viewport)
        self.assertFalse(obj.modifiers["Armature"].show_viewport)
        self.assertLess(rig.max_error(rig.evaluated(obj), self.rest) / self.diag, 1e-6)  # nothing skins it
        obj.modifiers["Skinlab"].show_viewport = True
        bpy.context.view_layer.update()
        # 2) The Armature modifier's eye turned off while the add-on was off: off after the (late) take-back.
        sl, obj = cycle(lambda o: setattr(o.modifiers["Armature"], "show_viewport", False))
        bpy.context.view_layer.update()
        self.assertFalse(obj.modifiers["Skinlab"].show_viewport)
        self.assertFalse(obj.modifiers["Armature"].show_viewport)
        self.assertTrue(sl.status(obj)["active"])
        # 3) Skinlab's own eye turned on while handed over (the Armature modifier's left as the hand-over set it).
        obj.modifiers["Skinlab"].show_viewport = True
        bpy.context.view_layer.update()
        sl, obj = cycle(lambda o: setattr(o.modifiers["Skinlab"], "show_viewport", True))
        bpy.context.view_layer.update()
        bpy.context.scene.frame_set(1)
        bpy.context.scene.frame_set(10)
        self.assertTrue(obj.modifiers["Skinlab"].show_viewport)
        self.assertFalse(obj.modifiers["Armature"].show_viewport)
        self.assertLess(rig.max_error(rig.evaluated(obj), skinned) / self.diag, rig.TOL['DQS'])


if __name__ == "__main__":
    common.main()
