"""Render > Skinlab LBS/DQS Turntable (skinlab.render_turntable): outputs, the scene left as it was, clear errors.

The procedural arm (tools/comparison/arm.py), forearm twisted 180 degrees, 2 orbit frames at 64x48.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import shutil  # noqa: E402
import unittest  # noqa: E402

import bpy  # noqa: E402

sys.path.insert(0, os.path.join(common.REPO, 'tools'))
from comparison import arm, images  # noqa: E402

OUT = os.path.join(common.SCRATCH, 'turntable_operator')


def snapshot(scene):
    r = scene.render
    return {
        'objects': sorted(o.name for o in bpy.data.objects),
        'meshes': len(bpy.data.meshes), 'cameras': len(bpy.data.cameras), 'curves': len(bpy.data.curves),
        'materials': len(bpy.data.materials), 'collections': len(bpy.data.collections),
        'camera': scene.camera, 'res': (r.resolution_x, r.resolution_y, r.resolution_percentage),
        'engine': r.engine, 'filepath': r.filepath, 'format': r.image_settings.file_format,
        'view': scene.view_settings.view_transform,
        'hidden': sorted(o.name for o in bpy.data.objects if o.hide_render),
    }


class Operator(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        common.enable_addon()
        bpy.ops.wm.read_homefile(use_empty=True)
        cls.mesh, cls.rig = arm.build()
        arm.twist(cls.rig, 180.0)
        bpy.context.view_layer.objects.active = cls.mesh
        cls.mesh.select_set(True)

    def test_renders_and_restores(self):
        if os.path.isdir(OUT):
            shutil.rmtree(OUT)
        scene = bpy.context.scene
        before = snapshot(scene)
        res = bpy.ops.skinlab.render_turntable(directory=OUT + os.sep, orbit_frames=2, resolution_x=64,
                                               resolution_y=48, heat_map=True, reference=True)
        self.assertEqual(res, {'FINISHED'})
        self.assertEqual(snapshot(scene), before, 'the scene was not left as it was')
        for i in (1, 2):
            w, h, buf = images.load(os.path.join(OUT, 'frames', 'frame_%04d.png' % i))
            self.assertEqual((w, h), (4 * 64 + 3 * 2, 48))
        self.assertTrue(os.path.isfile(os.path.join(OUT, 'contact_sheet.png')))
        with open(os.path.join(OUT, 'turntable.mp4'), 'rb') as f:
            self.assertEqual(f.read(8)[4:8], b'ftyp')
        # LBS and DQS tiles differ at the twisted elbow (the middle of the first frame's tiles).
        _, _, lbs = images.load(os.path.join(OUT, 'tiles', 'col0_0001.png'))
        _, _, dqs = images.load(os.path.join(OUT, 'tiles', 'col1_0001.png'))
        _, _, ref = images.load(os.path.join(OUT, 'tiles', 'col3_0001.png'))

        def mid(b):
            return [b[4 * (y * 64 + x) + c] for y in range(20, 28) for x in range(28, 36) for c in range(3)]
        diff = max(abs(a - b) for a, b in zip(mid(lbs), mid(dqs)))
        self.assertGreater(diff, 0.1)
        # Skinlab's DQS and Blender's Preserve Volume agree (positions within 1e-6 here), so their pixels do too.
        same = max(abs(a - b) for a, b in zip(mid(dqs), mid(ref)))
        self.assertLess(same, 0.05)

    def test_no_armature_is_an_error(self):
        me = bpy.data.meshes.new('plain')
        me.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
        ob = bpy.data.objects.new('plain', me)
        bpy.context.scene.collection.objects.link(ob)
        bpy.context.view_layer.objects.active = ob
        try:
            with self.assertRaises(RuntimeError) as cm:
                bpy.ops.skinlab.render_turntable(directory=OUT + os.sep, orbit_frames=1)
            self.assertIn('armature', str(cm.exception))
        finally:
            bpy.context.view_layer.objects.active = self.mesh
            bpy.data.objects.remove(ob)
            bpy.data.meshes.remove(me)

    def test_relative_folder_unsaved_file(self):
        with self.assertRaises(RuntimeError) as cm:
            bpy.ops.skinlab.render_turntable(directory='//turntable/', orbit_frames=1)
        self.assertIn('save the file', str(cm.exception))


if __name__ == '__main__':
    common.main()
