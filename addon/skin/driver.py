# SPDX-License-Identifier: GPL-3.0-or-later
"""The frame driver: every skinned object of the scene is deformed again when the pose, the frame or the objects
change.

- depsgraph_update_post: viewport posing, moving objects, the method changing, weight painting.
- frame_change_post: scrubbing, playback and `blender -b -a` renders (there the depsgraph is the render one, so the
  pose is read from the evaluated armature).
- undo_post / redo_post: the attribute in the undo step may predate the pose: re-check weights and re-deform; an
  undo step written while the add-on was off is taken back from Blender's modifier.
- load_post: a new file: forget every bind, take back what the save handed over, deform every skinned object.
- save_pre / save_post: a file is written with Blender's own Armature modifier showing the pose (hand_over in
  output.py), so that it opens animated where the add-on is not installed; the add-on takes it back after the
  write and when it opens such a file.

Frame changes and pose edits go through batch.frame: one pose read an armature and one library call for every skin
that can take it (batch.py); the others, and every skin the first time or after a change, through update().

Our own attribute write from a handler tags the mesh inside Blender's update, and Blender evaluates it in a second
pass of that update that calls no handler (checked on 3.4.1, 4.3.2 and 5.2.2), so it never comes back as a change
and there is no loop; a re-entry guard covers the rest. A write from elsewhere (Add, Rebind, undo, a file opened)
comes back at the next update, which is checked like an edit. Any geometry update of the mesh in Object Mode (a
script moving vertices or shape-key points, a shape-key setting) makes the skin read its rest positions again, one
bulk read, with no read at all on the frames in between.

Weights set by a script (`vertex_groups[...].add` / `.remove` in Object Mode) tag the mesh the same way, so such an
update also reads the weights back and the skin binds again only if they differ from its bind's (_check_weights,
Skin._weights_differ): vertex by vertex, or for a big mesh with few groups in bulk (groups.prefetch: one Geometry
Nodes evaluation for every such object, then one more with their modifiers back, before the skins update). The
bulk read costs a pass a group and an evaluation, so for most meshes (dozens of groups) the loop is cheaper.
Where the update cannot be told from another one that Blender lists the same way, a shape-key value changing with
it (animated keys list the mesh on every frame) or a render, nothing is read and the skin's status says its
weights are not checked since then, until the next update that can be checked.
"""
import bpy
from bpy.app.handlers import persistent

from . import batch, groups, inputs, output, skins

_busy = False


def update(obj, depsgraph, force=False, written=None):
    """Deform obj (an original mesh object) for depsgraph's frame and write the result; True if it wrote. Never
    raises for bad input: the reason goes to the object's status (Skin.update)."""
    if output.find_modifier(obj) is None:
        return False
    return skins.get(obj).update(obj, depsgraph, force, written)


def skinned_objects(scene):
    """The scene's mesh objects that have a Skinlab modifier."""
    return [o for o in scene.objects if o.type == 'MESH' and output.find_modifier(o) is not None]


def update_scene(scene, depsgraph, force=False):
    written = set()
    for obj in skinned_objects(scene):
        update(obj, depsgraph, force, written)


def _updated_keys(depsgraph):
    """Keys of the original IDs this update touched, and the subset whose geometry changed."""
    ids, geometry = set(), set()
    for u in depsgraph.updates:
        idb = u.id
        orig = getattr(idb, "original", idb)
        if orig is None:
            continue
        k = (type(orig).__name__, getattr(orig, "name_full", orig.name))
        ids.add(k)
        if u.is_updated_geometry:
            geometry.add(k)
    return ids, geometry


def _key(idb):
    return (type(idb).__name__, getattr(idb, "name_full", idb.name))


def _edited(obj, skin, depsgraph, checks):
    """obj's mesh changed in Object Mode, not by our own write: its rest is read again, and its weights too
    (appended to checks) unless the update may be its shape keys' alone, which no read can tell apart."""
    skin.invalidate(skins.REST)
    if skins.is_render(depsgraph):
        skin.unchecked = "a change during a render"
    elif skin.keys_moved(obj, depsgraph):
        skin.unchecked = "a shape-key change on frame %d" % bpy.context.scene.frame_current
    elif skin.inputs is not None:
        checks.append(obj)


