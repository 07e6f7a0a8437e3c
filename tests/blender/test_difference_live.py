"""The live difference view (skinlab.compare.live): Properties > Object > Skinlab > Difference.

The procedural arm skinned by Skinlab DQS, its forearm keyframed from 0 to 180 degrees of twist. With the view on,
each frame change colours the mesh by |DQS - LBS| at a fixed scale: the evaluated colour attribute is checked
against the distance computed here, on two frames. It costs one more deform a frame while on and none while off
(Skin.deform calls counted); final renders leave it out unless asked.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import unittest  # noqa: E402
from array import array  # noqa: E402

import bpy  # noqa: E402

sys.path.insert(0, os.path.join(common.REPO, 'tools'))
from comparison import arm  # noqa: E402


class Live(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.sk = common.enable_addon()
        pkg = cls.sk.__name__
        cls.skins = sys.modules[pkg + '.skin.skins']
        cls.diff = sys.modules[pkg + '.compare.difference']
        cls.colormap = sys.modules[pkg + '.compare.colormap']
        cls.live = sys.modules[pkg + '.compare.live']

    def setUp(self):
        bpy.ops.wm.read_homefile(use_empty=True)
        self.mesh, self.rig = arm.build()
        self.sk.add(self.mesh, method='DQS', armature=self.rig)
        pb = self.rig.pose.bones[arm.BONE_FORE]
        pb.rotation_mode = 'XYZ'
        for frame, angle in ((1, 0.0), (11, 180.0)):
            pb.rotation_euler = (0.0, angle * 3.14159265 / 180.0, 0.0)
            pb.keyframe_insert('rotation_euler', frame=frame)
        self.calls = []      # methods deformed
        self.in_render = []  # methods deformed in a frame step of a render's depsgraph
        skin_cls = self.skins.Skin
        orig, orig_update = skin_cls.deform, skin_cls.update
        mode = ['VIEWPORT']

        def counting(skin, obj, method, matrices, *args, **kw):
            (self.in_render if mode[0] == 'RENDER' else self.calls).append(method)
            return orig(skin, obj, method, matrices, *args, **kw)

        def update(skin, obj, depsgraph, *args, **kw):
            mode[0] = getattr(depsgraph, 'mode', 'VIEWPORT')
            try:
                return orig_update(skin, obj, depsgraph, *args, **kw)
            finally:
                mode[0] = 'VIEWPORT'
        skin_cls.deform, skin_cls.update = counting, update
        self.addCleanup(setattr, skin_cls, 'deform', orig)
        self.addCleanup(setattr, skin_cls, 'update', orig_update)
        # Skins the frame's batch takes (skin/batch.py) are deformed in one library call, not by Skin.deform: count
        # those deforms too, and the hooks' deforms with the batch's depsgraph mode.
        from skinlab.skin import batch
        orig_run = batch._run

        def run(todo, depsgraph):
            mode[0] = getattr(depsgraph, 'mode', 'VIEWPORT')
            try:
                (self.in_render if mode[0] == 'RENDER' else self.calls).extend(p.method for p in todo)
                return orig_run(todo, depsgraph)
            finally:
                mode[0] = 'VIEWPORT'
        batch._run = run
        self.addCleanup(setattr, batch, '_run', orig_run)

    def evaluated(self):
        dg = bpy.context.evaluated_depsgraph_get()
        d = self.diff.distances(self.mesh, dg)
        me = self.mesh.evaluated_get(dg).data
        col = array('f', bytes(16 * len(me.vertices)))
        me.color_attributes[self.diff.HEAT_ATTR].data.foreach_get('color', col)
        lbs = self.sk.deform(self.mesh, depsgraph=dg, method='LBS')
        dqs = self.sk.deform(self.mesh, depsgraph=dg, method='DQS')
        want = [sum((lbs[3 * i + k] - dqs[3 * i + k]) ** 2 for k in range(3)) ** 0.5 for i in range(len(lbs) // 3)]
        return d, col, want

    def test_colours_follow_the_distance_frame_by_frame(self):
        s = self.mesh.skinlab_difference
        s.show = True
        scale = self.live.scale_of(self.mesh)
        self.assertAlmostEqual(scale, 0.05 * (2 * arm.RADIUS + arm.UPPER + arm.FORE), places=5)
        largest = []
        for frame in (4, 9):
            bpy.context.scene.frame_set(frame)
            d, col, want = self.evaluated()
            self.assertLess(max(abs(a - b) for a, b in zip(d, want)), 1e-5, 'distances on frame %d' % frame)
            worst = max(max(abs(col[4 * i + k] - c[k]) for k in range(3))
                        for i, c in enumerate(self.colormap.color(x / scale) for x in want))
            self.assertLess(worst, 2e-3, 'colours on frame %d' % frame)
            largest.append(max(want))
        self.assertGreater(largest[1], largest[0] + 0.05, 'the twist grows: the colours must have changed')
        # Another second method and another scale: the next frame uses them.
        s.against, s.scale_kind, s.length = 'COR', 'LENGTH', 0.5
        bpy.context.scene.frame_set(10)
        dg = bpy.context.evaluated_depsgraph_get()
        cor = self.sk.deform(self.mesh, depsgraph=dg, method='COR')
        dqs = self.sk.deform(self.mesh, depsgraph=dg, method='DQS')
        d = self.diff.distances(self.mesh, dg)
        want = [sum((cor[3 * i + k] - dqs[3 * i + k]) ** 2 for k in range(3)) ** 0.5 for i in range(len(cor) // 3)]
        self.assertLess(max(abs(a - b) for a, b in zip(d, want)), 1e-5)
        self.assertAlmostEqual(self.live.scale_of(self.mesh), 0.5)

    def test_one_extra_deform_while_on_none_while_off(self):
        scene = bpy.context.scene
        del self.calls[:]
        scene.frame_set(3)
        self.assertEqual(self.calls, ['DQS'])
        self.assertIsNone(self.diff.find_modifier(self.mesh))
        self.mesh.skinlab_difference.show = True
        del self.calls[:]
        scene.frame_set(5)
        self.assertEqual(sorted(self.calls), ['DQS', 'LBS'])
        self.mesh.skinlab_difference.show = False
        del self.calls[:]
        scene.frame_set(7)
        self.assertEqual(self.calls, ['DQS'])
        self.assertIsNone(self.diff.find_modifier(self.mesh))
        names = {a.name for a in self.mesh.data.attributes}
        self.assertFalse({self.diff.COMPARE_ATTR, self.diff.HEAT_ATTR} & names, 'the view left attributes')

    def test_off_in_final_renders_unless_asked(self):
        scene = bpy.context.scene
        s = self.mesh.skinlab_difference
        s.show = True
        mod = self.diff.find_modifier(self.mesh)
        self.assertFalse(mod.show_render)
        self.assertTrue(mod.show_viewport)
        r = scene.render
        r.engine = 'BLENDER_WORKBENCH'
        r.resolution_x, r.resolution_y, r.resolution_percentage = 64, 48, 100
        scene.display.shading.color_type = 'VERTEX'
        scene.display.shading.light = 'FLAT'
        cam = bpy.data.objects.new('cam', bpy.data.cameras.new('cam'))
        scene.collection.objects.link(cam)
        scene.camera = cam
        cam.location, cam.rotation_euler = (0.0, -7.0, 0.0), (1.5708, 0.0, 0.0)
        r.filepath = os.path.join(common.SCRATCH, 'difference_render_')
        r.image_settings.file_format = 'PNG'
        scene.frame_start = scene.frame_end = 11

        def joint_pixel():
            # The viewport at frame 3, frame 11 rendered as `blender -a` does: the render's own frame step deforms.
            # Returns the joint's pixel and the deforms made in frame steps of the render's depsgraph.
            scene.frame_set(3)
            del self.in_render[:]
            bpy.ops.render.render(animation=True)
            during = list(self.in_render)
            img = bpy.data.images.load(r.filepath + '0011.png', check_existing=False)
            try:
                px = img.pixels[:]
            finally:
                bpy.data.images.remove(img)
            k = 4 * (24 * 64 + 32)
            return px[k:k + 3], during
        p, during = joint_pixel()
        self.assertEqual(during, ['DQS'], 'the render deformed for a view it does not show')
        self.assertLess(max(p) - min(p), 0.05, 'the heat shows in a final render: %r' % (p,))
        s.in_render = True
        self.assertTrue(mod.show_render)
        p, during = joint_pixel()
        self.assertEqual(sorted(during), ['DQS', 'LBS'])
        self.assertTrue(p[0] > 0.6 and p[0] > p[1] + 0.3 and p[2] < 0.3, 'the twisted joint is not red: %r' % (p,))

    def test_remove_takes_the_view_along(self):
        self.mesh.skinlab_difference.show = True
        self.assertIsNotNone(self.diff.find_modifier(self.mesh))
        self.sk.remove(self.mesh)
        self.assertFalse(self.mesh.skinlab_difference.show)
        self.assertIsNone(self.diff.find_modifier(self.mesh))
        self.assertNotIn(self.diff.COMPARE_ATTR, self.mesh.data.attributes)

    def test_refused_without_skinlab(self):
        self.sk.remove(self.mesh)
        self.mesh.skinlab_difference.show = True
        self.assertFalse(self.mesh.skinlab_difference.show)
        self.assertIsNone(self.diff.find_modifier(self.mesh))
        self.assertIn('not skinned by Skinlab', self.live.linked_problem(self.mesh))


if __name__ == '__main__':
    common.main()
