"""Weights set by a script in Object Mode (`vertex_groups[...].add` / `.remove`): Blender's Armature modifier shows
them on its next evaluation, and so must Skinlab, with no Rebind. Such an edit tags the mesh as a modifier toggle
or Skinlab's own write does; the driver then reads the weights back in bulk (skin/groups.py) and binds again only
if they differ from the bind's. Where the update cannot be checked (a shape-key change with it), the status must not
say "Skinning" until an update that can be checked. Every check compares with Blender's own Armature modifier.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
import test_addon_rig as rig  # noqa: E402

import math  # noqa: E402
import unittest  # noqa: E402

import bpy  # noqa: E402

skinlab = common.enable_addon()
FRAMES = ((1, 0.0), (10, 1.2), (20, -0.8))


def module(name):
    return sys.modules[skinlab.__name__ + ".skin." + name]


def checks(obj):
    """How often obj's skin read its weights back and compared them."""
    return module("skins").get(obj).weight_checks


class WeightsByScript(unittest.TestCase):
    def setUp(self):
        rig.clear_scene()
        self.obj, self.arm = rig.build_rig()
        rig.key_poses(self.arm, FRAMES)
        bpy.context.scene.frame_set(10)
        self.diag = rig.diagonal(rig.rest(self.obj))

    def assertMatches(self, method, what):
        ref = rig.blender_reference(self.obj, method)
        err = rig.max_error(rig.evaluated(self.obj), ref) / self.diag
        self.assertLessEqual(err, rig.TOL[method], "%s: %.3g of the diagonal off Blender's" % (what, err))
        return ref

    def edit(self):
        """Half the vertices of the 'upper' group get a new weight, a few leave it (a script's edit)."""
        vg = self.obj.vertex_groups["upper"]
        n = len(self.obj.data.vertices)
        vg.add(list(range(0, n, 2)), 0.9, 'REPLACE')
        vg.remove(list(range(1, n, 7)))

    def test_add_and_remove_then_update(self):
        for method in ('LBS', 'DQS'):
            with self.subTest(method=method):
                self.setUp()
                skinlab.add(self.obj, method=method)
                before = self.assertMatches(method, "after Add")
                binds = skinlab.status(self.obj)["bind_count"]
                self.edit()
                bpy.context.view_layer.update()
                after = self.assertMatches(method, "after the script's weights")
                self.assertGreater(rig.max_error(after, before) / self.diag, 1e-3)  # the edit shows in Blender
                self.assertEqual(skinlab.status(self.obj)["bind_count"], binds + 1)
                self.assertTrue(skinlab.status(self.obj)["status"].startswith("Skinning"))
                skinlab.remove(self.obj)

    def test_bulk_read_on_a_big_mesh_with_few_groups(self):
        # Big meshes with few groups are read in bulk (a Geometry Nodes pass inside the handler, then the stack
        # evaluated again as it was): the same results, and the read does not come back as an edit.
        driver = module("driver")
        saved = driver.BULK_MIN_VERTICES
        driver.BULK_MIN_VERTICES = 0
        self.addCleanup(setattr, driver, "BULK_MIN_VERTICES", saved)
        stats = module("groups").stats
        skinlab.add(self.obj, method='DQS')
        bpy.context.view_layer.update()
        reads, binds = stats["read"], skinlab.status(self.obj)["bind_count"]
        w = self.weight_of(3, "upper")
        self.obj.vertex_groups["upper"].add([3], 0.5, 'REPLACE')
        self.obj.vertex_groups["upper"].add([3], w, 'REPLACE')  # back: the same weights
        bpy.context.view_layer.update()
        self.assertEqual(stats["read"], reads + 1)
        self.assertEqual(skinlab.status(self.obj)["bind_count"], binds)
        self.edit()
        bpy.context.view_layer.update()
        self.assertEqual(stats["read"], reads + 2)
        self.assertEqual(skinlab.status(self.obj)["bind_count"], binds + 1)
        bpy.context.view_layer.update()
        bpy.context.view_layer.update()
        self.assertEqual(stats["read"], reads + 2)  # the read's own changes are not taken for an edit: no loop
        self.assertEqual([m.name for m in self.obj.modifiers], ["Armature", "Skinlab"])
        self.assertMatches('DQS', "after the script's weights, read in bulk")

    def weight_of(self, v, group):
        g = self.obj.vertex_groups[group].index
        return next((e.weight for e in self.obj.data.vertices[v].groups if e.group == g), 0.0)

    def test_edit_then_frame_change(self):
        skinlab.add(self.obj, method='DQS')
        bpy.context.scene.frame_set(20)
        self.assertMatches('DQS', "frame 20")
        self.edit()
        bpy.context.scene.frame_set(10)  # no depsgraph update between the edit and the frame
        self.assertMatches('DQS', "frame 10 after the script's weights")
        self.assertTrue(skinlab.status(self.obj)["status"].startswith("Skinning"))

    def test_no_rebind_and_no_read_without_an_edit(self):
        skinlab.add(self.obj, method='LBS')
        # Add's own write comes back at the next update, after whatever a script did in between: that one update
        # is checked (one read). After it, nothing is read.
        reads = checks(self.obj)
        bpy.context.view_layer.update()
        self.assertEqual(checks(self.obj), reads + 1)
        binds, reads = skinlab.status(self.obj)["bind_count"], checks(self.obj)
        # Frame changes and pose edits read nothing back (our own writes are no edits).
        for f in (20, 1, 10):
            bpy.context.scene.frame_set(f)
        self.arm.pose.bones["upper"].rotation_euler.x += 0.2
        bpy.context.view_layer.update()
        bpy.context.view_layer.update()
        self.assertEqual(checks(self.obj), reads)
        self.assertEqual(skinlab.status(self.obj)["bind_count"], binds)
        # A modifier toggled tags the mesh as a weight edit does: the weights are read back, found the same, and
        # the bind is kept.
        wave = self.obj.modifiers.new("Wave", 'WAVE')
        wave.show_viewport = False
        bpy.context.view_layer.update()
        self.assertEqual(skinlab.status(self.obj)["bind_count"], binds)
        self.assertGreater(checks(self.obj), reads)
        self.assertMatches('LBS', "after a modifier toggle")
        # Nor does the read start a loop: one more update with nothing changed reads nothing.
        reads = checks(self.obj)
        bpy.context.view_layer.update()
        bpy.context.view_layer.update()
        self.assertEqual(checks(self.obj), reads)

    def test_with_a_shape_key_change_the_status_does_not_claim(self):
        self.obj.shape_key_add(name="Basis")
        kb = self.obj.shape_key_add(name="Fat")
        for d in kb.data:
            d.co = d.co * 1.2
        kb.value = 0.3
        skinlab.add(self.obj, method='LBS')
        bpy.context.view_layer.update()
        self.assertTrue(skinlab.status(self.obj)["status"].startswith("Skinning"))
        # The key's value and the weights change together: Blender lists the mesh as changed either way, and a
        # key slider dragged lists it on every step, so Skinlab reads nothing back and says so.
        kb.value = 0.6
        self.edit()
        bpy.context.view_layer.update()
        st = skinlab.status(self.obj)
        self.assertFalse(st["status"].startswith("Skinning"), st["status"])
        self.assertIn("Weights and shape keys not checked since a shape-key change", st["status"])
        self.assertFalse(st["error"])
        # The next update that can be checked reads the weights back: the result is Blender's again.
        self.arm.pose.bones["upper"].rotation_euler.x += 0.2
        bpy.context.view_layer.update()
        self.assertMatches('LBS', "after the next update")
        self.assertTrue(skinlab.status(self.obj)["status"].startswith("Skinning"))


