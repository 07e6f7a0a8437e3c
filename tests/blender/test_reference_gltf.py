"""Skinlab against Blender's Armature modifier on the glTF characters of data/gltf, every frame of every clip.

For each character, clip and frame, in one scene:
  reference LBS = Armature modifier, Preserve Volume off;  reference DQS = Armature modifier, Preserve Volume on;
  Skinlab       = the "Skinlab" modifier (skinlab.add) with the Armature modifier standing aside, and
                  skinlab.deform(obj, method=...), which returns the same positions without touching the scene.
Pass: LBS within 1e-5 and DQS within 1e-4 of the rest mesh's bounding-box diagonal (mesh-local positions).
The importer parents each mesh to its armature under a rotated empty (Y-up to Z-up); a second pass per character
moves, turns and scales the objects and unparents the mesh, so the object transforms must be folded in right.
These rigs have no bone scale, so every Blender version must agree.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import math  # noqa: E402
import unittest  # noqa: E402

import bpy  # noqa: E402
from mathutils import Matrix, Vector  # noqa: E402

import reference as ref  # noqa: E402

METHODS = ('LBS', 'DQS')
skinlab = None


def move_objects(meshes, arm):
    """Unparent the meshes (keeping their place) and give meshes and armature new world transforms."""
    for i, m in enumerate(meshes):
        mw = m.matrix_world.copy()
        m.parent = None
        m.matrix_world = (Matrix.Translation(Vector((0.3, -0.2, 0.1 * i)))
                          @ Matrix.Rotation(math.radians(25), 4, Vector((1, 2, 3)).normalized())
                          @ Matrix.Scale(1.5, 4) @ mw)
    top = arm
    while top.parent is not None:
        top = top.parent
    top.matrix_world = (Matrix.Translation(Vector((-1.0, 0.5, 2.0)))
                        @ Matrix.Rotation(math.radians(-40), 4, Vector((0.2, 1, -0.5)).normalized())
                        @ Matrix.Scale(0.7, 4) @ top.matrix_world)
    bpy.context.view_layer.update()


class GltfReference(unittest.TestCase):
    maxDiff = None

    @classmethod
    def setUpClass(cls):
        global skinlab
        skinlab = common.enable_addon()

    def check_character(self, filename, moved):
        meshes, arm = ref.import_gltf(filename)
        if moved:
            move_objects(meshes, arm)
        clips = ref.clips(arm)
        self.assertTrue(clips, "%s: no animation clips" % filename)
        report, over = [], []
        for obj in meshes:
            seen = []
            for action in clips:
                frames = ref.play_clip(arm, action)
                # The clip really plays: on 5.x the action needs its slot, and no other clip may stay on.
                self.assertEqual(arm.animation_data.action, action)
                if hasattr(arm.animation_data, "action_slot"):
                    self.assertIsNotNone(arm.animation_data.action_slot, "%s: no action slot" % action.name)
                bpy.context.scene.frame_set(frames[0] + 5)
                here = ref.evaluated_positions(obj)
                for other, pos in seen:
                    self.assertGreater(ref.max_distance(here, pos)[0], 0.0, "clips %s and %s give the same pose"
                                       % (other, action.name))
                seen.append((action.name, here))
                label = "%s%s %s %s" % ("moved " if moved else "", filename, obj.name[:10], ref.clip_name(action))
                r, o = ref.compare_frames(skinlab, obj, arm, frames, METHODS, label)
                report += r
                over += o
        print("\n" + "\n".join("  " + l for l in report))
        self.assertEqual(over, [], "over tolerance:\n" + "\n".join(over))


def _make(filename, moved):
    def test(self):
        self.check_character(filename, moved)
    return test


for _f in ref.CHARACTERS:
    _n = os.path.splitext(_f)[0].lower()
    setattr(GltfReference, "test_%s" % _n, _make(_f, False))
    setattr(GltfReference, "test_%s_moved" % _n, _make(_f, True))

if __name__ == "__main__":
    common.main()
