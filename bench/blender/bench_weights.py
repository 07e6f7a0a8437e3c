"""What a weight edit by a script costs: Skinlab reads the weights back in bulk on each geometry update of a skinned
mesh that is not its own write (driver.py, _check_weights), and binds again only if they differ.

    blender --background --factory-startup --python-exit-code 1 --python bench/blender/bench_weights.py -- \
        [--out build/bench] [--sizes 50000,500000] [--addon-path build] [--budget 2.0]

Writes OUT/blender-weights-VERSION.json and .md. The scene is bench_blender.py's tree mesh (64 bones, 64 vertex
groups, 4 influences a vertex), skinned by Skinlab LBS. Timed, median ms from the change to the evaluated mesh:
- "pose": a pose change (the root bone's rotation): no weight is read (the baseline);
- "same": `vertex_groups[0].add([0], w, 'REPLACE')` with vertex 0's own weight: Blender lists the mesh as changed,
  Skinlab reads every group back, finds them equal and keeps its bind;
- "changed": the same call with another weight each time: read back, differ, read by the loop and bound again;
- "blender same": "same" with Blender's Armature modifier instead of Skinlab (Skinlab removed), for the ratio.
Checked outside the timing: after "changed", Skinlab's evaluated positions equal Blender's with the same weights.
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
    p = argparse.ArgumentParser(prog="bench_weights.py")
    p.add_argument("--out", default=os.path.join(bb.REPO, "build", "bench"))
    p.add_argument("--sizes", default="50000,500000")
    p.add_argument("--addon-path", default=os.path.join(bb.REPO, "build"))
    p.add_argument("--budget", type=float, default=2.0)
    return p.parse_args(argv)


def timed(change, obj, budget, n_max=30):
    """Median ms of change() + the update that evaluates obj, over at most n_max tries or budget seconds."""
    times = []
    start = time.perf_counter()
    for i in range(n_max):
        if i >= 5 and time.perf_counter() - start > budget:
            break
        change(i)
        t0 = time.perf_counter()
        bpy.context.view_layer.update()
        me = obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
        _ = me.vertices[7].co[0]
        if i >= bb.WARMUP:
            times.append(1e3 * (time.perf_counter() - t0))
    times.sort()
    return times[len(times) // 2] if times else float("nan")


def vertex0_weight(obj):
    g = obj.vertex_groups[0].index
    return next((e.weight for e in obj.data.vertices[0].groups if e.group == g), 0.0)


def bench_size(n_target, skinlab, args):
    bb.clear_scene()
    obj, arm, info = bb.build_scene(n_target)
    poses = bb.root_poses()
    root = arm.pose.bones[0]
    root.rotation_mode = 'QUATERNION'
    vg = obj.vertex_groups[0]
    w0 = vertex0_weight(obj)
    groups = sys.modules[skinlab.__name__ + ".skin.groups"]
    skinlab.add(obj, method='LBS')
    bpy.context.view_layer.update()
    row = {"vertices": len(obj.data.vertices), "groups": len(obj.vertex_groups)}

    def pose(i):
        root.rotation_quaternion = poses[i % len(poses)]

    def same(i):
        vg.add([0], w0, 'REPLACE')

    def changed(i):
        vg.add([0], 0.2 + 0.01 * (i % 50), 'REPLACE')

    reads, binds = groups.stats["read"], skinlab.status(obj)["bind_count"]
    row["pose_ms"] = timed(pose, obj, args.budget)
    row["pose_reads"] = groups.stats["read"] - reads
    reads = groups.stats["read"]
    row["same_ms"] = timed(same, obj, args.budget)
    row["same_reads"] = groups.stats["read"] - reads
    row["same_binds"] = skinlab.status(obj)["bind_count"] - binds
    binds = skinlab.status(obj)["bind_count"]
    row["changed_ms"] = timed(changed, obj, args.budget)
    row["changed_binds"] = skinlab.status(obj)["bind_count"] - binds
    got = bb.evaluated_positions(obj)
    skinlab.remove(obj)
    mod = obj.modifiers["Armature"]
    mod.use_deform_preserve_volume = False
    bpy.context.view_layer.update()
    want = bb.evaluated_positions(obj)
    row["max_diff"] = max(abs(a - b) for a, b in zip(got[::97], want[::97]))
    row["blender_same_ms"] = timed(same, obj, args.budget)
    row["same_over_blender"] = row["same_ms"] / row["blender_same_ms"]
    return row


def markdown(doc):
    lines = ["# Weight edits by a script (Blender %s, %s)" % (doc["blender"], doc["cpu"]), "",
             "Median ms from the change to the evaluated mesh; LBS. `bench/run.sh weights`.", "",
             "| vertices | groups | pose | same weights (reads, binds) | changed weights (binds) | Blender, same | "
             "same / Blender | max diff |", "|---|---|---|---|---|---|---|---|"]
    for r in doc["rows"]:
        lines.append("| %d | %d | %.1f | %.1f (%d, %d) | %.1f (%d) | %.1f | %.2f | %.1e |" % (
            r["vertices"], r["groups"], r["pose_ms"], r["same_ms"], r["same_reads"], r["same_binds"],
            r["changed_ms"], r["changed_binds"], r["blender_same_ms"], r["same_over_blender"], r["max_diff"]))
    return "\n".join(lines) + "\n"


def main():
    args = parse_args()
    skinlab = bb.enable_addon(args.addon_path)
    cpu = "unknown"
    with open("/proc/cpuinfo") as f:
        for line in f:
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    doc = {"blender": bpy.app.version_string, "cpu": "%s, load average %.1f" % (cpu, os.getloadavg()[0]),
           "rows": []}
    for n in (int(s) for s in args.sizes.split(",")):
        doc["rows"].append(bench_size(n, skinlab, args))
    os.makedirs(args.out, exist_ok=True)
    base = os.path.join(args.out, "blender-weights-%d.%d" % bpy.app.version[:2])
    with open(base + ".json", "w") as f:
        json.dump(doc, f, indent=1)
    with open(base + ".md", "w") as f:
        f.write(markdown(doc))
    print(markdown(doc))
    bad = [r for r in doc["rows"] if not r["max_diff"] <= 1e-4 or r["pose_reads"] or r["same_binds"]]
    if bad:
        print("bench_weights: check failed: %r" % bad, file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
