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

from .native import uint_array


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


def ensure_centers(e, ctx):
    """Give e's bind its COR centres (from e.mesh's triangles) unless it has them for the triangles it was made on."""
    mesh = e.mesh
    check = e.cor_check or e.cor_tris is None
    if e.bind.has_centers and not check:
        return
    tris = triangles(mesh) if (check or not e.bind.has_centers) else e.cor_tris
    e.cor_check = False
    if e.bind.has_centers and tris == e.cor_tris:
        return
    t0 = time.perf_counter()
    e.bind.compute_cor(ctx, tris)
    e.cor_ms = (time.perf_counter() - t0) * 1000.0
    e.cor_tris = tris
    e.cor_count += 1
