"""Errors that point at the cause: each refusal names the object, the bone, vertex or shape key, and the value, in a
rigger's words, both from skinlab.add (raised) and in the status of a skin that was fine until the bad value came
(reported, nothing written)."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
import test_addon_rig as rig  # noqa: E402

import unittest  # noqa: E402

import bpy  # noqa: E402

skinlab = common.enable_addon()
SkinlabError = skinlab.SkinlabError


class MessageTest(unittest.TestCase):
    def setUp(self):
        rig.clear_scene()
        self.obj, self.arm = rig.build_rig()
        rig.pose_rig(self.arm)

    def both(self, pattern, break_it, mend_it, reread=False):
        """break_it() makes the value bad: add() must raise pattern; after mend_it() and Add, break_it() again
        must put pattern in the status and write nothing. reread: the change is one Skinlab reads only on Rebind
        (or a mode round trip): a script's edit of a shape key's data."""
        break_it()
        bpy.context.view_layer.update()
        with self.assertRaisesRegex(SkinlabError, pattern):
            skinlab.add(self.obj, method='DQS')
        self.assertIsNone(skinlab.skin.output.find_modifier(self.obj))
        mend_it()
        bpy.context.view_layer.update()
        skinlab.add(self.obj, method='DQS')
        last = rig.evaluated(self.obj)
        break_it()
        bpy.context.view_layer.update()
        if reread:
            with self.assertRaisesRegex(SkinlabError, pattern):
                skinlab.rebind(self.obj)
        st = skinlab.status(self.obj)
        self.assertTrue(st["error"])
        self.assertRegex(st["status"], pattern)
        self.assertEqual(rig.evaluated(self.obj), last)
        self.assertNotIn("SKL_MAX_ABS_VALUE", st["status"])
        self.assertNotIn("weight", st["status"])

    def test_nan_rotation_names_the_bone(self):
        pb = self.arm.pose.bones["upper"]
        good = tuple(pb.rotation_quaternion)
        self.both(r"bone 'upper' of armature 'RigArmature' has a rotation quaternion value that is NaN",
                  lambda: setattr(pb, "rotation_quaternion", (float('nan'), 0.0, 0.0, 1.0)),
                  lambda: setattr(pb, "rotation_quaternion", good))

    def test_huge_location_names_the_bone_and_value(self):
        pb = self.arm.pose.bones["lower"]
        self.both(r"bone 'lower' .* location value that is 1e\+20, beyond the 1e\+15 Skinlab accepts",
                  lambda: setattr(pb, "location", (1e20, 0.0, 0.0)),
                  lambda: setattr(pb, "location", (0.0, 0.0, 0.0)))

    def test_object_transform(self):
        self.both(r"object 'RigArmature' has a transform whose value is 1e\+25",
                  lambda: setattr(self.arm, "location", (0.0, 1e25, 0.0)),
                  lambda: setattr(self.arm, "location", (0.1, 0.3, -0.2)))

    def test_vertex_at_1e30(self):
        # The vertex is looked up afresh each time: on 4.x a MeshVertex kept across an evaluation may point into a
        # position array that a later write copied away (implicit sharing), and writing through it misses the mesh.
        good = tuple(self.obj.data.vertices[17].co)
        self.both(r"vertex 17 of mesh 'RigMesh' is at \(1e\+30, .*beyond the 1e\+15 Skinlab accepts",
                  lambda: setattr(self.obj.data.vertices[17], "co", (1e30, good[1], good[2])),
                  lambda: setattr(self.obj.data.vertices[17], "co", good))

    def test_shape_key_names_the_key(self):
        self.obj.shape_key_add(name="Basis")
        kb = self.obj.shape_key_add(name="Smile")
        kb.value = 0.5
        good = tuple(kb.data[3].co)
        # (Blender stores an infinite coordinate as the largest float, 3.4e+38)
        self.both(r"shape key 'Smile' of mesh 'RigMesh' puts vertex 3 at \((inf|3.4e\+38), .*beyond the 1e\+15",
                  lambda: setattr(kb.data[3], "co", (float('inf'), 0.0, 0.0)),
                  lambda: setattr(kb.data[3], "co", good), reread=True)


if __name__ == "__main__":
    common.main()
