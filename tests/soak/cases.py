"""Failure cases and the reproducer scripts written for them (no bpy: the driver writes them too).

A case is a dict: kind and op (its signature: the kind of failure and the operation of the step where it showed),
message, pair, config (the scene), steps (the shrunk sequence), seed, blender, found_at (the failing step's index
in the session), session_steps, shrunk (bool), trials.
"""
import json
import os
import pprint

HERE = os.path.dirname(os.path.abspath(__file__))


def signature(case):
    return (case["kind"], case["op"])


def slug(case):
    return "%s-%s-%s-seed%s-step%s" % (case.get("blender", "blender").replace(".", "_"), case["kind"], case["op"],
                                       case.get("seed", "x"), case.get("found_at", "x"))


def _lit(x, indent):
    return pprint.pformat(x, indent=1, width=110, compact=True, sort_dicts=True).replace("\n", "\n" + " " * indent)


def _shown(path):
    """path as a command in the checkout would name it."""
    repo = os.path.dirname(os.path.dirname(HERE))
    p = os.path.abspath(path)
    return os.path.relpath(p, repo) if p.startswith(repo + os.sep) else p


def reproducer(case, path):
    """The text of a reproducer script to be saved at path."""
    steps = ",\n".join("    " + _lit(s, 4) for s in case["steps"])
    head = "%s at %s (pair %s)" % (case["kind"], case["op"], case.get("pair"))
    msg = case.get("message", "").replace('"""', "'''")
    return '''"""Soak reproducer: %s.

%s

Found on Blender %s, seed %s, step %s of the session; %s to %d steps (%s shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python %s
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = %r
SCENE = %s
STEPS = [
%s,
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
''' % (head, msg, case.get("blender"), case.get("seed"), case.get("found_at"),
       "shrunk" if case.get("shrunk") else "partly shrunk (time ran out)", len(case["steps"]), case.get("trials", 0),
       _shown(path), list(signature(case)), _lit(case["config"], 8), steps)


def write_reproducer(case, folder):
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, slug(case) + ".py")
    case["reproducer"] = path
    with open(path, "w") as f:
        f.write(reproducer(case, path))
    with open(path[:-3] + ".json", "w") as f:
        json.dump(case, f, indent=1, sort_keys=True)
    return path


def prune_config(config, keep_rigs=None, drop_mesh=None):
    """A copy of config with only the rigs in keep_rigs (ids) and without the mesh id drop_mesh."""
    out = {"rigs": []}
    for r in config["rigs"]:
        if keep_rigs is not None and r["id"] not in keep_rigs:
            continue
        r2 = dict(r)
        r2["meshes"] = [m for m in r["meshes"] if m["id"] != drop_mesh]
        out["rigs"].append(r2)
    return out


def smaller_configs(config):
    """Scenes with one rig or one mesh less, smallest first."""
    rigs = [r["id"] for r in config["rigs"]]
    out = []
    if len(rigs) > 1:
        for rid in rigs:
            out.append(prune_config(config, keep_rigs=[x for x in rigs if x != rid]))
    for r in config["rigs"]:
        if len(r["meshes"]) > 1 or len(config["rigs"]) > 1:
            for m in r["meshes"]:
                out.append(prune_config(config, drop_mesh=m["id"]))
    return out
