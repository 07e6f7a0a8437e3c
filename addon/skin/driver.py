# SPDX-License-Identifier: GPL-3.0-or-later
"""The frame driver: every skinned object of the scene is deformed again when the pose, the frame or the objects
change.

- depsgraph_update_post: viewport posing, moving objects, the method changing, weight painting.
- frame_change_post: scrubbing, playback and `blender -b -a` renders (there the depsgraph is the render one, so the
  pose is read from the evaluated armature).
- undo_post / redo_post: the attribute in the undo step may predate the pose: re-check weights and re-deform.
- load_post: a new file: forget every bind; they are rebuilt lazily on the next update.

Frame changes and pose edits go through batch.frame: one pose read an armature and one library call for every skin
that can take it (batch.py); the others, and every skin the first time or after a change, through update().

Our own attribute write triggers one more depsgraph update; it finds the same bone matrices as last time and stops
there, so there is no loop. A re-entry guard covers the rest.
"""
import bpy
from bpy.app.handlers import persistent

from . import batch, output, skins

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


def _restore_orphans(scene, ids):
    """A Skinlab modifier deleted by hand (not with Remove): give the Armature modifier back, as remove() does."""
    for kind, name in ids:
        if kind != 'Object':
            continue
        obj = scene.objects.get(name)
        if (obj is not None and obj.type == 'MESH' and obj.skinlab.armature_modifier
                and output.find_modifier(obj) is None):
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
        ids, geometry = _updated_keys(depsgraph)
        if not ids:
            return
        _restore_orphans(scene, ids)
        batch.changed()  # a skin may have come or gone
        touched_keys = set()
        for obj in skinned_objects(scene):
            arm = obj.skinlab.armature
            touched = _key(obj) in ids or _key(obj.data) in ids
            if arm is not None:
                touched = touched or _key(arm) in ids or (arm.data is not None and _key(arm.data) in ids)
            if not touched:
                continue
            if arm is not None and arm.data is not None and _key(arm.data) in ids:
                skins.get(obj).invalidate(skins.ARMATURE)  # the armature was edited: its rest may differ
            if obj.mode == 'WEIGHT_PAINT' and _key(obj.data) in geometry:
                skins.get(obj).invalidate(skins.WEIGHTS)  # a brush stroke: re-read the weights
            k = skins.key_of(obj)
            # A pose edit updates the armature's data too: the batch checks the rest itself (batch._pose). Anything
            # that touched the object or its mesh (a vertex group renamed, a modifier changed, our own write seen
            # again) takes the skin through the full update once.
            if _key(obj) in ids or _key(obj.data) in ids:
                batch.forget(k)
            touched_keys.add(k)
        if touched_keys:
            batch.frame(scene, depsgraph, only=touched_keys)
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
        batch.frame(scene, depsgraph)  # every skin of the scene, one library call (batch.py)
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
        batch.frame(bpy.context.scene, bpy.context.evaluated_depsgraph_get(), force=True)
    except Exception as ex:  # never let a handler traceback escape into Blender's undo
        print("Skinlab: after undo:", ex)
    finally:
        _busy = False


@persistent
def on_load(*args):
    batch.reset()
    skins.clear()


_HANDLERS = (
    ("depsgraph_update_post", on_depsgraph_update),
    ("frame_change_post", on_frame_change),
    ("undo_post", on_undo),
    ("redo_post", on_undo),
    ("load_post", on_load),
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
    for name, fn in _HANDLERS:
        _remove_ours(getattr(bpy.app.handlers, name), fn)
    batch.reset()
    skins.clear()
