# SPDX-License-Identifier: GPL-3.0-or-later
"""The cross-section through a joint: the outlines of rest, LBS, DQS and CoR drawn over each other.

The plane halves the bend (for a straight limb, twisted or not, it is the limb's own cross-section). Each method's
mesh is cut by that plane near the joint; the rest mesh, carried rigidly by the parent bone, is cut by the plane
across the limb there. The outlines share one frame: the joint at the centre, the inside of the bend to the right,
the bend axis up. Blender draws them: each outline is a curve with a thin bevel in an orthographic Workbench
render with flat light, so the lines keep their colours exactly.
"""
import math
import os
import tempfile
from array import array

import bpy
from mathutils import Vector

from . import images, labels, stage as stage_mod

# Okabe-Ito colours: told apart with any colour vision. Display values.
COLORS = {'rest': (0.80, 0.80, 0.80), 'LBS': (0.90, 0.62, 0.0), 'DQS': (0.34, 0.71, 0.91),
          'COR': (0.0, 0.62, 0.45), 'BLEND': (0.80, 0.47, 0.65), 'Blender': (0.94, 0.89, 0.26)}


def triangles(mesh):
    """Vertex index triples of the mesh's triangulation (flat array('i'), 3 a triangle)."""
    mesh.calc_loop_triangles()
    tris = array('i', bytes(4 * 3 * len(mesh.loop_triangles)))
    mesh.loop_triangles.foreach_get('vertices', tris)
    return tris


def cut(world, tris, point, normal, eu, ev, radius):
    """Segments [((u0, v0), (u1, v1))] where the plane (point, normal) cuts the triangles, within radius of point.

    world: 3N world coordinates; eu, ev: the plane's axes (unit, orthogonal to normal)."""
    px, py, pz = point
    nx, ny, nz = normal
    r2 = radius * radius
    n = len(world) // 3
    dist = [0.0] * n
    near = [False] * n
    for i in range(n):
        x, y, z = world[3 * i] - px, world[3 * i + 1] - py, world[3 * i + 2] - pz
        dist[i] = x * nx + y * ny + z * nz
        near[i] = x * x + y * y + z * z < 4.0 * r2

    def at(a, b):
        t = dist[a] / (dist[a] - dist[b])
        q = [world[3 * a + k] + t * (world[3 * b + k] - world[3 * a + k]) for k in range(3)]
        d = (q[0] - px, q[1] - py, q[2] - pz)
        return (d[0] * eu[0] + d[1] * eu[1] + d[2] * eu[2], d[0] * ev[0] + d[1] * ev[1] + d[2] * ev[2])

    segs = []
    for k in range(0, len(tris), 3):
        a, b, c = tris[k], tris[k + 1], tris[k + 2]
        if not (near[a] or near[b] or near[c]):
            continue
        pts = []
        for p, q in ((a, b), (b, c), (c, a)):
            if (dist[p] < 0.0) != (dist[q] < 0.0):
                pts.append(at(p, q))
        if len(pts) == 2:
            (u0, v0), (u1, v1) = pts
            if ((u0 + u1) * 0.5) ** 2 + ((v0 + v1) * 0.5) ** 2 < r2:
                segs.append(tuple(pts))
    return segs


def chains(segs, tol):
    """Segments joined end to end into polylines (lists of (u, v))."""
    def key(p):
        return (round(p[0] / tol), round(p[1] / tol))
    ends = {}
    for i, (p, q) in enumerate(segs):
        ends.setdefault(key(p), []).append(i)
        ends.setdefault(key(q), []).append(i)
    used = [False] * len(segs)
    out = []
    for i in range(len(segs)):
        if used[i]:
            continue
        used[i] = True
        line = list(segs[i])
        for forward in (True, False):
            while True:
                tip = line[-1] if forward else line[0]
                nxt = next((j for j in ends.get(key(tip), ()) if not used[j]), None)
                if nxt is None:
                    break
                used[nxt] = True
                p, q = segs[nxt]
                other = q if key(p) == key(tip) else p
                if forward:
                    line.append(other)
                else:
                    line.insert(0, other)
        out.append(line)
    return out


