"""Skinlab against Blender's Armature modifier on the glTF characters of data/gltf, every frame of every clip.

For each character, clip and frame, in one scene:
  reference LBS = Armature modifier, Preserve Volume off;  reference DQS = Armature modifier, Preserve Volume on;
  Skinlab       = the "Skinlab" modifier (skinlab.add) with the Armature modifier standing aside, and
                  skinlab.deform(obj, method=...), which returns the same positions without touching the scene.
Pass: LBS within 1e-5 and DQS within 1e-4 of the rest mesh's bounding-box diagonal (mesh-local positions).
The importer parents each mesh to its armature under a rotated empty (Y-up to Z-up); a second pass per character
moves, turns and scales the objects and unparents the mesh, so the object transforms must be folded in right; a
third and fourth (CesiumMan, Fox) give the mesh, or the armature, a non-uniform object scale (Skinlab may refuse
that, per method, but must not deform wrongly).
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


def skew_objects(meshes, arm, which):
    """Non-uniform object scale on the meshes or on the armature (meshes unparented so it does not cancel):
    Blender blends Preserve Volume in armature space, where the bone matrices stay rigid."""
    for m in meshes:
        mw = m.matrix_world.copy()
        m.parent = None
        m.matrix_world = mw
        if which == "mesh":
            m.matrix_world = mw @ Matrix.Diagonal((1.0, 1.4, 0.8, 1.0))
    if which == "armature":
        top = arm
        while top.parent is not None:
            top = top.parent
        top.matrix_world = Matrix.Diagonal((1.3, 1.0, 0.7, 1.0)) @ top.matrix_world
    bpy.context.view_layer.update()


class GltfReference(unittest.TestCase):
    maxDiff = None

    @classmethod
    def setUpClass(cls):
        global skinlab
        skinlab = common.enable_addon()

    def check_character(self, filename, variant):
        meshes, arm = ref.import_gltf(filename)
        if variant == "moved":
            move_objects(meshes, arm)
        elif variant is not None:
            skew_objects(meshes, arm, variant)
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
                label = "%s%s %s %s" % (variant + " " if variant else "", filename, obj.name[:10],
                                         ref.clip_name(action))
                if variant in ("mesh", "armature"):
                    # Non-uniform object scale: Skinlab may refuse it (say, "apply the scale"), never get it wrong.
                    ref.refuse_or_match(self, skinlab, obj, arm, frames, label, METHODS,
                                        ways=("modifier", "deform()"))
                    continue
                r, o = ref.compare_frames(skinlab, obj, arm, frames, METHODS, label)
                report += r
                over += o
        print("\n" + "\n".join("  " + l for l in report))
        self.assertEqual(over, [], "over tolerance:\n" + "\n".join(over))


def _make(filename, variant):
    def test(self):
        self.check_character(filename, variant)
    return test


for _f in ref.CHARACTERS:
    _n = os.path.splitext(_f)[0].lower()
    setattr(GltfReference, "test_%s" % _n, _make(_f, None))
    setattr(GltfReference, "test_%s_moved" % _n, _make(_f, "moved"))
# Non-uniform object scale: two characters are enough to show it is handled.
for _f in ("CesiumMan.glb", "Fox.glb"):
    _n = os.path.splitext(_f)[0].lower()
    setattr(GltfReference, "test_%s_skewed_mesh" % _n, _make(_f, "mesh"))
    setattr(GltfReference, "test_%s_skewed_armature" % _n, _make(_f, "armature"))

if __name__ == "__main__":
    common.main()
