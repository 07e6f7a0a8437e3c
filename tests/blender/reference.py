"""Helpers for the reference tests: load a character, play its clips, read evaluated positions, measure errors.

Shared by test_reference_*.py and test_render*.py. Needs bpy (import it from a Blender test only).
"""
import math
import os
import warnings
from array import array

import bpy

import common

GLTF = os.path.join(common.DATA, "gltf")

# The skinned characters of data/gltf (data/README.md), smallest first.
CHARACTERS = ("SimpleSkin.gltf", "RiggedSimple.glb", "RiggedFigure.glb", "CesiumMan.glb", "Fox.glb")


def import_gltf(filename):
    """Empty the scene, import data/gltf/FILENAME; return (mesh objects with an Armature modifier, armature)."""
    try:
        import numpy
        # Debian 12's numpy 1.24 dropped numpy.bool, which the 3.4 glTF importer still uses (numpy 2 has it again).
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # 1.24 warns on the look-up itself
            missing = not hasattr(numpy, "bool")
        if missing:
            numpy.bool = bool
    except ImportError:
        pass  # the importer itself then reports that numpy is missing
    # read_homefile keeps enabled add-ons and their handlers; read_factory_settings would disable them.
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=os.path.join(GLTF, filename))
    meshes = [o for o in bpy.data.objects if o.type == 'MESH' and armature_modifier(o) is not None]
    if not meshes:
        raise RuntimeError("%s: no mesh with an Armature modifier after import" % filename)
    arm = armature_modifier(meshes[0]).object
    return sorted(meshes, key=lambda o: o.name), arm


def armature_modifier(obj):
    for m in obj.modifiers:
        if m.type == 'ARMATURE':
            return m
    return None


def clips(arm):
    """The actions that animate this armature: the importer puts each glTF animation in an NLA track."""
    ad = arm.animation_data
    acts = []
    if ad is not None:
        for t in ad.nla_tracks:
            for s in t.strips:
                if s.action is not None and s.action not in acts:
                    acts.append(s.action)
        if ad.action is not None and ad.action not in acts:
            acts.append(ad.action)
    return sorted(acts, key=lambda a: a.name)


def clip_name(action):
    # 3.4 and 4.3 name an action "CLIP_ARMATURE", 5.2 just "CLIP".
    return action.name.split("_")[0] if action.name.split("_")[0] else action.name


def play_clip(arm, action):
    """Make ACTION the only animation of ARM (NLA off) and return its frames, every integer frame it covers."""
    ad = arm.animation_data or arm.animation_data_create()
    ad.use_nla = False  # the importer's NLA tracks would add the other clips on top
    for t in ad.nla_tracks:
        t.mute = True
    ad.action = action
    # 4.4+ actions have slots; assigning the action picks the matching one, but make sure (the importer's is "OB...").
    if hasattr(ad, "action_slot") and ad.action_slot is None and len(action.slots):
        ad.action_slot = action.slots[0]
    lo, hi = action.frame_range
    return list(range(int(math.floor(lo + 1e-3)), int(math.ceil(hi - 1e-3)) + 1))


def evaluated_positions(obj, depsgraph=None):
    """Mesh-local positions of OBJ's evaluated mesh (all modifiers as they are now), as array('f') of 3N."""
    dg = depsgraph or bpy.context.evaluated_depsgraph_get()
    ob = obj.evaluated_get(dg)
    me = ob.to_mesh()
    try:
        buf = array('f', bytes(4 * 3 * len(me.vertices)))
        me.vertices.foreach_get("co", buf)
    finally:
        ob.to_mesh_clear()
    return buf


def rest_positions(obj):
    buf = array('f', bytes(4 * 3 * len(obj.data.vertices)))
    obj.data.vertices.foreach_get("co", buf)
    return buf


def bbox_diagonal(pos):
    lo = [min(pos[i::3]) for i in range(3)]
    hi = [max(pos[i::3]) for i in range(3)]
    return math.sqrt(sum((h - l) ** 2 for l, h in zip(lo, hi)))


