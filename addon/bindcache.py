# SPDX-License-Identifier: GPL-3.0-or-later
"""The per-object bind cache, and when to rebuild it.

Entries are keyed by the object's full name, which survives undo, save and reload (an Object pointer does not);
they hold no Blender data, only flat arrays and the library's bind. Every use re-validates the sizes against the
mesh as it is now, so a bind of the wrong size never reaches C.

Rebuild rules: a changed topology signature (vertex, edge, face or loop count, vertex group names, deform bones,
armature) re-reads everything; a "check" (after weight painting, leaving Edit Mode, undo, reload) re-reads the
weights and rest positions and rebuilds only if they differ. When the objects move relative to each other the bone
rest frames in mesh space move too: the C bind is made again from the arrays already read, but only once a DQS pose
has a scaled bone (the library reads the frames for nothing else). A placement that is no similarity (non-uniform
scale or shear between mesh and armature) binds in armature space, as Blender computes, and maps the result back.
"""
from array import array

from mathutils import Matrix

from . import bbone, gather, methods, native
from .native import SkinlabError


class Entry:
    def __init__(self, key):
        self.key = key
        self.token = None
        self.signature = None
        self.bone_names = []
        self.rest = self.offsets = self.bones = self.weights = None
        self.bone_rest = None  # the bind's bone rest frames
        self.want_bone_rest = None  # the frames for the objects' placement now
        self.bind_rest = None  # the rest positions the bind was made with (mesh or armature space)
        self.rest_inv = None  # inv(bone.matrix_local) a bone, armature space
        self.bbone = None  # bbone.Expansion when an influence is on a B-Bone: the bind's bones are its slots
        # BLEND's factors (methods.py): the key they were read for, and the per-vertex factors (None: one factor).
        self.blend_key = None
        self.blend_weights = None
        # Whether binds carry the blend options: only once BLEND is used (the object's method, or a deform() call),
        # so that LBS / DQS binds keep ABI 1's option layout.
        self.want_blend = False
        self.blend_in_bind = False
        # COR (methods.py): the mesh to read triangles from, the triangles the centres were made from, a flag to
        # read them again (after Edit Mode / undo), how many times and how long (ms) the centres were computed.
        self.mesh = self.obj = None
        self.cor_tris = None
        self.cor_check = False
        self.cor_count = 0
        self.cor_ms = 0.0
        self.rest_dirty = True  # the armature's rest may have changed (edited, undo, reload)
        self.placement = None  # armature space to mesh space, as a tuple, when bone_rest was made
        # Set when that placement is no similarity (non-uniform scale or shear between mesh and armature): the bind
        # is then made in armature space, as Blender's Armature modifier computes, and to_mesh maps its output back.
        self.to_mesh = None
        self.tmp = None
        self.bind = None
        self.out = None
        self.needs_check = False
        self.last_mode = None
        self.last_matrices = None
        self.last_method = None
        # Status, shown by the panel and read by benchmarks through obj.skinlab.
        self.status = "Not bound yet"
        self.warning = ""
        self.error = False
        self.n_vertices = 0
        self.n_bones = 0
        self.n_influences = 0
        self.last_ms = 0.0
        self.deform_count = 0
        self.bind_count = 0

    def set_status(self, text, error=False):
        self.status = text
        self.error = error

    def free(self):
        if self.bind is not None:
            self.bind.close()
        self.bind = None


_entries = {}


def key_of(obj):
    return getattr(obj, "name_full", obj.name)


def peek(obj):
    """The object's entry, or None; never creates one."""
    return _entries.get(key_of(obj.original if hasattr(obj, "original") else obj))


def entry(obj):
    """The object's entry, created empty when missing."""
    k = key_of(obj)
    e = _entries.get(k)
    if e is None:
        e = _entries[k] = Entry(k)
    return e


def drop(obj):
    e = _entries.pop(key_of(obj), None)
    if e is not None:
        e.free()


def mark_all_check():
    """After undo, redo or loading a file: re-read weights before the next deform (cheap when nothing changed)."""
    for e in _entries.values():
        e.needs_check = True
        e.rest_dirty = True
        e.last_matrices = None


def clear():
    for e in _entries.values():
        e.free()
    _entries.clear()


def keys():
    return list(_entries)


def identity(obj):
    """What tells one object from another that took its name: session_uid (4.x+), else the address."""
    uid = getattr(obj, "session_uid", None)
    return ("uid", uid) if uid is not None else ("ptr", obj.as_pointer())


def signature(obj, arm):
    mesh = obj.data
    return (len(mesh.vertices), len(mesh.edges), len(mesh.polygons), len(mesh.loops),
            tuple(vg.name for vg in obj.vertex_groups),
            tuple(gather.deform_bone_names(arm)), key_of(arm), bbone.layout_key(arm))


