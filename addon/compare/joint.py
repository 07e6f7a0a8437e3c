# SPDX-License-Identifier: GPL-3.0-or-later
"""The joint a close-up looks at: finding the elbow, bending and twisting it, and its frame in world space."""
import math

from mathutils import Quaternion, Vector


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


def rest_hinge(rig, bone):
    """The bend axis in the bone's local space: the normal of the rest plane of parent and bone, so that a
    slightly bent rest limb flexes the way it already leans; a straight limb bends about the bone's local X."""
    b = rig.data.bones[bone]
    axis = Vector((1.0, 0.0, 0.0))
    if b.parent is not None:
        up = (b.parent.tail_local - b.parent.head_local).normalized()
        fo = (b.tail_local - b.head_local).normalized()
        hinge = up.cross(fo)
        if hinge.length > 0.05:  # more than about 3 degrees of rest bend
            axis = (b.matrix_local.to_3x3().inverted() @ hinge).normalized()
    return axis


def bend_twist(rig, bone, bend=0.0, twist=0.0):
    """Pose `bone`: twist it about its own axis, then bend it about rest_hinge (degrees). Returns the hinge axis
    in world space."""
    if bone not in rig.pose.bones:
        raise ValueError("the armature %s has no bone %s" % (rig.name, bone))
    axis = rest_hinge(rig, bone)
    pb = rig.pose.bones[bone]
    pb.rotation_mode = 'QUATERNION'
    pb.rotation_quaternion = (Quaternion(axis, math.radians(bend)) @
                              Quaternion(Vector((0.0, 1.0, 0.0)), math.radians(twist)))
    b = rig.data.bones[bone]
    return (rig.matrix_world.to_3x3() @ (b.matrix_local.to_3x3() @ axis)).normalized()


def rest_pose(rig):
    """Every pose bone back to rest, the action detached (the chosen pose alone deforms the mesh)."""
    if rig.animation_data:
        rig.animation_data.action = None
    for pb in rig.pose.bones:
        pb.location = (0.0, 0.0, 0.0)
        pb.rotation_mode = 'QUATERNION'
        pb.rotation_quaternion = (1.0, 0.0, 0.0, 0.0)
        pb.scale = (1.0, 1.0, 1.0)


class Frame:
    """The joint at the head of `bone`, in world space, for the pose evaluated in depsgraph (rest=True: at rest).

    head: the joint; up: towards the parent's head (unit); fore: along the bone (unit); hinge: the bend axis
    (unit); bend: the angle between the limb's two parts, 0 when straight; length: the longer bone's length."""

    def __init__(self, rig, bone, depsgraph=None, rest=False):
        mw = rig.matrix_world
        if rest:
            b = rig.data.bones[bone]
            head, tail = mw @ b.head_local, mw @ b.tail_local
            p = b.parent
            phead = mw @ p.head_local if p else head - (tail - head)
            x_axis = mw.to_3x3() @ b.matrix_local.to_3x3() @ rest_hinge(rig, bone)
        else:
            ev = rig.evaluated_get(depsgraph) if depsgraph is not None else rig
            pb = ev.pose.bones[bone]
            head, tail = mw @ pb.head, mw @ pb.tail
            phead = mw @ pb.parent.head if pb.parent else head - (tail - head)
            x_axis = mw.to_3x3() @ pb.matrix.to_3x3() @ rest_hinge(rig, bone)
        self.head = head
        self.fore = (tail - head).normalized()
        self.up = (phead - head).normalized()
        self.length = max((tail - head).length, (phead - head).length)
        self.bend = math.pi - self.up.angle(self.fore, math.pi)
        h = x_axis.normalized()
        self.hinge = h

    def inner(self):
        """Unit vector into the bend (between the two parts of the limb), or the hinge's normal when straight."""
        b = self.up + self.fore
        if b.length > 1e-3:
            return b.normalized()
        return self.hinge.cross(self.fore).normalized()

    def bend_view(self, toward_inside=65.0):
        """Camera direction for a bend: from the side (along the hinge), turned toward the inside of the elbow
        by toward_inside degrees so that the inner crease faces the camera."""
        a = math.radians(toward_inside)
        side = self.hinge if self.hinge.z >= 0.0 or abs(self.hinge.z) < 0.3 else -self.hinge
        return (side * math.cos(a) + self.inner() * math.sin(a)).normalized()

    def twist_view(self, off_axis=70.0):
        """Camera direction for a twist: looking along the forearm toward the joint, off_axis degrees from it,
        so the twisted neck shows its narrowing down the limb."""
        side = self.fore.cross(Vector((0.0, 0.0, 1.0)))
        if side.length < 0.3:
            side = self.fore.cross(Vector((0.0, 1.0, 0.0)))
        side = side.normalized()
        up = side.cross(self.fore).normalized()
        a = math.radians(off_axis)
        d = self.fore * math.cos(a) + (side * 0.8 + up * 0.6).normalized() * math.sin(a)
        return d.normalized()

