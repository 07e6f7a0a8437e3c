"""Skinlab's Blender benchmark: from a pose change to the evaluated mesh, Skinlab against the Armature modifier.

    blender --background --factory-startup --python-exit-code 1 --python bench/blender/bench_blender.py -- \
        [--out build/bench] [--sizes 50000,1000000] [--addon-path build] [--rounds 2]

Writes OUT/blender-VERSION.json and OUT/blender-VERSION.md (VERSION = bpy.app.version_string's X.Y.Z).

The scene: a tube swept along a branching 64-bone tree (the kernel benchmark's tree), 4 influences a vertex
(the bone itself, its parent, its children or siblings), weights quantised to 1/32 so that vertex groups can be
filled by a few thousand VertexGroup.add batches, one a (group, weight) pair, instead of a loop over vertices.
Every bone is posed at random (fixed seed) so LBS and DQS differ; each timed update then changes the root bone's
rotation, cycling through 4 poses, which moves every vertex.

Timed, for each configuration (Armature modifier with Preserve Volume off / on; Skinlab LBS / DQS / BLEND / COR), in
the same process and scene:
- "pose edit": set pose_bone.rotation_quaternion, then view_layer.update() and obj.evaluated_get(depsgraph).data
  down to reading one evaluated vertex (what a viewport redraw after a pose change waits for);
- "frame change": scene.frame_set() on keyframed poses (playback; Skinlab runs in frame_change_post).
Checked, outside the timed region: Skinlab's deform_count grew (its handler ran) on every update, the probe vertex
moved, and the evaluated positions equal the Armature modifier's for the same pose (LBS vs Preserve Volume off, DQS
vs on, BLEND vs the per-vertex mix of the two by the "blend" vertex group, a ramp along each bone); COR has no
Blender counterpart: its second round must repeat its first. The COR precompute (skl_bind_compute_cor on the
mesh's triangles, once a bind) is timed on its own. Blocks run in two rounds (forward, then reverse order); medians
pool both rounds.
"""
import argparse
import json
import math
import os
import platform
import random
import sys
import time
from array import array

import bpy
from mathutils import Quaternion, Vector

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
N_BONES = 64
N_POSES = 4
WEIGHT_STEPS = 32  # weights are multiples of 1/32
WARMUP = 2
SLOW_MS = 250.0  # a first warm-up update slower than this: one warm-up, at least 3 timed updates a round
SEED = 2026
# Targets, checked on Blender 5.2 (the others are listed for information).
TARGET_VERSION = (5, 2)
TARGET_DQS_VS_PV = 0.5    # Skinlab DQS time <= 0.5 x Armature Preserve Volume time, at 1M vertices
TARGET_LBS_VS_ARM = 0.8   # Skinlab LBS time <= 0.8 x Armature LBS time, at 1M vertices
TARGET_SMALL_MS = 2.0     # at 50k vertices, <= 2 ms an update


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="bench_blender.py")
    p.add_argument("--out", default=os.path.join(REPO, "build", "bench"))
    p.add_argument("--sizes", default="50000,1000000", help="vertex counts (rounded to 64 square tubes)")
    p.add_argument("--addon-path", default=os.path.join(REPO, "build"), help="folder holding the skinlab package")
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--budget", type=float, default=2.5, help="seconds of timed updates a block a round, at most")
    return p.parse_args(argv)


# ---------------------------------------------------------------------------------------------------------- scene