def check_mesh(obj):
    """Inputs Skinlab refuses, with the reason; raises SkinlabError."""
    mesh = obj.data
    if len(mesh.vertices) == 0:
        raise SkinlabError("mesh '%s' has no vertices" % mesh.name)
    if mesh.shape_keys is not None and len(mesh.shape_keys.key_blocks) > 0:
        raise SkinlabError("mesh '%s' has shape keys: Skinlab deforms the base mesh only, so it would drop them; "
                           "apply or remove the shape keys, or use Blender's Armature modifier" % mesh.name)
    if len(obj.vertex_groups) == 0:
        raise SkinlabError("object '%s' has no vertex groups: nothing to skin it with" % obj.name)


def _read(e, obj, arm):
    """Read rest positions and influences; True if they differ from what the entry holds."""
    mesh = obj.data
    bone_names = gather.deform_bone_names(arm)
    if not bone_names:
        raise SkinlabError("armature '%s' has no deform bones" % arm.name)
    gmap = gather.group_bone_map(obj, bone_names)
    if all(b < 0 for b in gmap):
        raise SkinlabError("no vertex group of '%s' names a deform bone of '%s'" % (obj.name, arm.name))
    rest = gather.rest_positions(mesh)
    offsets, bones, weights = gather.influences(mesh, gmap)
    changed = (bone_names != e.bone_names or rest != e.rest or offsets != e.offsets or bones != e.bones
               or weights != e.weights)
    e.bone_names, e.rest, e.offsets, e.bones, e.weights = bone_names, rest, offsets, bones, weights
    return changed


def ensure(obj, arm, mesh_eval_obj=None, arm_eval=None):
    """A valid bind for obj (original object) skinned by arm (original armature); returns the entry.

    mesh_eval_obj / arm_eval: the evaluated objects whose transforms place the bones (defaults: the originals)."""
    check_mesh(obj)
    e = entry(obj)
    token = identity(obj)
    if token != e.token:
        # Another object under the same name (deleted and made again), or the same one after undo: re-read once.
        e.needs_check = True
        e.token = token
    sig = signature(obj, arm)
    rebuild = False
    if sig != e.signature or e.rest is None:
        _read(e, obj, arm)
        e.signature = sig
        rebuild = True
    elif e.needs_check:
        rebuild = _read(e, obj, arm)
        e.cor_check = True
    e.want_blend = e.want_blend or obj.skinlab.method == 'BLEND'
    bkey = methods.blend_key(obj) if e.want_blend else None
    if bkey != e.blend_key or bkey is not None and bkey[0] and (e.needs_check or rebuild):
        weights = methods.blend_weights(obj, bkey) if bkey is not None else None
        if bkey != e.blend_key or weights != e.blend_weights:
            rebuild = True
        e.blend_key, e.blend_weights = bkey, weights
    e.needs_check = False
    e.mesh, e.obj = obj.data, obj  # valid for the deform() that follows this call (COR's triangles, BLEND)
    src_mesh, src_arm = mesh_eval_obj or obj, arm_eval or arm
    if rebuild or e.rest_dirty or e.rest_inv is None or arm.mode == 'EDIT':
        e.rest_inv = gather.rest_inverses(src_arm, e.bone_names)
        e.placement = None
        e.rest_dirty = False
    a, _ = gather.to_mesh_space(src_mesh, src_arm)
    placement = tuple(a[0]) + tuple(a[1]) + tuple(a[2])
    if placement != e.placement or rebuild or e.bind is None:
        if gather.is_similarity(a):
            e.want_bone_rest = gather.bone_rest_matrices(a, src_arm, e.bone_names)
            to_mesh = None
        else:
            e.want_bone_rest = gather.bone_rest_matrices(Matrix.Identity(4), src_arm, e.bone_names)
            to_mesh = a
        if (to_mesh is None) != (e.to_mesh is None) or to_mesh is not None:
            rebuild = True  # another space, or the rest in armature space moved
        e.to_mesh = to_mesh
        e.placement = placement
        # B-Bones: which segment joints a vertex follows depends on its rest position in armature space, so the
        # slot expansion is made again whenever the placement, the rest or the weights change.
        e.bbone = bbone.expand(src_arm, e.bone_names, e.rest, e.offsets, e.bones, e.weights, a.inverted_safe())
        if e.bbone is not None:
            e.want_bone_rest = bbone.bone_rest_matrices(a if to_mesh is None else Matrix.Identity(4), src_arm,
                                                        e.bone_names, e.bbone)
            rebuild = True
    # A bone_rest that only moved with the objects (same space) waits in want_bone_rest: deform() rebuilds with
    # it when a DQS pose has a scaled bone, the only case the library reads it in.
    if rebuild or e.bind is None:
        _make_bind(e)
    if e.bind.vertex_count != len(obj.data.vertices) or e.bind.bone_count != n_slots(e):
        # Cannot happen unless the mesh changed under us between the signature and now; never hand C a bad size.
        e.free()
        raise SkinlabError("the bind of '%s' no longer matches its mesh: rebind" % obj.name)
    return e


