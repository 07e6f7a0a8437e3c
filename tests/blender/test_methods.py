"""The BLEND and COR methods through the add-on (the Skinlab modifier's evaluated mesh and skinlab.deform()).

BLEND (a per-vertex mix, 0 = LBS, 1 = DQS): a blend group at 0 gives exactly Skinlab's LBS (and Blender's within
1e-5 of the rest diagonal), at 1 exactly DQS (Blender's within 1e-4); half the vertices at 0 and half at 1 give each
its own; with no group, blend_factor 0 / 1 / 0.5 give LBS / DQS / their midpoint; switching the group re-deforms.
COR (Optimized Centers of Rotation) on the procedural arm (tools/comparison/arm.py): twisted 180 degrees it keeps
the volume within 1% (LBS loses far more); bent 120 degrees it bulges less than DQS at the elbow; its centres are
computed once a bind and again after a weight change (Weight Paint) or a topology change, and the result then equals
a fresh bind's.
"""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import unittest  # noqa: E402

import bpy  # noqa: E402

import reference as ref  # noqa: E402

sys.path.insert(0, os.path.join(common.REPO, "tools"))
from comparison import arm as arm_mod, measure  # noqa: E402

skinlab = None


def evaluated(obj):
    bpy.context.view_layer.update()
    return ref.evaluated_positions(obj)


def tube():
    bpy.ops.wm.read_homefile(use_empty=True)
    obj, arm = ref.build_tube_rig()
    frames = [1, 2, 3, 4]
    ref.keyframe_random_poses(arm, frames, seed=21, scale=False)
    bpy.context.scene.frame_set(3)
    return obj, arm


def group(obj, name, weight_of):
    g = obj.vertex_groups.new(name=name)
    for i in range(len(obj.data.vertices)):
        g.add([i], weight_of(i), 'REPLACE')
    return g


def skinlab_only(obj, method):
    """Skinlab's own result for method, with a fresh bind (add, read, remove)."""
    skinlab.add(obj, method=method)
    out = evaluated(obj)
    skinlab.remove(obj)
    return out


