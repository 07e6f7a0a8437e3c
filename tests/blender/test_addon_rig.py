"""The procedural rig the add-on tests share (imported by the other test_addon_*.py), and a check of the rig itself.

build_rig(): a cylinder along z with rings of vertices, an armature of two deform bones ("lower", "upper") plus one
bone with Deform off ("helper"), vertex groups for all three and one ("stray") that names no bone, an Armature
modifier, and non-trivial object transforms on both objects. pose_rig(): a bend that moves every ring.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import math  # noqa: E402
import unittest  # noqa: E402
from array import array  # noqa: E402

import bpy  # noqa: E402
from mathutils import Quaternion  # noqa: E402


def clear_scene():
    """Empty the file (read_factory_settings would also turn the add-on off)."""
    if bpy.context.object is not None and bpy.context.object.mode != 'OBJECT':
        bpy.ops.object.mode_set(mode='OBJECT')
    for coll in (bpy.data.objects, bpy.data.meshes, bpy.data.armatures, bpy.data.actions, bpy.data.node_groups):
        for idb in list(coll):
            coll.remove(idb)
    bpy.context.scene.frame_set(1)


def build_rig(name="Rig", rings=12, sides=16, radius=0.3, length=2.0, transforms=True):
    """(mesh object, armature object). The Armature modifier has Preserve Volume off."""
    scene = bpy.context.scene
    verts = []
    for r in range(rings):
        z = length * r / (rings - 1)
        for s in range(sides):
            a = 2.0 * math.pi * s / sides
            verts.append((radius * math.cos(a), radius * math.sin(a), z))
    faces = []
    for r in range(rings - 1):
        for s in range(sides):
            a, b = r * sides + s, r * sides + (s + 1) % sides
            faces.append((a, b, b + sides, a + sides))
    me = bpy.data.meshes.new(name + "Mesh")
    me.from_pydata(verts, [], faces)
    me.update()
    obj = bpy.data.objects.new(name, me)
    scene.collection.objects.link(obj)

    arm_data = bpy.data.armatures.new(name + "Armature")
    arm = bpy.data.objects.new(name + "Armature", arm_data)
    scene.collection.objects.link(arm)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode='EDIT')
    lower = arm_data.edit_bones.new("lower")
    lower.head, lower.tail = (0, 0, 0), (0, 0, length / 2)
    upper = arm_data.edit_bones.new("upper")
    upper.head, upper.tail = (0, 0, length / 2), (0, 0, length)
    upper.parent = lower
    upper.use_connect = True
    helper = arm_data.edit_bones.new("helper")
    helper.head, helper.tail = (0.5, 0, 0), (0.5, 0, 0.5)
    helper.use_deform = False
    bpy.ops.object.mode_set(mode='OBJECT')

    groups = {n: obj.vertex_groups.new(name=n) for n in ("lower", "upper", "helper", "stray")}
    for i, (x, y, z) in enumerate(verts):
        t = min(max((z - 0.35 * length) / (0.3 * length), 0.0), 1.0)  # blend zone around the joint
        if t < 1.0:
            groups["lower"].add([i], 1.0 - t, 'REPLACE')
        if t > 0.0:
            groups["upper"].add([i], t, 'REPLACE')
        groups["helper"].add([i], 0.7, 'REPLACE')  # bone with Deform off: ignored
        if i % 3 == 0:
            groups["stray"].add([i], 0.9, 'REPLACE')  # no bone of that name: ignored

    mod = obj.modifiers.new("Armature", 'ARMATURE')
    mod.object = arm
    mod.use_deform_preserve_volume = False
    if transforms:
        obj.location = (0.4, -0.2, 0.1)
        obj.rotation_euler = (0.2, 0.1, 0.3)
        obj.scale = (1.1, 1.1, 1.1)
        arm.location = (0.1, 0.3, -0.2)
        arm.rotation_euler = (0.0, 0.15, -0.1)
    bpy.context.view_layer.objects.active = obj
    bpy.context.view_layer.update()
    return obj, arm


def pose_rig(arm, angle=0.9, twist=0.4):
    """Bend "upper" about x and twist "lower" about z."""
    up = arm.pose.bones["upper"]
    lo = arm.pose.bones["lower"]
    up.rotation_mode = lo.rotation_mode = 'QUATERNION'
    up.rotation_quaternion = Quaternion((1, 0, 0), angle)
    lo.rotation_quaternion = Quaternion((0, 0, 1), twist) @ Quaternion((0, 1, 0), 0.25 * angle)
    bpy.context.view_layer.update()


def key_poses(arm, frames_angles):
    """Keyframe "upper"'s bend at each (frame, angle)."""
    up = arm.pose.bones["upper"]
    up.rotation_mode = 'QUATERNION'
    for frame, angle in frames_angles:
        up.rotation_quaternion = Quaternion((1, 0, 0), angle)
        up.keyframe_insert("rotation_quaternion", frame=frame)


