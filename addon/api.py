# SPDX-License-Identifier: GPL-3.0-or-later
"""The scripting API, re-exported by the package: skinlab.add, skinlab.remove, skinlab.deform, skinlab.status.

Every failure raises SkinlabError with a message that says what to fix; a failed add() changes nothing.
"""
import bpy

from .core import native
from .core.native import SkinlabError
from .skin import batch, driver, groups, inputs, output, skins, stack
from .skin.skins import armature_of  # noqa: F401 (skinlab.api.armature_of)
from .ui import props

__all__ = ("SkinlabError", "add", "add_many", "remove", "deform", "status", "frame_stats")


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


def add(obj, method='DQS', armature=None, prefetch=True, dq_sign=None):
    """Skin obj with Skinlab (adding or updating its modifier) and return the "Skinlab" modifier.

    armature: the armature object; by default the object of obj's Armature modifier, or its armature parent. That
    Armature modifier is turned off while Skinlab stands in for it, and turned back on by remove().
    prefetch: read the vertex groups in bulk (skin/groups.py) rather than vertex by vertex. (DQS, BLEND and COR
    then read a vertex's own order of its groups, which Blender's sign rule follows, only where a pose needs it.)
    dq_sign: DQS's sign rule, 'BLENDER' (as Preserve Volume, the default) or 'STRONGEST' (order-independent);
    None keeps obj.skinlab.dq_sign."""
    obj = _mesh_object(obj)
    _fresh(obj)  # first: _check_add leaves the stack's plan on the skin
    plan = _check_add(obj, _method(method), armature)
    if dq_sign is not None:
        if dq_sign not in native.DQ_SIGNS:
            raise SkinlabError("unknown sign rule %r: use 'BLENDER' or 'STRONGEST'" % (dq_sign,))
        obj.skinlab.dq_sign = dq_sign
    if prefetch:
        _prefetch([(obj, plan[1])])
    try:
        depsgraph = bpy.context.evaluated_depsgraph_get()
        _trial(obj, plan, depsgraph)
        mod = _commit(obj, plan)
    finally:
        groups.clear()  # what the bind did not take must not serve a later one
    driver.update(obj, depsgraph, force=True)
    return mod


def _fresh(obj):
    """A first Add reads everything afresh: what a failed Add read stays behind (no handler watches an object
    without Skinlab's modifier), and the user may have mended it since."""
    if output.find_modifier(obj) is None:
        skins.drop(obj)


def _prefetch(pairs):
    """The vertex groups of the objects about to bind, read in bulk (one evaluation for all)."""
    jobs = []
    for obj, arm in pairs:
        skin = skins.peek(obj)
        if (skin is not None and skin.bind is not None and skin.token == skins.identity(obj)
                and skin.signature == skins.signature(obj, arm) and skins.WEIGHTS not in skin.stale):
            continue  # bound and unchanged: nothing will be read
        names = inputs.deform_bone_names(arm)
        if names:
            jobs.append((obj, inputs.group_bone_map(obj, names), len(names)))
    return groups.prefetch(jobs) if jobs else 0


def _check_add(obj, method, armature):
    """(method, armature, its Armature modifier) for add(), or SkinlabError saying why obj cannot be added."""
    if obj.library is not None:
        raise SkinlabError("'%s' is linked from the library '%s' and cannot be changed in this file: make a library "
                           "override of it first (Object > Library Override > Make), then add Skinlab to the "
                           "override" % (obj.name, obj.library.filepath))
    if obj.mode == 'EDIT':
        raise SkinlabError("'%s' is in Edit Mode: leave it first" % obj.name)
    if armature is not None:
        if not isinstance(armature, bpy.types.Object) or armature.type != 'ARMATURE':
            raise SkinlabError("armature= must be an armature object, got %r" % (armature,))
        arm = armature
    else:
        arm = skins.armature_of(obj)
    arm_mod = inputs.armature_modifier_for(obj, arm)
    if arm_mod is None and obj.skinlab.saved_object == arm:
        arm_mod = output.stood_in_modifier(obj)  # already standing in, its armature detached
    stack_plan = stack.plan(obj, arm, output.find_modifier(obj), arm_mod)  # raises for what Skinlab cannot do
    skins.get(obj).plan = stack_plan
    return method, arm, arm_mod


