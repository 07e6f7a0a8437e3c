# SPDX-License-Identifier: GPL-3.0-or-later
"""Vertex-group weights in bulk: a temporary Geometry Nodes modifier copies each group into a point attribute.

Blender has no bulk API for vertex-group weights: a loop over `vertex.groups` costs 1-2 us a vertex (seconds at
1M vertices). Geometry Nodes reads a vertex group by name like any attribute, so a modifier whose Store Named
Attribute nodes copy each wanted group into a FLOAT point attribute makes them readable with one foreach_get a
group, or read in place (the attribute's own memory, when it is one plain float array); the library then turns
the dense arrays into CSR influences (skl_sparsify_weights). Measured in
BLENDER-NOTES.md: 8 groups on 1M vertices, 1.9 s by the loop against 0.06 s this way on 5.2 (0.66 s / 0.28 s on 3.4).

What it takes: adding modifiers and evaluating the depsgraph, which a handler must not do. So this runs from
operators and the API (skinlab.add, add_many), never from a frame or depsgraph handler, and for many objects at
once: every object gets its modifier, one view_layer.update() evaluates them all (Blender spreads the objects over its threads),
then each is read and everything is put back. The weights read are the vertex groups' own: every other modifier is
switched off for the read (shape keys do not change weights). An object this cannot serve (linked from a library,
in Edit Mode, no groups to read) is left to the loop in gather.influences.

The influences come out in group-index order a vertex, not in each vertex's own entry order (`vertex.groups`).
LBS does not depend on that order: its bind, and every LBS result, is bitwise the same as from the loop
(tests/blender/test_shot_bind.py). Blender's DQS sign rule (the default of DQS, BLEND and COR) takes each influence
in the vertex's own order, which only the loop gives: a skin read here is marked unordered (Inputs.ordered) and
bound lazily (SKL_DQ_SIGN_BLENDER_LAZY): only where a pose makes the order matter (bones nearly 180 degrees apart
at a vertex) does the library name the vertices, whose own order is then read from `vertex.groups`
(Skin.give_order); every other vertex's result is bitwise the one of a bind from the loop.
"""
import time
from array import array

import bpy

from ..core import native

_PREFIX = "skinlab_w"
_MARK = "skinlab_weights_reader"

_prefetched = {}  # (mesh key, gmap tuple) -> (offsets, bones, weights)
stats = {"read": 0, "served": 0, "last_s": {}}  # objects read in bulk, binds that took one; the last call's times


def _new_socket(ng, name, in_out):
    if hasattr(ng, "interface"):  # 4.0+
        ng.interface.new_socket(name=name, in_out=in_out, socket_type='NodeSocketGeometry')
    elif in_out == 'INPUT':
        ng.inputs.new('NodeSocketGeometry', name)
    else:
        ng.outputs.new('NodeSocketGeometry', name)


def _float_output(node):
    for sock in node.outputs:  # 3.4's Named Attribute has one output a type: the enabled FLOAT one
        if sock.type == 'VALUE' and sock.enabled:
            return sock
    return node.outputs[0]


def _float_input(node):
    for sock in node.inputs:  # 3.4's Store Named Attribute has one Value input a type
        if sock.name == "Value" and sock.type == 'VALUE' and sock.enabled:
            return sock
    return node.inputs["Value"]


def _reader(names):
    """A node group copying each vertex group in names into the FLOAT point attribute skinlab_w<i>."""
    ng = bpy.data.node_groups.new("Skinlab Weights Reader", 'GeometryNodeTree')
    ng[_MARK] = 1
    _new_socket(ng, "Geometry", 'INPUT')
    _new_socket(ng, "Geometry", 'OUTPUT')
    if hasattr(ng, "is_modifier"):
        ng.is_modifier = True
    nodes, links = ng.nodes, ng.links
    prev = nodes.new('NodeGroupInput').outputs[0]
    for i, name in enumerate(names):
        read = nodes.new('GeometryNodeInputNamedAttribute')
        read.data_type = 'FLOAT'
        read.inputs["Name"].default_value = name
        store = nodes.new('GeometryNodeStoreNamedAttribute')
        store.data_type = 'FLOAT'
        store.domain = 'POINT'
        store.inputs["Name"].default_value = _PREFIX + str(i)
        links.new(prev, store.inputs["Geometry"])
        links.new(_float_output(read), _float_input(store))
        prev = store.outputs["Geometry"]
    links.new(prev, nodes.new('NodeGroupOutput').inputs[0])
    return ng