# Where the bulk read (a pass a group, plus an evaluation) is cheaper than the loop over the vertices (about 1-2 us
# a vertex): BLENDER-NOTES.md, 8 groups on 1M vertices, and bench/run.sh weights.
BULK_MIN_VERTICES = 100000
BULK_MAX_GROUPS = 16


def _check_weights(objs):
    """Mark the skins of objs to compare their weights in their update (Skin._weights_differ). Big meshes with
    few groups are read in bulk first: one evaluation with a reading modifier for all of them, then one with their
    stacks as they were, so that the frame's update below reads the scene as it is and the read's own changes are
    not taken for an edit. Runs inside a handler, with our handlers held off (_busy)."""
    jobs = []
    for obj in objs:
        skin = skins.get(obj)
        skin.invalidate(skins.GROUPS)
        names = skin.inputs.bone_names
        gmap = skins.inputs.group_bone_map(obj, names)
        # Only a bind made from a bulk read (group order) is checked by one: a bind made in each vertex's own order
        # follows that order (Blender's DQS sign rule), which only the loop reads.
        if (not skin.inputs.ordered and len(obj.data.vertices) >= BULK_MIN_VERTICES
                and sum(1 for b in gmap if b >= 0) <= BULK_MAX_GROUPS):
            jobs.append((obj, gmap, len(names)))
    if not jobs:
        return
    try:
        if groups.prefetch(jobs):
            bpy.context.view_layer.update()
    except (RuntimeError, ReferenceError):  # Blender refused the read: the update reads them vertex by vertex
        groups.clear()


def _restore_orphans(scene, ids):
    """A Skinlab modifier gone by hand (not with Remove): deleted, give the Armature modifier back, as remove() does;
    applied (Ctrl+A: the mesh now holds the skinned positions), leave the object as applying the Armature modifier
    would, that modifier gone too."""
    for kind, name in ids:
        if kind != 'Object':
            continue
        obj = scene.objects.get(name)
        if (obj is not None and obj.type == 'MESH' and obj.skinlab.armature_modifier
                and output.find_modifier(obj) is None):
            skin = skins.peek(obj)
            if output.was_applied(obj, skin.inputs.rest if skin is not None and skin.inputs is not None else None):
                output.forget_stand_in(obj)
            else:
                skins.catch_up_renames(obj)
                output.restore(obj)
            skins.drop(obj)


@persistent
def on_depsgraph_update(scene, depsgraph=None):
    global _busy
    if _busy:
        return
    _busy = True
    try:
        if depsgraph is None:
            depsgraph = bpy.context.evaluated_depsgraph_get()
        if _pending:
            _busy = False
            _take_on_pending()
            _busy = True
        ids, geometry = _updated_keys(depsgraph)
        if not ids:
            return
        _restore_orphans(scene, ids)
        batch.changed()  # a skin may have come or gone
        touched_keys = set()
        checks = []
        for obj in skinned_objects(scene):
            arm = obj.skinlab.armature
            touched = _key(obj) in ids or _key(obj.data) in ids
            if arm is not None:
                touched = touched or _key(arm) in ids or (arm.data is not None and _key(arm.data) in ids)
            if not touched:
                continue
            if arm is not None and arm.data is not None and _key(arm.data) in ids:
                skins.get(obj).invalidate(skins.ARMATURE)  # the armature was edited: its rest may differ
            k = skins.key_of(obj)
            if _key(obj.data) in geometry:
                skin = skins.get(obj)
                if obj.mode == 'WEIGHT_PAINT':
                    skin.invalidate(skins.WEIGHTS)  # a brush stroke: re-read the weights
                elif obj.mode == 'OBJECT':
                    _edited(obj, skin, depsgraph, checks)  # a script, a tool or a shape-key setting
            elif obj.mode == 'OBJECT' and skins.peek(obj) is not None and skins.peek(obj).unchecked:
                if not skins.peek(obj).keys_moved(obj, depsgraph) and skins.peek(obj).inputs is not None:
                    checks.append(obj)  # the first update since one that could not be checked: check now
                    batch.forget(k)  # through Skin.update, which compares
            # A pose edit updates the armature's data too: the batch checks the rest itself (batch._pose). Anything
            # that touched the object or its mesh (a vertex group renamed, a modifier changed, our own write seen
            # again) takes the skin through the full update once.
            if _key(obj) in ids or _key(obj.data) in ids:
                batch.forget(k)
            touched_keys.add(k)
        if touched_keys:
            if checks:
                _check_weights(checks)
            skins.limit_threads(depsgraph)
            try:
                batch.frame(scene, depsgraph, only=touched_keys)
            finally:
                groups.clear()  # a read no skin took must not serve a later bind
    finally:
        _busy = False