def max_distance(a, b):
    """Largest distance between matching points of two 3N arrays, and the vertex where it is."""
    if len(a) != len(b):
        raise AssertionError("vertex counts differ: %d vs %d" % (len(a) // 3, len(b) // 3))
    worst, where = 0.0, -1
    for i in range(0, len(a), 3):
        d = (a[i] - b[i]) ** 2 + (a[i + 1] - b[i + 1]) ** 2 + (a[i + 2] - b[i + 2]) ** 2
        if d > worst or d != d:  # a NaN must count as the worst
            worst, where = d, i // 3
    return math.sqrt(worst), where


class Worst:
    """The largest error seen over many frames, with the frame and vertex it came from."""

    def __init__(self):
        self.err, self.frame, self.vertex = 0.0, None, -1

    def add(self, err, frame, vertex):
        if err > self.err or err != err or self.frame is None:
            self.err, self.frame, self.vertex = err, frame, vertex

    def __str__(self):
        return "%.3g (frame %s, vertex %d)" % (self.err, self.frame, self.vertex)


def build_tube_rig(name="Tube", n_bones=4, rings=24, sides=12, length=4.0, radius=0.4):
    """A tube along +Z bound to a chain of N bones with smooth two- and three-bone weights; returns (mesh, armature).

    Made from nothing (bpy.data only) so the test owns every number: vertex groups in an order that is not the bone
    order, weights that do not sum to 1, groups for a non-deform bone and for no bone (both ignored), a vertex with no
    deform weight and one whose weights sum to 5e-5 (both stay at rest)."""
    arm_data = bpy.data.armatures.new(name + "Arm")
    arm = bpy.data.objects.new(name + "Arm", arm_data)
    bpy.context.scene.collection.objects.link(arm)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode='EDIT')
    seg = length / n_bones
    prev = None
    for b in range(n_bones):
        eb = arm_data.edit_bones.new("B%d" % b)
        eb.head = (0.0, 0.0, b * seg)
        eb.tail = (0.0, 0.05 * b, (b + 1) * seg)  # a slight lean so the bone rolls are not all the same
        eb.roll = 0.3 * b
        if prev is not None:
            eb.parent = prev
            eb.use_connect = False
        prev = eb
    helper = arm_data.edit_bones.new("Helper")  # no deform: its group must not move anything
    helper.head, helper.tail = (1.0, 0.0, 0.0), (1.0, 0.0, 1.0)
    helper.use_deform = False
    bpy.ops.object.mode_set(mode='OBJECT')

    verts, faces = [], []
    for r in range(rings + 1):
        z = length * r / rings
        for s in range(sides):
            a = 2 * math.pi * s / sides
            verts.append((radius * math.cos(a), radius * math.sin(a), z))
    for r in range(rings):
        for s in range(sides):
            a, b = r * sides + s, r * sides + (s + 1) % sides
            faces.append((a, b, b + sides, a + sides))
    me = bpy.data.meshes.new(name)
    me.from_pydata(verts, [], faces)
    me.update()
    obj = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(obj)
    groups = {}
    for b in reversed(range(n_bones)):  # groups in reverse bone order
        groups[b] = obj.vertex_groups.new(name="B%d" % b)
    helper_group = obj.vertex_groups.new(name="Helper")
    stray = obj.vertex_groups.new(name="NoSuchBone")  # a group without a bone: ignored
    for i, (x, y, z) in enumerate(verts):
        t = z / seg - 0.5  # position along the chain in bone units, bone centres at integers
        for b in range(n_bones):
            w = max(0.0, 1.0 - abs(t - b) / 1.5)  # overlaps up to three bones
            if b == 0 and t < 0 or b == n_bones - 1 and t > n_bones - 1:
                w = 1.0
            if w > 0.0:
                groups[b].add([i], w * (0.8 + 0.2 * (i % 3)), 'REPLACE')  # unnormalised on purpose
        if i % 5 == 0:
            helper_group.add([i], 0.7, 'REPLACE')
        if i % 7 == 0:
            stray.add([i], 0.5, 'REPLACE')
    # Edge cases Blender leaves at rest: no deform weight at all, and a weight sum at or below 1e-4.
    for g in groups.values():
        g.remove([0, 1])
    groups[0].add([1], 5e-5, 'REPLACE')
    mod = obj.modifiers.new("Armature", 'ARMATURE')
    mod.object = arm
    return obj, arm


def keyframe_random_poses(arm, frames, seed, scale=True, max_angle=0.9, scale_range=(0.6, 1.5)):
    """Keyframe a pseudo-random pose on every frame: rotations, non-uniform scales (if SCALE), a root offset."""
    import random
    rnd = random.Random(seed)
    from mathutils import Quaternion, Vector
    ad = arm.animation_data_create()
    ad.use_nla = False
    ad.action = None
    for pb in arm.pose.bones:
        pb.rotation_mode = 'QUATERNION'
    for f in frames:
        for i, pb in enumerate(arm.pose.bones):
            axis = Vector((rnd.uniform(-1, 1), rnd.uniform(-1, 1), rnd.uniform(-1, 1)))
            if axis.length < 1e-3:
                axis = Vector((0, 0, 1))
            pb.rotation_quaternion = Quaternion(axis.normalized(), rnd.uniform(-max_angle, max_angle))
            if scale:
                pb.scale = [rnd.uniform(*scale_range) for _ in range(3)]
            else:
                pb.scale = (1.0, 1.0, 1.0)
            pb.location = [rnd.uniform(-0.2, 0.2) for _ in range(3)] if i == 0 else (0.0, 0.0, 0.0)
            for path in ("rotation_quaternion", "scale", "location"):
                pb.keyframe_insert(path, frame=f)
    return ad.action


TOL = {'LBS': 1e-5, 'DQS': 1e-4}  # of the rest mesh's bounding-box diagonal (issue 3's acceptance)


def armature_frames(obj, frames, methods):
    """Armature-modifier positions for every frame: {method: [array per frame]}; LBS = Preserve Volume off."""
    mod = armature_modifier(obj)
    out = {}
    for method in methods:
        mod.use_deform_preserve_volume = (method == 'DQS')
        out[method] = []
        for f in frames:
            bpy.context.scene.frame_set(f)
            out[method].append(evaluated_positions(obj))
    mod.use_deform_preserve_volume = False
    return out


def skinlab_frames(skinlab, obj, arm, frames, method):
    """Skinlab's positions for every frame, through its modifier and through skinlab.deform(); removes it after."""
    skinlab.add(obj, method=method, armature=arm)
    arm_mod = armature_modifier(obj)
    if arm_mod is not None and (arm_mod.show_viewport or arm_mod.show_render):
        raise AssertionError("skinlab.add left the Armature modifier on: the mesh would be deformed twice")
    by_mod, by_api = [], []
    for f in frames:
        bpy.context.scene.frame_set(f)
        by_mod.append(evaluated_positions(obj))
        by_api.append(skinlab.deform(obj, method=method))  # as a script calls it: its own depsgraph
    skinlab.remove(obj)
    return by_mod, by_api


def compare_frames(skinlab, obj, arm, frames, methods, label, min_motion=1e-2, ways=("modifier", "deform()")):
    """Skinlab against the Armature modifier on every frame, both ways in (modifier, deform()).

    Returns (report lines, lines over tolerance). Raises AssertionError where the comparison could not fail:
    the frames must move the mesh, and Preserve Volume must change it when both methods are compared."""
    rest = rest_positions(obj)
    diag = bbox_diagonal(rest)
    if not diag > 0.0:
        raise AssertionError("%s: empty mesh" % label)
    refs = armature_frames(obj, frames, methods)
    # Motion against the evaluated mesh with the Armature modifier off (the rest, after any other modifiers).
    mod = armature_modifier(obj)
    mod.show_viewport = False
    bpy.context.scene.frame_set(frames[0])
    still = evaluated_positions(obj)
    mod.show_viewport = True
    motion = max(max_distance(p, still)[0] for p in refs[methods[0]]) / diag
    if not motion > min_motion:
        raise AssertionError("%s: the frames do not move the mesh (%.3g of the diagonal)" % (label, motion))
    if len(methods) == 2:
        lbs_dqs = max(max_distance(a, b)[0] for a, b in zip(refs['LBS'], refs['DQS'])) / diag
        # More than twice the DQS tolerance: Skinlab running the other method could not pass.
        if not lbs_dqs > 2 * TOL['DQS']:
            raise AssertionError("%s: Preserve Volume changes too little to tell the methods apart (%.3g)"
                                 % (label, lbs_dqs))
    report, over = [], []
    for method in methods:
        by_mod, by_api = skinlab_frames(skinlab, obj, arm, frames, method)
        for way, got in (("modifier", by_mod), ("deform()", by_api)):
            if way not in ways:
                continue
            worst = Worst()
            for f, r, g in zip(frames, refs[method], got):
                err, v = max_distance(g, r)
                worst.add(err / diag, f, v)
            line = "%-36s %-8s %s %3d frames  max error / diagonal %s  (tol %g)" % (
                label, way, method, len(frames), worst, TOL[method])
            report.append(line)
            if not worst.err <= TOL[method]:
                over.append(line)
    # skinlab.remove gave the Armature modifier back (Preserve Volume off): its positions must come out again.
    if 'LBS' in refs:
        mid = len(frames) // 2
        bpy.context.scene.frame_set(frames[mid])
        err, _ = max_distance(evaluated_positions(obj), refs['LBS'][mid])
        if not err / diag <= 1e-7:
            over.append("%s: after skinlab.remove the Armature modifier gives %.3g off its own reference"
                        % (label, err / diag))
    return report, over


def refuse_or_match(test, skinlab, obj, arm, frames, label, methods=('LBS', 'DQS'), ways=("modifier",),
                    min_motion=1e-2):
    """For set-ups Skinlab may not support: for each method, skinlab.add either refuses (SkinlabError, object left
    as it was) or what it accepts matches the Armature modifier on every frame given. Prints the outcome."""
    stack = [(m.type, m.show_viewport) for m in obj.modifiers]
    accepted = []
    for method in methods:
        try:
            skinlab.add(obj, method=method, armature=arm)
        except skinlab.SkinlabError as ex:
            print("\n  %s: %s refused by skinlab.add: %s" % (label, method, ex))
            test.assertEqual([(m.type, m.show_viewport) for m in obj.modifiers], stack,
                             "refused, but the modifier stack changed")
            continue
        skinlab.remove(obj)
        accepted.append(method)
    if not accepted:
        return
    report, over = compare_frames(skinlab, obj, arm, frames, tuple(accepted), label, min_motion=min_motion,
                                  ways=ways)
    print("\n  stack %s\n" % [t for t, _ in stack] + "\n".join("  " + l for l in report))
    test.assertEqual(over, [], "over tolerance:\n" + "\n".join(over))
