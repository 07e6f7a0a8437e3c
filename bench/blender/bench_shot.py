"""Skinlab's shot benchmark: one armature skinning many meshes, a frame change to every evaluated mesh.

    blender --background --factory-startup --python-exit-code 1 --python bench/blender/bench_shot.py -- \
        [--out build/bench] [--shapes 1x1000000,20x50000,200x5000,50x1000] [--addon-path build] [--rounds 2]
        [--budget 2.0] [--tag NAME] [--no-reopen]

Writes OUT/shot-VERSION[-TAG].json and .md (VERSION = Blender's X.Y.Z).

The scene (issue 10): one 32-bone armature (a chain up +Z, 0.25 a bone) and N grid meshes ("objects x vertices"),
each a vertical strip of the chain's height, placed on a ring around the chain (each its own location and turn, so
every object has its own placement), with its own mesh datablock and vertex groups: 4 influences a vertex at most,
by the row's distance to each bone's middle, quantised to 1/32 so that the groups fill with a few hundred
VertexGroup.add calls. Every bone is keyframed on frames 1-4 (random turns of 5-25 degrees, fixed seed).

Timed, a frame change: scene.frame_set(next frame) + view_layer.update(), then one evaluated vertex read from every
object (`obj.evaluated_get(depsgraph).data.vertices[probe].co`). Configurations, in one process and scene, two
rounds in opposite orders (medians pool both):
- armature_lbs, armature_pv: Blender's Armature modifier, Preserve Volume off / on;
- floor: Skinlab's output path with nothing else: a frame_change_post handler that writes precomputed positions
  into a point attribute with one foreach_set an object (and tags the mesh), read by a Geometry Nodes Set Position
  modifier; it reads no pose and runs no kernel. The Armature modifiers are off and detached meanwhile;
- skinlab_lbs, skinlab_dqs: Skinlab (DQS against Preserve Volume).
Per object (issue 10's "per-object cost"): (Skinlab - floor - Skinlab's C deform time) / objects, in microseconds.
Also from the frame_change_post handlers alone (a first and a last handler of the benchmark's around them): the same
difference of the handlers' medians, which leaves out Blender's evaluation (the same work for both) and most of the noise.
The C deform time: the add-on's own timing of its C calls in the frame, when it reports one (skinlab.frame_stats),
else the same deforms called again outside the frame (each object's bind and pose, one library call an object).
Binding: skinlab.add on every object (skinlab.add_many where the add-on has it), unbound: LBS twice (the first
Skinlab block, and again at the end after remove), then DQS once. Reopen: the scene saved with Skinlab on, opened again in this process (wm.open_mainfile); timed are
Skinlab's load_post work plus the first update showing the opened frame, and the first frame change after it, each
against a steady frame of the reopened file.
Checked outside the timing: every object's probe moved on every timed frame; Skinlab's evaluated meshes equal the
Armature modifier's for the same frame (LBS within 1e-5 of the mesh's bounding-box diagonal against Preserve Volume
off, DQS within 1e-4 against it on), the floor's equal its precomputed positions, Skinlab's handler ran.
"""
import argparse
import json
import math
import os
import platform
import random
import sys
import tempfile
import time
from array import array

import bpy
from mathutils import Quaternion, Vector

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
N_BONES = 32
BONE_LENGTH = 0.25
HEIGHT = N_BONES * BONE_LENGTH
STRIP_WIDTH = 0.4
RING_RADIUS = 0.5
N_FRAMES = 4
WEIGHT_STEPS = 32
WARMUP = 2
SEED = 2026
FLOOR_ATTRIBUTE = "shot_floor_position"
FLOOR_GROUP = "ShotFloor"
LBS_TOL, DQS_TOL = 1e-5, 1e-4  # of the bounding-box diagonal: the reference tests' tolerances
TARGET_VERSION = (5, 2)
TARGET_VS_FLOOR = 1.5
TARGET_PER_OBJECT_US = 20.0
TARGET_BIND_1M_S = 0.5
TARGET_BIND_200_S = 1.0
TARGET_REOPEN = 2.0
CONFIGS = ("armature_lbs", "armature_pv", "floor", "skinlab_lbs", "skinlab_dqs")
NAMES = {"armature_lbs": "Armature", "armature_pv": "Armature PV", "floor": "floor", "skinlab_lbs": "Skinlab LBS",
         "skinlab_dqs": "Skinlab DQS"}


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="bench_shot.py")
    p.add_argument("--out", default=os.path.join(REPO, "build", "bench"))
    p.add_argument("--shapes", default="1x1000000,20x50000,200x5000,50x1000", help="OBJECTSxVERTICES, comma-separated")
    p.add_argument("--addon-path", default=os.path.join(REPO, "build"), help="folder holding the skinlab package")
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--budget", type=float, default=2.0, help="seconds of timed frames a block a round, at most")
    p.add_argument("--tag", default="", help="suffix of the output files' names (e.g. base)")
    p.add_argument("--no-reopen", action="store_true", help="skip the save-and-reopen measure")
    p.add_argument("--playback", default="", help="a playback_shot.py JSON (bench/run.sh shot makes one just before) "
                   "to put in this benchmark's JSON and table")
    return p.parse_args(argv)


