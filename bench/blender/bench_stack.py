"""Skinlab's stack benchmark: deformers before the skinning and the Armature modifier's mask, Skinlab against
Blender's own stack in the same process.

    blender --background --factory-startup --python-exit-code 1 --python bench/blender/bench_stack.py -- \
        [--out build/bench] [--sizes 50000,1000000] [--addon-path build] [--budget 2.5]

Writes OUT/blender-stack-VERSION.json and .md. The scene is bench_blender.py's tree mesh (64 bones, 4 influences a
vertex), with a Displace modifier (direction Normal, no texture) before the Armature modifier. Timed, median ms
from a change to the evaluated mesh:
- "pose": a pose change (the root bone's rotation), as bench_blender.py's pose path: Blender's Armature modifier
  (Preserve Volume off / on) against Skinlab LBS / DQS, whose input is then what the Displace leaves (the AFFINE
  output: per-vertex maps, stack.py);
- "deformer": the Displace strength changes and the pose does not: Blender evaluates the stack; Skinlab has nothing
  to write (its maps hold), so only Blender's evaluation of its node group is timed;
- "mask": no deformer before, the Armature modifier masked by the scene's "blend" group (a ramp along each bone):
  Skinlab's ABSOLUTE output with the library's mask mix.
Checked outside the timing: on the first update of each pose Skinlab's evaluated positions equal Blender's (max
coordinate difference over every k-th vertex), and Skinlab wrote on every pose update (its handler ran).
"""
import argparse
import json
import os
import sys
import time

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import bench_blender as bb  # noqa: E402


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="bench_stack.py")
    p.add_argument("--out", default=os.path.join(bb.REPO, "build", "bench"))
    p.add_argument("--sizes", default="50000,1000000")
    p.add_argument("--addon-path", default=os.path.join(bb.REPO, "build"))
    p.add_argument("--budget", type=float, default=2.5)
    return p.parse_args(argv)


