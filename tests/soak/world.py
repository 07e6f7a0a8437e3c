"""The soak tester's view of the Blender session: the pairs and rigs in the scene, the add-on under test, and the
small Blender calls whose spelling differs between 3.4, 4.3 and 5.2. Needs bpy.

A pair is two mesh objects made from one mesh: the "skin" side, which Skinlab may deform, and its "twin", which keeps
Blender's own Armature modifier. They carry their pair id and side as custom properties (soak_pair, soak_side), so
the tester finds them again after undo, save and reload, duplication and a library override. A rig carries soak_rig.
"""
import os
import sys

import bpy

VERSION = bpy.app.version
HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
BUILD = os.path.join(REPO, "build")
ADDON = "skinlab"


# ---------------------------------------------------------------------------------------------- the add-on under test

def addon():
    """The skinlab module (enabled from build/, as tests/blender/common.py does), or None while it is disabled."""
    import addon_utils
    if ADDON not in bpy.context.preferences.addons:
        return None
    mod = sys.modules.get(ADDON)
    if mod is None:
        mod = addon_utils.enable(ADDON, default_set=True, handle_error=None)
    return mod


def enable_addon():
    import addon_utils
    if BUILD not in sys.path:
        sys.path.insert(0, BUILD)
    if ADDON in bpy.context.preferences.addons and sys.modules.get(ADDON) is not None:
        return sys.modules[ADDON]
    mod = addon_utils.enable(ADDON, default_set=True, handle_error=None)
    if mod is None:
        raise RuntimeError("could not enable the skinlab add-on from %s (run ./build.sh)" % BUILD)
    return mod


def disable_addon():
    import addon_utils
    addon_utils.disable(ADDON, default_set=True, handle_error=None)


def claims():
    """What the code under test says it supports (skinlab.SUPPORTS), plus SOAK_CLAIMS (words joined by commas, to
    try the switch by hand); a refusal of a claimed setup is a failure. Empty when it claims nothing."""
    mod = addon()
    out = set(getattr(mod, "SUPPORTS", ()) or ()) if mod is not None else set()
    for w in os.environ.get("SOAK_CLAIMS", "").split(","):
        w = w.strip()
        if w.startswith("-"):
            out.discard(w[1:])
        elif w:
            out.add(w.lstrip("+"))
    return frozenset(out)


def preferences():
    mod = addon()
    if mod is None:
        return None
    a = bpy.context.preferences.addons.get(ADDON)
    return a.preferences if a is not None else None


def skinlab_active(obj):
    """True if Skinlab says it deforms obj (its modifier is there)."""
    mod = addon()
    if mod is None:
        return skinlab_modifier(obj) is not None
    return bool(mod.status(obj).get("active"))


def skinlab_modifier(obj):
    """Skinlab's modifier on obj: the add-on's own answer where it gives one (skinlab.skin.output.find_modifier,
    what its tests use), else a Geometry Nodes modifier whose node group carries Skinlab's mark."""
    mod = addon()
    find = getattr(getattr(getattr(mod, "skin", None), "output", None), "find_modifier", None)
    if find is None:
        find = getattr(getattr(mod, "apply", None), "find_modifier", None)  # the session's base code
    if find is not None:
        try:
            return find(obj)
        except Exception:
            pass
    for m in obj.modifiers:
        if m.type == 'NODES' and m.node_group is not None and m.node_group.get("skinlab_node_group") == 1:
            return m
    m = obj.modifiers.get("Skinlab")
    return m if m is not None and m.type == 'NODES' else None


# ------------------------------------------------------------------------------------------------ pairs and rigs

def scene_objects():
    return [o for o in bpy.context.scene.objects if o.library is None]


def pairs():
    """{pair id: [skin object or None, twin object or None]} over the scene's local (or overridden) objects."""
    out = {}
    for o in scene_objects():
        pid = o.get("soak_pair")
        side = o.get("soak_side")
        if o.type != 'MESH' or pid is None or side not in ("skin", "twin"):
            continue
        slot = out.setdefault(int(pid), [None, None])
        slot[0 if side == "skin" else 1] = o
    return out


def pair(pid):
    return pairs().get(pid, [None, None])


def full_pairs():
    """Pairs with both sides there, as {id: (skin, twin)}."""
    return {k: (s, t) for k, (s, t) in pairs().items() if s is not None and t is not None}


def rigs():
    out = {}
    for o in scene_objects():
        if o.type == 'ARMATURE' and o.get("soak_rig") is not None:
            out[int(o["soak_rig"])] = o
    return out


def rig(rid):
    return rigs().get(rid)


def rig_of(obj):
    """The pair's rig id (soak_rig on the mesh objects)."""
    r = obj.get("soak_rig")
    return int(r) if r is not None else None


def armature_modifier(obj):
    """The first Armature modifier: on the skin side, the one Skinlab stands in for."""
    for m in obj.modifiers:
        if m.type == 'ARMATURE':
            return m
    return None


def logical_stack(obj):
    """Modifier names without Skinlab's own: the stack as the twin has it."""
    sk = skinlab_modifier(obj)
    return [m.name for m in obj.modifiers if m != sk]


def editable(idb):
    """A local datablock (not linked from a library, not an override): its data can be edited."""
    return idb is not None and idb.library is None and getattr(idb, "override_library", None) is None


def mesh_editable(obj):
    return obj.library is None and obj.data is not None and obj.data.library is None


def is_override(obj):
    return getattr(obj, "override_library", None) is not None


# --------------------------------------------------------------------------------------------- calling Blender

def update():
    """What the UI does after every change: evaluate the depsgraph (which runs the update handlers)."""
    bpy.context.view_layer.update()


def select_only(objs, active=None):
    vl = bpy.context.view_layer
    for o in vl.objects:
        if o.select_get():
            o.select_set(False)
    for o in objs:
        o.select_set(True)
    vl.objects.active = active if active is not None else (objs[0] if objs else None)


def override(obj, objs=None):
    """A context for an operator on obj (active and the only one selected)."""
    objs = [obj] if objs is None else objs
    select_only(objs, obj)
    return bpy.context.temp_override(object=obj, active_object=obj, selected_objects=objs,
                                     selected_editable_objects=objs)


def mode_set(obj, mode):
    with override(obj):
        bpy.ops.object.mode_set(mode=mode)


def to_object_mode():
    """Leave any mode the last step left behind."""
    for o in bpy.context.scene.objects:
        if o.mode != 'OBJECT' and o.library is None:
            try:
                mode_set(o, 'OBJECT')
            except RuntimeError:
                pass


def move_modifier(obj, name, index):
    mods = obj.modifiers
    names = [m.name for m in mods]
    cur = names.index(name)
    if cur == index:
        return
    if hasattr(mods, "move"):  # 4.0+
        mods.move(cur, index)
    else:
        with override(obj):
            bpy.ops.object.modifier_move_to_index(modifier=name, index=index)


def order_modifiers(obj, names):
    """Reorder obj's modifiers to names (a permutation of their names)."""
    for i, n in enumerate(names):
        move_modifier(obj, n, i)


def apply_modifier(obj, name):
    with override(obj):
        bpy.ops.object.modifier_apply(modifier=name)
