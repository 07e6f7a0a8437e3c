"""One copy of the character per compared method, and the deformed positions of each copy.

Column keys (the --methods values):
    lbs, dqs        Skinlab's LBS / DQS (the "Skinlab" modifier) when the built add-on loads; otherwise Blender's
                    Armature modifier with Preserve Volume off / on, and the label says so
    armature        Blender's Armature modifier, Preserve Volume on (Blender's own DQS): the reference column
    armature-lbs    Blender's Armature modifier, Preserve Volume off
    blend, cor      Skinlab's BLEND (a per-vertex LBS/DQS mix: the mesh's obj.skinlab.blend_group, else its
                    blend_factor, 0.5 by default) and COR (Optimized Centers of Rotation); Skinlab only
"""
import os
import sys
from array import array

import bpy

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
KEYS = ('lbs', 'dqs', 'armature', 'armature-lbs', 'blend', 'cor')
SKINLAB_ONLY = {'blend': ('BLEND', 'Skinlab Blend'), 'cor': ('COR', 'Skinlab COR')}


class Column:
    def __init__(self, key, label, backend, method):
        self.key = key            # the --methods value
        self.label = label        # what the image says
        self.backend = backend    # 'skinlab' or 'armature'
        self.method = method      # 'LBS', 'DQS', 'BLEND' or 'COR'
        self.objects = []         # this column's mesh copies
        self.collection = None


_skinlab = None


def load_skinlab(required=False):
    """The enabled skinlab module from build/skinlab, or None (with the reason printed) when it cannot load."""
    global _skinlab
    if _skinlab is not None and 'skinlab' in bpy.context.preferences.addons:
        return _skinlab
    _skinlab = None  # never loaded, or a factory reset disabled it: enable again
    import addon_utils
    build = os.path.join(REPO, 'build')
    reason = None
    if not os.path.isfile(os.path.join(build, 'skinlab', '__init__.py')):
        reason = 'build/skinlab is missing (run ./build.sh)'
    else:
        if build not in sys.path:
            sys.path.insert(0, build)
        try:
            mod = addon_utils.enable('skinlab', default_set=True, handle_error=None)
        except Exception as e:  # an add-on that fails to register must not end the render
            mod, reason = None, 'enabling it failed: %s' % e
        if mod is not None and not all(hasattr(mod, f) for f in ('add', 'remove', 'deform')):
            mod, reason = None, 'it has no add/remove/deform API yet'
        elif mod is None and reason is None:
            reason = 'addon_utils.enable returned nothing'
        _skinlab = mod
    if _skinlab is None:
        msg = 'skinlab add-on not used: %s' % reason
        if required:
            raise RuntimeError(msg)
        print('note: %s; LBS/DQS columns use Blender\'s Armature modifier' % msg)
    return _skinlab


def columns_for(keys, backend='auto'):
    """Column descriptions for method keys; backend 'auto' uses Skinlab when it loads, 'armature' never does."""
    sk = None
    if backend in ('auto', 'skinlab') and any(k in ('lbs', 'dqs') for k in keys):
        sk = load_skinlab(required=(backend == 'skinlab'))
    if any(k in SKINLAB_ONLY for k in keys):
        if backend == 'armature':
            raise ValueError('methods %s need Skinlab, not --backend armature' % ', '.join(
                k for k in keys if k in SKINLAB_ONLY))
        sk = load_skinlab(required=True)
    cols = []
    for k in keys:
        if k not in KEYS:
            raise ValueError('unknown method %r (choose from %s)' % (k, ', '.join(KEYS)))
        if k in SKINLAB_ONLY:
            m, label = SKINLAB_ONLY[k]
            cols.append(Column(k, label, 'skinlab', m))
        elif k in ('lbs', 'dqs'):
            m = k.upper()
            if sk is not None:
                cols.append(Column(k, 'Skinlab ' + m, 'skinlab', m))
            else:
                cols.append(Column(k, m + ' (Blender Armature)', 'armature', m))
        elif k == 'armature':
            cols.append(Column(k, 'Blender Preserve Volume', 'armature', 'DQS'))
        else:
            cols.append(Column(k, 'Blender Armature', 'armature', 'LBS'))
    return cols


def armature_modifier(obj):
    for m in obj.modifiers:
        if m.type == 'ARMATURE':
            return m
    return None


def make_column(col, meshes, arm, scene):
    """Copy `meshes` (full mesh copies: the Skinlab attribute lives on the mesh) into a collection for `col`."""
    col.collection = bpy.data.collections.new('Skinlab column ' + col.key)
    scene.collection.children.link(col.collection)
    for src in meshes:
        ob = src.copy()
        ob.data = src.data.copy()
        ob.name = '%s [%s]' % (src.name, col.key)
        col.collection.objects.link(ob)
        mod = armature_modifier(ob)
        if mod is None:
            mod = ob.modifiers.new('Armature', 'ARMATURE')
            mod.object = arm
        if col.backend == 'skinlab':
            load_skinlab(required=True).add(ob, method=col.method, armature=arm)
        else:
            sk = _skinlab if _skinlab is not None and 'skinlab' in bpy.context.preferences.addons else None
            if sk is not None and any(m.type == 'NODES' and m.name == 'Skinlab' for m in ob.modifiers):
                sk.remove(ob)  # the input already used Skinlab: give this column the Armature modifier back
            mod = armature_modifier(ob)
            mod.object = mod.object or arm
            mod.use_deform_preserve_volume = (col.method == 'DQS')
            mod.show_viewport = mod.show_render = True
        col.objects.append(ob)
    return col


def local_positions(ob, col, depsgraph=None, method=None):
    """Deformed mesh-local coordinates of one column copy (3N floats) as the column's backend computes them.

    method overrides the column's ('LBS'/'DQS'), e.g. for a heat map; with the armature backend that flips
    the copy's Preserve Volume for the evaluation and back.
    """
    method = method or col.method
    depsgraph = depsgraph or bpy.context.evaluated_depsgraph_get()
    if col.backend == 'skinlab':
        return load_skinlab(required=True).deform(ob, depsgraph=depsgraph, method=method)
    mod = armature_modifier(ob)
    old = mod.use_deform_preserve_volume
    mod.use_deform_preserve_volume = (method == 'DQS')
    try:
        if old != mod.use_deform_preserve_volume:
            bpy.context.view_layer.update()
        depsgraph = bpy.context.evaluated_depsgraph_get()
        ev = ob.evaluated_get(depsgraph)
        me = ev.to_mesh()
        try:
            buf = array('f', bytes(4 * 3 * len(me.vertices)))
            me.vertices.foreach_get('co', buf)
        finally:
            ev.to_mesh_clear()
    finally:
        if old != mod.use_deform_preserve_volume:
            mod.use_deform_preserve_volume = old
            bpy.context.view_layer.update()
    return buf


def rest_positions(ob):
    buf = array('f', bytes(4 * 3 * len(ob.data.vertices)))
    ob.data.vertices.foreach_get('co', buf)
    return buf


def to_world(ob, co):
    m = ob.matrix_world
    out = []
    for i in range(0, len(co), 3):
        v = m @ _vec(co[i], co[i + 1], co[i + 2])
        out.append((v.x, v.y, v.z))
    return out


def _vec(x, y, z):
    from mathutils import Vector
    return Vector((x, y, z))
