"""The stack around the skinning together with shape keys, saved files, linked duplicates and library overrides (the
plain shape-key cases are in test_stack_shape_keys.py): two animated keys (one past its slider's 1) under Multi
Modifier without a mask group; keys and a Displace before, saved and reopened (the saved file hands the pose to
Blender's modifier while it is written); two objects sharing one mesh, each posed by its own rig, with a Displace
before; a library-overridden character whose mesh stays linked, with a Displace before its Armature modifier (the
Displace turned off and on while skinned; saved, reopened, and resynced after the library changed). Blender's own
stack on the same frames is the reference: LBS within 1e-5, DQS within 1e-4 of the diagonal on every frame
(stackref.check shows first that the feature changes Blender's result, so a Skinlab that dropped it would fail).
The maps of a linked or shared mesh live on the object's helper.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import unittest  # noqa: E402

import bpy  # noqa: E402

import reference as ref  # noqa: E402
import stackref  # noqa: E402
from stackref import FRAMES  # noqa: E402
from stackref import displace, other_rig, ramp, setter  # noqa: E402

skinlab = None
LIB = os.path.join(common.SCRATCH, "stack_override_library.blend")
SHOT = os.path.join(common.SCRATCH, "stack_override_shot.blend")


def keys(obj, lo=0.0, hi=1.0):
    """Two relative keys on obj, animated on every frame: "Bulge" pushes the upper half outwards and up, "Lean" moves
    the lower half sideways (masked by no group, with a slider range past 1). Returns the two key blocks."""
    obj.shape_key_add(name="Basis")
    bulge = obj.shape_key_add(name="Bulge")
    lean = obj.shape_key_add(name="Lean")
    for v, b, l in zip(obj.data.vertices, bulge.data, lean.data):
        x, y, z = v.co
        if z > 2.0:
            b.co = (1.35 * x, 1.35 * y, z + 0.2)
        if z < 2.0:
            l.co = (x + 0.25 * (2.0 - z) / 2.0, y, z)
    lean.slider_max = 1.5
    stackref.key_values(bulge, "value", ramp(lo, hi))
    stackref.key_values(lean, "value", list(reversed(ramp(0.1, 1.4))))
    return bulge, lean


def muter(*kbs):
    """A stackref.check `without` that mutes the keys (off) and unmutes them (on)."""
    def without(on):
        for kb in kbs:
            kb.mute = not on
    return without


class StackInterplay(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        global skinlab
        skinlab = common.enable_addon()

    def test_shape_keys_under_multi_modifier_without_mask(self):
        obj, arm = stackref.tube()
        kbs = keys(obj)
        other_rig(obj, arm)
        mod = obj.modifiers["Armature"]
        mod.use_multi_modifier = True
        old = bpy.app.version < (4, 0, 0)  # 3.4: no mask group leaves the previous result (test_armature_options)
        stackref.check(self, skinlab, obj, arm, "shape keys, Multi Modifier, no mask", muter(*kbs),
                       methods=('LBS',) if old else ('LBS', 'DQS'), held=stackref.HELD if old else ())

    def test_save_and_reopen_with_keys_and_a_deformer_before(self):
        # A saved file hands the pose to Blender's Armature modifier while it is written, and Skinlab takes it back
        # (after the save, and on opening it): the AFFINE output must come back with it, on every frame.
        obj, arm = stackref.tube()
        keys(obj)
        displace(obj)
        arm_mod = obj.modifiers["Armature"]
        refs = stackref.blender_frames(obj, arm_mod, FRAMES, 'DQS')
        diag = ref.bbox_diagonal(ref.rest_positions(obj))
        skinlab.add(obj, method='DQS', armature=arm)
        bpy.context.scene.frame_set(3)
        path = os.path.join(common.SCRATCH, "stack_interplay_saved.blend")
        bpy.ops.wm.save_as_mainfile(filepath=path)
        for label in ("after saving", "reopened"):
            if label == "reopened":
                bpy.ops.wm.open_mainfile(filepath=path)
                obj = bpy.data.objects["Tube"]
            got = []
            for f in FRAMES:
                bpy.context.scene.frame_set(f)
                got.append(ref.evaluated_positions(obj))
            st = skinlab.status(obj)
            self.assertTrue(st["active"], label)
            self.assertFalse(st["error"], "%s: %s" % (label, st["status"]))
            self.assertFalse(obj.modifiers["Armature"].show_viewport, "%s: Blender's modifier still on" % label)
            w = stackref.worst(got, refs, FRAMES, diag)
            print("\n  shape keys + Displace before, %s, DQS: max error / diagonal %s" % (label, w))
            self.assertLessEqual(w.err, stackref.TOL['DQS'], label)

    def test_linked_duplicates_with_a_deformer_before(self):
        # Two objects share one mesh (Duplicate Linked), each skinned by its own rig posed on its own, with a Displace
        # before: each keeps its own maps (on a helper of its own) and matches its own Blender stack.
        obj, arm = stackref.tube()
        displace(obj)
        arm2 = arm.copy()
        arm2.data = arm.data.copy()
        arm2.animation_data_clear()
        arm2.name = "OtherRig"
        bpy.context.scene.collection.objects.link(arm2)
        ref.keyframe_random_poses(arm2, FRAMES, seed=9, scale=False, max_angle=0.7)
        dup = obj.copy()
        dup.name = "TubeCopy"
        bpy.context.scene.collection.objects.link(dup)
        dup.modifiers["Armature"].object = arm2
        dup.location.x = 3.0
        self.assertEqual(dup.data, obj.data)
        pairs = ((obj, arm), (dup, arm2))
        diag = ref.bbox_diagonal(ref.rest_positions(obj))
        for method in ('LBS', 'DQS'):
            refs = [stackref.blender_frames(o, o.modifiers["Armature"], FRAMES, method) for o, _ in pairs]
            apart = max(ref.max_distance(a, b)[0] for a, b in zip(*refs)) / diag
            self.assertGreater(apart, 1e-2, "the two rigs pose the mesh alike")
            for o, a in pairs:
                skinlab.add(o, method=method, armature=a)
            got = [[], []]
            for f in FRAMES:
                bpy.context.scene.frame_set(f)
                for k, (o, _) in enumerate(pairs):
                    got[k].append(ref.evaluated_positions(o))
            for k, (o, _) in enumerate(pairs):
                st = skinlab.status(o)
                self.assertFalse(st["error"], "%s: %s" % (o.name, st["status"]))
                w = stackref.worst(got[k], refs[k], FRAMES, diag)
                print("\n  linked duplicate %s, Displace before, %s: max error / diagonal %s" % (o.name, method, w))
                self.assertLessEqual(w.err, stackref.TOL[method], "%s %s" % (o.name, method))
            for o, _ in pairs:
                skinlab.remove(o)

    def test_override_with_a_deformer_before(self):
        # The library's character has a Displace before its Armature modifier; the shot links it and overrides it,
        # its mesh stays linked.
        write_library()
        with bpy.data.libraries.load(LIB, link=True) as (_src, dst):
            dst.collections = ["Character"]
        inst = bpy.data.objects.new("CharacterInstance", None)
        inst.instance_type = 'COLLECTION'
        inst.instance_collection = dst.collections[0]
        bpy.context.scene.collection.objects.link(inst)
        inst.select_set(True)
        bpy.context.view_layer.objects.active = inst
        self.assertEqual(bpy.ops.object.make_override_library(), {'FINISHED'})
        obj, arm = character()
        self.assertIsNotNone(obj.override_library)
        self.assertIsNotNone(obj.data.library, "the mesh of an override stays linked")
        bpy.context.scene.frame_start, bpy.context.scene.frame_end = FRAMES[0], FRAMES[-1]
        stackref.check(self, skinlab, obj, arm, "library override, Displace before",
                       setter(obj.modifiers["Displace"], "show_viewport", False))
        # The Displace turned off while Skinlab is on: the helper's positions again (ABSOLUTE), then its maps.
        d, arm_mod = obj.modifiers["Displace"], obj.modifiers["Armature"]
        diag = ref.bbox_diagonal(ref.rest_positions(obj))
        with_d = stackref.blender_frames(obj, arm_mod, FRAMES[:3], 'DQS')
        d.show_viewport = False
        without_d = stackref.blender_frames(obj, arm_mod, FRAMES[:3], 'DQS')
        d.show_viewport = True
        skinlab.add(obj, method='DQS', armature=arm)
        for on, refs in ((False, without_d), (True, with_d)):
            d.show_viewport = on
            got = []
            for f in FRAMES[:3]:
                bpy.context.scene.frame_set(f)
                got.append(ref.evaluated_positions(obj))
            st = skinlab.status(obj)
            self.assertFalse(st["error"], st["status"])
            w = stackref.worst(got, refs, FRAMES[:3], diag)
            print("\n  library override, Displace %s while skinned, DQS: max error / diagonal %s"
                  % ("on" if on else "off", w))
            self.assertLessEqual(w.err, stackref.TOL['DQS'])
        # Saved, reopened, and reopened after the library changed (one more object: a resync of the override).
        bpy.ops.wm.save_as_mainfile(filepath=SHOT)
        for label, extra in (("reopened", False), ("after a resync", True)):
            if extra:
                write_library(extra=True)
            bpy.ops.wm.open_mainfile(filepath=SHOT)
            if extra:
                self.assertIn("Prop", [o.name.split(".")[0] for o in bpy.context.scene.objects], "no resync")
            obj = character()[0]
            got = []
            for f in FRAMES[:3]:
                bpy.context.scene.frame_set(f)
                got.append(ref.evaluated_positions(obj))
            st = skinlab.status(obj)
            self.assertTrue(st["active"], label)
            self.assertFalse(st["error"], "%s: %s" % (label, st["status"]))
            w = stackref.worst(got, with_d, FRAMES[:3], diag)
            print("\n  library override, Displace before, %s, DQS: max error / diagonal %s" % (label, w))
            self.assertLessEqual(w.err, stackref.TOL['DQS'], label)
        skinlab.remove(obj)


def write_library(extra=False):
    """The tube rig with a Displace before its Armature modifier in a collection "Character", saved as LIB (extra:
    with one more object in it, for a resync); leaves an empty file."""
    obj, arm = stackref.tube(name="Char")
    displace(obj)
    coll = bpy.data.collections.new("Character")
    bpy.context.scene.collection.children.link(coll)
    for o in (obj, arm):
        bpy.context.scene.collection.objects.unlink(o)
        coll.objects.link(o)
    if extra:
        coll.objects.link(bpy.data.objects.new("Prop", bpy.data.meshes.new("Prop")))
    bpy.ops.wm.save_as_mainfile(filepath=LIB, copy=True)
    bpy.ops.wm.read_homefile(use_empty=True)


def character():
    objs = bpy.context.scene.objects
    return (next(o for o in objs if o.type == 'MESH' and o.name.startswith("Char") and "(Skinlab)" not in o.name),
            next(o for o in objs if o.type == 'ARMATURE'))


if __name__ == "__main__":
    common.main()
