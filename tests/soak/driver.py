#!/usr/bin/env python3
"""Run the soak tester in child Blenders, catch crashes and hangs, shrink them, and sum up (plain python3, no bpy).

    python3 tests/soak/driver.py --blender sid --steps 50000 --fresh           # the long run (./build.sh soak)
    python3 tests/soak/driver.py --blender host,trixie,sid --steps 2000        # fixed seeds, as CI runs it
    python3 tests/soak/driver.py --blender-bin /usr/bin/blender --steps 300    # one Blender binary

Each Blender gets sessions (a scene from a seed, then up to --session-steps random steps) until --steps steps, in
child processes of at most --chunk sessions each. A child that dies (a signal, a non-zero exit without its
summary) or stops writing its journal for --hang-s seconds is a crash (or hang) at the step its journal names; the
driver then shrinks that case itself, one child Blender a trial, and goes on with the seeds that child had left.
Other failures are shrunk inside the child. Everything lands in --out (default build/soak/NAME): summary.json of
each child, found/*.py reproducers, report.json and report.md for all. Exit status 1 if anything failed.
"""
import argparse
import json
import os
import random
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)

import cases  # noqa: E402
import shrink as shrinking  # noqa: E402

SOAK = os.path.join(HERE, "soak.py")


def blender_cmd(name=None, binary=None):
    if binary:
        return [binary]
    return [os.path.join(REPO, "tools", "blender.sh"), "run", name]


def _read_journal(path):
    out = []
    try:
        with open(path) as f:
            for line in f:
                try:
                    out.append(json.loads(line))
                except ValueError:
                    pass  # a line cut by the crash
    except OSError:
        pass
    return out


def run_child(cmd, args, journal, hang_s, limit_s):
    """Run soak.py ARGS in a child Blender; (return code or 'hang', seconds, log tail)."""
    full = cmd + ["-b", "--factory-startup", "--python-exit-code", "1", "--python", SOAK, "--"] + args
    t0 = time.time()
    log_path = journal + ".log"
    with open(log_path, "w") as log:
        p = subprocess.Popen(full, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                             start_new_session=True)
        rc = None
        while rc is None:
            try:
                rc = p.wait(timeout=2)
            except subprocess.TimeoutExpired:
                now = time.time()
                last = os.path.getmtime(journal) if os.path.exists(journal) else t0
                if now - max(last, t0) > hang_s or (limit_s and now - t0 > limit_s):
                    os.killpg(p.pid, 9)
                    p.wait()
                    rc = "hang" if now - max(last, t0) > hang_s else "limit"
    with open(log_path, errors="replace") as f:
        tail = f.read()[-4000:]
    return rc, time.time() - t0, tail


def journal_sequences(recs):
    """[(event, config, seed, steps, index of the step left unchecked or None)] of a journal, one a session or
    replay, and the "checked" records of the sessions' steps (not of the shrinker's replays)."""
    seqs, checked = [], []
    for r in recs:
        if r["ev"] in ("session", "replay"):
            seqs.append([r["ev"], r["config"], r.get("seed"), [], None])
        elif not seqs:
            continue
        elif r["ev"] == "step":
            seq = seqs[-1]
            if r["i"] == len(seq[3]):
                seq[3].append([r["op"], r["params"]])
            seq[4] = r["i"]
        elif r["ev"] == "checked":
            seqs[-1][4] = None
            if seqs[-1][0] == "session":
                checked.append(r)
    return seqs, checked


def crash_case(journal, rc, tail, blender):
    """The case of the step a dead child was running, from its journal (None if it was not in a step)."""
    seqs, _ = journal_sequences(_read_journal(journal))
    if not seqs or seqs[-1][4] is None or seqs[-1][4] != len(seqs[-1][3]) - 1:
        return None
    ev, config, seed, steps, i = seqs[-1]
    kind = "hang" if rc == "hang" else "crash"
    return {"kind": kind, "op": steps[-1][0], "pair": steps[-1][1].get("pair"), "config": config,
            "steps": steps, "seed": seed, "found_at": i, "blender": blender, "shrunk": False,
            "trials": 0, "message": "Blender %s (exit %s) in step %d (%s)%s. Output's end:\n%s" % (
                "hung" if kind == "hang" else "died", rc, i, steps[-1][0],
                " of a shrink trial" if ev == "replay" else "", tail[-1500:])}