def median(xs):
    t = sorted(xs)
    n = len(t)
    if not n:
        return None
    return t[n // 2] if n % 2 else 0.5 * (t[n // 2 - 1] + t[n // 2])


# ---------------------------------------------------------------------------------------------------------- scene

def clear_scene():
    for ob in list(bpy.data.objects):
        bpy.data.objects.remove(ob, do_unlink=True)
    for coll in (bpy.data.meshes, bpy.data.armatures, bpy.data.actions):
        for d in list(coll):
            coll.remove(d)
    for ng in list(bpy.data.node_groups):
        bpy.data.node_groups.remove(ng)


def grid_size(n_target):
    cols = max(2, int(round(math.sqrt(n_target * STRIP_WIDTH / HEIGHT))))
    rows = max(2, int(round(n_target / cols)))
    return rows, cols


def row_weights(z):
    """{bone: quantised weight} for a vertex at height z: up to 4 bones by distance to their middles."""
    t = z / BONE_LENGTH
    out = {}
    for j in range(int(math.floor(t)) - 2, int(math.floor(t)) + 3):
        if 0 <= j < N_BONES:
            w = max(0.0, 1.4 - abs(t - (j + 0.5)))
            q = int(round(w * WEIGHT_STEPS))
            if q > 0:
                out[j] = q
    strongest = sorted(out.items(), key=lambda kv: -kv[1])[:4]
    return dict(strongest)


def template_mesh(n_target):
    """A grid strip of about n_target vertices with its vertex groups: (mesh, group batches)."""
    rows, cols = grid_size(n_target)
    n = rows * cols
    co = array('f', bytes(12 * n))
    for r in range(rows):
        z = HEIGHT * (r + 0.5) / rows
        for c in range(cols):
            i = 3 * (r * cols + c)
            co[i] = STRIP_WIDTH * (c / (cols - 1) - 0.5)
            co[i + 1] = 0.0
            co[i + 2] = z
    loops = array('i')
    for r in range(rows - 1):
        a, b = r * cols, (r + 1) * cols
        for c in range(cols - 1):
            loops.extend((a + c, a + c + 1, b + c + 1, b + c))
    nf = len(loops) // 4
    mesh = bpy.data.meshes.new("ShotGrid")
    mesh.vertices.add(n)
    mesh.vertices.foreach_set('co', co)
    mesh.loops.add(len(loops))
    mesh.loops.foreach_set('vertex_index', loops)
    mesh.polygons.add(nf)
    mesh.polygons.foreach_set('loop_start', array('i', range(0, len(loops), 4)))
    mesh.polygons.foreach_set('loop_total', array('i', [4]) * nf)
    mesh.update(calc_edges=True)
    batches = {}
    for r in range(rows):
        for bone, q in row_weights(HEIGHT * (r + 0.5) / rows).items():
            batches.setdefault((bone, q), []).extend(range(r * cols, (r + 1) * cols))
    return mesh, batches, rows, cols


def build_scene(n_objects, n_target):
    t0 = time.perf_counter()
    scene = bpy.context.scene
    arm_data = bpy.data.armatures.new("ShotRig")
    arm = bpy.data.objects.new("ShotRig", arm_data)
    scene.collection.objects.link(arm)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode='EDIT')
    prev = None
    for i in range(N_BONES):
        eb = arm_data.edit_bones.new("bone_%02d" % i)
        eb.head, eb.tail = (0, 0, i * BONE_LENGTH), (0, 0, (i + 1) * BONE_LENGTH)
        if prev is not None:
            eb.parent = prev
            eb.use_connect = True
        prev = eb
    bpy.ops.object.mode_set(mode='OBJECT')

    mesh, batches, rows, cols = template_mesh(n_target)
    objs = []
    for k in range(n_objects):
        me = mesh if k == 0 else mesh.copy()
        me.name = "ShotGrid_%03d" % k
        obj = bpy.data.objects.new("ShotGrid_%03d" % k, me)
        scene.collection.objects.link(obj)
        angle = 2.0 * math.pi * k / n_objects
        obj.location = (RING_RADIUS * math.cos(angle), RING_RADIUS * math.sin(angle), 0.0)
        obj.rotation_euler = (0.0, 0.0, angle + 0.5 * math.pi)
        if k == 0:
            groups = [obj.vertex_groups.new(name="bone_%02d" % i) for i in range(N_BONES)]
            for (bone, q), idx in batches.items():
                groups[bone].add(idx, q / WEIGHT_STEPS, 'REPLACE')
        else:  # the same groups and weights: copy the names (the weights came with the mesh copy on 3.x-5.x)
            for i in range(N_BONES):
                if ("bone_%02d" % i) not in obj.vertex_groups:
                    obj.vertex_groups.new(name="bone_%02d" % i)
        mod = obj.modifiers.new("Armature", 'ARMATURE')
        mod.object = arm
        mod.use_vertex_groups = True
        mod.use_bone_envelopes = False
        mod.use_deform_preserve_volume = False
        objs.append(obj)
    # Mesh copies made before the template had its groups would lack weights: they were made after, but check.
    for obj in objs[1:2]:
        v = obj.data.vertices[len(obj.data.vertices) // 2]
        if not v.groups:
            raise RuntimeError("mesh copies lost the vertex weights on this Blender")

    rng = random.Random(SEED)
    for pb in arm.pose.bones:
        pb.rotation_mode = 'QUATERNION'
    for f in range(N_FRAMES):
        for pb in arm.pose.bones:
            axis = Vector((rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-0.3, 0.3))).normalized()
            pb.rotation_quaternion = Quaternion(axis, math.radians(rng.uniform(5, 25)))
            pb.keyframe_insert("rotation_quaternion", frame=1 + f)
    scene.frame_start, scene.frame_end = 1, N_FRAMES
    scene.frame_set(1)
    info = {"objects": n_objects, "vertices_per_object": rows * cols, "rows": rows, "columns": cols,
            "vertices": n_objects * rows * cols, "bones": N_BONES, "influences_per_vertex_max": 4,
            "frames": N_FRAMES, "build_s": round(time.perf_counter() - t0, 3)}
    return arm, objs, info


