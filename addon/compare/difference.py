# SPDX-License-Identifier: GPL-3.0-or-later
"""The difference between two skinning results as a colour on the mesh, computed by Geometry Nodes.

A "Skinlab Difference" modifier goes after whatever shows method A (Skinlab's modifier, or Blender's Armature
modifier). The positions of method B are written into the POINT FLOAT_VECTOR attribute "skinlab_compare_position"
(mesh-local); the node group measures |A - B| per point in world units (times the object's scale), stores it as
the FLOAT attribute "skinlab_difference" and maps it through the heat colours (colormap.STOPS, 0 at the first
stop, the modifier's Scale and above at the last) into the colour attribute "skinlab_heat", which Workbench shows
in its Attribute colour mode and EEVEE and Cycles read through an Attribute node. No per-vertex Python: one
foreach_set of B's positions a frame, the rest is Blender's own evaluation.
Used by the comparison renderer's heat column and by the live difference view.
"""
import bpy

from . import colormap, compat

GROUP = "Skinlab Difference"
MODIFIER = "Skinlab Difference"
COMPARE_ATTR = "skinlab_compare_position"
DISTANCE_ATTR = "skinlab_difference"
HEAT_ATTR = "skinlab_heat"
_MARK = "skinlab_difference_group"
_VERSION = 1  # bump when the node layout changes: older groups are rebuilt


def _valid(ng):
    return ng is not None and ng.bl_idname == 'GeometryNodeTree' and ng.get(_MARK) == _VERSION


def node_group():
    """The node group (made once a file): Geometry, Scale (world units shown red), Object Scale -> Geometry."""
    for ng in bpy.data.node_groups:
        if _valid(ng) and ng.library is None:
            return ng
    ng = bpy.data.node_groups.new(GROUP, 'GeometryNodeTree')
    ng[_MARK] = _VERSION
    compat.new_socket(ng, "Geometry", 'INPUT', 'NodeSocketGeometry')
    compat.new_socket(ng, "Scale", 'INPUT', 'NodeSocketFloat')
    compat.new_socket(ng, "Object Scale", 'INPUT', 'NodeSocketVector')
    compat.new_socket(ng, "Geometry", 'OUTPUT', 'NodeSocketGeometry')
    if hasattr(ng, "is_modifier"):
        ng.is_modifier = True
    n, link = ng.nodes, ng.links.new
    gin, gout = n.new('NodeGroupInput'), n.new('NodeGroupOutput')
    other = n.new('GeometryNodeInputNamedAttribute')
    other.data_type = 'FLOAT_VECTOR'
    other.inputs["Name"].default_value = COMPARE_ATTR
    pos = n.new('GeometryNodeInputPosition')
    sub = n.new('ShaderNodeVectorMath')
    sub.operation = 'SUBTRACT'
    mul = n.new('ShaderNodeVectorMath')
    mul.operation = 'MULTIPLY'
    length = n.new('ShaderNodeVectorMath')
    length.operation = 'LENGTH'
    div = n.new('ShaderNodeMath')
    div.operation = 'DIVIDE'
    div.use_clamp = True
    ramp = n.new('ShaderNodeValToRGB')
    _heat_ramp(ramp.color_ramp)
    store_d = n.new('GeometryNodeStoreNamedAttribute')
    store_d.data_type, store_d.domain = 'FLOAT', 'POINT'
    store_d.inputs["Name"].default_value = DISTANCE_ATTR
    store_c = n.new('GeometryNodeStoreNamedAttribute')
    store_c.data_type, store_c.domain = 'FLOAT_COLOR', 'POINT'
    store_c.inputs["Name"].default_value = HEAT_ATTR

    link(pos.outputs[0], sub.inputs[0])
    link(compat.enabled_socket(other.outputs, 'VECTOR'), sub.inputs[1])
    link(sub.outputs[0], mul.inputs[0])
    link(gin.outputs[2], mul.inputs[1])
    link(mul.outputs[0], length.inputs[0])
    length_out = compat.enabled_socket(length.outputs, 'VALUE')
    link(length_out, div.inputs[0])
    link(gin.outputs[1], div.inputs[1])
    link(div.outputs[0], ramp.inputs[0])
    link(gin.outputs[0], store_d.inputs[0])
    link(length_out, compat.enabled_socket(store_d.inputs, 'VALUE'))
    link(store_d.outputs[0], store_c.inputs[0])
    link(ramp.outputs[0], compat.enabled_socket(store_c.inputs, 'RGBA'))
    link(store_c.outputs[0], gout.inputs[0])
    for i, node in enumerate((gin, other, sub, mul, length, div, ramp, store_d, store_c, gout)):
        node.location = (200 * i - 1000, 0)
    return ng