def shrink_crash(cmd, case, work, hang_s, deadline):
    """Shrink a crash or hang case, one child Blender a trial."""
    n = [0]

    def fails(cand):
        n[0] += 1
        path = os.path.join(work, "trial%d.json" % n[0])
        with open(path, "w") as f:
            json.dump({"config": case["config"], "steps": cand}, f)
        journal = path + ".journal"
        result = path + ".result"
        rc, _, tail = run_child(cmd, ["replay", "--case", path, "--result", result, "--journal", journal], journal,
                                hang_s, 0)
        if rc == 0 and os.path.exists(result):
            return None
        c = crash_case(journal, rc, tail, case["blender"])
        if c is not None and c["kind"] == case["kind"] and c["op"] == case["op"]:
            return c["found_at"]
        return None

    first = shrinking.focus(case["steps"], case["pair"], case["config"]) if case.get("pair") is not None else None
    steps, trials = shrinking.shrink(case["steps"], fails, deadline, first=first)
    case.update(steps=steps, trials=trials, shrunk=time.time() < deadline)
    return case


def run_blender(name, cmd, a, out):
    """All sessions on one Blender; its figures and failures."""
    os.makedirs(out, exist_ok=True)
    if a.fresh:
        rng = random.Random()
        seeds = [rng.randrange(1, 1 << 30) for _ in range(10 * max(1, a.steps // a.session_steps) + 10)]
    else:
        seeds = list(range(a.seed, a.seed + 10 * max(1, a.steps // a.session_steps) + 10))
    totals = {"steps": 0, "applied": {}, "not_applicable": {}, "seconds": {}, "variants": {}, "refusals": 0,
              "compared": 0,
              "compared_skinlab": 0, "skinning_checked": 0, "reported": 0, "sessions": 0, "children": 0}
    failures = []
    version = None
    t0 = time.time()
    deadline = t0 + a.budget_s if a.budget_s else None
    k = 0
    while totals["steps"] < a.steps and seeds and (deadline is None or time.time() < deadline):
        chunk, seeds = seeds[:a.chunk], seeds[a.chunk:]
        k += 1
        d = os.path.join(out, "child%03d" % k)
        os.makedirs(d, exist_ok=True)
        journal = os.path.join(d, "journal.jsonl")
        left = a.steps - totals["steps"]
        args = ["run", "--seeds", ",".join(map(str, chunk)), "--steps", str(a.session_steps),
                "--total-steps", str(left), "--out", d, "--shrink-s", str(a.shrink_s)]
        if deadline is not None:
            args += ["--deadline-s", str(max(10, int(deadline - time.time())))]
        rc, secs, tail = run_child(cmd, args, journal, a.hang_s, 0)
        totals["children"] += 1
        summary_path = os.path.join(d, "summary.json")
        if rc == 0 and os.path.exists(summary_path):
            with open(summary_path) as f:
                summ = json.load(f)
            version = summ["blender"]
            _add(totals, summ["stats"])
            totals["sessions"] += summ["sessions"]
            failures += summ["failures"]
            for fl in summ["failures"]:
                print("soak %s: %s at %s (seed %s): %s" % (name, fl["kind"], fl["op"], fl["seed"],
                                                          fl["reproducer"]))
            continue
        # The child died: what was it doing? Its failures found before are in found/ (written before shrinking).
        recs = _read_journal(journal)
        done_seeds = [r["seed"] for r in recs if r["ev"] == "session"]
        # Its figures, from the journal.
        for r in journal_sequences(recs)[1]:
            key = "applied" if r.get("state") == "ok" else "not_applicable"
            totals[key][r["op"]] = totals[key].get(r["op"], 0) + 1
            totals["steps"] += 1
        totals["sessions"] += len(done_seeds)
        fdir = os.path.join(d, "found")
        for fn in sorted(os.listdir(fdir)) if os.path.isdir(fdir) else ():
            if fn.endswith(".json"):
                with open(os.path.join(fdir, fn)) as f:
                    c = json.load(f)
                failures.append({x: c.get(x) for x in ("kind", "op", "pair", "message", "seed", "found_at",
                                                       "reproducer")})
        case = crash_case(journal, rc, tail, version or name)
        if case is None:
            failures.append({"kind": "crash", "op": None, "pair": None, "seed": done_seeds[-1] if done_seeds else
                             None, "found_at": None, "reproducer": None,
                             "message": "Blender exited %s outside a step; log: %s.log\n%s" % (rc, journal,
                                                                                             tail[-1500:])})
        else:
            print("soak %s: %s at step %d (%s), seed %s: shrinking it in child Blenders" % (
                name, case["kind"], case["found_at"], case["op"], case["seed"]))
            shrink_crash(cmd, case, d, a.hang_s, time.time() + a.shrink_s)
            case["reproducer"] = cases.write_reproducer(case, os.path.join(d, "found"))
            failures.append({x: case.get(x) for x in ("kind", "op", "pair", "message", "seed", "found_at",
                                                      "reproducer")})
            print("soak %s: reproducer (%d steps): %s" % (name, len(case["steps"]), case["reproducer"]))
        # Go on with the seeds that child had not started.
        started = set(done_seeds)
        seeds = [s for s in chunk if s not in started] + seeds
    totals["seconds_total"] = round(time.time() - t0, 1)
    return {"name": name, "blender": version, "stats": totals, "failures": failures}


def _add(totals, stats):
    for key in ("steps", "refusals", "compared", "compared_skinlab", "skinning_checked", "reported"):
        totals[key] += stats.get(key, 0)
    for key in ("applied", "not_applicable", "seconds", "variants"):
        for op, v in stats.get(key, {}).items():
            totals[key][op] = round(totals[key].get(op, 0) + v, 3)


def report(results, a):
    lines = ["# Soak run", "", "%s steps a Blender asked, %s seeds, sessions of up to %d steps." % (
        a.steps, "fresh" if a.fresh else "fixed (from %d)" % a.seed, a.session_steps), ""]
    lines.append("| Blender | steps | sessions | operation kinds used (variants) | pair checks (Skinlab on) | "
                 "failures | seconds |")
    lines.append("|---|---|---|---|---|---|---|")
    for r in results:
        s = r["stats"]
        lines.append("| %s | %d | %d | %d of %d (%d) | %d (%d) | %d | %.0f |" % (
            r["blender"] or r["name"], s["steps"], s["sessions"], len(s["applied"]), a.op_kinds,
            len(s["variants"]), s["compared"], s["compared_skinlab"], len(r["failures"]), s["seconds_total"]))
    for r in results:
        for fl in r["failures"]:
            lines.append("")
            lines.append("- %s: **%s** at %s (seed %s, step %s): %s" % (
                r["blender"] or r["name"], fl["kind"], fl["op"], fl["seed"], fl["found_at"],
                (fl["message"] or "").splitlines()[0][:300]))
            lines.append("  reproducer: %s" % fl["reproducer"])
    return "\n".join(lines) + "\n"


def op_kinds():
    import ast
    with open(os.path.join(HERE, "ops.py")) as f:
        tree = ast.parse(f.read())
    n = 0
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef):
            for d in node.decorator_list:
                if isinstance(d, ast.Call) and getattr(d.func, "id", "") == "op":
                    n += 1
    return n


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--blender", default="sid", help="names from tools/blender.sh list, comma-separated")
    p.add_argument("--blender-bin", default=None, help="a Blender binary to run instead")
    p.add_argument("--steps", type=int, default=2000, help="steps a Blender")
    p.add_argument("--session-steps", type=int, default=400)
    p.add_argument("--chunk", type=int, default=25, help="sessions a child Blender")
    p.add_argument("--seed", type=int, default=1, help="first seed (fixed seeds)")
    p.add_argument("--fresh", action="store_true", help="fresh random seeds")
    p.add_argument("--budget-s", type=float, default=0, help="stop starting sessions after this long (a Blender)")
    p.add_argument("--shrink-s", type=float, default=120, help="time to shrink one failure")
    p.add_argument("--hang-s", type=float, default=120, help="a step taking this long is a hang")
    p.add_argument("--out", default=None)
    a = p.parse_args(argv)
    a.op_kinds = op_kinds()
    names = ["bin"] if a.blender_bin else [n for n in a.blender.split(",") if n]
    results = []
    for name in names:
        out = a.out or os.path.join(REPO, "build", "soak", name)
        if len(names) > 1 and a.out:
            out = os.path.join(a.out, name)
        results.append(run_blender(name, blender_cmd(name, a.blender_bin), a, out))
    text = report(results, a)
    base = a.out or os.path.join(REPO, "build", "soak")
    os.makedirs(base, exist_ok=True)
    with open(os.path.join(base, "report.md"), "w") as f:
        f.write(text)
    with open(os.path.join(base, "report.json"), "w") as f:
        json.dump({"results": results, "args": vars(a)}, f, indent=1, sort_keys=True)
    print(text)
    bad = sum(len(r["failures"]) for r in results)
    short = [r for r in results if r["stats"]["steps"] < a.steps]
    for r in short:
        print("soak: %s ran %d steps, fewer than the %d asked" % (r["name"], r["stats"]["steps"], a.steps))
    return 1 if bad or short else 0


if __name__ == "__main__":
    sys.exit(main())