def tree_bones():
    """(head, tail, parent) per bone: bone i's parent is (i-1)//2; a child leaves its parent's tail 35 degrees off
    its direction, alternating the bending plane per level, 0.8 times as long (as bench/kernel/mesh.c)."""
    angle = math.radians(35.0)
    frames = [(Vector((0, 0, 0)), Vector((0, 0, 1)), Vector((1, 0, 0)), Vector((0, 1, 0)), 1.0)]
    for i in range(1, N_BONES):
        head_p, dir_p, u_p, v_p, len_p = frames[(i - 1) // 2]
        depth = (i + 1).bit_length() - 1
        side = 1.0 if i & 1 else -1.0
        bend = u_p if depth & 1 else v_p
        d = (math.cos(angle) * dir_p + side * math.sin(angle) * bend).normalized()
        u = (u_p - u_p.dot(d) * d).normalized()
        frames.append((head_p + len_p * dir_p, d, u, d.cross(u), 0.8 * len_p))
    return frames


def neighbours(b):
    """Three distinct bones near bone b: parent first, then children, sibling, grandparent, uncle."""
    parent = (b - 1) // 2 if b > 0 else None
    cand = []
    if parent is not None:
        cand.append(parent)
    cand += [c for c in (2 * b + 1, 2 * b + 2) if c < N_BONES]
    if parent is not None:
        cand += [s for s in (2 * parent + 1, 2 * parent + 2) if s != b and s < N_BONES]
        if parent > 0:
            gp = (parent - 1) // 2
            cand.append(gp)
            cand += [s for s in (2 * gp + 1, 2 * gp + 2) if s != parent and s < N_BONES]
    out = []
    for c in cand + list(range(N_BONES)):
        if c != b and c not in out:
            out.append(c)
    return out[:3]


def clear_scene():
    for ob in list(bpy.data.objects):
        bpy.data.objects.remove(ob, do_unlink=True)
    for coll in (bpy.data.meshes, bpy.data.armatures, bpy.data.actions):
        for d in list(coll):
            coll.remove(d)


def build_scene(n_target):
    """Mesh object + armature for about n_target vertices; returns (obj, arm, info)."""
    t_start = time.perf_counter()
    side = max(4, int(round(math.sqrt(n_target / N_BONES))))  # each bone: side rings x side vertices around
    per_bone = side * side
    n = N_BONES * per_bone
    frames = tree_bones()

    # Positions: a ring of `side` vertices at each of `side` stations along each bone.
    cs = [(math.cos(2 * math.pi * k / side), math.sin(2 * math.pi * k / side)) for k in range(side)]
    co = array('f', bytes(12 * n))
    for b, (head, d, u, v, length) in enumerate(frames):
        radius = 0.15 * length
        base = 3 * b * per_bone
        for r in range(side):
            t = (r + 0.5) / side
            cx, cy, cz = head + (t * length) * d
            i = base + 3 * side * r
            for c, s in cs:
                co[i] = cx + radius * (c * u.x + s * v.x)
                co[i + 1] = cy + radius * (c * u.y + s * v.y)
                co[i + 2] = cz + radius * (c * u.z + s * v.z)
                i += 3
    # Quads between consecutive rings of one bone; the same pattern for each bone, offset.
    local = array('i')
    for r in range(side - 1):
        a, bb = r * side, (r + 1) * side
        for k in range(side):
            k1 = (k + 1) % side
            local.extend((a + k, a + k1, bb + k1, bb + k))
    loops = array('i')
    for b in range(N_BONES):
        off = b * per_bone
        loops.extend([x + off for x in local])
    n_faces = len(loops) // 4

    mesh = bpy.data.meshes.new("BenchTree")
    mesh.vertices.add(n)
    mesh.vertices.foreach_set('co', co)
    mesh.loops.add(len(loops))
    mesh.loops.foreach_set('vertex_index', loops)
    mesh.polygons.add(n_faces)
    mesh.polygons.foreach_set('loop_start', array('i', range(0, len(loops), 4)))
    mesh.polygons.foreach_set('loop_total', array('i', [4]) * n_faces)
    mesh.update(calc_edges=True)
    obj = bpy.data.objects.new("BenchTree", mesh)
    bpy.context.scene.collection.objects.link(obj)

    arm_data = bpy.data.armatures.new("BenchRig")
    arm = bpy.data.objects.new("BenchRig", arm_data)
    bpy.context.scene.collection.objects.link(arm)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode='EDIT')
    ebs = []
    for i, (head, d, _u, _v, length) in enumerate(frames):
        eb = arm_data.edit_bones.new("bone_%02d" % i)
        eb.head, eb.tail = head, head + length * d
        if i > 0:
            eb.parent = ebs[(i - 1) // 2]
        ebs.append(eb)
    bpy.ops.object.mode_set(mode='OBJECT')

    # Weights: the same per-tube-vertex pattern for every bone, by role (self, 3 neighbours); quantised so that
    # each (group, weight) pair is one VertexGroup.add call.
    t_w = time.perf_counter()
    roles = [dict() for _ in range(4)]  # role -> {weight step: [local vertex indices]}
    for r in range(side):
        t = (r + 0.5) / side
        for k in range(side):
            th = 2 * math.pi * k / side
            s = 0.5 + 0.5 * math.cos(th)
            ws = (0.6 + 0.15 * math.sin(3 * th) ** 2, 0.4 * (1 - t), 0.4 * t * s, 0.4 * t * (1 - s))
            j = r * side + k
            for role, w in enumerate(ws):
                q = max(1, int(round(w * WEIGHT_STEPS)))
                roles[role].setdefault(q, []).append(j)
    groups = [obj.vertex_groups.new(name="bone_%02d" % i) for i in range(N_BONES)]
    batches = {}
    for b in range(N_BONES):
        off = b * per_bone
        for role, bone in enumerate([b] + neighbours(b)):
            for q, idx in roles[role].items():
                batches.setdefault((bone, q), []).extend(x + off for x in idx)
    for (bone, q), idx in batches.items():
        groups[bone].add(idx, q / WEIGHT_STEPS, 'REPLACE')
    # BLEND's factors: a ramp from LBS (0) at each bone's root to DQS (1) at its tip, in WEIGHT_STEPS + 1 batches.
    blend = obj.vertex_groups.new(name="blend")
    ramp = {}
    for r in range(side):
        q = int(round(WEIGHT_STEPS * r / max(1, side - 1)))
        ramp.setdefault(q, []).extend(b * per_bone + r * side + k for b in range(N_BONES) for k in range(side))
    for q, idx in ramp.items():
        blend.add(idx, q / WEIGHT_STEPS, 'REPLACE')
    obj.skinlab.blend_group = "blend"
    t_groups = time.perf_counter() - t_w

    mod = obj.modifiers.new("Armature", 'ARMATURE')
    mod.object = arm
    mod.use_vertex_groups = True
    mod.use_bone_envelopes = False
    mod.use_deform_preserve_volume = False

    rng = random.Random(SEED)
    for pb in arm.pose.bones:
        pb.rotation_mode = 'QUATERNION'
        axis = Vector((rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1))).normalized()
        pb.rotation_quaternion = Quaternion(axis, math.radians(rng.uniform(10, 40)))
    info = {"vertices": n, "faces": n_faces, "bones": N_BONES, "influences_per_vertex": 4,
            "vertex_group_batches": len(batches), "build_s": round(time.perf_counter() - t_start, 3),
            "vertex_groups_s": round(t_groups, 3)}
    return obj, arm, info