# ---------------------------------------------------------------------------------------------------------- floor

def _floor_node_group():
    ng = bpy.data.node_groups.get(FLOOR_GROUP)
    if ng is not None:
        return ng
    ng = bpy.data.node_groups.new(FLOOR_GROUP, 'GeometryNodeTree')
    if hasattr(ng, "interface"):
        ng.interface.new_socket(name="Geometry", in_out='INPUT', socket_type='NodeSocketGeometry')
        ng.interface.new_socket(name="Geometry", in_out='OUTPUT', socket_type='NodeSocketGeometry')
    else:
        ng.inputs.new('NodeSocketGeometry', "Geometry")
        ng.outputs.new('NodeSocketGeometry', "Geometry")
    if hasattr(ng, "is_modifier"):
        ng.is_modifier = True
    gin, gout = ng.nodes.new('NodeGroupInput'), ng.nodes.new('NodeGroupOutput')
    setpos = ng.nodes.new('GeometryNodeSetPosition')
    attr = ng.nodes.new('GeometryNodeInputNamedAttribute')
    attr.data_type = 'FLOAT_VECTOR'
    attr.inputs["Name"].default_value = FLOOR_ATTRIBUTE
    out = next((s for s in attr.outputs if s.type == 'VECTOR' and s.enabled), attr.outputs[0])
    ng.links.new(gin.outputs[0], setpos.inputs["Geometry"])
    ng.links.new(out, setpos.inputs["Position"])
    if "Exists" in attr.outputs:
        ng.links.new(attr.outputs["Exists"], setpos.inputs["Selection"])
    ng.links.new(setpos.outputs["Geometry"], gout.inputs[0])
    return ng


class Floor:
    """The design's floor: one foreach_set an object of positions computed beforehand, nothing else."""

    def __init__(self, objs, arm, positions):
        self.objs, self.arm = objs, arm
        self.table = [(o.data, positions[o.name]) for o in objs]  # mesh, {frame: array('f')}
        self.saved = []

    def on(self):
        ng = _floor_node_group()
        for o in self.objs:
            mod = o.modifiers["Armature"]
            self.saved.append((mod.show_viewport, mod.show_render))
            mod.show_viewport = mod.show_render = False
            mod.object = None
            if FLOOR_ATTRIBUTE not in o.data.attributes:
                o.data.attributes.new(FLOOR_ATTRIBUTE, 'FLOAT_VECTOR', 'POINT')
            m = o.modifiers.new("ShotFloor", 'NODES')
            m.node_group = ng
        bpy.app.handlers.frame_change_post.append(self.handler)

    def off(self):
        bpy.app.handlers.frame_change_post.remove(self.handler)
        for o, (sv, sr) in zip(self.objs, self.saved):
            o.modifiers.remove(o.modifiers["ShotFloor"])
            mod = o.modifiers["Armature"]
            mod.object = self.arm
            mod.show_viewport, mod.show_render = sv, sr
        self.saved = []

    def handler(self, scene, depsgraph=None):
        f = scene.frame_current
        for mesh, frames in self.table:
            mesh.attributes[FLOOR_ATTRIBUTE].data.foreach_set('vector', frames[f])
            mesh.update_tag()


# ---------------------------------------------------------------------------------------------------- measuring

def evaluated_positions(obj):
    me = obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
    out = array('f', bytes(12 * len(me.vertices)))
    me.vertices.foreach_get('co', out)
    return out


def max_diff(a, b):
    if len(a) != len(b):
        return float("inf")
    return max(abs(x - y) for x, y in zip(a, b)) if len(a) < 200000 else max(
        abs(a[i] - b[i]) for i in range(0, len(a), 7))


class Block:
    def __init__(self):
        self.times = []
        self.unchanged = 0
        self.misses = 0
        self.diff = None
        self.c_ms = []
        self.handler_ms = []
        self.handler_cpu_ms = []

    def summary(self):
        return {"median_ms": median(self.times), "min_ms": min(self.times) if self.times else None,
                "frames": len(self.times), "probe_unchanged": self.unchanged, "handler_misses": self.misses,
                "max_diff_vs_reference": self.diff, "c_deform_median_ms": median(self.c_ms),
                "handlers_median_ms": median(self.handler_ms),
                "handlers_min_ms": min(self.handler_ms) if self.handler_ms else None,
                "handlers_cpu_median_ms": median(self.handler_cpu_ms)}