def _can_read(obj):
    return (obj.type == 'MESH' and obj.library is None and obj.data is not None and obj.data.library is None
            and obj.mode == 'OBJECT' and len(obj.data.vertices) > 0 and getattr(obj, "override_library", None)
            is None)


def prefetch(jobs):
    """Read the vertex groups of many objects at once. jobs: [(object, gmap)], gmap a list of bone indices a
    vertex group (-1: not read), n_bones. Fills the cache take() serves; returns how many objects were read."""
    from . import driver
    todo = []
    for obj, gmap, n_bones in jobs:
        groups = [g for g, b in enumerate(gmap) if b >= 0]
        if groups and _can_read(obj):
            todo.append((obj, gmap, n_bones, groups))
    if not todo:
        return 0
    readers = {}
    saved = []
    added = []
    busy = driver._busy
    driver._busy = True  # our own handlers ignore the updates this causes
    t0 = time.perf_counter()
    t_read = t_sparse = 0.0
    try:
        for obj, gmap, n_bones, groups in todo:
            names = tuple(obj.vertex_groups[g].name for g in groups)
            ng = readers.get(names)
            if ng is None:
                ng = readers[names] = _reader(names)
            for m in obj.modifiers:
                saved.append((m, m.show_viewport))
                m.show_viewport = False
            mod = obj.modifiers.new("Skinlab Weights", 'NODES')
            mod.node_group = ng
            added.append((obj, mod))
        t1 = time.perf_counter()
        bpy.context.view_layer.update()
        dg = bpy.context.evaluated_depsgraph_get()
        t2 = time.perf_counter()
        n_read = 0
        for obj, gmap, n_bones, groups in todo:
            me = obj.evaluated_get(dg).data
            n = len(me.vertices)
            if n != len(obj.data.vertices):
                continue
            t3 = time.perf_counter()
            attrs = []
            for i in range(len(groups)):
                attr = me.attributes.get(_PREFIX + str(i))
                if attr is None or attr.domain != 'POINT' or attr.data_type != 'FLOAT' or len(attr.data) != n:
                    break
                attrs.append(attr)
            if len(attrs) != len(groups):
                continue
            group_bone = native.uint_array(gmap[g] for g in groups)
            addresses = _addresses(attrs, n)
            arrays = None
            if addresses is None:  # not one plain float array: copy it out
                arrays = []
                for attr in attrs:
                    w = array('f', bytes(4 * n))
                    attr.data.foreach_get("value", w)
                    arrays.append(w)
            t4 = time.perf_counter()
            _prefetched[_key(obj, gmap)] = native.sparsify(arrays, n, group_bone, n_bones, addresses)
            t_read += t4 - t3
            t_sparse += time.perf_counter() - t4
            n_read += 1
        stats["read"] += n_read
        stats["last_s"] = {"set_up": t1 - t0, "evaluate": t2 - t1, "read": t_read, "sparsify": t_sparse}
        return n_read
    finally:
        for obj, mod in added:
            obj.modifiers.remove(mod)
        for m, show in saved:
            m.show_viewport = show
        for ng in readers.values():
            bpy.data.node_groups.remove(ng)
        driver._busy = busy


def _addresses(attrs, n):
    """Where each attribute's n floats lie, when each is one plain array of 4-byte floats (its first and last
    elements' addresses 4 (n - 1) bytes apart, aligned): the library then reads the evaluated mesh's own memory,
    which stays alive until the modifiers are removed, with no copy. None otherwise."""
    out = []
    for attr in attrs:
        data = attr.data
        first = data[0].as_pointer()
        if first == 0 or first % 4 or data[n - 1].as_pointer() - first != 4 * (n - 1):
            return None
        out.append(first)
    return out


def _key(obj, gmap):
    return (obj.data.name_full, len(obj.data.vertices), tuple(gmap))


def take(obj, gmap):
    """The influences prefetch() read for obj with this group map, or None; each is served once."""
    if not _prefetched:
        return None
    got = _prefetched.pop(_key(obj, gmap), None)
    if got is not None:
        stats["served"] += 1
    return got


def clear():
    _prefetched.clear()
