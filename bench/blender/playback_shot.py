"""Viewport playback of the shot scene, frames a second, Skinlab against the Armature modifier. Needs a real window
(run it under Xvfb):

    xvfb-run -a -s "-screen 0 1280x800x24" blender --factory-startup --python bench/blender/playback_shot.py -- \
        [--out build/bench] [--shape 200x5000] [--seconds 6] [--addon-path build]

Writes OUT/playback-VERSION.json and .md. The scene is bench_shot.py's (one 32-bone rig, N grid meshes, keyframed
on frames 1-4). Frames are stepped by a timer (bpy.app.timers, scene.frame_set, then back to Blender's event loop,
which redraws the 3D viewport before the next step: Mesa's llvmpipe under Xvfb, drawing costs what it costs there,
for every configuration alike). screen.animation_play was tried first: under Xvfb it advanced one frame and
stopped (Blender 3.4.1). Frames are counted by a frame_change_post handler over the last `--seconds` of each run,
after a warm-up of at least one second and three frames (the first update after an Add checks what Add wrote, once);
configurations in two rounds, opposite orders.
"""
import argparse
import json
import os
import sys
import time

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import bench_shot as shot  # noqa: E402

CONFIGS = ("armature_lbs", "skinlab_lbs", "armature_pv", "skinlab_dqs")
WARMUP_S, WARMUP_FRAMES = 1.0, 3  # before the timed seconds: at least this long and this many frames


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="playback_shot.py")
    p.add_argument("--out", default=os.path.join(shot.REPO, "build", "bench"))
    p.add_argument("--shape", default="200x5000")
    p.add_argument("--seconds", type=float, default=6.0)
    p.add_argument("--addon-path", default=os.path.join(shot.REPO, "build"))
    p.add_argument("--tag", default="")
    return p.parse_args(argv)


ARGS = parse_args()
STATE = {"frames": 0, "t": [], "results": {}, "queue": [], "error": None}


def count(scene, depsgraph=None):
    STATE["frames"] += 1
    STATE["t"].append(time.perf_counter())


def set_config(cfg, skinlab, objs):
    for o in objs:
        if skinlab.status(o)["active"]:
            skinlab.remove(o)
    for o in objs:
        o.modifiers["Armature"].use_deform_preserve_volume = cfg == "armature_pv"
    if cfg.startswith("skinlab"):
        method = "LBS" if cfg == "skinlab_lbs" else "DQS"
        if getattr(skinlab, "add_many", None):
            skinlab.add_many(objs, method=method)
        else:
            for o in objs:
                skinlab.add(o, method=method)


def step():
    """The timer: one configuration at a time. While playing, each call steps one frame (scene.frame_set) and
    returns 0, so that Blender's event loop redraws the viewport between two frames; returns None when done."""
    try:
        q = STATE["queue"]
        phase = STATE.get("phase")
        scene = bpy.context.scene
        if phase is None:
            if not q:
                finish()
                return None
            set_config(q[0], STATE["skinlab"], STATE["objs"])
            STATE["frames"], STATE["t"] = 0, []
            STATE["phase"], STATE["start"], STATE["timed"] = "playing", time.perf_counter(), None
            return 0.0
        now = time.perf_counter()
        if STATE["timed"] is None and now - STATE["start"] >= WARMUP_S and STATE["frames"] >= WARMUP_FRAMES:
            STATE["timed"] = now  # warm: the first frames after an Add pay its one-time checks
        if STATE["timed"] is None or now - STATE["timed"] < ARGS.seconds:
            scene.frame_set(1 + scene.frame_current % shot.N_FRAMES)
            return 0.0
        cfg = q.pop(0)
        start = STATE["timed"]
        kept = [x for x in STATE["t"] if x >= start]
        fps = (len(kept) - 1) / (kept[-1] - kept[0]) if len(kept) > 1 else 0.0
        STATE["results"].setdefault(cfg, []).append(fps)
        print("playback %s: %.2f fps (%d frames timed)" % (cfg, fps, len(kept)), flush=True)
        STATE["phase"] = None
        return 0.2
    except Exception as ex:  # report and quit: a benchmark must not hang a window
        import traceback
        traceback.print_exc()
        STATE["error"] = "%s: %s" % (type(ex).__name__, ex)
        finish()
        return None


def finish():
    version = "%d.%d.%d" % tuple(bpy.app.version[:3])
    res = {c: sorted(v)[len(v) // 2] if v else None for c, v in STATE["results"].items()}
    doc = {"benchmark": "skinlab playback", "blender": version, "shape": ARGS.shape, "cpu": shot.cpu_name(),
           "cpu_flags": shot.cpu_flags(), "logical_cpus": os.cpu_count(),
           "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "seconds": ARGS.seconds,
           "method": "timer-driven frame steps (bpy.app.timers + scene.frame_set) in a real 3D viewport under Xvfb "
                     "(Mesa llvmpipe), which redraws between two steps",
           "fps_runs": STATE["results"], "fps_median": res, "error": STATE["error"]}
    r = {}
    for s, a in (("skinlab_lbs", "armature_lbs"), ("skinlab_dqs", "armature_pv")):
        if res.get(s) and res.get(a):
            r[s + "_over_" + a] = res[s] / res[a]
    doc["ratios"] = r
    os.makedirs(ARGS.out, exist_ok=True)
    name = "playback-%s%s" % (version, "-" + ARGS.tag if ARGS.tag else "")
    with open(os.path.join(ARGS.out, name + ".json"), "w") as f:
        json.dump(doc, f, indent=1)
    lines = ["# Skinlab playback: Blender %s, %s" % (version, ARGS.shape), "",
             "%s, %s CPUs, %s. %s; median of 2 runs a configuration, %.0f s each." % (
                 doc["cpu"], doc["logical_cpus"], doc["date"], doc["method"], ARGS.seconds), "",
             "| configuration | fps (median) | runs |", "|---|---|---|"]
    for c in CONFIGS:
        lines.append("| %s | %s | %s |" % (c, shot.fmt(res.get(c)), ", ".join("%.2f" % x for x in
                                                                            STATE["results"].get(c, []))))
    lines += ["", "Skinlab LBS / Armature: %s; Skinlab DQS / Armature Preserve Volume: %s (>= 1: Skinlab plays at "
              "least as fast)." % (shot.fmt(r.get("skinlab_lbs_over_armature_lbs")),
                                   shot.fmt(r.get("skinlab_dqs_over_armature_pv")))]
    if STATE["error"]:
        lines += ["", "**Error**: %s" % STATE["error"]]
    with open(os.path.join(ARGS.out, name + ".md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines), flush=True)
    bpy.ops.wm.quit_blender()


def main():
    skinlab = shot.enable_addon(ARGS.addon_path)
    n_obj, n_v = (int(x) for x in ARGS.shape.lower().split("x"))
    shot.clear_scene()
    arm, objs, info = shot.build_scene(n_obj, n_v)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, shot.N_FRAMES
    bpy.app.handlers.frame_change_post.append(count)
    STATE.update(skinlab=skinlab, objs=objs, queue=list(CONFIGS) + list(reversed(CONFIGS)))
    bpy.app.timers.register(step, first_interval=2.0)


main()