_one_bone = {}  # n -> (offsets, bones, weights) of a skin where every vertex follows bone 0 fully


def transform_points(points, m, out=None):
    """m @ p for every point of points (array('f') of 3N), computed by the library: a one-bone skin, LBS."""
    n = len(points) // 3
    arrays = _one_bone.get(n)
    if arrays is None:
        _one_bone.clear()
        arrays = _one_bone[n] = (native.uint_array(range(n + 1)), native.uint_array(bytes(4 * n)),
                                 array('f', [1.0]) * n)
    bind = native.Bind(points, arrays[0], arrays[1], arrays[2], 1)
    try:
        return bind.deform(native.context(), 'LBS', gather.matrix34(m), out)
    finally:
        bind.close()


def n_slots(e):
    """The bind's bone count: the deform bones, or the B-Bone expansion's slots."""
    return len(e.bone_names) if e.bbone is None else e.bbone.n_slots


def _blend_options(e):
    """The bind's BLEND options: per-vertex factors, one factor, or none (ABI-1 layout) when the factor is 0."""
    e.blend_in_bind = e.blend_key is not None
    if e.blend_weights is not None:
        return {"blend_weights": e.blend_weights}
    factor = e.blend_key[1] if e.blend_key else 0.0
    return {"blend_factor": factor} if factor else {}


def _make_bind(e, keep_rest=False):
    if not keep_rest or e.bind_rest is None:
        e.bind_rest = e.rest if e.to_mesh is None else transform_points(e.rest, e.to_mesh.inverted_safe())
    e.free()
    e.last_matrices = None
    x = e.bbone
    if x is None:
        e.bind = native.Bind(e.bind_rest, e.offsets, e.bones, e.weights, len(e.bone_names), e.want_bone_rest,
                             **_blend_options(e))
    else:
        e.bind = native.Bind(e.bind_rest, x.offsets, x.bones, x.weights, x.n_slots, e.want_bone_rest,
                             **_blend_options(e))
    e.bone_rest = e.want_bone_rest
    e.bind_count += 1
    e.n_vertices = e.bind.vertex_count
    e.n_bones = e.bind.bone_count
    e.n_influences = e.bind.influence_count


def any_scaled(matrices, tol=1e-6):
    """True if a 3x4 matrix in matrices has a 3x3 part that is not a rotation (scale, shear or reflection)."""
    for k in range(0, len(matrices), 12):
        m = matrices[k:k + 12]
        c = ((m[0], m[4], m[8]), (m[1], m[5], m[9]), (m[2], m[6], m[10]))
        for i in range(3):
            if abs(c[i][0] * c[i][0] + c[i][1] * c[i][1] + c[i][2] * c[i][2] - 1.0) > tol:
                return True
            j = (i + 1) % 3
            if abs(c[i][0] * c[j][0] + c[i][1] * c[j][1] + c[i][2] * c[j][2]) > tol:
                return True
        det = (c[0][0] * (c[1][1] * c[2][2] - c[1][2] * c[2][1]) - c[1][0] * (c[0][1] * c[2][2] - c[0][2] * c[2][1])
               + c[2][0] * (c[0][1] * c[1][2] - c[0][2] * c[1][1]))
        if det < 0.0:
            return True
    return False


def deform(e, method, matrices, out=None):
    """Skin with e's bind into out (array('f') of 3N, made if None), in mesh space whatever space the bind is in."""
    if method == 'BLEND' and not e.blend_in_bind and e.mesh is not None:
        # First BLEND on a bind made without the blend options (deform(method='BLEND') on another method's object).
        e.want_blend = True
        e.blend_key = methods.blend_key(e.obj)
        e.blend_weights = methods.blend_weights(e.obj, e.blend_key)
        _make_bind(e, keep_rest=True)
    if method != 'LBS' and e.bone_rest != e.want_bone_rest and any_scaled(matrices):
        _make_bind(e, keep_rest=True)  # DQS, BLEND and COR split a scaled bone in its rest frame
    if method == 'COR':
        methods.ensure_centers(e, native.context())
    if e.to_mesh is None:
        return e.bind.deform(native.context(), method, matrices, out)
    e.tmp = e.bind.deform(native.context(), method, matrices, e.tmp if e.tmp is not None and len(e.tmp) == 3 *
                          e.bind.vertex_count else None)
    return transform_points(e.tmp, e.to_mesh, out)
