"""The soak tester's entry point inside Blender, and reproduce() for the reproducer scripts.

    blender -b --factory-startup --python tests/soak/soak.py -- run --seeds 1,2 --steps 400 --out DIR
    blender -b --factory-startup --python tests/soak/soak.py -- replay --case CASE.json --result OUT.json
    blender -b --factory-startup --python tests/soak/soak.py -- shrink --case CASE.json --out DIR

Normally tests/soak/driver.py runs these, in a child Blender it can watch for crashes (see tests/soak/README.md).
run: one session a seed (a scene drawn from the seed, then random steps, checked after each) until a failure or the
step count; each failure is shrunk here, within --shrink-s seconds, and written to DIR/found/ as a reproducer.
DIR/summary.json gets the figures. replay: one sequence, for the driver's shrinking of a crash.
"""
import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import cases  # noqa: E402
import session as sessions  # noqa: E402


def _case(s, seed, config, steps, failure, index, n_steps):
    return {"kind": failure.kind, "op": steps[index][0], "pair": failure.pair, "message": failure.message,
            "config": config, "steps": steps[:index + 1], "seed": seed, "found_at": index,
            "session_steps": n_steps, "blender": sessions.blender_version(), "shrunk": False, "trials": 0}


def cmd_run(a):
    s = sessions.Session(os.path.join(a.out, "journal.jsonl"))
    deadline = time.time() + a.deadline_s if a.deadline_s else None
    found = []
    sessions_done = 0
    t0 = time.time()
    for seed in [int(x) for x in a.seeds.split(",") if x]:
        if deadline is not None and time.time() > deadline or a.total_steps and s.stats["steps"] >= a.total_steps:
            break
        config, steps, found_here = s.random_session(seed, a.steps, deadline)
        sessions_done += 1
        for failure, index, upto in found_here:
            case = _case(s, seed, config, upto, failure, index, len(steps))
            print("soak: seed %d: %s at step %d (%s): %s" % (seed, failure.kind, index, upto[index][0],
                                                            failure.message.splitlines()[0][:200]))
            # Written before shrinking too: if a shrink trial kills Blender, the driver still finds the case.
            case["reproducer"] = cases.write_reproducer(case, os.path.join(a.out, "found"))
            if failure.kind != "tester" and a.shrink_s > 0:
                s.shrink_case(case, time.time() + a.shrink_s)
                case["reproducer"] = cases.write_reproducer(case, os.path.join(a.out, "found"))
            print("soak: reproducer (%d steps): %s" % (len(case["steps"]), case["reproducer"]))
            found.append(case)
    summary = {"blender": sessions.blender_version(), "seeds": a.seeds, "sessions": sessions_done,
               "seconds": round(time.time() - t0, 1), "stats": s.stats,
               "failures": [{k: c[k] for k in ("kind", "op", "pair", "message", "seed", "found_at", "reproducer")}
                            for c in found],
               "claims": sorted(sessions.world.claims())}
    with open(os.path.join(a.out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1, sort_keys=True)
    return 0


def cmd_replay(a):
    with open(a.case) as f:
        case = json.load(f)
    s = sessions.Session(a.journal)
    seen = s.replay(case["config"], case["steps"])
    with open(a.result, "w") as f:
        json.dump([{"i": i, "kind": x.kind, "op": case["steps"][i][0], "pair": x.pair, "message": x.message}
                   for i, x in seen], f)
    return 0


def cmd_shrink(a):
    with open(a.case) as f:
        case = json.load(f)
    s = sessions.Session(os.path.join(a.out, "journal.jsonl"))
    s.shrink_case(case, time.time() + a.shrink_s if a.shrink_s else None)
    case["reproducer"] = cases.write_reproducer(case, os.path.join(a.out, "found"))
    print("soak: reproducer (%d steps): %s" % (len(case["steps"]), case["reproducer"]))
    return 0


def reproduce(config, steps):
    """Replay a reproducer's steps, checking after each; print what fails; exit 1 if anything does."""
    s = sessions.Session()
    seen = s.replay(config, steps, stop_at_failure=False)
    for i, f in seen:
        print("soak: step %d (%s): %s" % (i, steps[i][0], f))
    print("soak: %d steps, %d failures" % (len(steps), len(seen)))
    sys.stdout.flush()
    sys.exit(1 if seen else 0)


def main(argv):
    p = argparse.ArgumentParser(prog="soak.py")
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--seeds", required=True)
    r.add_argument("--steps", type=int, default=400, help="steps a session")
    r.add_argument("--total-steps", type=int, default=0, help="start no session after this many steps")
    r.add_argument("--out", required=True)
    r.add_argument("--deadline-s", type=float, default=0)
    r.add_argument("--shrink-s", type=float, default=120)
    q = sub.add_parser("replay")
    q.add_argument("--case", required=True)
    q.add_argument("--result", required=True)
    q.add_argument("--journal", default=None)
    k = sub.add_parser("shrink")
    k.add_argument("--case", required=True)
    k.add_argument("--out", required=True)
    k.add_argument("--shrink-s", type=float, default=0)
    a = p.parse_args(argv)
    if getattr(a, "out", None):
        os.makedirs(a.out, exist_ok=True)
    return {"run": cmd_run, "replay": cmd_replay, "shrink": cmd_shrink}[a.cmd](a)


if __name__ == "__main__":
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    try:
        rc = main(argv)
    except SystemExit:
        raise
    except BaseException:
        import traceback
        traceback.print_exc()
        rc = 2
    sys.stdout.flush()
    sys.exit(rc)
