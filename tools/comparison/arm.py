"""The procedural arm: the classic candy-wrapper test case, built in code.

A closed capsule along +X (shoulder at x = -UPPER, elbow at the origin, wrist at x = +FORE) with two bones,
'upper' and 'forearm'. The forearm weight rises smoothly (smoothstep) from 0 to 1 across the elbow over
x in [-BLEND, +BLEND], so every vertex near the joint is a real two-bone blend.
With roll 0 the bones' local Y runs along +X and local X is world -Y: a rotation about local X bends the
elbow upward in the XZ plane (seen from a camera at -Y), a rotation about local Y twists the forearm.
"""
import math

import bpy

UPPER = 1.2
FORE = 1.2
RADIUS = 0.25
BLEND = 0.3
AROUND = 32        # vertices a ring
BODY_RINGS = 48    # rings along the cylinder part (shoulder to wrist)
CAP_RINGS = 6      # rings in each hemispherical cap, pole excluded

BONE_UPPER = 'upper'
BONE_FORE = 'forearm'


def smoothstep(e0, e1, x):
    t = min(1.0, max(0.0, (x - e0) / (e1 - e0)))
    return t * t * (3.0 - 2.0 * t)


def forearm_weight(x):
    return smoothstep(-BLEND, BLEND, x)


def capsule(upper=UPPER, fore=FORE, radius=RADIUS, around=AROUND, body_rings=BODY_RINGS, cap_rings=CAP_RINGS):
    """Vertices (x, y, z) and faces (index tuples, outward winding) of a closed capsule from -upper to +fore."""
    # Profile from the shoulder pole to the wrist pole: (x, ring radius).
    prof = []
    for i in range(1, cap_rings + 1):
        phi = 0.5 * math.pi * i / cap_rings
        prof.append((-upper - radius * math.cos(phi), radius * math.sin(phi)))
    for i in range(1, body_rings):
        prof.append((-upper + (upper + fore) * i / body_rings, radius))
    for i in range(cap_rings, 0, -1):
        phi = 0.5 * math.pi * i / cap_rings
        prof.append((fore + radius * math.cos(phi), radius * math.sin(phi)))
    verts = [(-upper - radius, 0.0, 0.0)]
    for x, r in prof:
        for j in range(around):
            a = 2.0 * math.pi * j / around
            verts.append((x, r * math.cos(a), r * math.sin(a)))
    verts.append((fore + radius, 0.0, 0.0))
    last = len(verts) - 1
    faces = []
    ring = lambda k, j: 1 + k * around + (j % around)  # noqa: E731
    for j in range(around):
        faces.append((0, ring(0, j + 1), ring(0, j)))
    for k in range(len(prof) - 1):
        for j in range(around):
            faces.append((ring(k, j), ring(k, j + 1), ring(k + 1, j + 1), ring(k + 1, j)))
    k = len(prof) - 1
    for j in range(around):
        faces.append((ring(k, j), ring(k, j + 1), last))
    return verts, faces


def build(collection=None, name='SkinlabArm'):
    """Create the arm in `collection` (default: the scene's): returns (mesh_obj, arm_obj), rest pose."""
    scene = bpy.context.scene
    collection = collection or scene.collection
    arm_data = bpy.data.armatures.new(name + '_rig')
    arm = bpy.data.objects.new(name + '_rig', arm_data)
    collection.objects.link(arm)
    view_layer = bpy.context.view_layer
    prev_active = view_layer.objects.active
    view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode='EDIT')
    up = arm_data.edit_bones.new(BONE_UPPER)
    up.head, up.tail, up.roll = (-UPPER, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0
    fo = arm_data.edit_bones.new(BONE_FORE)
    fo.head, fo.tail, fo.roll = (0.0, 0.0, 0.0), (FORE, 0.0, 0.0), 0.0
    fo.parent, fo.use_connect = up, True
    bpy.ops.object.mode_set(mode='OBJECT')
    view_layer.objects.active = prev_active

    verts, faces = capsule()
    me = bpy.data.meshes.new(name)
    me.from_pydata(verts, [], faces)
    me.validate()
    for p in me.polygons:
        p.use_smooth = True
    obj = bpy.data.objects.new(name, me)
    collection.objects.link(obj)
    g_up = obj.vertex_groups.new(name=BONE_UPPER)
    g_fo = obj.vertex_groups.new(name=BONE_FORE)
    for i, (x, _y, _z) in enumerate(verts):
        w = forearm_weight(x)
        if w < 1.0:
            g_up.add([i], 1.0 - w, 'REPLACE')
        if w > 0.0:
            g_fo.add([i], w, 'REPLACE')
    mod = obj.modifiers.new('Armature', 'ARMATURE')
    mod.object = arm
    obj.parent = arm
    return obj, arm


def set_pose(arm, pose):
    """pose: {bone name: (rx, ry, rz) degrees, XYZ Euler in the bone's local axes}; other bones stay at rest."""
    for pb in arm.pose.bones:
        pb.rotation_mode = 'XYZ'
        pb.rotation_euler = [math.radians(a) for a in pose.get(pb.name, (0.0, 0.0, 0.0))]
        pb.location = (0.0, 0.0, 0.0)
        pb.scale = (1.0, 1.0, 1.0)
    bpy.context.view_layer.update()


def bend(arm, degrees):
    set_pose(arm, {BONE_FORE: (degrees, 0.0, 0.0)})


def twist(arm, degrees):
    set_pose(arm, {BONE_FORE: (0.0, degrees, 0.0)})


# The named poses the tools and tests use; values in degrees.
POSES = {
    'rest': {},
    'bend120': {BONE_FORE: (120.0, 0.0, 0.0)},
    'twist180': {BONE_FORE: (0.0, 180.0, 0.0)},
    'bend90twist90': {BONE_FORE: (90.0, 90.0, 0.0)},
}
