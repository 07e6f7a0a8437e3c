"""Inputs: the procedural arm, .blend, .glb/.gltf, .fbx, a Pinocchio rig (OBJ). Each becomes (meshes, armature)."""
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


def find_elbow(rig):
    """A forearm bone: by name (forearm, lowerarm, elbow), else the highest middle bone of a three-bone limb."""
    hint = rig.get('comparison_elbow')
    if isinstance(hint, str) and hint in rig.data.bones:
        return hint
    names = [b.name for b in rig.data.bones]
    for pat in ('forearm', 'lowerarm', 'lower_arm', 'elbow'):
        hit = [n for n in names if pat in n.lower().replace('.', '_')]
        if hit:
            left = [n for n in hit if 'left' in n.lower() or n.lower().endswith(('.l', '_l'))]
            return (left or hit)[0]
    best = None
    for b in rig.data.bones:
        # A limb hangs from a branching bone: parent -> upper -> fore -> ...
        up = b.parent
        if up is None or up.parent is None or len(up.parent.children) < 3 or len(up.children) != 1:
            continue
        if len(b.children) != 1:
            continue
        z = (rig.matrix_world @ b.head_local).z
        if best is None or z > best[0]:
            best = (z, b.name)
    return best[1] if best else None


def rest_pose(rig):
    """Every pose bone back to rest, animation detached (the chosen pose alone deforms the mesh)."""
    if rig.animation_data:
        rig.animation_data.action = None
    for pb in rig.pose.bones:
        pb.location = (0.0, 0.0, 0.0)
        pb.rotation_mode = 'QUATERNION'
        pb.rotation_quaternion = (1.0, 0.0, 0.0, 0.0)
        pb.scale = (1.0, 1.0, 1.0)
    bpy.context.view_layer.update()


def bend_twist(rig, bone, bend=0.0, twist=0.0):
    """Twist `bone` about its own axis, then bend it (degrees) about the joint's hinge axis.

    The hinge is the normal of the plane of the parent bone and this one at rest, so that a slightly bent rest
    limb flexes the way it already leans; a straight limb bends about the bone's local X.
    Returns the hinge axis in world space.
    """
    import math
    from mathutils import Quaternion, Vector
    if bone not in rig.pose.bones:
        raise InputError('the armature %s has no bone %s' % (rig.name, bone))
    b = rig.data.bones[bone]
    axis = Vector((1.0, 0.0, 0.0))
    if b.parent is not None:
        up = (b.parent.tail_local - b.parent.head_local).normalized()
        fo = (b.tail_local - b.head_local).normalized()
        hinge = up.cross(fo)
        if hinge.length > 0.05:  # more than about 3 degrees of rest bend
            axis = (b.matrix_local.to_3x3().inverted() @ hinge).normalized()
    pb = rig.pose.bones[bone]
    pb.rotation_mode = 'QUATERNION'
    pb.rotation_quaternion = (Quaternion(axis, math.radians(bend)) @
                              Quaternion(Vector((0.0, 1.0, 0.0)), math.radians(twist)))
    bpy.context.view_layer.update()
    # The hinge in world space: a camera looking along it sees the bend side on.
    return (rig.matrix_world.to_3x3() @ (b.matrix_local.to_3x3() @ axis)).normalized()
