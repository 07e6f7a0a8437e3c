# SPDX-License-Identifier: GPL-3.0-or-later
"""B-Bones (bone.bbone_segments > 1) deform by segment, as Blender's Armature modifier does (armature_deform.cc).

Blender, per vertex and B-Bone: find the two segment joints next to the vertex's rest position (armature space) and
the blend between them, then deform by joint k's matrix with weight w * (1 - blend) and joint k+1's with w * blend.
The joint and the blend depend on the rest only (the bone's rest frame, its rest B-Bone shape, the mapping mode), so
the bind expands each B-Bone into one pseudo-bone a joint ("slot"): a vertex's weight for the bone is split between
its two joints, and the C library skins with the slots as if they were bones. Per frame, joint a's deform matrix in
armature space is

    pose_bone.matrix @ P_a @ inv(R_a) @ inv(bone.matrix_local)

with P_a / R_a = pose_bone.bbone_segment_matrix(a, rest=False / True) (joint a in bone space, posed / rest), which is
Blender's chan_mat @ arm_mat @ P_a @ inv(R_a) @ inv(arm_mat). Preserve Volume blends one dual quaternion a joint,
split against the joint's orthonormal rest frame normalize(bone.matrix_local @ R_a): the slots' rest frames.

The joint search: Blender 4.x+ exposes it (PoseBone.bbone_segment_index, both the Straight and the Curved mapping);
3.4 has only the Straight mapping, computed here: head_tail = (inv(matrix_local) @ co).y / bone.length, clamped to
[0, 1]; pre = head_tail * segments; k = clamp(floor(pre), 0, segments - 1); blend = clamp(pre - k, 0, 1).
"""
import math
from array import array

from mathutils import Matrix, Vector

from . import inputs
from ..core.mathutil import put34, unit_columns
from ..core.native import SkinlabError, uint_array


def bbone_indices(arm_obj, bone_names):
    """Indices into bone_names of the B-Bones (more than one segment)."""
    bones = arm_obj.data.bones
    out = []
    for i, name in enumerate(bone_names):
        b = bones.get(name)
        if b is not None and b.bbone_segments > 1:
            out.append(i)
    return out


def layout_key(arm_obj):
    """What decides the slot layout besides the rest: each deform bone's segment count (and mapping mode, 4.x+)."""
    return tuple((b.name, b.bbone_segments, getattr(b, "bbone_mapping_mode", "")) for b in arm_obj.data.bones
                 if b.use_deform and b.bbone_segments > 1)


class Expansion:
    """The slot layout of one bind: slot_bone[s] = (deform bone index, joint or -1 for a plain bone);
    offsets / bones / weights: the influences over slots (CSR)."""

    def __init__(self):
        self.slots = []
        self.rest_side = []  # per slot: inv(R_a) (joint rest, bone space) for a joint, None for a plain bone
        self.first_slot = []
        self.segments = []
        self.offsets = self.bones = self.weights = None

    @property
    def n_slots(self):
        return len(self.slots)


def _segment_finder(pb, bone, segments):
    """A function co_arm (Vector, armature space) -> (joint k, blend to k+1)."""
    if hasattr(pb, "bbone_segment_index"):  # 4.x+: Blender's own search, Straight and Curved
        def find(co):
            try:
                k, blend = pb.bbone_segment_index(co)
            except (RuntimeError, TypeError) as ex:
                raise SkinlabError("B-Bone '%s': %s" % (pb.name, ex)) from None
            return k, blend
        return find
    inv = bone.matrix_local.inverted_safe()
    row = inv[1]
    length = bone.length
    if not length > 0.0:
        raise SkinlabError("B-Bone '%s' has zero length" % bone.name)

    def find(co):
        y = row[0] * co[0] + row[1] * co[1] + row[2] * co[2] + row[3]
        ht = min(1.0, max(0.0, y / length))
        pre = ht * segments
        k = min(segments - 1, max(0, int(math.floor(pre))))
        blend = min(1.0, max(0.0, pre - k))
        return k, blend
    return find


