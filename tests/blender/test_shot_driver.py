"""The frame driver (addon/driver.py): many meshes of one rig deformed by one batch call a frame.

Every check holds the batch's result against the per-object path it replaces (skinlab.deform: the pose read bone by
bone in Python, one library call), bit for bit, and against Blender's own Armature modifier within the reference
tolerances."""
import os
import struct
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
import test_addon_rig as rig  # noqa: E402

import unittest  # noqa: E402
from array import array  # noqa: E402

import bpy  # noqa: E402
from mathutils import Quaternion  # noqa: E402

skinlab = common.enable_addon()
FRAMES = ((1, 0.0), (10, 1.2), (20, -0.8), (30, -0.8))  # 20 and 30 hold the same pose
N_COPIES = 6


def float_steps(x, n):
    """x moved by n steps of a 32-bit float (n < 0: down)."""
    bits = struct.unpack("<i", struct.pack("<f", x))[0]
    return struct.unpack("<f", struct.pack("<i", bits + (n if x >= 0 else -n)))[0]


def attribute(obj):
    """What Skinlab wrote for obj: the positions attribute, array('f') of 3N."""
    me = obj.data
    buf = array('f', bytes(12 * len(me.vertices)))
    me.attributes["skinlab_position"].data.foreach_get("vector", buf)
    return buf