def _trial(obj, plan, depsgraph):
    """A trial bind and deform before anything changes: bad weights, groups or a NaN pose raise here and the
    object stays as it was."""
    method, arm, _ = plan
    skin = skins.get(obj)
    skin.result(obj, method, skin.pose(obj, arm, depsgraph), depsgraph)


def _commit(obj, plan):
    """The scene changes of add(): the settings, the attribute, the stand-in, the modifier."""
    method, arm, arm_mod = plan
    settings = obj.skinlab
    settings.armature = arm
    settings.method = method
    if output.needs_helper(obj):
        # The mesh is linked (a library override): the result goes to a local helper object's mesh.
        output.ensure_helper(obj, skins.get(obj).inputs.rest)
    elif output.find_modifier(obj) is None:
        # Start from the rest, so that the attribute never reads as zeros (Blender 3.4 shows a missing one so).
        output.write_positions(obj.data, skins.get(obj).inputs.rest)
    prefs = props.preferences()
    new = output.find_modifier(obj) is None
    output.stand_in(obj, arm_mod, detach=prefs.detach_armature if prefs is not None else True)
    mod = output.add_modifier(obj, arm_mod)
    if new and arm_mod is not None:
        # The switch keeps what the user sees: a hidden Armature modifier gives a hidden Skinlab one.
        mod.show_viewport, mod.show_render = settings.saved_show_viewport, settings.saved_show_render
    # Renders with the UI open run frame handlers on the render thread: locking the interface keeps drawing from
    # reading the mesh while the handler writes it.
    for scene in obj.users_scene:
        if scene.skinlab_lock_interface_was < 0:
            scene.skinlab_lock_interface_was = int(scene.render.use_lock_interface)
        scene.render.use_lock_interface = True
    batch.changed()
    return mod


def add_many(objs, method='DQS'):
    """add() on every object at once: their vertex groups read in bulk by one evaluation, every trial bind
    made on one depsgraph, then every scene change, so that Blender does not evaluate the scene again between two
    objects. Returns the modifiers of the objects added; if some could not be, raises SkinlabError naming each,
    after the others were added."""
    method = _method(method)
    objs = [_mesh_object(o) for o in objs]
    plans, errors = [], []
    for o in objs:
        try:
            _fresh(o)
            plans.append((o, _check_add(o, method, None)))
        except SkinlabError as ex:
            errors.append(str(ex))
    _prefetch([(o, p[1]) for o, p in plans])
    depsgraph = bpy.context.evaluated_depsgraph_get()
    ready, mods = [], []
    try:
        for o, p in plans:
            try:
                _trial(o, p, depsgraph)
                ready.append((o, p))
            except SkinlabError as ex:
                errors.append(str(ex))
    finally:
        groups.clear()
    for o, p in ready:
        mods.append(_commit(o, p))
    for o, _ in ready:
        driver.update(o, depsgraph, force=True)
    if errors:
        raise SkinlabError("; ".join(errors))
    return mods


def frame_stats():
    """The frame driver's last frame (skin/batch.py): a dict (skins; fast: deformed in the one batch call; slow:
    updated one by one; unchanged: rig and placement did not move; failed; c_ms: the batch call; frame_ms: the
    driver's whole frame)."""
    return dict(batch.stats)


