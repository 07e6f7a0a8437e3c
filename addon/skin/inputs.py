# SPDX-License-Identifier: GPL-3.0-or-later
"""What a skin reads from Blender, as flat arrays: rest positions, vertex groups as CSR influences over deform
bones, the bones' rest frames and pose matrices.

Blender's rules (armature_deform.cc): a vertex group whose name matches no bone, or a bone with Deform off, is
ignored; weights are normalised (in C); a vertex with no weight stays put.
"""
from array import array

from mathutils import Matrix

from ..core.mathutil import put34, unit_columns
from ..core.native import SkinlabError, uint_array


def find_armature(obj):
    """(armature object or None, Armature modifier or None): the object of obj's first Armature modifier that has
    one, else obj's armature parent."""
    for mod in obj.modifiers:
        if mod.type == 'ARMATURE' and mod.object is not None:
            return mod.object, mod
    if obj.parent is not None and obj.parent.type == 'ARMATURE':
        return obj.parent, None
    return None, None


def iter_deformed_meshes(scene, arm):
    """The scene's mesh objects arm deforms, one at a time: through an Armature modifier, an armature parent, or
    Skinlab standing in for either. (An operator's poll stops at the first that qualifies.)"""
    for obj in scene.objects:
        if obj.type != 'MESH':
            continue
        s = obj.skinlab
        if (s.armature == arm or s.saved_object == arm or find_armature(obj)[0] == arm
                or any(m.type == 'ARMATURE' and m.object == arm for m in obj.modifiers)):
            yield obj


def deformed_meshes(scene, arm):
    """The scene's mesh objects arm deforms, as a list."""
    return list(iter_deformed_meshes(scene, arm))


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
    """The positions Blender deforms before any pose, array('f') of 3N: the mesh's own vertex coordinates, or with
    shape keys the reference key's (Blender's key mix starts there, whatever the mesh's coordinates say)."""
    out = array('f', bytes(12 * len(mesh.vertices)))
    pos = mesh.attributes.get("position") if hasattr(mesh, "attributes") else None
    key = mesh.shape_keys
    if key is not None and len(key.key_blocks) > 0:
        key.reference_key.data.foreach_get('co', out)
    elif pos is not None and pos.domain == 'POINT' and pos.data_type == 'FLOAT_VECTOR':
        pos.data.foreach_get('vector', out)  # 3.5+: one copy (vertices' 'co' goes vertex by vertex there)
    else:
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


def group_weights(obj, names):
    """{name: array('f') of one weight a vertex (0 outside the group)} for each of names that names a vertex group
    of obj, read in one pass over the vertices (no bulk API: about 2 us a vertex)."""
    index = {}
    for name in names:
        vg = obj.vertex_groups.get(name)
        if vg is not None:
            index[vg.index] = name
    n = len(obj.data.vertices)
    out = {name: array('f', bytes(4 * n)) for name in index.values()}
    if not out:
        return out
    by_index = {gi: out[name] for gi, name in index.items()}
    for v in obj.data.vertices:
        for g in v.groups:
            a = by_index.get(g.group)
            if a is not None:
                a[v.index] = g.weight
    return out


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
        put34(unit_columns(a @ bone.matrix_local), flat)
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
        put34(a @ pb.matrix @ inv @ b, flat)
    return array('f', flat)
