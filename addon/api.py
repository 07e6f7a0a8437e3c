# SPDX-License-Identifier: GPL-3.0-or-later
"""The scripting API, re-exported by the package: skinlab.add, skinlab.remove, skinlab.deform, skinlab.status.

Every failure raises SkinlabError with a message that says what to fix; a failed add() changes nothing.
"""
import bpy

from . import apply, bbone, bindcache, gather, native, props
from .native import SkinlabError

__all__ = ("SkinlabError", "add", "remove", "deform", "status")


def _mesh_object(obj):
    if not isinstance(obj, bpy.types.Object):
        raise SkinlabError("expected a mesh object, got %r" % (obj,))
    if obj.type != 'MESH':
        raise SkinlabError("object '%s' is a %s, not a mesh" % (obj.name, obj.type.lower()))
    return obj


def _method(method):
    if method not in native.METHODS:  # LBS, DQS, BLEND (obj.skinlab.blend_group / blend_factor), COR
        raise SkinlabError("unknown method %r: use %s" % (method, ", ".join("'%s'" % m for m in native.METHODS)))
    return method


def armature_of(obj):
    """The armature that skins obj: obj.skinlab.armature, else its Armature modifier's object, else its parent."""
    arm = obj.skinlab.armature or obj.skinlab.saved_object
    if arm is None:
        arm, _ = gather.find_armature(obj)
    if arm is None:
        if obj.skinlab.armature_modifier:
            raise SkinlabError("the armature of '%s' is gone (deleted?): pick one in the Skinlab panel and Rebind"
                               % obj.name)
        raise SkinlabError("'%s' has no armature: pass armature=, add an Armature modifier, or parent it to an "
                           "armature" % obj.name)
    if arm.type != 'ARMATURE':
        raise SkinlabError("'%s' is a %s, not an armature" % (arm.name, arm.type.lower()))
    return arm


def check_shared_mesh(obj, arm, method):
    """The attribute lives on the mesh: objects sharing it must pose it alike (same armature, method and relative
    transform), or one would overwrite the other's pose."""
    mesh = obj.data
    if mesh.users <= 1:
        return
    rel = obj.matrix_world.inverted_safe() @ arm.matrix_world
    for other in bpy.data.objects:
        if other == obj or other.data != mesh or apply.find_modifier(other) is None:
            continue
        other_arm = other.skinlab.armature or gather.find_armature(other)[0]
        same = (other_arm == arm and other.skinlab.method == method)
        if same:
            orel = other.matrix_world.inverted_safe() @ other_arm.matrix_world
            same = all(abs(rel[i][j] - orel[i][j]) <= 1e-6 * (1.0 + abs(rel[i][j]))
                       for i in range(4) for j in range(4))
        if not same:
            raise SkinlabError("mesh '%s' is shared by '%s' and '%s', which pose it differently: make it single "
                               "user (Object > Relations > Make Single User)" % (mesh.name, obj.name, other.name))


def pose(obj, depsgraph, arm=None):
    """(entry with a valid bind, bone matrices array('f')) for obj's current pose in depsgraph."""
    if arm is None:
        arm = armature_of(obj)
    try:
        mesh_eval = obj.evaluated_get(depsgraph)
        arm_eval = arm.evaluated_get(depsgraph)
    except (RuntimeError, ReferenceError) as ex:
        raise SkinlabError("cannot evaluate '%s' / '%s': %s" % (obj.name, arm.name, ex)) from None
    entry = bindcache.ensure(obj, arm, mesh_eval, arm_eval)
    if entry.bbone is not None:  # B-Bones: one matrix a segment joint (bbone.py)
        return entry, bbone.pose_matrices(mesh_eval, arm_eval, entry.bone_names, entry.bbone, entry.rest_inv,
                                          armature_space=entry.to_mesh is not None)
    return entry, gather.pose_matrices(mesh_eval, arm_eval, entry.bone_names, entry.rest_inv,
                                       armature_space=entry.to_mesh is not None)