@persistent
def on_frame_change(scene, depsgraph=None):
    global _busy
    if _busy:
        return
    _busy = True
    try:
        if depsgraph is None:
            depsgraph = bpy.context.evaluated_depsgraph_get()
        if _pending:
            _busy = False
            _take_on_pending()
            _busy = True
        # A mesh this frame evaluated as changed was edited since the last frame (a script, then frame_set), or
        # written by Add, Rebind or undo since (checked the same way).
        _, geometry = _updated_keys(depsgraph)
        checks = []
        # Only a mesh's geometry update can be an edit; the skinned objects come from the batch's list (kept until
        # something adds or removes a skin), not from a walk over the scene's objects and modifiers.
        meshes = any(k[0] == 'Mesh' for k in geometry)
        for obj in batch.skinned(scene) if meshes else ():
            try:
                if _key(obj.data) not in geometry or obj.mode != 'OBJECT':
                    continue
            except ReferenceError:  # removed since the list was made (the batch lists again)
                continue
            _edited(obj, skins.get(obj), depsgraph, checks)
            batch.forget(skins.key_of(obj))
        if checks:
            _check_weights(checks)
        skins.limit_threads(depsgraph)
        try:
            batch.frame(scene, depsgraph)  # every skin of the scene, one library call (batch.py)
        finally:
            groups.clear()
    finally:
        _busy = False


@persistent
def on_undo(scene, *args):
    global _busy
    skins.invalidate_all()
    batch.reset()
    if _busy:
        return
    _busy = True
    try:
        # An undo step written while the add-on was off (or by a save) holds objects handed over to Blender's
        # modifier: with the add-on on, Skinlab takes them back, as after enabling it.
        take_back_all()
        batch.frame(bpy.context.scene, bpy.context.evaluated_depsgraph_get(), force=True)
    except Exception as ex:  # never let a handler traceback escape into Blender's undo
        print("Skinlab: after undo:", ex)
    finally:
        _busy = False


@persistent
def on_load(*args):
    """A file opened: forget every skin, take back what a save handed over to Blender's Armature modifier, and
    deform every skinned object at once, so that what shows and what the panel says are true from the start."""
    batch.reset()
    skins.clear()
    _refresh_when_enabled()


@persistent
def on_save_pre(*args):
    """The file written must show the pose where the add-on is not installed: hand every skinned object over to
    Blender's own Armature modifier for the write (on_save_post takes it back)."""
    for obj in bpy.data.objects:
        if obj.type == 'MESH' and obj.library is None:
            try:
                skins.catch_up_renames(obj)  # the file's Armature modifier reads the groups by the bones' names
                output.hand_over(obj)
            except (RuntimeError, ReferenceError, AttributeError) as ex:
                print("Skinlab: before saving, '%s': %s" % (obj.name, ex))


@persistent
def on_save_post(*args):
    take_back_all()


def take_back_all():
    """Skinlab's modifiers on again where a save handed them over (or the add-on, when it was disabled). An object
    whose result needs a helper it has not got yet (a library override skinned in its library, or hidden until
    now) gets one at its next update, which follows at once after a load, an enable or an undo: left handed over,
    it showed Blender's modifier under a panel saying Skinlab, and a later undo took it back with the eye it had
    at the save."""
    for obj in bpy.data.objects:
        if obj.type == 'MESH' and obj.library is None and obj.skinlab.handed_over:
            try:
                output.take_back(obj)
            except (RuntimeError, ReferenceError, AttributeError) as ex:
                print("Skinlab: taking back '%s': %s" % (obj.name, ex))


