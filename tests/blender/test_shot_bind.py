"""Binding in bulk (addon/groups.py, skinlab.add_many): vertex groups read by a temporary Geometry Nodes modifier
and turned into influences by the library, against the loop over every vertex's groups that it replaces."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
import test_addon_rig as rig  # noqa: E402

import unittest  # noqa: E402

import bpy  # noqa: E402

skinlab = common.enable_addon()
from skinlab.core import native  # noqa: E402
from skinlab.skin import groups, skins  # noqa: E402
from skinlab.skin import inputs as gather  # noqa: E402


def per_vertex(offsets, bones, weights):
    """{vertex: sorted (bone, weight) with weight > 0}: what a bind keeps, whatever the order."""
    out = []
    for v in range(len(offsets) - 1):
        out.append(sorted((bones[k], weights[k]) for k in range(offsets[v], offsets[v + 1]) if weights[k] > 0.0))
    return out


class BulkBindTest(unittest.TestCase):
    def setUp(self):
        rig.clear_scene()
        self.obj, self.arm = rig.build_rig(rings=30, sides=24)
        obj = self.obj
        # a few hostile entries: a zero weight, a vertex with no group at all, groups added out of order
        obj.vertex_groups["upper"].add([5], 0.0, 'REPLACE')
        for g in obj.vertex_groups:
            g.remove([7])
        obj.vertex_groups["lower"].add([9], 0.25, 'ADD')
        mod = obj.modifiers.new("Subsurf", 'SUBSURF')  # after the Armature modifier: must not change the read
        mod.levels = 1
        rig.pose_rig(self.arm)

    def test_bulk_read_equals_the_loop(self):
        obj, arm = self.obj, self.arm
        names = gather.deform_bone_names(arm)
        gmap = gather.group_bone_map(obj, names)
        loop = gather.influences(obj.data, gmap)
        shown = [m.show_viewport for m in obj.modifiers]
        self.assertEqual(groups.prefetch([(obj, gmap, len(names))]), 1)
        bulk = groups.take(obj, gmap)
        self.assertIsNotNone(bulk)
        self.assertIsNone(groups.take(obj, gmap))  # served once
        self.assertEqual(per_vertex(*bulk), per_vertex(*loop))
        # everything put back: the modifiers, their visibility, no reader group left
        self.assertEqual([m.show_viewport for m in obj.modifiers], shown)
        self.assertEqual([m.name for m in obj.modifiers], ["Armature", "Subsurf"])
        self.assertFalse([ng for ng in bpy.data.node_groups if ng.get("skinlab_weights_reader")])
        # binds from either: bitwise the same LBS (DQS under Blender's sign rule follows each vertex's own order,
        # which only the loop gives: test_bulk_bind_reads_in_order_for_dqs)
        rest = gather.rest_positions(obj.data)
        ctx = native.context()
        m = gather.pose_matrices(obj, arm, names)
        a = native.Bind(rest, *loop, len(names)).deform(ctx, 'LBS', m)
        b = native.Bind(rest, *bulk, len(names)).deform(ctx, 'LBS', m)
        self.assertEqual(a.tobytes(), b.tobytes())

    def test_bulk_bind_orders_on_demand_for_dqs(self):
        obj = self.obj
        skinlab.add(obj, method='LBS')
        skin = skins.peek(obj)
        self.assertFalse(skin.inputs.ordered)  # read in bulk
        lbs = rig.evaluated(obj)
        obj.skinlab.method = 'DQS'
        bpy.context.scene.frame_set(bpy.context.scene.frame_current + 1)
        # not read again: the bind asks for a vertex's own group order only where a pose makes it matter (bones
        # nearly 180 degrees apart at a vertex holding three or more; tests/c/test_batch.c, test_reference_setups)
        skin = skins.peek(obj)
        self.assertFalse(skin.inputs.ordered)
        self.assertTrue(skin.bind.lazy_order)
        self.assertEqual(skin.status.order_reads, 0)
        dqs = rig.evaluated(obj)
        diag = rig.diagonal(rig.rest(obj))
        self.assertGreater(rig.max_error(lbs, dqs) / diag, 1e-3)
        ref = rig.blender_reference(obj, 'DQS')
        self.assertLessEqual(rig.max_error(dqs, ref) / diag, rig.TOL['DQS'])
        skinlab.remove(obj)
        skinlab.add(obj, method='DQS', prefetch=False)  # the loop, each vertex's own order
        self.assertTrue(skins.peek(obj).inputs.ordered)
        self.assertEqual(dqs.tobytes(), rig.evaluated(obj).tobytes())

    def test_add_many_as_add(self):
        copies = [self.obj]
        for k in range(1, 5):
            o = self.obj.copy()
            o.data = self.obj.data.copy()
            o.name = "Copy%d" % k
            bpy.context.scene.collection.objects.link(o)
            o.location.y += 0.8 * k
            copies.append(o)
        bpy.context.view_layer.update()
        served = groups.stats["served"]
        skinlab.add_many(copies, method='LBS')
        self.assertEqual(groups.stats["served"] - served, len(copies))  # every bind took the bulk read
        for o in copies:
            st = skinlab.status(o)
            self.assertTrue(st["active"] and not st["error"], st)
            got = rig.evaluated(o)
            skinlab.remove(o)
            skinlab.add(o, method='LBS', prefetch=False)  # the loop
            self.assertEqual(got.tobytes(), rig.evaluated(o).tobytes(), o.name)
        self.assertFalse(groups._prefetched)

    def test_reopen_binds_in_bulk(self):
        # A file opened: every skin bound again from one bulk read for all (driver.refresh_all), not vertex by
        # vertex, and showing what Blender's modifier shows.
        copies = [self.obj]
        for k in range(1, 3):
            o = self.obj.copy()
            o.data = self.obj.data.copy()
            o.name = "Copy%d" % k
            bpy.context.scene.collection.objects.link(o)
            o.location.y += 0.8 * k
            copies.append(o)
        skinlab.add_many(copies, method='DQS')
        path = os.path.join(common.SCRATCH, "shot_bind_reopen_%d.blend" % os.getpid())
        bpy.ops.wm.save_as_mainfile(filepath=path)
        self.addCleanup(os.remove, path)
        served = groups.stats["served"]
        bpy.ops.wm.open_mainfile(filepath=path)
        objs = [o for o in bpy.data.objects if o.type == 'MESH' and o.skinlab.armature is not None]
        self.assertEqual(len(objs), 3)
        self.assertEqual(groups.stats["served"] - served, 3)  # every bind at load took the one bulk read
        for o in objs:
            skin = skins.peek(o)
            self.assertIsNotNone(skin)
            self.assertFalse(skin.inputs.ordered)
            st = skinlab.status(o)
            self.assertTrue(st["active"] and not st["error"], st)
            got = rig.evaluated(o)
            diag = rig.diagonal(rig.rest(o))
            self.assertLessEqual(rig.max_error(got, rig.blender_reference(o, 'DQS')) / diag, rig.TOL['DQS'])
        self.assertFalse(groups._prefetched)

    def test_add_many_reports_the_bad_one(self):
        bad = bpy.data.objects.new("NoGroups", bpy.data.meshes.new("NoGroups"))
        bad.data.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
        bpy.context.scene.collection.objects.link(bad)
        bad.parent = self.arm
        with self.assertRaisesRegex(skinlab.SkinlabError, "NoGroups"):
            skinlab.add_many([bad, self.obj], method='DQS')
        self.assertTrue(skinlab.status(self.obj)["active"])  # the good one was added all the same
        self.assertFalse(skinlab.status(bad)["active"])


if __name__ == "__main__":
    common.main()