def evaluated(obj):
    """Mesh-local positions of obj's evaluated mesh, array('f') of 3N."""
    dg = bpy.context.evaluated_depsgraph_get()
    ob = obj.evaluated_get(dg)
    me = ob.to_mesh()
    try:
        buf = array('f', bytes(12 * len(me.vertices)))
        me.vertices.foreach_get("co", buf)
    finally:
        ob.to_mesh_clear()
    return buf


def rest(obj):
    buf = array('f', bytes(12 * len(obj.data.vertices)))
    obj.data.vertices.foreach_get("co", buf)
    return buf


def diagonal(pos):
    lo = [min(pos[i::3]) for i in range(3)]
    hi = [max(pos[i::3]) for i in range(3)]
    return math.sqrt(sum((h - l) ** 2 for h, l in zip(hi, lo)))


def max_error(a, b):
    """Largest distance between corresponding points of two 3N arrays."""
    assert len(a) == len(b), (len(a), len(b))
    worst = 0.0
    for i in range(0, len(a), 3):
        d = math.sqrt((a[i] - b[i]) ** 2 + (a[i + 1] - b[i + 1]) ** 2 + (a[i + 2] - b[i + 2]) ** 2)
        worst = max(worst, d)
    return worst


def blender_reference(obj, method):
    """The Armature modifier's own positions (Preserve Volume on for DQS), with Skinlab out of the way."""
    mod = obj.modifiers["Armature"]
    saved = mod.show_viewport, mod.use_deform_preserve_volume, mod.object
    mod.show_viewport = True
    if mod.object is None:  # Skinlab detached it while standing in
        mod.object = obj.skinlab.saved_object
    mod.use_deform_preserve_volume = (method == 'DQS')
    sk = obj.modifiers.get("Skinlab")
    sk_saved = sk.show_viewport if sk is not None else None
    if sk is not None:
        sk.show_viewport = False
    try:
        return evaluated(obj)
    finally:
        mod.show_viewport, mod.use_deform_preserve_volume, mod.object = saved
        if sk is not None:
            sk.show_viewport = sk_saved


TOL = {'LBS': 1e-5, 'DQS': 1e-4}


class RigTest(unittest.TestCase):
    def test_rig_bends_under_blenders_modifier(self):
        clear_scene()
        obj, arm = build_rig()
        r = rest(obj)
        self.assertEqual(len(r), 3 * 12 * 16)
        self.assertLess(max_error(evaluated(obj), r), 1e-6)  # rest pose: the modifier changes nothing
        pose_rig(arm)
        moved = max_error(evaluated(obj), r)
        self.assertGreater(moved / diagonal(r), 0.1)
        # Preserve Volume gives other positions on this bend, so the two methods are told apart.
        self.assertGreater(max_error(blender_reference(obj, 'DQS'), blender_reference(obj, 'LBS')) / diagonal(r),
                           1e-3)


if __name__ == "__main__":
    common.main()
