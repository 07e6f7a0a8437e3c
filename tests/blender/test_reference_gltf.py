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

TOL = {'LBS': 1e-5, 'DQS': 1e-4}
METHODS = ('LBS', 'DQS')
skinlab = None


def reference_frames(obj, frames):
    """Armature-modifier positions for every frame: {method: [array per frame]}; Skinlab's modifier stays off."""
    mod = ref.armature_modifier(obj)
    out = {}
    for method in METHODS:
        mod.use_deform_preserve_volume = (method == 'DQS')
        out[method] = []
        for f in frames:
            bpy.context.scene.frame_set(f)
            out[method].append(ref.evaluated_positions(obj))
    mod.use_deform_preserve_volume = False
    return out


def skinlab_frames(obj, arm, frames, method):
    """Skinlab's positions for every frame, through the modifier and through skinlab.deform()."""
    skinlab.add(obj, method=method, armature=arm)
    arm_mod = ref.armature_modifier(obj)
    if arm_mod is not None and (arm_mod.show_viewport or arm_mod.show_render):
        raise AssertionError("skinlab.add left the Armature modifier on: the mesh would be deformed twice")
    by_mod, by_api = [], []
    for f in frames:
        bpy.context.scene.frame_set(f)
        by_mod.append(ref.evaluated_positions(obj))
        by_api.append(skinlab.deform(obj, depsgraph=bpy.context.evaluated_depsgraph_get(), method=method))
    skinlab.remove(obj)
    return by_mod, by_api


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
        report, failures = [], []
        for obj in meshes:
            diag = ref.bbox_diagonal(ref.rest_positions(obj))
            self.assertGreater(diag, 0.0)
            for action in clips:
                frames = ref.play_clip(arm, action)
                refs = reference_frames(obj, frames)
                # The test could fail: the clip must move the mesh and Preserve Volume must change it.
                rest = ref.rest_positions(obj)
                moved_most = max(ref.max_distance(p, rest)[0] for p in refs['LBS'])
                lbs_dqs = max(ref.max_distance(a, b)[0] for a, b in zip(refs['LBS'], refs['DQS']))
                self.assertGreater(moved_most, 1e-2 * diag, "%s %s: the clip does not move the mesh"
                                   % (filename, action.name))
                self.assertGreater(lbs_dqs, 1e-6 * diag, "%s %s: Preserve Volume changes nothing"
                                   % (filename, action.name))
                for method in METHODS:
                    by_mod, by_api = skinlab_frames(obj, arm, frames, method)
                    for name, got in (("modifier", by_mod), ("deform()", by_api)):
                        worst = ref.Worst()
                        for f, r, g in zip(frames, refs[method], got):
                            err, v = ref.max_distance(g, r)
                            worst.add(err / diag, f, v)
                        line = "%-16s %-6s %-9s %-8s %s %3d frames  max error / diagonal %s  (tol %g)" % (
                            filename, obj.name[:6], ref.clip_name(action), name, method, len(frames), worst,
                            TOL[method])
                        report.append(line)
                        if not worst.err <= TOL[method]:
                            failures.append(line)
                # Remove gave the Armature modifier back: the reference must come out again.
                bpy.context.scene.frame_set(frames[len(frames) // 2])
                err, _ = ref.max_distance(ref.evaluated_positions(obj), refs['LBS'][len(frames) // 2])
                self.assertLessEqual(err / diag, 1e-7, "%s: skinlab.remove did not restore the Armature modifier"
                                     % filename)
        print("\n" + "\n".join("  %s%s" % ("moved  " if moved else "", l) for l in report))
        self.assertEqual(failures, [], "over tolerance:\n" + "\n".join(failures))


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