def time_strength(obj, disp, skinlab, budget):
    """Median ms of a Displace strength change to the evaluated mesh, and how often Skinlab wrote meanwhile."""
    times, writes = [], 0
    before = skinlab.status(obj)["deform_count"] if skinlab and skinlab.status(obj)["active"] else None
    strength = disp.strength
    start = time.perf_counter()
    for i in range(40):
        if i >= 7 and time.perf_counter() - start > budget:
            break
        disp.strength = 0.01 + 0.002 * (i % 5)
        t0 = time.perf_counter()
        bpy.context.view_layer.update()
        me = obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
        _ = me.vertices[7].co[0]
        if i >= bb.WARMUP:
            times.append(1e3 * (time.perf_counter() - t0))
    if before is not None:
        writes = skinlab.status(obj)["deform_count"] - before
    # Back to the strength the pose blocks' references were taken at (the next block compares with them).
    disp.strength = strength
    bpy.context.view_layer.update()
    times.sort()
    return times[len(times) // 2], writes


def bench_size(n, skinlab, args):
    bb.clear_scene()
    obj, arm, info = bb.build_scene(n)
    arm_mod = obj.modifiers["Armature"]
    disp = obj.modifiers.new("Displace", 'DISPLACE')
    disp.direction = 'NORMAL'
    disp.strength = 0.01
    if hasattr(obj.modifiers, "move"):
        obj.modifiers.move(len(obj.modifiers) - 1, 0)
    else:
        with bpy.context.temp_override(object=obj, active_object=obj):
            bpy.ops.object.modifier_move_to_index(modifier=disp.name, index=0)
    bpy.context.view_layer.update()
    res = {"scene": info, "pose": {}, "deformer": {}, "mask": {}}
    refs = {}
    stride = max(1, info["vertices"] // 100000)
    for case in ("pose", "mask"):
        if case == "mask":
            disp.show_viewport = False
            arm_mod.vertex_group = "blend"
            refs = {}
        for cfg, method in (("armature_lbs", None), ("armature_pv", None), ("skinlab_lbs", "LBS"),
                            ("skinlab_dqs", "DQS")):
            blk = bb.Block(cfg)
            if method is None:
                if skinlab.status(obj)["active"]:
                    skinlab.remove(obj)
                arm_mod.use_deform_preserve_volume = cfg == "armature_pv"
                key = "lbs" if cfg == "armature_lbs" else "pv"
                bb.run_block(blk, obj, arm, 'pose', None, args.budget, refs, key, True)
            else:
                arm_mod.use_deform_preserve_volume = False
                skinlab.add(obj, method=method)
                key = "lbs" if method == "LBS" else "pv"
                bb.run_block(blk, obj, arm, 'pose', skinlab, args.budget, refs, key, False)
                if case == "pose":
                    ms, writes = time_strength(obj, disp, skinlab, args.budget)
                    res["deformer"][cfg] = {"median_ms": ms, "skinlab_writes": writes}
            if method is None and case == "pose":
                ms, _ = time_strength(obj, disp, None, args.budget)
                res["deformer"][cfg] = {"median_ms": ms}
            res[case][cfg] = blk.summary()
        if skinlab.status(obj)["active"]:
            skinlab.remove(obj)
    res["stride"] = stride
    return res


def markdown(doc):
    lines = ["# Skinlab stack benchmark: Blender %s" % doc["blender"], "",
             "%s, %d CPUs. Median ms from a change to the evaluated mesh (the tree mesh, 64 bones, 4 influences); "
             "a Displace before the Armature modifier (pose, deformer), or the Armature modifier masked (mask)."
             % (doc["cpu"], doc["cpus"]), "",
             "| vertices | case | Armature | Armature PV | Skinlab LBS | Skinlab DQS | LBS ratio | DQS ratio "
             "| max diff LBS / DQS |", "|---|---|---|---|---|---|---|---|---|"]
    for r in doc["results"]:
        for case in ("pose", "deformer", "mask"):
            c = r[case]
            a, pv = c["armature_lbs"]["median_ms"], c["armature_pv"]["median_ms"]
            sl, sd = c["skinlab_lbs"]["median_ms"], c["skinlab_dqs"]["median_ms"]
            diff = ("%.2g / %.2g" % (c["skinlab_lbs"].get("max_diff_vs_reference") or 0,
                                     c["skinlab_dqs"].get("max_diff_vs_reference") or 0)
                    if case != "deformer" else "writes %s / %s" % (c["skinlab_lbs"]["skinlab_writes"],
                                                                  c["skinlab_dqs"]["skinlab_writes"]))
            lines.append("| %d | %s | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %s |" % (
                r["scene"]["vertices"], case, a, pv, sl, sd, sl / a, sd / pv, diff))
    return "\n".join(lines) + "\n"


def main():
    args = parse_args()
    os.makedirs(args.out, exist_ok=True)
    version = "%d.%d.%d" % tuple(bpy.app.version[:3])
    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((l.split(":", 1)[1].strip() for l in f if l.startswith("model name")), cpu)
    except OSError:
        pass
    skinlab = bb.enable_addon(args.addon_path)
    results = []
    for n in [int(s) for s in args.sizes.split(",") if s.strip()]:
        print("size %d" % n)
        results.append(bench_size(n, skinlab, args))
    bb.clear_scene()
    doc = {"blender": version, "cpu": cpu, "cpus": os.cpu_count() or 0, "results": results}
    base = os.path.join(args.out, "blender-stack-%s" % version)
    with open(base + ".json", "w") as f:
        json.dump(doc, f, indent=1)
    with open(base + ".md", "w") as f:
        f.write(markdown(doc))
    print(markdown(doc))
    # Fail on a wrong result or a missed write: a figure of a broken run is no figure.
    bad = []
    tol = 1e-4
    for r in results:
        for case in ("pose", "mask"):
            for cfg in ("skinlab_lbs", "skinlab_dqs"):
                s = r[case][cfg]
                if s["handler_misses"] or not (s.get("max_diff_vs_reference") is not None
                                               and s["max_diff_vs_reference"] <= tol):
                    bad.append("%d %s %s: %s" % (r["scene"]["vertices"], case, cfg, s))
        for cfg in ("skinlab_lbs", "skinlab_dqs"):
            if r["deformer"][cfg]["skinlab_writes"]:
                bad.append("%d deformer %s: Skinlab wrote %d times" % (r["scene"]["vertices"], cfg,
                                                                       r["deformer"][cfg]["skinlab_writes"]))
    if bad:
        print("bench_stack: FAILED\n  " + "\n  ".join(bad))
        sys.exit(1)


if __name__ == "__main__":
    main()