class BlendMethod(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        global skinlab
        skinlab = common.enable_addon()

    def setUp(self):
        self.obj, self.arm = tube()
        self.diag = ref.bbox_diagonal(ref.rest_positions(self.obj))
        self.blender = {m: ref.armature_frames(self.obj, [3], (m,))[m][0] for m in ('LBS', 'DQS')}
        self.assertGreater(ref.max_distance(self.blender['LBS'], self.blender['DQS'])[0] / self.diag, 1e-3)
        self.own = {m: skinlab_only(self.obj, m) for m in ('LBS', 'DQS')}

    def err(self, a, b):
        return ref.max_distance(a, b)[0] / self.diag

    def test_group_at_0_and_1(self):
        group(self.obj, "MixZero", lambda i: 0.0)
        group(self.obj, "MixOne", lambda i: 1.0)
        self.obj.skinlab.blend_group = "MixZero"
        skinlab.add(self.obj, method='BLEND')
        self.assertEqual(self.obj.skinlab.method, 'BLEND')
        at0 = evaluated(self.obj)
        self.obj.skinlab.blend_group = "MixOne"  # the handler re-binds with the other group's factors
        at1 = evaluated(self.obj)
        by_api = skinlab.deform(self.obj)
        st = skinlab.status(self.obj)
        self.assertFalse(st["error"], st["status"])
        print("\n  BLEND group 0: %.3g from Skinlab LBS, %.3g from Blender LBS; group 1: %.3g from Skinlab DQS, "
              "%.3g from Blender DQS (of the diagonal)" % (self.err(at0, self.own['LBS']),
                                                         self.err(at0, self.blender['LBS']),
                                                         self.err(at1, self.own['DQS']),
                                                         self.err(at1, self.blender['DQS'])))
        self.assertLessEqual(self.err(at0, self.own['LBS']), 1e-7)
        self.assertLessEqual(self.err(at1, self.own['DQS']), 1e-7)
        self.assertLessEqual(self.err(by_api, at1), 1e-7)
        self.assertLessEqual(self.err(at0, self.blender['LBS']), ref.TOL['LBS'])
        self.assertLessEqual(self.err(at1, self.blender['DQS']), ref.TOL['DQS'])

    def test_group_per_vertex(self):
        group(self.obj, "Mix", lambda i: float(i % 2))
        self.obj.skinlab.blend_group = "Mix"
        skinlab.add(self.obj, method='BLEND')
        got = evaluated(self.obj)
        worst = {0: 0.0, 1: 0.0}
        for i in range(len(got) // 3):
            want = self.own['DQS' if i % 2 else 'LBS']
            d = math.sqrt(sum((got[3 * i + k] - want[3 * i + k]) ** 2 for k in range(3)))
            worst[i % 2] = max(worst[i % 2], d / self.diag)
        print("\n  BLEND per vertex: even vertices %.3g from LBS, odd %.3g from DQS" % (worst[0], worst[1]))
        self.assertLessEqual(worst[0], 1e-7)
        self.assertLessEqual(worst[1], 1e-7)

    def test_global_factor(self):
        s = self.obj.skinlab
        s.blend_group = "NoSuchGroup"  # missing: the global factor counts
        s.blend_factor = 0.0
        skinlab.add(self.obj, method='BLEND')
        f0 = evaluated(self.obj)
        s.blend_factor = 1.0
        f1 = evaluated(self.obj)
        s.blend_factor = 0.5
        half = evaluated(self.obj)
        mid = [(a + b) * 0.5 for a, b in zip(self.own['LBS'], self.own['DQS'])]
        print("\n  BLEND factor 0: %.3g from LBS; 1: %.3g from DQS; 0.5: %.3g from the midpoint" % (
            self.err(f0, self.own['LBS']), self.err(f1, self.own['DQS']), self.err(half, mid)))
        self.assertLessEqual(self.err(f0, self.own['LBS']), 1e-7)
        self.assertLessEqual(self.err(f1, self.own['DQS']), 1e-7)
        self.assertLessEqual(self.err(half, mid), 1e-6)
        self.assertGreater(self.err(half, self.own['LBS']), 1e-4)

    def test_painted_group_is_read_again(self):
        # Painting the blend group (Weight Paint, then back to Object Mode) re-reads the factors.
        g = group(self.obj, "Mix", lambda i: 0.0)
        self.obj.skinlab.blend_group = "Mix"
        skinlab.add(self.obj, method='BLEND')
        self.assertLessEqual(self.err(evaluated(self.obj), self.own['LBS']), 1e-7)
        bpy.context.view_layer.objects.active = self.obj
        bpy.ops.object.mode_set(mode='WEIGHT_PAINT')
        g.add(list(range(len(self.obj.data.vertices))), 1.0, 'REPLACE')
        bpy.ops.object.mode_set(mode='OBJECT')
        self.assertLessEqual(self.err(evaluated(self.obj), self.own['DQS']), 1e-7)

    def test_deform_blend_on_an_lbs_object(self):
        # skinlab.deform(method='BLEND') on an object skinned with LBS: the bind takes the blend options then.
        self.obj.skinlab.blend_factor = 1.0
        skinlab.add(self.obj, method='LBS')
        got = skinlab.deform(self.obj, method='BLEND')
        self.assertLessEqual(self.err(got, self.own['DQS']), 1e-7)
        self.assertLessEqual(self.err(evaluated(self.obj), self.own['LBS']), 1e-7)


class CorMethod(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        global skinlab
        skinlab = common.enable_addon()

    def setUp(self):
        bpy.ops.wm.read_homefile(use_empty=True)
        self.obj, self.rig = arm_mod.build()
        self.rest = ref.rest_positions(self.obj)
        self.tris = measure.triangles([tuple(p.vertices) for p in self.obj.data.polygons])
        self.v0 = measure.signed_volume(self.rest, self.tris)

    def positions(self, method):
        return skinlab.deform(self.obj, method=method)

    def test_twist_keeps_volume(self):
        skinlab.add(self.obj, method='COR')
        arm_mod.twist(self.rig, 180.0)
        bpy.context.view_layer.update()
        vol = {m: measure.signed_volume(self.positions(m), self.tris) / self.v0 - 1.0 for m in ('LBS', 'DQS', 'COR')}
        by_mod = measure.signed_volume(evaluated(self.obj), self.tris) / self.v0 - 1.0
        print("\n  twist 180: volume change LBS %+.2f%%, DQS %+.2f%%, COR %+.2f%% (modifier %+.2f%%)" % (
            100 * vol['LBS'], 100 * vol['DQS'], 100 * vol['COR'], 100 * by_mod))
        self.assertLess(vol['LBS'], -0.05, "LBS must lose volume here, or the test could not fail")
        self.assertLessEqual(abs(vol['COR']), 0.01)
        self.assertLessEqual(abs(by_mod - vol['COR']), 1e-6)

    def bulge(self, pos):
        """Largest outward move of a vertex off the posed skeleton (the upper bone and the forearm as segments),
        against its rest distance to the x axis."""
        pb = self.rig.pose.bones[arm_mod.BONE_FORE]
        head = (self.rig.matrix_world.inverted() @ self.obj.matrix_world).inverted() @ pb.head
        tail = (self.rig.matrix_world.inverted() @ self.obj.matrix_world).inverted() @ pb.tail
        segs = (((-arm_mod.UPPER, 0.0, 0.0), (0.0, 0.0, 0.0)), (tuple(head), tuple(tail)))

        def dist_seg(p, a, b):
            ab = [b[k] - a[k] for k in range(3)]
            ap = [p[k] - a[k] for k in range(3)]
            ll = sum(x * x for x in ab)
            t = max(0.0, min(1.0, sum(ab[k] * ap[k] for k in range(3)) / ll)) if ll > 0 else 0.0
            return math.sqrt(sum((ap[k] - t * ab[k]) ** 2 for k in range(3)))
        worst = 0.0
        for i in range(len(pos) // 3):
            x, y, z = self.rest[3 * i:3 * i + 3]
            if not -arm_mod.UPPER < x < arm_mod.FORE:
                continue
            r0 = math.sqrt(y * y + z * z)
            p = pos[3 * i:3 * i + 3]
            r = min(dist_seg(p, a, b) for a, b in segs)
            worst = max(worst, r - r0)
        return worst

    def test_bend_bulges_less_than_dqs(self):
        skinlab.add(self.obj, method='COR')
        arm_mod.bend(self.rig, 120.0)
        bpy.context.view_layer.update()
        pos = {m: self.positions(m) for m in ('DQS', 'COR')}
        b = {m: self.bulge(pos[m]) for m in pos}
        print("\n  bend 120: largest outward bulge DQS %.4f, COR %.4f (radius %.2f)" % (b['DQS'], b['COR'],
                                                                                     arm_mod.RADIUS))
        self.assertGreater(max(measure.distances(pos['DQS'], pos['COR'])), 1e-3, "COR must differ from DQS")
        self.assertLess(b['COR'], b['DQS'])

    def test_cache_rebuilds(self):
        skinlab.add(self.obj, method='COR')
        arm_mod.bend(self.rig, 90.0)
        bpy.context.view_layer.update()
        st = skinlab.status(self.obj)
        self.assertFalse(st["error"], st["status"])
        self.assertEqual(st["cor_count"], 1)
        first = evaluated(self.obj)
        arm_mod.bend(self.rig, 60.0)
        bpy.context.view_layer.update()
        self.assertEqual(skinlab.status(self.obj)["cor_count"], 1, "a pose change must reuse the centres")
        # A weight change in Weight Paint: the weights are read again, the bind and its centres made again.
        bpy.context.view_layer.objects.active = self.obj
        bpy.ops.object.mode_set(mode='WEIGHT_PAINT')
        g = self.obj.vertex_groups[arm_mod.BONE_FORE]
        near = [i for i in range(len(self.rest) // 3) if abs(self.rest[3 * i]) < 0.2]
        g.add(near, 1.0, 'REPLACE')
        bpy.ops.object.mode_set(mode='OBJECT')
        bpy.context.view_layer.update()
        changed = evaluated(self.obj)
        self.assertEqual(skinlab.status(self.obj)["cor_count"], 2, "a weight change must recompute the centres")
        skinlab.remove(self.obj)
        skinlab.add(self.obj, method='COR')
        fresh = evaluated(self.obj)
        self.assertLessEqual(max(measure.distances(changed, fresh)), 1e-6)
        del first
        # A topology change (new vertices): the centres again.
        count = skinlab.status(self.obj)["cor_count"]
        me = self.obj.data
        me.vertices.add(3)
        me.update()
        bpy.context.view_layer.update()
        evaluated(self.obj)
        st = skinlab.status(self.obj)
        self.assertFalse(st["error"], st["status"])
        self.assertEqual(st["cor_count"], count + 1, "a topology change must recompute the centres")

    def test_triangulation_change_recomputes(self):
        # Same counts, other triangles: each quad's loops start one vertex later, so its split diagonal flips.
        # Edit Mode in and out (what a user's edit does) makes the add-on read the triangles again.
        skinlab.add(self.obj, method='COR')
        arm_mod.bend(self.rig, 100.0)
        bpy.context.view_layer.update()
        evaluated(self.obj)
        before = skinlab.status(self.obj)
        from skinlab.skin import methods as sk_methods
        tris0 = sk_methods.triangles(self.obj.data)
        me = self.obj.data
        for p in me.polygons:
            if p.loop_total != 4:
                continue
            idx = list(p.loop_indices)
            vs = [me.loops[i].vertex_index for i in idx]
            es = [me.loops[i].edge_index for i in idx]
            for k, i in enumerate(idx):
                me.loops[i].vertex_index = vs[(k + 1) % 4]
                me.loops[i].edge_index = es[(k + 1) % 4]
        me.update()
        self.assertNotEqual(sk_methods.triangles(me), tris0, "the triangles must change, or the test proves nothing")
        bpy.context.view_layer.objects.active = self.obj
        bpy.ops.object.mode_set(mode='EDIT')
        bpy.ops.object.mode_set(mode='OBJECT')
        got = evaluated(self.obj)
        after = skinlab.status(self.obj)
        self.assertFalse(after["error"], after["status"])
        self.assertEqual(after["cor_count"], before["cor_count"] + 1)
        skinlab.remove(self.obj)
        skinlab.add(self.obj, method='COR')
        fresh = evaluated(self.obj)
        self.assertLessEqual(max(measure.distances(got, fresh)), 1e-6)


if __name__ == "__main__":
    common.main()