def add(obj, method='DQS', armature=None):
    """Skin obj with Skinlab (adding or updating its modifier) and return the "Skinlab" modifier.

    armature: the armature object; by default the object of obj's Armature modifier, or its armature parent. That
    Armature modifier is turned off while Skinlab stands in for it, and turned back on by remove()."""
    obj = _mesh_object(obj)
    method = _method(method)
    if obj.mode == 'EDIT':
        raise SkinlabError("'%s' is in Edit Mode: leave it first" % obj.name)
    if armature is not None:
        if not isinstance(armature, bpy.types.Object) or armature.type != 'ARMATURE':
            raise SkinlabError("armature= must be an armature object, got %r" % (armature,))
        arm = armature
    else:
        arm = armature_of(obj)
    arm_mod = gather.armature_modifier_for(obj, arm)
    if arm_mod is None and obj.skinlab.saved_object == arm:
        arm_mod = apply.stood_in_modifier(obj)  # already standing in, its armature detached
    problem = apply.stack_problem(obj, apply.find_modifier(obj), arm_mod)
    if problem:
        raise SkinlabError(problem)
    check_shared_mesh(obj, arm, method)
    # A trial bind and deform before anything changes: bad weights, groups or a NaN pose raise here and the
    # object stays as it was.
    depsgraph = bpy.context.evaluated_depsgraph_get()
    entry, matrices = pose(obj, depsgraph, arm)
    bindcache.deform(entry, method, matrices)

    settings = obj.skinlab
    settings.armature = arm
    settings.method = method
    if apply.find_modifier(obj) is None:
        # Start from the rest, so that the attribute never reads as zeros (Blender 3.4 shows a missing one so).
        apply.write_positions(obj.data, bindcache.entry(obj).rest)
    prefs = props.preferences()
    apply.stand_in(obj, arm_mod, detach=prefs.detach_armature if prefs is not None else True)
    mod = apply.add_modifier(obj, arm_mod)
    # Renders with the UI open run frame handlers on the render thread: locking the interface keeps drawing from
    # reading the mesh while the handler writes it.
    for scene in obj.users_scene:
        scene.render.use_lock_interface = True
    from . import handlers  # here: handlers imports this module
    handlers.refresh(obj, depsgraph, force=True)
    return mod


def remove(obj):
    """Remove Skinlab from obj: its modifier and attribute go, the Armature modifier comes back as it was.
    Returns True if there was something to remove."""
    obj = _mesh_object(obj)
    had = apply.find_modifier(obj) is not None
    apply.restore(obj)
    apply.remove_modifier(obj)
    if obj.mode != 'EDIT':
        apply.remove_attribute(obj.data)
    bindcache.drop(obj)
    obj.skinlab.armature = None
    return had


def deform(obj, depsgraph=None, method=None):
    """The skinned positions of obj for the current frame: array('f') of 3N mesh-local coordinates. Changes nothing
    in the scene. method: 'LBS', 'DQS', 'BLEND' or 'COR' (default: obj.skinlab.method)."""
    obj = _mesh_object(obj)
    method = _method(method or obj.skinlab.method)
    if depsgraph is None:
        depsgraph = bpy.context.evaluated_depsgraph_get()
    entry, matrices = pose(obj, depsgraph)
    return bindcache.deform(entry, method, matrices)


def status(obj):
    """What Skinlab knows about obj in this session: a dict (status, error, vertices, bones, influences,
    last_deform_ms, deform_count, bind_count)."""
    obj = _mesh_object(obj)
    e = bindcache.peek(obj)
    if e is None:
        return {"status": "Not bound yet", "error": False, "vertices": 0, "bones": 0, "influences": 0,
                "last_deform_ms": 0.0, "deform_count": 0, "bind_count": 0, "active": apply.find_modifier(obj)
                is not None}
    return {"status": e.status, "error": e.error, "vertices": e.n_vertices, "bones": e.n_bones,
            "influences": e.n_influences, "last_deform_ms": e.last_ms, "deform_count": e.deform_count,
            "bind_count": e.bind_count, "active": apply.find_modifier(obj) is not None,
            "cor_count": e.cor_count, "cor_ms": e.cor_ms}