class ShotTest(unittest.TestCase):
    def setUp(self):
        rig.clear_scene()
        obj, arm = rig.build_rig()
        rig.key_poses(arm, FRAMES)
        lower = arm.pose.bones["lower"]
        lower.rotation_mode = 'QUATERNION'
        for frame, angle in FRAMES:  # the lower bone twists too, so DQS and LBS part
            lower.rotation_quaternion = Quaternion((0, 0, 1), 0.5 * angle)
            lower.keyframe_insert("rotation_quaternion", frame=frame)
        self.objs = [obj]
        for k in range(1, N_COPIES):
            o = obj.copy()
            o.data = obj.data.copy()
            o.name = "Rig%d" % k
            bpy.context.scene.collection.objects.link(o)
            o.location.x += 0.7 * k
            o.rotation_euler.z += 0.3 * k
            self.objs.append(o)
        self.arm = arm
        bpy.context.scene.frame_set(1)
        self.diag = rig.diagonal(rig.rest(obj))

    def add_all(self, methods):
        for o, m in zip(self.objs, methods):
            skinlab.add(o, method=m)

    def assertAsPerObject(self, o, what):
        got = attribute(o)
        want = skinlab.deform(o)  # the per-object path: gather.pose_matrices, one skl_deform
        self.assertEqual(got.tobytes(), want.tobytes(), "%s: %s differs from the per-object path" % (what, o.name))

    def test_one_batch_bitwise_as_per_object(self):
        methods = ['LBS', 'DQS', 'BLEND', 'LBS', 'DQS', 'COR']
        self.add_all(methods)
        scene = bpy.context.scene
        for frame in (10, 20, 1, 10):
            counts = [o.skinlab.deform_count for o in self.objs]
            scene.frame_set(frame)
            st = skinlab.frame_stats()
            for o, c in zip(self.objs, counts):
                self.assertGreater(o.skinlab.deform_count, c, "frame %d: %s not deformed" % (frame, o.name))
                self.assertAsPerObject(o, "frame %d" % frame)
        # After the first frame change every skin is on the fast path: one batch call for all.
        self.assertEqual(st["fast"], N_COPIES, st)
        self.assertEqual(st["slow"], 0, st)
        self.assertIsNotNone(st["c_ms"])
        for o, m in zip(self.objs, methods):
            if m in ('LBS', 'DQS'):
                err = rig.max_error(rig.evaluated(o), rig.blender_reference(o, m)) / self.diag
                self.assertLessEqual(err, rig.TOL[m], "%s %s: %.3g of the diagonal off Blender's" % (o.name, m, err))

    def test_rig_that_did_not_move_costs_nothing(self):
        self.add_all(['DQS'] * N_COPIES)
        scene = bpy.context.scene
        scene.frame_set(10)
        scene.frame_set(20)
        counts = [o.skinlab.deform_count for o in self.objs]
        scene.frame_set(30)  # the same pose as frame 20
        st = skinlab.frame_stats()
        self.assertEqual([o.skinlab.deform_count for o in self.objs], counts)
        self.assertEqual(st["unchanged"], N_COPIES, st)
        self.assertEqual(st["fast"] + st["slow"], 0, st)

    def test_nan_pose_fails_alone(self):
        # A second rig whose pose turns NaN: its mesh reports the error, the first rig's meshes keep skinning.
        other, arm2 = rig.build_rig(name="Other")
        self.add_all(['LBS'] * N_COPIES)
        skinlab.add(other, method='DQS')
        scene = bpy.context.scene
        scene.frame_set(10)
        scene.frame_set(20)
        arm2.pose.bones["upper"].rotation_mode = 'QUATERNION'
        arm2.pose.bones["upper"].rotation_quaternion = (float("nan"),) * 4
        counts = [o.skinlab.deform_count for o in self.objs]
        scene.frame_set(10)
        st = skinlab.status(other)
        self.assertTrue(st["error"], st)
        for o, c in zip(self.objs, counts):
            self.assertGreater(o.skinlab.deform_count, c)
            self.assertFalse(skinlab.status(o)["error"], skinlab.status(o)["status"])
            self.assertAsPerObject(o, "beside a NaN rig")
        # The pose made finite again: it skins again.
        arm2.pose.bones["upper"].rotation_quaternion = (1.0, 0.0, 0.0, 0.0)
        scene.frame_set(20)
        self.assertFalse(skinlab.status(other)["error"], skinlab.status(other)["status"])

    def test_deleted_armature_fails_alone(self):
        other, arm2 = rig.build_rig(name="Other")
        self.add_all(['DQS'] * N_COPIES)
        skinlab.add(other, method='LBS')
        scene = bpy.context.scene
        scene.frame_set(10)
        scene.frame_set(20)
        bpy.data.objects.remove(arm2, do_unlink=True)
        counts = [o.skinlab.deform_count for o in self.objs]
        scene.frame_set(10)
        self.assertTrue(skinlab.status(other)["error"], skinlab.status(other))
        for o, c in zip(self.objs, counts):
            self.assertGreater(o.skinlab.deform_count, c)
            self.assertAsPerObject(o, "beside a deleted armature")

    def test_changes_between_frames(self):
        self.add_all(['LBS'] * N_COPIES)
        scene = bpy.context.scene
        scene.frame_set(10)
        scene.frame_set(20)
        a, b, c = self.objs[1], self.objs[2], self.objs[3]
        # a script moves one mesh, changes one method and hides one skin, then the frame changes
        a.location.z += 0.4
        b.skinlab.method = 'DQS'
        c.modifiers["Skinlab"].show_viewport = False
        hidden = c.skinlab.deform_count
        scene.frame_set(10)
        for o in self.objs:
            if o is not c:
                self.assertAsPerObject(o, "after the changes")
        self.assertEqual(c.skinlab.deform_count, hidden)
        err = rig.max_error(rig.evaluated(a), rig.blender_reference(a, 'LBS')) / self.diag
        self.assertLessEqual(err, rig.TOL['LBS'])
        c.modifiers["Skinlab"].show_viewport = True
        scene.frame_set(1)
        self.assertGreater(c.skinlab.deform_count, hidden)
        self.assertAsPerObject(c, "shown again")
        # removed: it leaves the batch, the others stay on it
        skinlab.remove(b)
        scene.frame_set(10)
        st = skinlab.frame_stats()
        self.assertEqual(st["skins"], N_COPIES - 1, st)
        for o in self.objs:
            if o is not b:
                self.assertAsPerObject(o, "after a remove")

    def test_tiny_moves_between_frames(self):
        # The batch tells a placement that did not change from the world matrices' floats, exactly: a move below
        # mathutils' own equality tolerance (FLT_EPSILON) still takes the new placement, bit for bit.
        self.add_all(['LBS'] * N_COPIES)
        scene = bpy.context.scene
        scene.frame_set(20)
        scene.frame_set(10)
        before = [attribute(o).tobytes() for o in self.objs]
        # A few float steps (0.2 apart by 1.5e-8 each): abs difference < FLT_EPSILON, so Matrix == calls them equal.
        self.arm.location.z = float_steps(self.arm.location.z, 4)  # the armature: every mesh's placement moves
        self.objs[1].location.x = float_steps(self.objs[1].location.x, -3)  # and one mesh against it
        scene.frame_set(20)
        scene.frame_set(10)
        after = [attribute(o).tobytes() for o in self.objs]
        self.assertTrue(sum(a != b for a, b in zip(after, before)) >= N_COPIES - 1, "the moves changed no result")
        for o in self.objs:
            self.assertAsPerObject(o, "after a move below FLT_EPSILON")
        scene.frame_set(20)  # and on the batch from the new placement
        self.assertEqual(skinlab.frame_stats()["fast"], N_COPIES, skinlab.frame_stats())
        for o in self.objs:
            self.assertAsPerObject(o, "on the batch after the move")

    def test_pose_edit_uses_the_batch(self):
        self.add_all(['DQS'] * N_COPIES)
        bpy.context.view_layer.update()
        up = self.arm.pose.bones["upper"]
        for angle in (0.3, 0.9, -0.4):
            up.rotation_quaternion = Quaternion((1, 0, 0), angle)
            bpy.context.view_layer.update()
            for o in self.objs:
                self.assertAsPerObject(o, "pose edit %.1f" % angle)
        st = skinlab.frame_stats()
        self.assertEqual(st["fast"], N_COPIES, st)


if __name__ == "__main__":
    common.main()