def expand(arm_obj, bone_names, rest, offsets, bones, weights, mesh_to_arm):
    """The slot expansion of a skin, or None when no influence is on a B-Bone.

    arm_obj: the (evaluated) armature whose pose bones hold the B-Bone data; rest: mesh-space rest positions
    (array('f') 3N); offsets / bones / weights: influences over bone_names; mesh_to_arm: mesh space to armature
    space (Blender's premat)."""
    bb = bbone_indices(arm_obj, bone_names)
    if not bb:
        return None
    # Only B-Bones that some vertex follows get slots; the others deform nothing and stay one slot.
    is_bb = set(bb) & set(bones)
    if not is_bb:
        return None
    pose = arm_obj.pose
    if pose is None:
        raise SkinlabError("armature '%s' has no pose" % arm_obj.name)
    x = Expansion()
    finders = {}
    for i, name in enumerate(bone_names):
        x.first_slot.append(len(x.slots))
        bone = arm_obj.data.bones[name]
        if i in is_bb:
            segs = bone.bbone_segments
            x.segments.append(segs)
            x.slots.extend((i, a) for a in range(segs + 1))
            pb = pose.bones.get(name)
            if pb is None:
                raise SkinlabError("bone '%s' is gone from armature '%s': rebind" % (name, arm_obj.name))
            finders[i] = _segment_finder(pb, bone, segs)
            # The rest side depends on the rest only; an edited rest makes the expansion again (skin.py).
            x.rest_side.extend(_segment(pb, a, True).inverted_safe() for a in range(segs + 1))
        else:
            x.segments.append(1)
            x.slots.append((i, -1))
            x.rest_side.append(None)
    first = x.first_slot
    m = mesh_to_arm
    new_off, new_bones, new_w = [0], [], []
    add_b, add_w = new_bones.append, new_w.append
    n = len(rest) // 3
    for v in range(n):
        lo, hi = offsets[v], offsets[v + 1]
        co = None
        for j in range(lo, hi):
            b, w = bones[j], weights[j]
            f = finders.get(b)
            if f is None:
                add_b(first[b])
                add_w(w)
                continue
            if co is None:
                co = m @ Vector((rest[3 * v], rest[3 * v + 1], rest[3 * v + 2]))
            k, blend = f(co)
            add_b(first[b] + k)
            add_w(w * (1.0 - blend))
            add_b(first[b] + k + 1)
            add_w(w * blend)
        new_off.append(len(new_bones))
    x.offsets, x.bones, x.weights = uint_array(new_off), uint_array(new_bones), array('f', new_w)
    return x


def _segment(pb, a, rest):
    try:
        return pb.bbone_segment_matrix(a, rest=rest)
    except (RuntimeError, TypeError) as ex:
        raise SkinlabError("B-Bone '%s': %s" % (pb.name, ex)) from None


def bone_rest_matrices(a, arm_obj, bone_names, x):
    """Each slot's rest frame, bone (joint) space to mesh space with unit axes (a: armature to mesh space)."""
    pbones = arm_obj.pose.bones
    bones = arm_obj.data.bones
    flat = []
    for i, joint in x.slots:
        name = bone_names[i]
        bone = bones.get(name)
        if bone is None:
            raise SkinlabError("bone '%s' is gone from armature '%s': rebind" % (name, arm_obj.name))
        m = a @ bone.matrix_local
        if joint >= 0:
            m = m @ _segment(pbones[name], joint, True)
        put34(unit_columns(m), flat)
    return array('f', flat)


def pose_matrices(mesh_obj, arm_obj, bone_names, x, rest_inv=None, armature_space=False):
    """Per slot, rest mesh space to posed mesh space, 3x4 row-major: array('f') of 12 a slot (as
    inputs.pose_matrices for plain bones)."""
    if armature_space:
        a = b = Matrix.Identity(4)
    else:
        a, b = inputs.to_mesh_space(mesh_obj, arm_obj)
    pose = arm_obj.pose
    if pose is None:
        raise SkinlabError("armature '%s' has no pose" % arm_obj.name)
    pbones = pose.bones
    flat = []
    cur, pb, base, inv = -1, None, None, None
    for (i, joint), rest_side in zip(x.slots, x.rest_side):
        if i != cur:
            name = bone_names[i]
            pb = pbones.get(name)
            if pb is None:
                raise SkinlabError("bone '%s' is gone from armature '%s': rebind" % (name, arm_obj.name))
            inv = rest_inv[i] if rest_inv is not None else pb.bone.matrix_local.inverted_safe()
            base = a @ pb.matrix
            cur = i
        if joint < 0:
            put34(base @ inv @ b, flat)
        else:
            put34(base @ _segment(pb, joint, False) @ rest_side @ inv @ b, flat)
    return array('f', flat)
