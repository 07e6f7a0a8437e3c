"""Render > Skinlab Comparison (skinlab.render_turntable): a thin front end to the comparison renderer.

The procedural arm (tools/comparison/arm.py), forearm twisted 180 degrees: a 2-frame preview turntable with
Skinlab LBS, DQS, Blender's Preserve Volume and the heat column, and a close-up; the user's scene is left as it
was; bad input gives a clear error.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import json  # noqa: E402
import shutil  # noqa: E402
import unittest  # noqa: E402

import bpy  # noqa: E402

sys.path.insert(0, os.path.join(common.REPO, 'tools'))
from comparison import arm  # noqa: E402

OUT = os.path.join(common.SCRATCH, 'turntable_operator')


def snapshot(scene):
    r = scene.render
    return {
        'objects': sorted(o.name for o in bpy.data.objects), 'meshes': sorted(m.name for m in bpy.data.meshes),
        'scenes': sorted(s.name for s in bpy.data.scenes), 'cameras': len(bpy.data.cameras),
        'curves': len(bpy.data.curves), 'materials': len(bpy.data.materials),
        'collections': len(bpy.data.collections), 'worlds': len(bpy.data.worlds), 'images': len(bpy.data.images),
        'node_groups': sorted(g.name for g in bpy.data.node_groups), 'camera': scene.camera,
        'res': (r.resolution_x, r.resolution_y, r.resolution_percentage), 'engine': r.engine,
        'filepath': r.filepath, 'format': r.image_settings.file_format, 'frame': scene.frame_current,
        'view': scene.view_settings.view_transform, 'users_scene': [s.name for s in arm_rig().users_scene],
        'hidden': sorted(o.name for o in bpy.data.objects if o.hide_render),
        'attributes': sorted(a.name for a in bpy.data.meshes['SkinlabArm'].attributes),
    }


def arm_rig():
    return bpy.data.objects['SkinlabArm_rig']


def compare():
    return sys.modules[common.enable_addon().__name__ + '.compare']


class Operator(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        common.enable_addon()
        bpy.ops.wm.read_homefile(use_empty=True)
        cls.mesh, cls.rig = arm.build()
        arm.twist(cls.rig, 180.0)
        bpy.context.scene.frame_current = 3
        bpy.context.view_layer.objects.active = cls.mesh
        cls.mesh.select_set(True)

    def test_turntable_renders_and_restores(self):
        if os.path.isdir(OUT):
            shutil.rmtree(OUT)
        scene = bpy.context.scene
        before = snapshot(scene)
        res = bpy.ops.skinlab.render_turntable(directory=OUT + os.sep, orbit_frames=2, preview=True,
                                               heat_map=True, reference=True)
        self.assertEqual(res, {'FINISHED'})
        self.assertEqual(snapshot(scene), before, 'the scene was not left as it was')
        with open(os.path.join(OUT, 'info.json'), encoding='utf-8') as f:
            info = json.load(f)
        self.assertEqual([c['key'] for c in info['columns']], ['lbs', 'dqs', 'armature', 'heat'])
        self.assertEqual(info['columns'][2]['label'], 'Blender Armature, Preserve Volume')
        self.assertEqual(info['pose'], 'frame 3')
        self.assertEqual(len(info['frames']), 2)
        self.assertTrue(os.path.isfile(os.path.join(OUT, 'contact_sheet.png')))
        with open(os.path.join(OUT, 'turntable.mp4'), 'rb') as f:
            self.assertEqual(f.read(8)[4:8], b'ftyp')
        images = compare().images
        tiles = os.path.join(OUT, 'tiles')
        lbs, dqs, ref = (images.load(os.path.join(tiles, '%s_0001.png' % k)) for k in ('lbs', 'dqs', 'armature'))

        def mid(im):
            return [v for y in range(im.h // 2 - 4, im.h // 2 + 4)
                    for v in im.row(y)[4 * (im.w // 2 - 4):4 * (im.w // 2 + 4)]]
        self.assertGreater(max(abs(a - b) for a, b in zip(mid(lbs), mid(dqs))), 0.1)
        # Skinlab's DQS and Blender's Preserve Volume agree (positions within 1e-6 here), so their pixels do too.
        self.assertLess(max(abs(a - b) for a, b in zip(mid(dqs), mid(ref))), 0.05)

    def test_closeup(self):
        out = OUT + '_closeup'
        if os.path.isdir(out):
            shutil.rmtree(out)
        scene = bpy.context.scene
        before = snapshot(scene)
        res = bpy.ops.skinlab.render_turntable(directory=out + os.sep, shot='CLOSEUP', preview=True)
        self.assertEqual(res, {'FINISHED'})
        self.assertEqual(snapshot(scene), before)
        with open(os.path.join(out, 'info.json'), encoding='utf-8') as f:
            info = json.load(f)
        self.assertEqual(info['kind'], 'closeup')
        self.assertTrue(os.path.isfile(os.path.join(out, 'contact_sheet.png')))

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

    def test_bad_joint(self):
        with self.assertRaises(RuntimeError) as cm:
            bpy.ops.skinlab.render_turntable(directory=OUT + os.sep, shot='CLOSEUP', joint='nope', preview=True)
        self.assertIn('nope', str(cm.exception))


if __name__ == '__main__':
    common.main()