class Plane:
    """A cutting plane: point, normal and in-plane axes eu (into the bend), ev (the bend axis)."""

    def __init__(self, point, normal, eu, ev):
        self.point, self.normal, self.eu, self.ev = Vector(point), Vector(normal), Vector(eu), Vector(ev)


def planes(rig, bone, depsgraph):
    """(posed plane, rest plane, parent's rigid motion as a world 4x4 matrix) for the joint at bone's head."""
    ev = rig.evaluated_get(depsgraph)
    pb = ev.pose.bones[bone]
    b = rig.data.bones[bone]
    mw = rig.matrix_world
    head, tail = mw @ pb.head, mw @ pb.tail
    fore = (tail - head).normalized()
    if pb.parent is not None:
        parent_motion = mw @ pb.parent.matrix @ b.parent.matrix_local.inverted() @ mw.inverted()
        up = (mw @ pb.parent.head - head)
        up = up.normalized() if up.length > 1e-9 else -fore
    else:
        parent_motion = mw @ pb.matrix @ b.matrix_local.inverted() @ mw.inverted()
        up = -fore
    from .joint import rest_hinge
    hinge_rest = (mw.to_3x3() @ b.matrix_local.to_3x3() @ rest_hinge(rig, bone)).normalized()
    hinge = (parent_motion.to_3x3() @ hinge_rest).normalized()
    inner = up + fore
    if inner.length < 1e-3 * (up.length + fore.length):
        inner = hinge.cross(fore)
    inner = (inner - inner.dot(hinge) * hinge).normalized()
    normal = fore - up
    normal = normal.normalized() if normal.length > 1e-6 else fore
    normal = (normal - normal.dot(hinge) * hinge - normal.dot(inner) * inner).normalized()
    posed = Plane(head, normal, inner, hinge)
    along = -up  # at rest the limb runs straight on from the upper part
    r_inner = (inner - inner.dot(along) * along)
    r_inner = r_inner.normalized() if r_inner.length > 1e-6 else hinge.cross(along).normalized()
    rest = Plane(head, along, r_inner, along.cross(r_inner).normalized() * (1.0 if along.cross(r_inner).dot(hinge)
                                                                            >= 0 else -1.0))
    return posed, rest, parent_motion