class HandlerClock:
    """The wall and CPU (this thread's) time of every frame_change_post handler of a frame change, between a
    first and a last handler of its own: the Python part of a frame (the floor's writes, or Skinlab's driver with
    its C call), apart from Blender's evaluation. On a shared machine its medians move far less than a whole frame's."""

    def __init__(self):
        self.t = None

    def first(self, *_a):
        self.t = (time.perf_counter(), time.thread_time())

    def last(self, *_a):
        if self.t is not None:
            self.ms = 1e3 * (time.perf_counter() - self.t[0])
            self.cpu_ms = 1e3 * (time.thread_time() - self.t[1])
        self.t = None

    def on(self):
        fc = bpy.app.handlers.frame_change_post
        fc.insert(0, self.first)
        fc.append(self.last)

    def off(self):
        fc = bpy.app.handlers.frame_change_post
        for h in (self.first, self.last):
            if h in fc:
                fc.remove(h)


def frame_step(scene, view_layer, objs, probe, frame):
    """One timed frame change; returns (ms, probes)."""
    t0 = time.perf_counter()
    scene.frame_set(frame)
    view_layer.update()
    dg = bpy.context.evaluated_depsgraph_get()
    probes = [o.evaluated_get(dg).data.vertices[probe].co[2] for o in objs]
    return 1e3 * (time.perf_counter() - t0), probes


def deform_counts(skinlab, objs):
    return sum(skinlab.status(o)["deform_count"] for o in objs)


def frame_stats(skinlab):
    fn = getattr(skinlab, "frame_stats", None) if skinlab is not None else None
    return fn() if fn is not None else None


def c_deform_offline(skinlab, objs, method):
    """The C deform time of an add-on that does not report one (the session's base code): each object's bind
    deformed by its last pose, one library call an object."""
    bc, native = getattr(skinlab, "bindcache", None), getattr(skinlab, "native", None)
    if bc is None or native is None:
        return None
    work = []
    for o in objs:
        e = bc.peek(o)
        if e is None or e.bind is None or e.last_matrices is None:
            return None
        work.append((e.bind, e.last_matrices, array('f', bytes(12 * e.bind.vertex_count))))
    ctx = native.context()
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        for bind, m, out in work:
            bind.deform(ctx, method, m, out)
        times.append(1e3 * (time.perf_counter() - t0))
    return median(times)


def run_block(blk, objs, probe, budget, refs, ref_key, skinlab=None, method=None):
    """Time frame changes cycling the keyed frames. refs[ref_key][frame][name]: reference positions (recorded when
    missing, else compared)."""
    start = time.perf_counter()
    last = None
    seen = set()
    i = -WARMUP
    min_frames = 6
    clock = HandlerClock()
    clock.on()
    try:
        _frames(blk, objs, probe, budget, refs, ref_key, skinlab, clock, start, last, seen, i, min_frames)
    finally:
        clock.off()
    if skinlab is not None and not blk.c_ms:
        c = c_deform_offline(skinlab, objs, method)
        if c is not None:
            blk.c_ms.append(c)


