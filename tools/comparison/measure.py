"""Measures on flat coordinate arrays (x0, y0, z0, x1, ...): no bpy here, so plain python3 can test them."""
import math


def triangles(polys):
    """Fan-triangulate polygons given as vertex index tuples."""
    tris = []
    for p in polys:
        for k in range(1, len(p) - 1):
            tris.append((p[0], p[k], p[k + 1]))
    return tris


def signed_volume(co, tris):
    """Sum of signed tetrahedra (origin, a, b, c) / 6: the enclosed volume of a closed, outward-wound mesh."""
    v = 0.0
    for a, b, c in tris:
        ax, ay, az = co[3 * a], co[3 * a + 1], co[3 * a + 2]
        bx, by, bz = co[3 * b], co[3 * b + 1], co[3 * b + 2]
        cx, cy, cz = co[3 * c], co[3 * c + 1], co[3 * c + 2]
        v += ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx)
    return v / 6.0


def weld_map(co, tol):
    """Vertex index -> index of the first vertex within a grid cell of size tol (importers split seams)."""
    seen = {}
    out = []
    inv = 1.0 / tol
    for i in range(len(co) // 3):
        key = (round(co[3 * i] * inv), round(co[3 * i + 1] * inv), round(co[3 * i + 2] * inv))
        out.append(seen.setdefault(key, i))
    return out


def is_closed(co, polys, tol=1e-5):
    """True when, after welding coincident vertices, every edge has exactly two faces (a watertight surface)."""
    w = weld_map(co, tol)
    count = {}
    for p in polys:
        n = len(p)
        for k in range(n):
            a, b = w[p[k]], w[p[(k + 1) % n]]
            if a == b:
                continue
            e = (a, b) if a < b else (b, a)
            count[e] = count.get(e, 0) + 1
    return bool(count) and all(c == 2 for c in count.values())


def distances(a, b):
    """Per-vertex Euclidean distance between two coordinate arrays of equal length."""
    n = len(a) // 3
    return [math.sqrt((a[3 * i] - b[3 * i]) ** 2 + (a[3 * i + 1] - b[3 * i + 1]) ** 2 +
                      (a[3 * i + 2] - b[3 * i + 2]) ** 2) for i in range(n)]


def radius_ratio(rest, posed, ring, axis_point, axis_dir):
    """Smallest (posed distance to the axis) / (rest distance to the axis) over the vertices in `ring`.

    The axis is the line through axis_point along axis_dir (unit), the bone's axis, which a pure twist keeps.
    """
    px, py, pz = axis_point
    dx, dy, dz = axis_dir

    def radial(co, i):
        x, y, z = co[3 * i] - px, co[3 * i + 1] - py, co[3 * i + 2] - pz
        t = x * dx + y * dy + z * dz
        return math.sqrt(max(0.0, x * x + y * y + z * z - t * t))

    return min(radial(posed, i) / radial(rest, i) for i in ring if radial(rest, i) > 1e-9)


def heat_colors(dist, scale):
    """Distances to RGBA floats (linear): 0 -> dark blue, scale and above -> red, through cyan, green, yellow."""
    stops = ((0.0, (0.02, 0.03, 0.25)), (0.25, (0.0, 0.35, 1.0)), (0.5, (0.0, 0.9, 0.2)),
             (0.75, (1.0, 0.85, 0.0)), (1.0, (1.0, 0.05, 0.0)))
    out = []
    inv = 1.0 / scale if scale > 0 else 0.0
    for d in dist:
        t = min(1.0, max(0.0, d * inv))
        for k in range(len(stops) - 1):
            t0, c0 = stops[k]
            t1, c1 = stops[k + 1]
            if t <= t1:
                u = (t - t0) / (t1 - t0)
                out.extend((c0[0] + u * (c1[0] - c0[0]), c0[1] + u * (c1[1] - c0[1]),
                            c0[2] + u * (c1[2] - c0[2]), 1.0))
                break
    return out


def segment_distance(p, a, b):
    """Distance from point p to the segment a-b (3-tuples)."""
    ab = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
    ap = (p[0] - a[0], p[1] - a[1], p[2] - a[2])
    ll = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2]
    t = (ab[0] * ap[0] + ab[1] * ap[1] + ab[2] * ap[2]) / ll if ll > 0 else 0.0
    t = min(1.0, max(0.0, t))
    return math.sqrt(sum((ap[k] - t * ab[k]) ** 2 for k in range(3)))


def bulge(rest, posed, idx, rest_segments, posed_segments):
    """The largest outward displacement beyond the rest surface at a joint: over the vertices idx, the distance of
    the posed vertex to the posed skeleton (the nearest of posed_segments, each (head, tail)) minus the distance of
    its rest position to the rest skeleton. 0 or more where the skin swells past its rest radius, negative where
    every vertex moved inward. Units of the coordinates."""
    worst = -math.inf
    for i in idx:
        r = rest[3 * i:3 * i + 3]
        p = posed[3 * i:3 * i + 3]
        d0 = min(segment_distance(r, a, b) for a, b in rest_segments)
        d1 = min(segment_distance(p, a, b) for a, b in posed_segments)
        worst = max(worst, d1 - d0)
    return worst