def _heat_ramp(ramp):
    ramp.color_mode = 'RGB'
    ramp.interpolation = 'LINEAR'
    els = ramp.elements
    while len(els) > 1:
        els.remove(els[-1])
    for k, (t, rgb) in enumerate(colormap.STOPS):
        e = els[0] if k == 0 else els.new(t)
        e.position = t
        e.color = tuple(rgb) + (1.0,)


def _input_ids(ng):
    if hasattr(ng, "interface"):
        items = [i for i in ng.interface.items_tree if getattr(i, "in_out", None) == 'INPUT']
    else:
        items = list(ng.inputs)
    return {i.name: i.identifier for i in items}


def find_modifier(obj):
    for mod in obj.modifiers:
        if mod.type == 'NODES' and _valid(mod.node_group):
            return mod
    return None


def add_modifier(obj, scale):
    """Add (or find) the difference modifier at the end of obj's stack and set its scale (world units)."""
    mod = find_modifier(obj)
    if mod is None:
        mod = obj.modifiers.new(MODIFIER, 'NODES')
        mod.node_group = node_group()
    mesh = obj.data
    if mesh.attributes.get(COMPARE_ATTR) is None:
        write_compare(obj, None)
    if mesh.color_attributes.get(HEAT_ATTR) is None:
        # The evaluated mesh shows the active colour attribute by its name: the original needs one of that name.
        mesh.color_attributes.new(name=HEAT_ATTR, type='FLOAT_COLOR', domain='POINT')
    compat.active_color(mesh, HEAT_ATTR)
    set_scale(obj, scale)
    return mod


def set_scale(obj, scale):
    mod = find_modifier(obj)
    ids = _input_ids(mod.node_group)
    compat.set_modifier_input(mod, ids["Scale"], max(float(scale), 1e-30))
    compat.set_modifier_input(mod, ids["Object Scale"], tuple(abs(c) for c in obj.matrix_world.to_scale()))


def write_compare(obj, positions):
    """B's mesh-local positions (3N floats; None: the rest, so that a missing B reads as no difference)."""
    mesh = obj.data
    attr = mesh.attributes.get(COMPARE_ATTR)
    if attr is not None and (attr.domain != 'POINT' or attr.data_type != 'FLOAT_VECTOR'):
        mesh.attributes.remove(attr)
        attr = None
    if attr is None:
        attr = mesh.attributes.new(COMPARE_ATTR, 'FLOAT_VECTOR', 'POINT')
    if positions is None:
        from array import array
        positions = array('f', bytes(12 * len(mesh.vertices)))
        mesh.vertices.foreach_get('co', positions)
    attr.data.foreach_set('vector', positions)
    mesh.update_tag()


def distances(obj, depsgraph):
    """The per-point distances (array('f'), world units) of obj's evaluated mesh, or None without the modifier."""
    from array import array
    ev = obj.evaluated_get(depsgraph)
    me = ev.data if ev.type == 'MESH' else None
    attr = me.attributes.get(DISTANCE_ATTR) if me is not None else None
    if attr is None:
        return None
    out = array('f', bytes(4 * len(attr.data)))
    attr.data.foreach_get('value', out)
    return out


def remove(obj):
    mod = find_modifier(obj)
    if mod is not None:
        obj.modifiers.remove(mod)
    mesh = obj.data
    for name in (COMPARE_ATTR, HEAT_ATTR):
        a = mesh.attributes.get(name)
        if a is not None:
            mesh.attributes.remove(a)
