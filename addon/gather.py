# SPDX-License-Identifier: GPL-3.0-or-later
"""Blender data to flat arrays: rest positions, vertex groups as CSR influences over deform bones, bone matrices.

Blender's rules (armature_deform.cc): a vertex group whose name matches no bone, or a bone with Deform off, is
ignored; weights are normalised (in C); a vertex with no weight stays put.
"""
from array import array

from mathutils import Matrix

from .native import SkinlabError, uint_array


def find_armature(obj):
    """(armature object or None, Armature modifier or None): the object of obj's first Armature modifier that has
    one, else obj's armature parent."""
    for mod in obj.modifiers:
        if mod.type == 'ARMATURE' and mod.object is not None:
            return mod.object, mod
    if obj.parent is not None and obj.parent.type == 'ARMATURE':
        return obj.parent, None
    return None, None


def armature_modifier_for(obj, arm):
    """obj's first Armature modifier that uses arm, or None."""
    for mod in obj.modifiers:
        if mod.type == 'ARMATURE' and mod.object == arm:
            return mod
    return None


def deform_bone_names(arm):
    """Names of arm's bones with Deform on, in the armature's bone order."""
    return [b.name for b in arm.data.bones if b.use_deform]


def group_bone_map(obj, bone_names):
    """For each vertex group index, the index of its deform bone in bone_names, or -1 when it has none."""
    index = {name: i for i, name in enumerate(bone_names)}
    return [index.get(vg.name, -1) for vg in obj.vertex_groups]


def rest_positions(mesh):
    """The mesh's own vertex coordinates, array('f') of 3N."""
    out = array('f', bytes(12 * len(mesh.vertices)))
    mesh.vertices.foreach_get('co', out)
    return out


def influences(mesh, gmap):
    """CSR influences (offsets array('I') N+1, bones array('I'), weights array('f')) from the vertex groups.

    Vertex-group weights have no bulk API: this loops over every vertex (about 2 us each), so it runs at bind time
    only. Groups mapped to -1 are skipped."""
    n_groups = len(gmap)
    offsets = [0]
    bones = []
    weights = []
    add_bone, add_weight, add_offset = bones.append, weights.append, offsets.append
    for v in mesh.vertices:
        for g in v.groups:
            gi = g.group
            b = gmap[gi] if gi < n_groups else -1
            if b >= 0:
                add_bone(b)
                add_weight(g.weight)
        add_offset(len(bones))
    return uint_array(offsets), uint_array(bones), array('f', weights)


def _put34(m, out):
    """Append the top 3 rows of a 4x4 mathutils Matrix to out, row-major."""
    r0, r1, r2 = m[0], m[1], m[2]
    out.extend((r0[0], r0[1], r0[2], r0[3], r1[0], r1[1], r1[2], r1[3], r2[0], r2[1], r2[2], r2[3]))


def to_mesh_space(mesh_obj, arm_obj):
    """(A, B): A maps armature space to mesh space, B = A inverted. Use the evaluated objects during renders."""
    a = mesh_obj.matrix_world.inverted_safe() @ arm_obj.matrix_world
    return a, a.inverted_safe()


def rest_inverses(arm_obj, bone_names):
    """inv(bone.matrix_local) for each bone (armature space); they change only when the armature is edited."""
    bones = arm_obj.data.bones
    out = []
    for name in bone_names:
        bone = bones.get(name)
        if bone is None:
            raise SkinlabError("bone '%s' is gone from armature '%s': rebind" % (name, arm_obj.name))
        out.append(bone.matrix_local.inverted_safe())
    return out


def bone_rest_matrices(a, arm_obj, bone_names):
    """Each bone's rest frame, bone space to mesh space (a: armature space to mesh space), 3x4 row-major:
    array('f') of 12 a bone.

    The axes are scaled to unit length: Blender splits a bone's scale in armature space, where the rest frame is
    orthonormal; a scaled object transform must not read as bone scale. The frame's directions and origin are what
    the split needs, and they are the same."""
    bones = arm_obj.data.bones
    flat = []
    for name in bone_names:
        bone = bones.get(name)
        if bone is None:
            raise SkinlabError("bone '%s' is gone from armature '%s': rebind" % (name, arm_obj.name))
        m = a @ bone.matrix_local
        for j in range(3):
            length = (m[0][j] ** 2 + m[1][j] ** 2 + m[2][j] ** 2) ** 0.5
            if length > 0.0:
                for i in range(3):
                    m[i][j] /= length
        _put34(m, flat)
    return array('f', flat)


def is_similarity(m, tol=1e-6):
    """True if m's 3x3 part is a rotation times a uniform scale (no shear, no non-uniform scale): then skinning in
    mesh space gives what Blender gets in armature space, for DQS too."""
    cols = [(m[0][j], m[1][j], m[2][j]) for j in range(3)]
    sq = [c[0] * c[0] + c[1] * c[1] + c[2] * c[2] for c in cols]
    s = max(sq)
    if not s > 0.0:
        return False
    for j in range(3):
        if abs(sq[j] - s) > tol * s:
            return False
        k = (j + 1) % 3
        if abs(sum(cols[j][i] * cols[k][i] for i in range(3))) > tol * s:
            return False
    return True


def matrix34(m):
    """A 4x4 mathutils Matrix as 3x4 row-major array('f')."""
    flat = []
    _put34(m, flat)
    return array('f', flat)


def pose_matrices(mesh_obj, arm_obj, bone_names, rest_inv=None, armature_space=False):
    """Per deform bone D = A @ (pose_bone.matrix @ inv(bone.matrix_local)) @ B, rest mesh space to posed mesh
    space, 3x4 row-major: array('f') of 12 a bone. Pass the evaluated objects (obj.evaluated_get(depsgraph)) so
    that renders see their own frame's pose. rest_inv: rest_inverses() of the same bones, if already known.
    armature_space: leave A and B out (the matrices then map armature space to armature space)."""
    if armature_space:
        a = b = Matrix.Identity(4)
    else:
        a, b = to_mesh_space(mesh_obj, arm_obj)
    pose = arm_obj.pose
    if pose is None:
        raise SkinlabError("armature '%s' has no pose" % arm_obj.name)
    pbones = pose.bones
    flat = []
    for i, name in enumerate(bone_names):
        pb = pbones.get(name)
        if pb is None:
            raise SkinlabError("bone '%s' is gone from armature '%s': rebind" % (name, arm_obj.name))
        inv = rest_inv[i] if rest_inv is not None else pb.bone.matrix_local.inverted_safe()
        _put34(a @ pb.matrix @ inv @ b, flat)
    return array('f', flat)