def order_rig():
    """(mesh, armature): three bones on one axis and a strip of vertices each in the groups a, b, c (in that order,
    weights 0.5, 0.3, 0.2), b and c posed 170 degrees either way about the axis, so that at every vertex two of its
    bones are 340 degrees apart and Blender's DQS sign rule follows the order of the vertex's own groups."""
    rig.clear_scene()
    scene = bpy.context.scene
    verts = [(0.3 * (1 + (i % 2)), 0.1 * (i % 3), 0.2 * i) for i in range(10)]
    me = bpy.data.meshes.new("OrderMesh")
    me.from_pydata(verts, [(i, i + 1) for i in range(9)], [])
    obj = bpy.data.objects.new("Order", me)
    scene.collection.objects.link(obj)
    arm = bpy.data.objects.new("OrderRig", bpy.data.armatures.new("OrderRig"))
    scene.collection.objects.link(arm)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode='EDIT')
    for name in "abc":
        eb = arm.data.edit_bones.new(name)
        eb.head, eb.tail = (0, 0, 0), (0, 0, 2)
    bpy.ops.object.mode_set(mode='OBJECT')
    for name, w in zip("abc", (0.5, 0.3, 0.2)):
        obj.vertex_groups.new(name=name).add(list(range(len(verts))), w, 'REPLACE')
    mod = obj.modifiers.new("Armature", 'ARMATURE')
    mod.object = arm
    for name, angle in (("b", 170.0), ("c", -170.0)):
        pb = arm.pose.bones[name]
        pb.rotation_mode = 'AXIS_ANGLE'
        pb.rotation_axis_angle = (math.radians(angle), 0.0, 1.0, 0.0)
    bpy.context.view_layer.objects.active = obj
    bpy.context.view_layer.update()
    return obj, arm


