# SPDX-License-Identifier: GPL-3.0-or-later
"""The columns of a comparison: one copy of the character a method, and the heat column.

A column holds full copies of the character's meshes (the Skinlab attribute lives on the mesh, so each column
needs its own), skinned by Skinlab with one method or by Blender's own Armature modifier. The heat column shows
method A coloured by its distance to method B (difference.py), at one fixed scale.
"""
from array import array

from .. import api
from ..skin import output
from . import difference

# key: (label, backend, method). Blender's columns carry Blender's own names for the modifier and its option.
METHODS = {
    'lbs': ("Skinlab LBS", 'skinlab', 'LBS'),
    'dqs': ("Skinlab DQS", 'skinlab', 'DQS'),
    'blend': ("Skinlab Blend", 'skinlab', 'BLEND'),
    'cor': ("Skinlab CoR", 'skinlab', 'COR'),
    'armature': ("Blender Armature, Preserve Volume", 'armature', 'DQS'),
    'armature-lbs': ("Blender Armature", 'armature', 'LBS'),
}
KEYS = tuple(METHODS)
SHORT = {'lbs': "LBS", 'dqs': "DQS", 'blend': "Blend", 'cor': "CoR", 'armature': "Blender PV",
         'armature-lbs': "Blender LBS"}


def armature_modifier(obj):
    return next((m for m in obj.modifiers if m.type == 'ARMATURE'), None)


class Column:
    def __init__(self, key, collection):
        self.key = key
        self.label, self.backend, self.method = METHODS[key]
        self.collection = collection
        self.objects = []   # this column's mesh copies, in the order of the source meshes
        self.heat = False

    def positions(self, i, depsgraph):
        """Mesh-local positions (3N floats) of copy i as this column's method computes them."""
        ob = self.objects[i]
        if self.backend == 'skinlab':
            return api.deform(ob, depsgraph=depsgraph, method=self.method)
        return evaluated_positions(ob, depsgraph)


def evaluated_positions(ob, depsgraph):
    ev = ob.evaluated_get(depsgraph)
    me = ev.to_mesh()
    try:
        buf = array('f', bytes(12 * len(me.vertices)))
        me.vertices.foreach_get('co', buf)
    finally:
        ev.to_mesh_clear()
    return buf


def _fill(stage, col, meshes, rig):
    for src in meshes:
        ob = src.copy()
        ob.data = src.data.copy()
        ob.name = '%s [%s]' % (src.name, col.key)
        stage.made += [ob, ob.data]
        col.collection.objects.link(ob)
        if col.backend == 'skinlab':
            api.add(ob, method=col.method, armature=rig)
        else:
            if output.find_modifier(ob) is not None:
                api.remove(ob)  # the input used Skinlab: this column gets Blender's modifier back
            mod = armature_modifier(ob)
            if mod is None:
                mod = ob.modifiers.new("Armature", 'ARMATURE')
            mod.object = mod.object or rig
            mod.use_deform_preserve_volume = (col.method == 'DQS')
            mod.show_viewport = mod.show_render = True
        col.objects.append(ob)


def make(stage, key, meshes, rig, hidden=False):
    """A column for method key: copies of meshes in a collection of the stage (not rendered if hidden)."""
    col = Column(key, stage.new_collection('Skinlab column ' + key))
    col.collection.hide_render = hidden
    _fill(stage, col, meshes, rig)
    return col


class HeatColumn(Column):
    """Method a's copies coloured by the distance to method b's result, red at `scale` (world units)."""

    def __init__(self, stage, a, b, meshes, rig, scale, others):
        super().__init__(a, stage.new_collection('Skinlab column heat'))
        self.key, self.a, self.b, self.heat = 'heat', a, b, True
        _fill(stage, self, meshes, rig)
        self.label = "%s to %s" % (SHORT[a], SHORT[b])
        if METHODS[b][1] == 'skinlab':
            self.b_column = None  # Skinlab computes b from the same copies' binds
        else:
            self.b_column = next((c for c in others if c.key == b), None) or make(stage, b, meshes, rig, hidden=True)
        for ob in self.objects:
            difference.add_modifier(ob, scale)
        stage.heat(self.objects)

    def b_positions(self, i, depsgraph):
        if self.b_column is not None:
            return self.b_column.positions(i, depsgraph)
        return api.deform(self.objects[i], depsgraph=depsgraph, method=METHODS[self.b][2])

    def update(self, stage, scale):
        """Write b's positions for the current pose and evaluate; returns the largest distance (world units)."""
        dg = stage.scene.view_layers[0].depsgraph
        for i, ob in enumerate(self.objects):
            difference.write_compare(ob, self.b_positions(i, dg))
            difference.set_scale(ob, scale)
        stage.scene.view_layers[0].update()
        return self.largest(dg)

    def set_scale(self, stage, scale):
        for ob in self.objects:
            difference.set_scale(ob, scale)
        stage.scene.view_layers[0].update()

    def largest(self, depsgraph):
        out = 0.0
        for ob in self.objects:
            d = difference.distances(ob, depsgraph)
            if d is not None and len(d):
                out = max(out, max(d))
        return out
