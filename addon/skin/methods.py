# SPDX-License-Identifier: GPL-3.0-or-later
"""What the BLEND and COR methods need beyond a plain bind.

- BLEND: a per-vertex mix of LBS and DQS (0 = LBS, 1 = DQS), from the vertex group named obj.skinlab.blend_group
  (a vertex outside the group reads 0, as Blender's vertex groups do); with no such group, obj.skinlab.blend_factor
  for every vertex. The factors are bind options: the bind is made again when they change.
- COR (Optimized Centers of Rotation): the library computes each vertex's centre from the mesh's triangles
  (mesh.loop_triangles) and the weights, once a bind, on the first COR deform. The centres live in the C bind: any
  rebuild (weights, topology, rest) drops them and the next COR deform computes them again; after Edit Mode or undo
  the triangles are read again and a changed triangulation recomputes them too.
"""
import time
from array import array

from ..core.native import uint_array


class BlendFactors:
    """A skin's BLEND factors. A skin reads them only once BLEND is asked for (its method, or a deform() call);
    until then its binds carry none and a change of the blend settings costs nothing."""

    def __init__(self):
        self.wanted = False
        self.key = None      # blend_key() they were read for
        self.weights = None  # per-vertex factors, or None: one factor for all
        self.in_bind = False

    def refresh(self, obj, reread):
        """Read the factors if the key changed (or, with a group, if reread); True if the bind must change."""
        self.wanted = self.wanted or obj.skinlab.method == 'BLEND'
        key = blend_key(obj) if self.wanted else None
        if key == self.key and not (key is not None and key[0] and reread):
            return False
        weights = blend_weights(obj, key) if key is not None else None
        changed = key != self.key or weights != self.weights
        self.key, self.weights = key, weights
        return changed

    def bind_options(self):
        """native.Bind's keyword arguments for these factors."""
        self.in_bind = self.key is not None
        if self.weights is not None:
            return {"blend_weights": self.weights}
        return {"blend_factor": self.key[1] if self.key else 0.0}


def blend_key(obj):
    """(group name or "" when obj has no such group, factor): what the bind's blend options are made from."""
    s = obj.skinlab
    name = s.blend_group
    return (name if name and obj.vertex_groups.get(name) is not None else "", round(float(s.blend_factor), 6))


def blend_weights(obj, key):
    """array('f') of one factor a vertex from the key's group, or None when the key has no group."""
    name = key[0]
    if not name:
        return None
    gi = obj.vertex_groups[name].index
    mesh = obj.data
    out = array('f', bytes(4 * len(mesh.vertices)))
    for v in mesh.vertices:
        for g in v.groups:
            if g.group == gi:
                out[v.index] = min(1.0, max(0.0, g.weight))
                break
    return out


def triangles(mesh):
    """The mesh's triangles as array('I') of 3 vertex indices each (mesh.loop_triangles)."""
    if hasattr(mesh, "calc_loop_triangles"):
        mesh.calc_loop_triangles()
    tris = uint_array(bytes(4 * 3 * len(mesh.loop_triangles)))
    if len(tris):
        mesh.loop_triangles.foreach_get("vertices", tris)
    return tris


class Centres:
    """COR's centres of a skin's bind: the triangles they were made from, whether to read the triangles again
    (after Edit Mode or undo), how many times and how long (ms) they were computed."""

    def __init__(self):
        self.tris = None
        self.check = False
        self.count = 0
        self.ms = 0.0

    def ensure(self, bind, mesh, ctx):
        """Give bind its centres (from mesh's triangles) unless it has them for the triangles it was made on."""
        if bind.has_centers and not (self.check or self.tris is None):
            return
        tris = triangles(mesh)
        self.check = False
        if bind.has_centers and tris == self.tris:
            return
        t0 = time.perf_counter()
        bind.compute_cor(ctx, tris)
        self.ms = (time.perf_counter() - t0) * 1000.0
        self.tris = tris
        self.count += 1