def remove(obj):
    """Remove Skinlab from obj: its modifier and attribute go, the Armature modifier comes back as it was.
    (A Skinlab modifier that came with a library override's character, added in the library file, is turned off
    instead: an override cannot delete its library's modifiers. Add turns it on again.)
    Returns True if there was something to remove."""
    obj = _mesh_object(obj)
    mod = output.find_modifier(obj)
    had = mod is not None
    if mod is not None and obj.skinlab.handed_over:
        # Still handed over to Blender's modifier (the add-on was off, or a file was written so, and no update has
        # taken it back yet): take it back first, so that the eye below is the one the user set on Skinlab's.
        output.take_back(obj)
    if mod is not None and output.stood_in_modifier(obj) is not None:
        # ... and back: the Armature modifier shows where Skinlab's showed (its eye is the one the user saw).
        obj.skinlab.saved_show_viewport, obj.skinlab.saved_show_render = mod.show_viewport, mod.show_render
    skins.catch_up_renames(obj)  # Blender's modifier comes back: its groups must name the bones as they are now
    output.restore(obj)
    if mod is not None and output.from_library(obj, mod):
        output.put_to_sleep(obj, mod)  # the override cannot delete its library's modifier: it goes off
    else:
        output.remove_modifier(obj)
    if obj.mode != 'EDIT' and not output.needs_helper(obj):
        output.remove_attribute(obj.data)
        stack.remove_maps(obj.data)
    from .compare import live  # the live difference view goes with the skinning it compares
    live.forget(obj)
    skins.drop(obj)
    batch.changed()
    obj.skinlab.armature = None
    for scene in obj.users_scene:  # the scene's last Skinlab object gives Lock Interface back as Add found it
        if scene.skinlab_lock_interface_was >= 0 and not driver.skinned_objects(scene):
            scene.render.use_lock_interface = bool(scene.skinlab_lock_interface_was)
            scene.skinlab_lock_interface_was = -1
    return had


def rebind(obj):
    """Read obj's weights and rest positions again and deform; raises SkinlabError with the reason if it fails."""
    obj = _mesh_object(obj)
    if output.find_modifier(obj) is None:
        raise SkinlabError("'%s' has no Skinlab modifier: nothing to rebind" % obj.name)
    skins.drop(obj)
    driver.update(obj, bpy.context.evaluated_depsgraph_get(), force=True)
    st = skins.get(obj).status
    if st.error:
        raise SkinlabError(st.text)


def deform(obj, depsgraph=None, method=None):
    """The skinned positions of obj for the current frame: array('f') of 3N mesh-local coordinates. Changes nothing
    in the scene. method: 'LBS', 'DQS', 'BLEND' or 'COR' (default: obj.skinlab.method).

    Where the skinning's input is what modifiers before it leave (or a Multi Modifier mixes with another Armature
    modifier's result), only Blender's evaluation has that input: it is read from the evaluated mesh, where
    Skinlab's modifier keeps it, and before Skinlab's modifier has run this raises SkinlabError saying so."""
    obj = _mesh_object(obj)
    method = _method(method or obj.skinlab.method)
    if depsgraph is None:
        depsgraph = bpy.context.evaluated_depsgraph_get()
    skin = skins.get(obj)
    arm = skins.armature_of(obj)
    arm_mod = output.stood_in_modifier(obj) or inputs.armature_modifier_for(obj, arm)
    skin.plan = stack.plan(obj, arm, output.find_modifier(obj), arm_mod)
    skin.depsgraph = depsgraph  # where an AFFINE plan's deform reads what came into Skinlab's modifier
    return skin.deform_frame(obj, method, skin.pose(obj, arm, depsgraph), depsgraph)


def status(obj):
    """What Skinlab knows about obj in this session: a dict (status, error, vertices, bones, influences,
    last_deform_ms, deform_count, bind_count, active, cor_count, cor_ms)."""
    obj = _mesh_object(obj)
    active = output.find_modifier(obj) is not None
    if active and obj.skinlab.handed_over:
        active = driver.take_back_early(obj)
        if not active:
            return {"status": "Handed over to Blender's Armature modifier until the next update",
                    "error": False, "vertices": 0, "bones": 0, "influences": 0, "last_deform_ms": 0.0,
                    "deform_count": 0, "bind_count": 0, "active": False}
    skin = skins.peek(obj)
    if skin is None:
        return {"status": "Not bound yet", "error": False, "vertices": 0, "bones": 0, "influences": 0,
                "last_deform_ms": 0.0, "deform_count": 0, "bind_count": 0, "active": active}
    st = skin.status
    return {"status": st.text, "error": st.error, "vertices": st.vertices, "bones": st.bones,
            "influences": st.influences, "last_deform_ms": st.last_ms, "deform_count": st.deform_count,
            "bind_count": st.bind_count, "active": active, "cor_count": skin.cor.count, "cor_ms": skin.cor.ms}