class GroupOrderByScript(unittest.TestCase):
    """A script that only changes the order of a vertex's groups (a group removed and added again with the same
    weight goes to the end of `vertex.groups`) changes Blender's Preserve Volume result, and so must Skinlab's,
    whether the skin was bound from the bulk read (lazily ordered) or vertex by vertex, and whether the check reads
    in bulk or by the loop."""

    def reorder(self, obj):
        """Every vertex's groups from a, b, c to c, a, b, weights unchanged."""
        idx = list(range(len(obj.data.vertices)))
        for name, w in (("a", 0.5), ("b", 0.3)):
            obj.vertex_groups[name].remove(idx)
        for name, w in (("a", 0.5), ("b", 0.3)):
            obj.vertex_groups[name].add(idx, w, 'REPLACE')

    def test_order_change_is_seen(self):
        driver = module("driver")
        saved = driver.BULK_MIN_VERTICES
        self.addCleanup(setattr, driver, "BULK_MIN_VERTICES", saved)
        for prefetch in (True, False):
            for bulk_check in (False, True):
                with self.subTest(bound_in_bulk=prefetch, checked_in_bulk=bulk_check):
                    driver.BULK_MIN_VERTICES = 0 if bulk_check else saved
                    obj, arm = order_rig()
                    diag = rig.diagonal(rig.rest(obj))
                    skinlab.add(obj, method='DQS', prefetch=prefetch)
                    bpy.context.view_layer.update()
                    before = rig.blender_reference(obj, 'DQS')
                    err = rig.max_error(rig.evaluated(obj), before) / diag
                    self.assertLessEqual(err, rig.TOL['DQS'], "after Add: %.3g of the diagonal off" % err)
                    self.assertEqual(module("skins").get(obj).inputs.ordered, not prefetch)
                    binds = skinlab.status(obj)["bind_count"]
                    self.reorder(obj)
                    self.assertEqual([obj.vertex_groups[g.group].name for g in obj.data.vertices[0].groups],
                                     ["c", "a", "b"])
                    bpy.context.view_layer.update()
                    after = rig.blender_reference(obj, 'DQS')
                    self.assertGreater(rig.max_error(after, before) / diag, 0.1)  # the order moves Blender's result
                    err = rig.max_error(rig.evaluated(obj), after) / diag
                    self.assertLessEqual(err, rig.TOL['DQS'], "after the order change: %.3g of the diagonal off" % err)
                    self.assertTrue(skinlab.status(obj)["status"].startswith("Skinning"))
                    # A lazy bind takes the new orders as they are; a bind in vertex order is made again.
                    self.assertEqual(skinlab.status(obj)["bind_count"], binds + (0 if prefetch else 1))


if __name__ == "__main__":
    common.main()
