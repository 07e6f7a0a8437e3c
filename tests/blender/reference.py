"""Helpers for the reference tests: load a character, play its clips, read evaluated positions, measure errors.

Shared by test_reference_*.py and test_render*.py. Needs bpy (import it from a Blender test only).
"""
import math
import os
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
        # Debian 12's numpy 1.24 dropped numpy.bool, which the 3.4 glTF importer still uses.
        if not hasattr(numpy, "bool") or numpy.bool is not bool:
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