def _frames(blk, objs, probe, budget, refs, ref_key, skinlab, clock, start, last, seen, i, min_frames):
    scene, view_layer = bpy.context.scene, bpy.context.view_layer
    while True:
        if i >= 0 and ((i >= min_frames and time.perf_counter() - start > budget) or i >= 40):
            break
        frame = 1 + (scene.frame_current % N_FRAMES)  # always another frame
        before = deform_counts(skinlab, objs) if skinlab else 0
        dt, probes = frame_step(scene, view_layer, objs, probe, frame)
        if i == -WARMUP and dt > 400.0:
            min_frames, i = N_FRAMES, -1
        if i >= 0:
            blk.times.append(dt)
            if getattr(clock, "ms", None) is not None:
                blk.handler_ms.append(clock.ms)
                blk.handler_cpu_ms.append(clock.cpu_ms)
                clock.ms = None
            if last is not None:
                blk.unchanged += sum(1 for a, b in zip(probes, last) if a == b)
            if skinlab is not None:
                if deform_counts(skinlab, objs) - before < len(objs):
                    blk.misses += 1
                st = frame_stats(skinlab)
                if st is not None and st.get("c_ms") is not None:
                    blk.c_ms.append(st["c_ms"])
            if frame not in seen:  # the first timed visit of a frame: full check, outside the timing
                seen.add(frame)
                table = refs.setdefault(ref_key, {}).setdefault(frame, {})
                check = objs if len(objs) <= 50 else objs[::max(1, len(objs) // 50)]
                if not table:
                    for o in objs:
                        table[o.name] = evaluated_positions(o)
                else:
                    for o in check:
                        d = max_diff(evaluated_positions(o), table[o.name])
                        blk.diff = d if blk.diff is None else max(blk.diff, d)
        last = probes
        i += 1


def enable_addon(addon_path):
    import addon_utils
    if addon_path not in sys.path:
        sys.path.insert(0, addon_path)
    mod = addon_utils.enable("skinlab", default_set=True, handle_error=None)
    if mod is None:
        raise RuntimeError("could not enable the skinlab add-on from %s" % addon_path)
    import skinlab
    return skinlab


def skinlab_add_all(skinlab, objs, method):
    """skinlab.add on every object; one call for all where the API takes a list."""
    t0 = time.perf_counter()
    if getattr(skinlab, "add_many", None) is not None:
        skinlab.add_many(objs, method=method)
    else:
        for o in objs:
            skinlab.add(o, method=method)
    return time.perf_counter() - t0


def skinlab_remove_all(skinlab, objs):
    for o in objs:
        if skinlab.status(o)["active"]:
            skinlab.remove(o)


def bench_shape(n_objects, n_vertices, skinlab, args):
    clear_scene()
    arm, objs, info = build_scene(n_objects, n_vertices)
    print("  scene: %d x %d vertices (%d rows x %d columns), built in %.1f s" % (
        n_objects, info["vertices_per_object"], info["rows"], info["columns"], info["build_s"]), flush=True)
    probe = (info["rows"] * 3 // 4) * info["columns"] + info["columns"] // 2
    me0 = objs[0].data
    lo = [min(v.co[i] for v in me0.vertices) for i in range(3)] if len(me0.vertices) <= 50000 else [
        -0.5 * STRIP_WIDTH, 0.0, 0.0]
    hi = [max(v.co[i] for v in me0.vertices) for i in range(3)] if len(me0.vertices) <= 50000 else [
        0.5 * STRIP_WIDTH, 0.0, HEIGHT]
    diag = math.sqrt(sum((h - l) ** 2 for h, l in zip(hi, lo)))
    bpy.context.view_layer.update()
    refs, blocks = {}, {}
    binds_s = []
    floor = None
    configs = list(CONFIGS) if skinlab is not None else [c for c in CONFIGS if not c.startswith("skinlab")]
    for rnd in range(args.rounds):
        order = configs if rnd % 2 == 0 else list(reversed(configs))
        # The floor needs the Armature modifier's positions: record them first in round 1.
        if rnd == 0:
            order = ["armature_lbs"] + [c for c in order if c != "armature_lbs"]
        for cfg in order:
            blk = blocks.setdefault(cfg, Block())
            if skinlab is not None and not cfg.startswith("skinlab"):
                skinlab_remove_all(skinlab, objs)
            if cfg.startswith("armature"):
                for o in objs:
                    o.modifiers["Armature"].use_deform_preserve_volume = cfg == "armature_pv"
                run_block(blk, objs, probe, args.budget, refs, "lbs" if cfg == "armature_lbs" else "pv")
            elif cfg == "floor":
                for o in objs:
                    o.modifiers["Armature"].use_deform_preserve_volume = False
                floor = Floor(objs, arm, {o.name: {f: refs["lbs"][f][o.name] for f in refs["lbs"]} for o in objs})
                floor.on()
                try:
                    run_block(blk, objs, probe, args.budget, refs, "lbs")
                finally:
                    floor.off()
            else:
                method = "LBS" if cfg == "skinlab_lbs" else "DQS"
                for o in objs:
                    o.modifiers["Armature"].use_deform_preserve_volume = False
                fresh = not any(skinlab.status(o)["active"] for o in objs)
                dt = skinlab_add_all(skinlab, objs, method)
                if fresh:
                    binds_s.append(dt)
                run_block(blk, objs, probe, args.budget, refs, "lbs" if method == "LBS" else "pv", skinlab, method)
                for o in objs:
                    st = skinlab.status(o)
                    if st["error"]:
                        blk.misses += 1
                        print("  %s: %s" % (o.name, st["status"]))
    # The bind once more, on objects made unbound by remove; and a DQS bind (Blender's DQS sign rule follows each
    # vertex's own group order, which a bulk read does not give).
    binds_dqs_s = []
    if skinlab is not None:
        skinlab_remove_all(skinlab, objs)
        binds_s.append(skinlab_add_all(skinlab, objs, "LBS"))
        skinlab_remove_all(skinlab, objs)
        binds_dqs_s.append(skinlab_add_all(skinlab, objs, "DQS"))
    res = {"scene": info, "bbox_diagonal": diag, "configs": {c: blocks[c].summary() for c in configs}}
    med = {c: res["configs"][c]["median_ms"] for c in configs}
    r = {}
    if med.get("floor"):
        for c in ("skinlab_lbs", "skinlab_dqs", "armature_lbs", "armature_pv"):
            if med.get(c):
                r[c + "_over_floor"] = med[c] / med["floor"]
    for s, a in (("skinlab_lbs", "armature_lbs"), ("skinlab_dqs", "armature_pv")):
        if med.get(s) and med.get(a):
            r[s + "_over_" + a] = med[s] / med[a]
    res["ratios"] = r
    per = {}
    for c in ("skinlab_lbs", "skinlab_dqs"):
        s = res["configs"].get(c)
        if s and s["median_ms"] is not None and med.get("floor") and s["c_deform_median_ms"] is not None:
            per[c] = 1e3 * (s["median_ms"] - med["floor"] - s["c_deform_median_ms"]) / n_objects
    res["per_object_us"] = per
    # The same from the handlers' time alone (HandlerClock): Skinlab's frame_change_post work less its C call, less
    # the floor's handler, an object; Blender's evaluation, the same for both, and most of the noise left out.
    per_h = {}
    fh = res["configs"].get("floor", {}).get("handlers_median_ms")
    for c in ("skinlab_lbs", "skinlab_dqs"):
        s = res["configs"].get(c)
        if s and s["handlers_median_ms"] is not None and fh is not None and s["c_deform_median_ms"] is not None:
            per_h[c] = 1e3 * (s["handlers_median_ms"] - fh - s["c_deform_median_ms"]) / n_objects
    res["per_object_handler_us"] = per_h
    res["c_deform_source"] = "skinlab.frame_stats" if frame_stats(skinlab) is not None else "offline, per object"
    res["bind_s"] = binds_s
    res["bind_dqs_s"] = binds_dqs_s
    if skinlab is not None and not args.no_reopen:
        res["reopen"] = reopen(skinlab, [o.name for o in objs], probe, args)
        objs = arm = None
    # Correctness rows
    checks = []
    for c in configs:
        s = res["configs"][c]
        tol = {"armature_lbs": 0.0, "armature_pv": 0.0, "floor": 0.0,
               "skinlab_lbs": LBS_TOL * diag, "skinlab_dqs": DQS_TOL * diag}[c]
        d = s["max_diff_vs_reference"]
        # The Armature modifier's first round records the references: with one round it has nothing to repeat.
        recorded = c.startswith("armature") and args.rounds == 1
        ok = (s["probe_unchanged"] == 0 and s["handler_misses"] == 0 and
              ((d is not None and d <= tol) or (d is None and recorded)))
        checks.append({"config": c, "pass": ok, "detail": "probe unchanged %d, handler misses %d, max diff vs "
                       "reference %s (tolerance %.2e)" % (s["probe_unchanged"], s["handler_misses"],
                                                          fmt(s["max_diff_vs_reference"], "%.2e"), tol)})
    if "reopen" in res:
        rp = res["reopen"]
        checks.append({"config": "reopen", "pass": rp["ok"], "detail": rp["detail"]})
    res["checks"] = checks
    return res


def reopen(skinlab, names, probe, args):
    """Save with Skinlab on, open again, time the first frame shown and the first frame change."""
    scene = bpy.context.scene
    path = os.path.join(tempfile.mkdtemp(prefix="skinlab-shot-"), "shot.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path, copy=True)
    marks = {}

    def first(*_a):
        marks["t0"] = time.perf_counter()

    def last(*_a):
        marks["t1"] = time.perf_counter()
    first.__name__, last.__name__ = "_shot_load_first", "_shot_load_last"
    lp = bpy.app.handlers.load_post
    lp.insert(0, first)
    lp.append(last)
    try:
        t0 = time.perf_counter()
        bpy.ops.wm.open_mainfile(filepath=path)
        open_s = time.perf_counter() - t0
    finally:
        for h in (first, last):
            if h in lp:
                lp.remove(h)
    scene = bpy.context.scene
    view_layer = bpy.context.view_layer
    objs = [bpy.data.objects[n] for n in names]
    load_ms = 1e3 * (marks.get("t1", 0.0) - marks.get("t0", 0.0))
    t0 = time.perf_counter()
    view_layer.update()
    dg = bpy.context.evaluated_depsgraph_get()
    shown = [o.evaluated_get(dg).data.vertices[probe].co[2] for o in objs]
    show_ms = 1e3 * (time.perf_counter() - t0)
    binds_before = sum(skinlab.status(o)["bind_count"] for o in objs)
    frame = 1 + (scene.frame_current % N_FRAMES)
    first_ms, probes = frame_step(scene, view_layer, objs, probe, frame)
    binds_first = sum(skinlab.status(o)["bind_count"] for o in objs)
    steady = []
    for _ in range(8):
        frame = 1 + (scene.frame_current % N_FRAMES)
        dt, p2 = frame_step(scene, view_layer, objs, probe, frame)
        steady.append(dt)
    st = median(steady)
    moved = sum(1 for a, b in zip(probes, shown) if a != b)
    errors = [o.name for o in objs if skinlab.status(o)["error"]]
    ok = moved == len(objs) and not errors
    first_frame_ms = load_ms + show_ms
    return {"open_s": open_s, "skinlab_load_post_ms": load_ms, "show_ms": show_ms,
            "first_frame_ms": first_frame_ms, "first_change_ms": first_ms, "steady_ms": st,
            "first_frame_over_steady": first_frame_ms / st if st else None,
            "first_change_over_steady": first_ms / st if st else None,
            "binds_before_first_change": binds_before, "binds_after_first_change": binds_first - binds_before,
            "restored": getattr(skinlab, "frame_stats", None) is not None and (skinlab.frame_stats() or {}).get(
                "restored"),
            "ok": ok, "detail": "objects moved on the first frame change %d of %d; errors %s" % (
                moved, len(objs), ", ".join(errors[:3]) or "none")}


def fmt(v, f="%.2f"):
    return "-" if v is None else f % v


def cpu_name():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def cpu_flags():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("flags"):
                    have = set(line.split(":", 1)[1].split())
                    return [x for x in ("avx2", "fma", "avx512f", "avx512bw", "avx512vl") if x in have]
    except OSError:
        pass
    return []


def main():
    args = parse_args()
    os.makedirs(args.out, exist_ok=True)
    version = "%d.%d.%d" % tuple(bpy.app.version[:3])
    load0 = os.getloadavg()[0]
    print("Shot benchmark on Blender %s (%s, %d CPUs, load %.2f)" % (version, cpu_name(), os.cpu_count() or 0, load0))
    skinlab, err = None, None
    try:
        skinlab = enable_addon(args.addon_path)
    except Exception as ex:
        err = "%s: %s" % (type(ex).__name__, ex)
        print("  Skinlab unavailable:", err)
    shapes = []
    for s in args.shapes.split(","):
        if s.strip():
            a, b = s.lower().split("x")
            shapes.append((int(a), int(b)))
    results = []
    for n_obj, n_vert in shapes:
        print("shape %d x %d" % (n_obj, n_vert), flush=True)
        res = bench_shape(n_obj, n_vert, skinlab, args)
        results.append(res)
        print("  " + "  ".join("%s %s ms" % (c, fmt(s["median_ms"])) for c, s in res["configs"].items()), flush=True)
        print("  ratios %s; per object us %s; bind s %s" % (
            {k: round(v, 3) for k, v in res["ratios"].items()}, {k: round(v, 1) for k, v in
                                                                res["per_object_us"].items()},
            [round(x, 3) for x in res["bind_s"]]), flush=True)
        if "reopen" in res:
            print("  reopen: %s" % {k: (round(v, 3) if isinstance(v, float) else v) for k, v in res["reopen"].items()})
    clear_scene()
    applies = tuple(bpy.app.version[:2]) == TARGET_VERSION
    targets = []
    for r in results:
        sc = r["scene"]
        shape = "%dx%d" % (sc["objects"], sc["vertices_per_object"])
        for c in ("skinlab_lbs", "skinlab_dqs"):
            v = r["ratios"].get(c + "_over_floor")
            if v is not None:
                targets.append(("%s <= %.1f x floor (%s)" % (NAMES[c], TARGET_VS_FLOOR, shape), v,
                                v <= TARGET_VS_FLOOR))
            v = r["per_object_us"].get(c)
            if v is not None:
                targets.append(("%s per-object cost <= %.0f us (%s)" % (NAMES[c], TARGET_PER_OBJECT_US, shape), v,
                                v <= TARGET_PER_OBJECT_US))
            v = r.get("per_object_handler_us", {}).get(c)
            if v is not None:
                targets.append(("%s per-object cost, handlers only, <= %.0f us (%s)" % (
                    NAMES[c], TARGET_PER_OBJECT_US, shape), v, v <= TARGET_PER_OBJECT_US))
        if r["bind_s"]:
            b = min(r["bind_s"])
            if sc["vertices_per_object"] >= 900000:
                targets.append(("bind <= %.1f s (%s)" % (TARGET_BIND_1M_S, shape), b, b <= TARGET_BIND_1M_S))
            if sc["objects"] >= 200:
                targets.append(("bind <= %.1f s (%s)" % (TARGET_BIND_200_S, shape), b, b <= TARGET_BIND_200_S))
        rp = r.get("reopen")
        if rp:
            worst = max(rp["first_frame_over_steady"] or 0, rp["first_change_over_steady"] or 0)
            targets.append(("reopen: first frame and first frame change <= %.0f x a steady frame (%s)"
                            % (TARGET_REOPEN, shape), worst, worst <= TARGET_REOPEN))
    playback = None
    if args.playback:
        try:
            with open(args.playback) as f:
                playback = json.load(f)
        except (OSError, ValueError) as ex:
            playback = {"error": "cannot read %s: %s" % (args.playback, ex)}
        for s, a in (("skinlab_lbs", "armature_lbs"), ("skinlab_dqs", "armature_pv")):
            v = (playback.get("ratios") or {}).get(s + "_over_" + a)
            targets.append(("playback: %s fps >= %s fps (%s, %s)" % (
                NAMES[s], NAMES[a], playback.get("shape", "?"), "timer-driven frame steps in a viewport under Xvfb"),
                v if v is not None else 0.0, v is not None and v >= 1.0))
    doc = {"benchmark": "skinlab shot", "blender": version, "blender_version_string": bpy.app.version_string,
           "tag": args.tag, "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "cpu": cpu_name(),
           "cpu_flags": cpu_flags(), "logical_cpus": os.cpu_count(), "load_average_1min": [load0, os.getloadavg()[0]],
           "rounds": args.rounds, "skinlab_error": err, "shapes": results, "playback": playback,
           "targets_apply": applies,
           "targets": [{"target": t, "value": v, "pass": ok} for t, v, ok in targets]}
    name = "shot-%s%s" % (version, "-" + args.tag if args.tag else "")
    jpath = os.path.join(args.out, name + ".json")
    with open(jpath, "w") as f:
        json.dump(doc, f, indent=1)
    mpath = os.path.join(args.out, name + ".md")
    with open(mpath, "w") as f:
        f.write(markdown(doc))
    print(open(mpath).read())
    print("wrote %s\nwrote %s" % (jpath, mpath))
    failed = err is not None or not all(c["pass"] for r in results for c in r["checks"])
    if failed:
        print("bench_shot: Skinlab unavailable or a check failed (see above)", file=sys.stderr)
    sys.stdout.flush()
    sys.exit(1 if failed else 0)


def markdown(doc):
    L = ["# Skinlab shot benchmark: Blender %s%s" % (doc["blender_version_string"],
                                                    " (%s)" % doc["tag"] if doc["tag"] else ""), "",
         "%s (%s), %s logical CPUs, load %.1f at the start and %.1f at the end; %s. Median ms from a frame change to "
         "every object's evaluated mesh, %d rounds." % (doc["cpu"], " ".join(doc["cpu_flags"]), doc["logical_cpus"],
                                                         doc["load_average_1min"][0], doc["load_average_1min"][1],
                                                         doc["date"], doc["rounds"]), ""]
    if doc["skinlab_error"]:
        L += ["**Skinlab could not be loaded**: %s" % doc["skinlab_error"], ""]
    L += ["| objects x vertices | %s | LBS / floor | DQS / floor | LBS / Armature | DQS / PV | C deform LBS ms | "
          "per object LBS us | per object DQS us | per object LBS us (handlers) | per object DQS us (handlers) | "
          "bind s (LBS) | bind s (DQS) |" % " | ".join(NAMES[c] for c in CONFIGS),
          "|---|" + "---|" * (len(CONFIGS) + 11)]
    for r in doc["shapes"]:
        sc, q, c = r["scene"], r["ratios"], r["configs"]
        ph = r.get("per_object_handler_us", {})
        L.append("| %d x %d | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
            sc["objects"], sc["vertices_per_object"],
            " | ".join(fmt(c.get(k, {}).get("median_ms")) for k in CONFIGS),
            fmt(q.get("skinlab_lbs_over_floor")), fmt(q.get("skinlab_dqs_over_floor")),
            fmt(q.get("skinlab_lbs_over_armature_lbs")), fmt(q.get("skinlab_dqs_over_armature_pv")),
            fmt(c.get("skinlab_lbs", {}).get("c_deform_median_ms")),
            fmt(r["per_object_us"].get("skinlab_lbs"), "%.1f"), fmt(r["per_object_us"].get("skinlab_dqs"), "%.1f"),
            fmt(ph.get("skinlab_lbs"), "%.1f"), fmt(ph.get("skinlab_dqs"), "%.1f"),
            ", ".join("%.2f" % b for b in r["bind_s"]) or "-", ", ".join("%.2f" % b for b in r.get("bind_dqs_s", []))
            or "-"))
    L += ["", "C deform time: %s. Per object: (Skinlab - floor - C deform) / objects, from whole frames; "
          "(handlers): the same from the frame_change_post handlers' time alone (Blender's evaluation left out)."
          % ", ".join(sorted(set(r["c_deform_source"] for r in doc["shapes"]))), ""]
    ro = [r for r in doc["shapes"] if r.get("reopen")]
    if ro:
        L += ["Reopen (saved with Skinlab LBS on, opened again in the same process):", "",
              "| objects x vertices | open s | Skinlab load_post ms | first update ms | first frame change ms | "
              "steady ms | first frame / steady | first change / steady | binds on the first change |",
              "|---|---|---|---|---|---|---|---|---|"]
        for r in ro:
            p = r["reopen"]
            L.append("| %d x %d | %.2f | %.1f | %.1f | %.1f | %.1f | %s | %s | %d |" % (
                r["scene"]["objects"], r["scene"]["vertices_per_object"], p["open_s"], p["skinlab_load_post_ms"],
                p["show_ms"], p["first_change_ms"], p["steady_ms"], fmt(p["first_frame_over_steady"]),
                fmt(p["first_change_over_steady"]), p["binds_after_first_change"]))
        L.append("")
    pb = doc.get("playback")
    if pb:
        fm, ratio = pb.get("fps_median") or {}, pb.get("ratios") or {}
        runs = max([len(v) for v in (pb.get("fps_runs") or {}).values()] or [0])
        L += ["Viewport playback (bench/blender/playback_shot.py, %s; %s; %s): frames a second, median of %d runs:"
              % (pb.get("shape", "?"), pb.get("method", "?"), pb.get("date", "?"), runs), "",
              "| Armature | Skinlab LBS | Armature PV | Skinlab DQS | LBS / Armature | DQS / PV |",
              "|---|---|---|---|---|---|",
              "| %s | %s | %s | %s | %s | %s |" % (
                  fmt(fm.get("armature_lbs")), fmt(fm.get("skinlab_lbs")), fmt(fm.get("armature_pv")),
                  fmt(fm.get("skinlab_dqs")), fmt(ratio.get("skinlab_lbs_over_armature_lbs")),
                  fmt(ratio.get("skinlab_dqs_over_armature_pv")))]
        if pb.get("error"):
            L += ["", "Playback error: %s" % pb["error"]]
        L.append("")
    L += ["## Targets%s" % ("" if doc["targets_apply"] else " (they apply to Blender 5.2; for information)"), "",
          "| target | measured | result |", "|---|---|---|"]
    for t in doc["targets"]:
        L.append("| %s | %.3g | %s |" % (t["target"], t["value"], ("PASS" if t["pass"] else "FAIL")
                                         if doc["targets_apply"] else ("(pass)" if t["pass"] else "(fail)")))
    L += ["", "## Checks", "", "| shape | config | detail | result |", "|---|---|---|---|"]
    for r in doc["shapes"]:
        for c in r["checks"]:
            L.append("| %dx%d | %s | %s | %s |" % (r["scene"]["objects"], r["scene"]["vertices_per_object"],
                                                   c["config"], c["detail"], "PASS" if c["pass"] else "FAIL"))
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    main()
