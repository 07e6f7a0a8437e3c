"""Inputs: the procedural arm, .blend, .glb/.gltf, .fbx, a Pinocchio rig (OBJ). Each becomes (meshes, armature).

Finding the elbow and bending or twisting a joint live in the add-on (skinlab.compare.joint)."""
import os
import re

import bpy

from . import arm as arm_mod
from . import methods


class InputError(Exception):
    """Bad input: the message says what to fix."""


def _numpy_for_gltf():
    # Debian's 3.4 glTF importer needs numpy.bool, which numpy 1.24 removed.
    try:
        import numpy
        if not hasattr(numpy, 'bool'):
            numpy.bool = bool
    except ImportError:
        if bpy.app.version < (3, 6, 0):
            raise InputError('importing glTF in Blender %s needs numpy: apt-get install python3-numpy'
                             % bpy.app.version_string)


def load(path):
    """Load an input into the current (empty) file; returns (skinned mesh objects, armature object)."""
    if path == 'arm':
        bpy.ops.wm.read_factory_settings(use_empty=True)
        mesh, rig = arm_mod.build()
        return [mesh], rig
    if not os.path.isfile(path):
        raise InputError('no such file: %s' % path)
    ext = os.path.splitext(path)[1].lower()
    if ext == '.blend':
        bpy.ops.wm.open_mainfile(filepath=path)
    else:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        if ext in ('.glb', '.gltf'):
            _numpy_for_gltf()
            bpy.ops.import_scene.gltf(filepath=path)
        elif ext == '.fbx':
            bpy.ops.import_scene.fbx(filepath=path)
        elif ext == '.obj':
            sk = methods.load_skinlab()
            try:
                import importlib
                pino = importlib.import_module(sk.__name__ + '.io_pinocchio') if sk else None
            except ImportError:
                pino = None
            if pino is None:
                raise InputError('a Pinocchio rig (OBJ) needs the skinlab add-on with io_pinocchio built (./build.sh)')
            try:
                mesh, rig = pino.load(path)
            except Exception as e:  # PinocchioError names the file and line
                raise InputError(str(e))
            # Pinocchio bones are named after the joint they end at: the forearm is the one ending at the hand.
            fore = next((b.name for b in rig.data.bones if b.parent and 'elbow' in b.parent.name.lower()), None)
            if fore:
                rig['comparison_elbow'] = fore
            for p in mesh.data.polygons:
                p.use_smooth = True  # the OBJ has no normals: shade it smooth like the other characters
            return [mesh], rig
        else:
            raise InputError('unsupported input %s: give a .blend, .glb, .gltf, .fbx, .obj (Pinocchio) or "arm"' % path)
    return find_character()


def find_character():
    """The armature that deforms the most vertices, and the meshes it deforms (Armature modifier or parent)."""
    by_arm = {}
    for ob in bpy.data.objects:
        if ob.type != 'MESH' or not ob.vertex_groups:
            continue
        rig = None
        mod = methods.armature_modifier(ob)
        if mod is not None and mod.object is not None:
            rig = mod.object
        elif ob.parent is not None and ob.parent.type == 'ARMATURE':
            rig = ob.parent
        if rig is not None:
            by_arm.setdefault(rig, []).append(ob)
    if not by_arm:
        raise InputError('no skinned mesh found: a mesh with vertex groups and an armature (modifier or parent)')
    rig = max(by_arm, key=lambda a: sum(len(m.data.vertices) for m in by_arm[a]))
    return by_arm[rig], rig


def parse_pose(text):
    """'bone=rx,ry,rz;bone2=...' (degrees) -> {bone: (rx, ry, rz)}, or a named arm pose ('twist180')."""
    if not text:
        return {}
    if text in arm_mod.POSES:
        return dict(arm_mod.POSES[text])
    pose = {}
    for part in filter(None, (p.strip() for p in text.split(';'))):
        m = re.fullmatch(r'(.+?)=\s*([-+0-9.eE]+)\s*,\s*([-+0-9.eE]+)\s*,\s*([-+0-9.eE]+)', part)
        if not m:
            raise InputError('bad --pose part %r: want bone=rx,ry,rz in degrees' % part)
        pose[m.group(1).strip()] = tuple(float(m.group(k)) for k in (2, 3, 4))
    return pose


def apply_pose(rig, pose, keep_others=True):
    """Rotate the named pose bones (XYZ Euler degrees on top of any animation already evaluated)."""
    import math
    missing = [b for b in pose if b not in rig.pose.bones]
    if missing:
        raise InputError('the armature %s has no bone %s (it has: %s)' % (
            rig.name, ', '.join(missing), ', '.join(b.name for b in rig.pose.bones)))
    for name, rot in pose.items():
        pb = rig.pose.bones[name]
        pb.rotation_mode = 'XYZ'
        pb.rotation_euler = [math.radians(a) for a in rot]
    bpy.context.view_layer.update()