def refresh_all():
    """Deform every skinned object of every scene now (after a load, or when the add-on is enabled)."""
    global _busy
    if _busy:
        return
    _busy = True
    try:
        _prefetch_all()
        depsgraph = bpy.context.evaluated_depsgraph_get()
        for scene in bpy.data.scenes:
            update_scene(scene, depsgraph if scene == bpy.context.scene else scene.view_layers[0].depsgraph,
                         force=True)
    except (RuntimeError, ReferenceError, AttributeError, IndexError) as ex:
        print("Skinlab: refresh:", ex)
    finally:
        groups.clear()  # what no bind took must not serve a later one
        _busy = False


def _prefetch_all():
    """Every skinned object's vertex groups read in bulk (groups.py: one evaluation for all), so that the binds
    of a file just opened, or of an add-on just enabled, do not read them vertex by vertex."""
    jobs, seen = [], set()
    for scene in bpy.data.scenes:
        for obj in skinned_objects(scene):
            arm = obj.skinlab.armature
            if obj.name_full in seen or arm is None or arm.type != 'ARMATURE':
                continue
            seen.add(obj.name_full)
            names = inputs.deform_bone_names(arm)
            if names:
                jobs.append((obj, inputs.group_bone_map(obj, names), len(names)))
    if jobs:
        groups.prefetch(jobs)


_pending = False  # the add-on was enabled and has not taken on the session's skinned objects yet


def _refresh_when_enabled():
    global _pending
    _pending = False
    take_back_all()
    refresh_all()
    return None  # once


def enabled():
    """The add-on was enabled (every module registered) in a session that may hold skinned objects, or a file
    handed over to Blender's modifier: take them on at the first chance. Registration itself runs with Blender's
    data out of reach, so a timer does it in the interface, and in a background session the first frame change or
    depsgraph update does."""
    global _pending
    _pending = True
    bpy.app.timers.register(_refresh_when_enabled, first_interval=0.0)


def take_back_early(obj):
    """obj is still handed over to Blender's Armature modifier while the add-on is on (it was enabled with
    Blender's data out of reach: addon_utils.enable registers so, from a script too, and in a background session
    no timer runs before the script goes on). Where the data can be written (a script asking skinlab.status), take
    obj back now, so that what status says and the eye the user sets next are Skinlab's modifier's; the full
    take-on still follows at the next update. Returns True if obj is Skinlab's now."""
    if not obj.skinlab.handed_over:
        return True
    if not _pending:
        return False
    try:
        return output.take_back(obj)
    except (AttributeError, RuntimeError):  # a panel's draw: no writes there; the update takes it back
        return False


def _take_on_pending():
    if _pending:
        _refresh_when_enabled()


_HANDLERS = (
    ("depsgraph_update_post", on_depsgraph_update),
    ("frame_change_post", on_frame_change),
    ("undo_post", on_undo),
    ("redo_post", on_undo),
    ("load_post", on_load),
    ("save_pre", on_save_pre),
    ("save_post", on_save_post),
)


def _remove_ours(handler_list, fn):
    # Also drop copies left by an earlier load of this module (a reload makes new function objects).
    for h in list(handler_list):
        if h is fn or (getattr(h, "__name__", "") == fn.__name__ and getattr(h, "__module__", "") == fn.__module__):
            handler_list.remove(h)


def register():
    for name, fn in _HANDLERS:
        lst = getattr(bpy.app.handlers, name)
        _remove_ours(lst, fn)
        lst.append(fn)



def unregister():
    if bpy.app.timers.is_registered(_refresh_when_enabled):
        bpy.app.timers.unregister(_refresh_when_enabled)
    for name, fn in _HANDLERS:
        _remove_ours(getattr(bpy.app.handlers, name), fn)
    # Disabled: nothing will update Skinlab's modifiers any more, so Blender's own skinning takes over, animated
    # (enabling the add-on again takes it back).
    try:
        for obj in bpy.data.objects:
            if obj.type == 'MESH' and obj.library is None:
                skins.catch_up_renames(obj)
                output.hand_over(obj)
    except (AttributeError, RuntimeError, ReferenceError) as ex:
        print("Skinlab: handing over to Blender's Armature modifier:", ex)
    batch.reset()
    skins.clear()