def root_poses():
    rng = random.Random(SEED + 1)
    out = []
    for _ in range(N_POSES):
        axis = Vector((rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1))).normalized()
        out.append(Quaternion(axis, math.radians(rng.uniform(20, 60))))
    return out


# ---------------------------------------------------------------------------------------------------- measuring

def evaluated_positions(obj):
    me = obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
    out = array('f', bytes(12 * len(me.vertices)))
    me.vertices.foreach_get('co', out)
    return out


def max_diff(a, b, stride):
    """Largest |a - b| over every stride-th vertex."""
    m = 0.0
    for i in range(0, len(a) // 3, stride):
        j = 3 * i
        m = max(m, abs(a[j] - b[j]), abs(a[j + 1] - b[j + 1]), abs(a[j + 2] - b[j + 2]))
    return m


class Block:
    """Timings and checks of one configuration on one path."""

    def __init__(self, name):
        self.name = name
        self.times = []
        self.handler_misses = 0  # updates after which Skinlab's deform_count did not grow
        self.unchanged = 0       # updates after which the probe vertex did not move
        self.ref_diff = None     # largest difference from the reference positions of the same pose
        self.ref_stale = None    # ... from the previous pose's reference (should be large)
        self.handler_ms = []     # Skinlab's own time in its handler (pose read + kernel + attribute write)

    def summary(self):
        t = sorted(self.times)
        n = len(t)
        med = (t[n // 2] if n % 2 else 0.5 * (t[n // 2 - 1] + t[n // 2])) if n else None
        h = sorted(self.handler_ms)
        return {"median_ms": med, "min_ms": t[0] if n else None, "updates": n,
                "handler_median_ms": h[len(h) // 2] if h else None,
                "handler_misses": self.handler_misses, "probe_unchanged": self.unchanged,
                "max_diff_vs_reference": self.ref_diff, "max_diff_vs_previous_pose": self.ref_stale}


def run_block(block, obj, arm, path, skinlab, budget, refs, ref_key, record):
    """Time updates on `path` ('pose' or 'frame'). refs[ref_key][pose] are reference positions: recorded when
    `record`, else compared against."""
    scene = bpy.context.scene
    view_layer = bpy.context.view_layer
    root = arm.pose.bones["bone_00"]
    poses = root_poses()
    probe_index = 40 * (len(obj.data.vertices) // N_BONES) + 7
    stride = max(1, len(obj.data.vertices) // 100000)
    last_probe = None
    seen = set()
    start = time.perf_counter()
    i = -WARMUP
    min_updates = 7
    while True:
        timed = i >= 0  # i counts this call's timed updates: at least min_updates, at most 40, within the budget
        if timed and ((i >= min_updates and time.perf_counter() - start > budget) or i >= 40):
            break
        k = i % N_POSES
        before = skinlab.status(obj)["deform_count"] if skinlab else 0
        if path == 'pose':
            root.rotation_quaternion = poses[k]
            t0 = time.perf_counter()
            view_layer.update()
        else:
            t0 = time.perf_counter()
            scene.frame_set(1 + k)
        me = obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
        probe = tuple(me.vertices[probe_index].co)
        dt = 1e3 * (time.perf_counter() - t0)
        if timed:
            block.times.append(dt)
            if skinlab:
                st = skinlab.status(obj)
                if st["deform_count"] <= before:
                    block.handler_misses += 1
                block.handler_ms.append(st["last_deform_ms"])
            if probe == last_probe:
                block.unchanged += 1
        last_probe = probe
        if i == -WARMUP and dt > SLOW_MS:  # slow updates (1M vertices on old Blenders): fewer of them
            min_updates = 3
            i = -1
        if timed and k not in seen:  # first timed update of each pose: full check, outside the timing
            seen.add(k)
            pos = evaluated_positions(obj)
            table = refs.setdefault(ref_key, {})
            if record:
                table[k] = pos
            elif k in table:
                d = max_diff(pos, table[k], stride)
                block.ref_diff = d if block.ref_diff is None else max(block.ref_diff, d)
                prev = table.get((k - 1) % N_POSES)
                if prev is not None:
                    s = max_diff(pos, prev, stride)
                    block.ref_stale = s if block.ref_stale is None else min(block.ref_stale, s)
        i += 1


def set_keyframes(arm):
    root = arm.pose.bones["bone_00"]
    for k, q in enumerate(root_poses()):
        root.rotation_quaternion = q
        root.keyframe_insert("rotation_quaternion", frame=1 + k)  # integer frames land on the keys exactly
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, N_POSES


def enable_addon(addon_path):
    import addon_utils
    if addon_path not in sys.path:
        sys.path.insert(0, addon_path)
    mod = addon_utils.enable("skinlab", default_set=True, handle_error=None)
    if mod is None:
        raise RuntimeError("could not enable the skinlab add-on from %s" % addon_path)
    import skinlab
    return skinlab


def bench_size(n_target, skinlab, skinlab_error, args):
    clear_scene()
    obj, arm, info = build_scene(n_target)
    print("  scene: %d vertices, %d faces, %d bones, %d vertex-group batches, built in %.2f s (groups %.2f s)"
          % (info["vertices"], info["faces"], info["bones"], info["vertex_group_batches"], info["build_s"],
             info["vertex_groups_s"]))
    bpy.context.view_layer.update()
    arm_mod = obj.modifiers["Armature"]
    refs = {}
    blocks = {}
    bind_ms, deform_call_ms, status_after_add, cor_ms = [], [], None, []
    configs = ["armature_lbs", "armature_pv", "skinlab_lbs", "skinlab_dqs", "skinlab_blend", "skinlab_cor"]
    blend_w = array('f', bytes(4 * len(obj.data.vertices)))
    gi = obj.vertex_groups["blend"].index
    for v in obj.data.vertices:
        for g in v.groups:
            if g.group == gi:
                blend_w[v.index] = g.weight
    if skinlab is None:
        configs = configs[:2]
    for path in ('pose', 'frame'):
        if path == 'frame':
            set_keyframes(arm)
        for rnd in range(args.rounds):
            order = configs if rnd % 2 == 0 else list(reversed(configs))
            for cfg in order:
                blk = blocks.setdefault((path, cfg), Block(cfg))
                if cfg.startswith("armature"):
                    if skinlab is not None and skinlab.status(obj)["active"]:
                        skinlab.remove(obj)
                    arm_mod.use_deform_preserve_volume = cfg == "armature_pv"
                    ref_key = "lbs" if cfg == "armature_lbs" else "pv"
                    record = (path, ref_key) not in refs
                    run_block(blk, obj, arm, path, None, args.budget, refs, (path, ref_key), record)
                else:
                    method = SKINLAB_METHODS[cfg]
                    arm_mod.use_deform_preserve_volume = False
                    fresh = not skinlab.status(obj)["active"]
                    cor_before = skinlab.status(obj)["cor_count"] if not fresh else 0
                    t0 = time.perf_counter()
                    skinlab.add(obj, method=method)
                    dt = 1e3 * (time.perf_counter() - t0)
                    if fresh:
                        bind_ms.append(dt)
                        status_after_add = skinlab.status(obj)
                    st = skinlab.status(obj)
                    if method == "COR" and st["cor_count"] > cor_before:
                        cor_ms.append(st["cor_ms"])
                    key = {"LBS": "lbs", "DQS": "pv", "BLEND": "blend", "COR": "cor"}[method]
                    if key == "blend" and (path, "blend") not in refs:
                        refs[(path, "blend")] = mix_refs(refs[(path, "lbs")], refs[(path, "pv")], blend_w)
                    for _ in range(3):  # the API call alone: pose matrices + kernel, nothing written
                        t0 = time.perf_counter()
                        skinlab.deform(obj, method=method)
                        deform_call_ms.append(1e3 * (time.perf_counter() - t0))
                    run_block(blk, obj, arm, path, skinlab, args.budget, refs, (path, key),
                              key == "cor" and (path, "cor") not in refs)
        if skinlab is not None and skinlab.status(obj)["active"]:
            skinlab.remove(obj)
    arm.animation_data_clear()

    # LBS and Preserve Volume must differ, or the DQS-vs-PV check would prove nothing.
    stride = max(1, info["vertices"] // 100000)
    lbs_vs_pv = max_diff(refs[("pose", "lbs")][0], refs[("pose", "pv")][0], stride)
    res = {"scene": info, "lbs_vs_preserve_volume_max_diff": lbs_vs_pv, "paths": {}}
    for path in ('pose', 'frame'):
        res["paths"][path] = {cfg: blocks[(path, cfg)].summary() for cfg in configs if (path, cfg) in blocks}
    if skinlab is not None:
        res["skinlab_add_ms"] = sorted(bind_ms)[len(bind_ms) // 2] if bind_ms else None
        res["skinlab_add_ms_all"] = bind_ms
        res["skinlab_deform_call_ms"] = sorted(deform_call_ms)[len(deform_call_ms) // 2] if deform_call_ms else None
        res["skinlab_status"] = status_after_add
        res["skinlab_cor_precompute_ms"] = cor_ms
    else:
        res["skinlab_error"] = skinlab_error
    return res


SKINLAB_METHODS = {"skinlab_lbs": "LBS", "skinlab_dqs": "DQS", "skinlab_blend": "BLEND", "skinlab_cor": "COR"}


def mix_refs(lbs, pv, blend_w):
    """{pose: (1 - b) LBS + b Preserve Volume, b a vertex's blend factor}: BLEND's reference from Blender's two."""
    out = {}
    for k in lbs:
        if k not in pv:
            continue
        a, d = lbs[k], pv[k]
        m = array('f', bytes(4 * len(a)))
        for i in range(len(a)):
            b = blend_w[i // 3]
            m[i] = (1.0 - b) * a[i] + b * d[i]
        out[k] = m
    return out


def ratios(res):
    out = {}
    for path, p in res["paths"].items():
        def med(c):
            return p.get(c, {}).get("median_ms")
        r = {}
        if med("skinlab_dqs") and med("armature_pv"):
            r["skinlab_dqs_over_armature_pv"] = med("skinlab_dqs") / med("armature_pv")
        if med("skinlab_lbs") and med("armature_lbs"):
            r["skinlab_lbs_over_armature_lbs"] = med("skinlab_lbs") / med("armature_lbs")
        if med("armature_pv") and med("armature_lbs"):
            r["armature_pv_over_lbs"] = med("armature_pv") / med("armature_lbs")
        if med("skinlab_dqs") and med("skinlab_lbs"):
            r["skinlab_dqs_over_lbs"] = med("skinlab_dqs") / med("skinlab_lbs")
        out[path] = r
    return out


def check_rows(res, tol):
    """Correctness of every Skinlab block: handler ran, mesh moved, matches the Armature modifier."""
    rows = []
    st, sc = res.get("skinlab_status"), res["scene"]
    if st is not None:  # the bind holds every vertex, bone and influence of the scene
        want = (sc["vertices"], sc["bones"], sc["vertices"] * sc["influences_per_vertex"])
        got = (st["vertices"], st["bones"], st["influences"])
        rows.append(("bind", "skinlab.add", "vertices, bones, influences %s (scene %s)%s" % (
            got, want, "; status: " + st["status"] if st["error"] else ""), got == want and not st["error"]))
    for path, p in res["paths"].items():
        for cfg, s in p.items():
            if not cfg.startswith("skinlab"):  # the reference itself: it moves, and round 2 repeats round 1
                rows.append((path, cfg, "probe unchanged %d, max diff vs its first round %s" % (
                    s["probe_unchanged"], fmt(s["max_diff_vs_reference"], "%.2e")),
                    s["probe_unchanged"] == 0 and (s["max_diff_vs_reference"] or 0.0) <= tol))
                continue
            ok = (s["handler_misses"] == 0 and s["probe_unchanged"] == 0 and s["max_diff_vs_reference"] is not None
                  and s["max_diff_vs_reference"] <= tol)
            vs = {"skinlab_cor": "its first round", "skinlab_blend": "the Armature LBS/PV mix"}.get(cfg, "Armature")
            rows.append((path, cfg, ("handler missed %d, probe unchanged %d, max diff vs " + vs + " %s (tolerance "
                                     "%.0e), vs previous pose %s") % (s["handler_misses"], s["probe_unchanged"],
                                                   fmt(s["max_diff_vs_reference"], "%.2e"), tol,
                                                   fmt(s["max_diff_vs_previous_pose"], "%.2e")), ok))
    return rows


def fmt(v, f="%.2f"):
    return "-" if v is None else f % v


def main():
    args = parse_args()
    os.makedirs(args.out, exist_ok=True)
    version = "%d.%d.%d" % tuple(bpy.app.version[:3])
    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    load_start = os.getloadavg()[0]
    print("Blender benchmark on Blender %s (%s, %d CPUs, load average %.2f)" % (version, cpu, os.cpu_count() or 0,
                                                                            load_start))
    skinlab, skinlab_error = None, None
    try:
        skinlab = enable_addon(args.addon_path)
    except Exception as ex:  # still time the Armature modifier; the run fails at the end
        skinlab_error = "%s: %s" % (type(ex).__name__, ex)
        print("  Skinlab unavailable:", skinlab_error)
    sizes = [int(s) for s in args.sizes.split(",") if s.strip()]
    results = []
    for n in sizes:
        print("size %d" % n)
        res = bench_size(n, skinlab, skinlab_error, args)
        res["ratios"] = ratios(res)
        results.append(res)
        for path, p in res["paths"].items():
            print("  %-5s " % path + "  ".join("%s %s ms" % (c, fmt(s["median_ms"])) for c, s in p.items()))
    clear_scene()

    # Targets (pose-edit path): apply to Blender 5.2; elsewhere listed for information.
    applies = tuple(bpy.app.version[:2]) == TARGET_VERSION
    targets = []
    for r in results:
        n, rp = r["scene"]["vertices"], r["ratios"]["pose"]
        if n >= 900000:  # the 1M-vertex targets
            if "skinlab_dqs_over_armature_pv" in rp:
                v = rp["skinlab_dqs_over_armature_pv"]
                targets.append(("Skinlab DQS <= %.1f x Armature Preserve Volume (%d vertices)"
                                % (TARGET_DQS_VS_PV, n), v, v <= TARGET_DQS_VS_PV))
            if "skinlab_lbs_over_armature_lbs" in rp:
                v = rp["skinlab_lbs_over_armature_lbs"]
                targets.append(("Skinlab LBS <= %.1f x Armature LBS (%d vertices)" % (TARGET_LBS_VS_ARM, n), v,
                                v <= TARGET_LBS_VS_ARM))
        elif n <= 100000:  # the 50k-vertex target
            for cfg in ("skinlab_lbs", "skinlab_dqs"):
                m = r["paths"]["pose"].get(cfg, {}).get("median_ms")
                if m is not None:
                    targets.append(("%s <= %.0f ms an update (%d vertices)" % (NAMES[cfg], TARGET_SMALL_MS, n), m,
                                    m <= TARGET_SMALL_MS))
    checks = []
    for r in results:
        for row in check_rows(r, 1e-4 * 4.0):  # the tree is about 4 units tall
            checks.append((r["scene"]["vertices"],) + row)

    doc = {"benchmark": "skinlab blender", "blender": version, "blender_version_string": bpy.app.version_string,
           "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "cpu": cpu, "logical_cpus": os.cpu_count(),
           "python": platform.python_version(), "load_average_1min": [load_start, os.getloadavg()[0]], "rounds": args.rounds, "warmup_updates": WARMUP,
           "skinlab_error": skinlab_error, "sizes": results,
           "targets_apply": applies,
           "targets": [{"target": t, "value": v, "pass": ok} for t, v, ok in targets],
           "checks": [{"vertices": n, "path": p, "config": c, "detail": d, "pass": ok} for n, p, c, d, ok in checks]}
    jpath = os.path.join(args.out, "blender-%s.json" % version)
    with open(jpath, "w") as f:
        json.dump(doc, f, indent=1, default=lambda o: list(o) if hasattr(o, "__iter__") else str(o))
    mpath = os.path.join(args.out, "blender-%s.md" % version)
    with open(mpath, "w") as f:
        f.write(markdown(doc))
    print(open(mpath).read())
    print("wrote %s\nwrote %s" % (jpath, mpath))
    failed = skinlab_error is not None or not all(ok for *_, ok in checks)
    if failed:
        print("bench: Skinlab unavailable or a check failed (see above)", file=sys.stderr)
    sys.stdout.flush()
    sys.exit(1 if failed else 0)


NAMES = {"armature_lbs": "Armature modifier", "armature_pv": "Armature, Preserve Volume",
         "skinlab_lbs": "Skinlab LBS", "skinlab_dqs": "Skinlab DQS", "skinlab_blend": "Skinlab BLEND",
         "skinlab_cor": "Skinlab COR"}


def markdown(doc):
    L = ["# Skinlab Blender benchmark: Blender %s" % doc["blender_version_string"], "",
         "%s, %s logical CPUs (1-minute load average %.1f at the start, %.1f at the end); %s. Milliseconds from a "
         "change to the evaluated mesh; median of all updates of %d rounds (after %d warm-up updates a block)."
         % (doc["cpu"], doc["logical_cpus"], doc["load_average_1min"][0], doc["load_average_1min"][1], doc["date"],
            doc["rounds"], doc["warmup_updates"]), ""]
    if doc["skinlab_error"]:
        L += ["**Skinlab could not be loaded**: %s" % doc["skinlab_error"], ""]
    for r in doc["sizes"]:
        s = r["scene"]
        L += ["## %d vertices, %d bones, %d influences a vertex" % (s["vertices"], s["bones"],
                                                                  s["influences_per_vertex"]), ""]
        L += ["| path | %s |" % " | ".join("%s ms" % NAMES[c] for c in NAMES),
              "|---|" + "---|" * len(NAMES)]
        for stat, what in (("median_ms", "median"), ("min_ms", "best")):
            for path, p in r["paths"].items():
                label = "pose edit (view_layer.update)" if path == "pose" else "frame change (frame_set)"
                L.append("| %s, %s | %s |" % (label, what, " | ".join(fmt(p.get(c, {}).get(stat)) for c in NAMES)))
        L += ["", "Ratios of the medians:", "", "| path | Skinlab DQS / Armature PV | Skinlab LBS / Armature | Armature PV / LBS | "
              "Skinlab DQS / LBS |", "|---|---|---|---|---|"]
        for path, q in r["ratios"].items():
            L.append("| %s | %s | %s | %s | %s |" % (path, fmt(q.get("skinlab_dqs_over_armature_pv")),
                                                     fmt(q.get("skinlab_lbs_over_armature_lbs")),
                                                     fmt(q.get("armature_pv_over_lbs")),
                                                     fmt(q.get("skinlab_dqs_over_lbs"))))
        for path, p in r["paths"].items():
            h = [(NAMES[c], p[c].get("handler_median_ms")) for c in SKINLAB_METHODS if c in p]
            if h:
                L.append("%s: of each update, Skinlab's handler (pose read, kernel, attribute write) took %s; the "
                         "rest is Blender's evaluation." % (path, ", ".join("%s %s ms" % (n, fmt(v)) for n, v in h)))
        L.append("")
        if r.get("skinlab_add_ms") is not None:
            L.append("Skinlab bind (`skinlab.add` on an unbound object: read vertex groups, bind, first deform and "
                     "write): %.0f ms (each: %s); `skinlab.deform` call alone (pose + kernel, nothing written): "
                     "%.2f ms." % (r["skinlab_add_ms"], ", ".join("%.0f" % x for x in r["skinlab_add_ms_all"]),
                                   r["skinlab_deform_call_ms"]))
        if r.get("skinlab_cor_precompute_ms"):
            L.append("COR precompute (`skl_bind_compute_cor` on the mesh's triangles, once a bind): %s ms." % ", ".join(
                "%.0f" % x for x in r["skinlab_cor_precompute_ms"]))
        L.append("Scene built in %.2f s (vertex groups %.2f s, %d VertexGroup.add batches). LBS vs Preserve Volume "
                 "differ by up to %.3g." % (s["build_s"], s["vertex_groups_s"], s["vertex_group_batches"],
                                            r["lbs_vs_preserve_volume_max_diff"]))
        L.append("")
    L += ["## Targets (pose edit path%s)" % ("" if doc["targets_apply"] else "; they apply to Blender 5.2, listed "
                                                                              "here for information"), "",
          "| target | measured | result |", "|---|---|---|"]
    for t in doc["targets"]:
        L.append("| %s | %.2f | %s |" % (t["target"], t["value"], ("PASS" if t["pass"] else "FAIL")
                                         if doc["targets_apply"] else ("(pass)" if t["pass"] else "(fail)")))
    L += ["", "## Checks", "", "| vertices | path | config | detail | result |", "|---|---|---|---|---|"]
    for c in doc["checks"]:
        L.append("| %d | %s | %s | %s | %s |" % (c["vertices"], c["path"], c["config"], c["detail"],
                                                 "PASS" if c["pass"] else "FAIL"))
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    main()