def figure(outlines, w, h, bend=True, unit=None):
    """The section figure, w x h: outlines [(name, polylines in plane units)] drawn in their colours."""
    pts = [p for _n, lines in outlines for line in lines for p in line]
    st = stage_mod.Stage("Skinlab section", 'workbench', w, h)
    try:
        sc = st.scene
        sc.display.shading.light = 'FLAT'
        sc.display.shading.color_type = 'OBJECT'
        sc.display.render_aa = '16'
        sc.render.filter_size = 1.0  # a narrow filter: the lines' middles keep their exact colours
        sc.world.color = tuple(labels._linear(c) for c in labels.PANEL_BG[:3])
        cam = st.camera
        cam.data.type = 'ORTHO'
        cam.data.sensor_fit = 'HORIZONTAL'
        if pts:
            umin, umax = min(p[0] for p in pts), max(p[0] for p in pts)
            vmin, vmax = min(p[1] for p in pts), max(p[1] for p in pts)
        else:
            umin = vmin = -1.0
            umax = vmax = 1.0
        # Keep the joint (0, 0) in the middle: symmetric about it, with room for the key and the scale bar.
        half_u = max(abs(umin), abs(umax)) * 1.25
        half_v = max(abs(vmin), abs(vmax)) * 1.25
        scale = max(2.0 * half_u / w, 2.0 * half_v / (h - 70)) or 1.0  # plane units a pixel
        cam.data.ortho_scale = scale * w
        cam.location = (0.0, 0.0, 10.0 * scale * h)
        cam.rotation_euler = (0.0, 0.0, 0.0)
        cam.data.clip_start = 0.1 * scale
        cam.data.clip_end = 100.0 * scale * h
        collapsed = set()
        for k, (name, lines) in enumerate(outlines):
            cu = bpy.data.curves.new("Skinlab section " + name, 'CURVE')
            cu.dimensions = '3D'
            # Each outline thinner than the one before and above it: where they coincide, all show as stripes.
            cu.bevel_depth = (7.0 - 1.5 * k) * 0.5 * scale  # 7, 5.5, 4 and 2.5 pixels wide
            cu.bevel_resolution = 0
            for line in lines:
                sp = cu.splines.new('POLY')
                sp.points.add(len(line) - 1)
                z = 8.0 * k * scale
                co = []
                for u, v in line:
                    co += (u, v, z, 1.0)
                sp.points.foreach_set('co', co)
            ob = st.new_object("Skinlab section " + name, cu)
            ob.color = tuple(labels._linear(c) for c in COLORS.get(name, (1, 1, 1))) + (1.0,)
            pts_k = [p for line in lines for p in line]
            us, vs = [p[0] for p in pts_k], [p[1] for p in pts_k]
            if max(max(us) - min(us), max(vs) - min(vs)) < 6.0 * scale:
                # Collapsed to (nearly) a point: a cross marks where, the key says so.
                cu.splines.clear()
                cx, cy, r = 0.5 * (max(us) + min(us)), 0.5 * (max(vs) + min(vs)), 9.0 * scale
                for a, b in (((cx - r, cy - r), (cx + r, cy + r)), ((cx - r, cy + r), (cx + r, cy - r))):
                    sp = cu.splines.new('POLY')
                    sp.points.add(1)
                    sp.points.foreach_set('co', (a[0], a[1], 8.0 * k * scale, 1.0, b[0], b[1], 8.0 * k * scale, 1.0))
                collapsed.add(name)
        # Scale bar: a round length near a fifth of the width, bottom left, labelled.
        bar = _round_length(0.22 * w * scale)
        x0, y0 = -0.5 * w * scale + 24 * scale, -0.5 * h * scale + 26 * scale
        cu = bpy.data.curves.new("Skinlab section bar", 'CURVE')
        cu.dimensions = '3D'
        cu.bevel_depth = 1.2 * scale
        sp = cu.splines.new('POLY')
        sp.points.add(1)
        sp.points.foreach_set('co', (x0, y0, 0.0, 1.0, x0 + bar, y0, 0.0, 1.0))
        ob = st.new_object("Skinlab section bar", cu)
        ob.color = (0.8, 0.8, 0.8, 1.0)
        _text(st, (unit(bar) if unit else '%g' % bar), x0 + bar + 8 * scale, y0, labels.MIN_SIZE * scale,
              labels.TEXT)
        if bend:
            _text(st, "right: the inside of the bend", 0.5 * w * scale - 14 * scale, y0, labels.MIN_SIZE * scale,
                  labels.DIM, align='RIGHT')
        # The key: each outline's name in its colour, top left.
        x = -0.5 * w * scale + 16 * scale
        y = 0.5 * h * scale - 22 * scale
        for name, _lines in outlines:
            text = (name if name != 'COR' else 'CoR') + (" (collapsed to a point, \u00d7)" if name in collapsed else "")
            ob = _text(st, text, x, y, labels.HEADER_SIZE * scale, COLORS.get(name))
            st.scene.view_layers[0].update()
            xs = [v[0] for v in ob.evaluated_get(st.scene.view_layers[0].depsgraph).bound_box]
            x += (max(xs) - min(xs)) + 18 * scale
        path = os.path.join(tempfile.mkdtemp(prefix="skinlab_section_"), "section.png")
        st.render(path)
        im = images.load(path)
        os.remove(path)
        os.rmdir(os.path.dirname(path))
        return im
    finally:
        st.remove()


def _text(st, body, x, y, size, rgb, align='LEFT'):
    cu = bpy.data.curves.new("Skinlab section text", 'FONT')
    cu.body = body
    cu.size = size
    cu.align_x, cu.align_y = align, 'CENTER'
    ob = st.new_object("Skinlab section text", cu)
    ob.location = (x, y, 0.01 * size)
    ob.color = tuple(labels._linear(c) for c in rgb) + (1.0,)
    return ob


def _round_length(x):
    """The largest of 1, 2, 5 times a power of ten not above x."""
    e = math.floor(math.log10(x)) if x > 0 else 0
    for m in (5, 2, 1):
        if m * 10 ** e <= x:
            return m * 10 ** e
    return 10 ** e
