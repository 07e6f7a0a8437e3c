"""A soak session inside Blender: build the scene, take random steps (or replay given ones), check after each.

Every step is journaled before it runs and after its check (JSON lines, flushed), so that the driver, which runs
Blender as a child process, knows the step that killed Blender if it dies. After each step that changes the scene
the session pushes an undo step, as the UI does after an operator, so that "undo" undoes exactly the last step.
"""
import json
import os
import random
import sys
import time
import traceback

import bpy

import cases
import check
import ops
import scene as scenes
import shrink as shrinking
import world


CRASH_ON = os.environ.get("SOAK_SELFTEST_CRASH", "")
MAX_FAILURES = 4  # a session goes on after a failure without that pair, up to this many


class StderrTee:
    """Keeps what Python writes to stderr (a handler's traceback lands there, and Blender carries on)."""

    def __init__(self, inner):
        self.inner = inner
        self.buf = []

    def write(self, s):
        self.buf.append(s)
        return self.inner.write(s)

    def flush(self):
        self.inner.flush()

    def take(self):
        s = "".join(self.buf)
        self.buf = []
        return s

    def __getattr__(self, name):
        return getattr(self.inner, name)


class Journal:
    def __init__(self, path):
        self.f = open(path, "a") if path else None

    def write(self, **rec):
        if self.f is not None:
            rec["t"] = round(time.time(), 3)
            self.f.write(json.dumps(rec, sort_keys=True) + "\n")
            self.f.flush()


class Session:
    def __init__(self, journal=None):
        self.journal = Journal(journal)
        if not isinstance(sys.stderr, StderrTee):
            sys.stderr = StderrTee(sys.stderr)
        self.tee = sys.stderr
        world.enable_addon()
        scenes.clear_file()
        self.blank = os.path.join(ops.world_tmp(), "blank.blend")
        bpy.ops.wm.save_as_mainfile(filepath=self.blank, check_existing=False)
        self.stats = {"steps": 0, "applied": {}, "not_applicable": {}, "seconds": {}, "refusals": 0,
                      "why_not_applicable": {}, "variants": {}}
        self.counting = False  # figures count the random sessions' steps, not the shrinker's replays
        self.states = []  # "ok" or "n/a" of each step run, for a caller that wants to know

    # --------------------------------------------------------------------------------------------- one step

    def reset(self, config):
        world.to_object_mode()
        if world.addon() is None:
            world.enable_addon()
        prefs = world.preferences()
        if prefs is not None:
            for p in prefs.bl_rna.properties:
                if not p.is_readonly and p.identifier not in ("rna_type", "bl_idname"):
                    prefs.property_unset(p.identifier)
        bpy.ops.wm.open_mainfile(filepath=self.blank)
        scenes.build(config)
        bpy.ops.ed.undo_push(message="soak: scene")
        self.tee.take()

    def step(self, i, name, params):
        """Run one step and check; returns the list of check.Failure (empty: all well)."""
        self.journal.write(ev="step", i=i, op=name, params=params)
        opx = ops.OPS[name]
        if name == CRASH_ON:
            import ctypes
            ctypes.string_at(0)  # the driver's self-test: a segfault in this step (SOAK_SELFTEST_CRASH=OP)
        out = ops.Outcome()
        failures = []
        t0 = time.perf_counter()
        state = "ok"
        try:
            opx.run(params, out)
            world.update()
        except ops.NotApplicable as ex:
            state = "n/a"
            why = str(ex).split(":")[0][:60]
            if self.counting:
                r = self.stats["why_not_applicable"].setdefault(name, {})
                r[why] = r.get(why, 0) + 1
        except ops.AddonException as ex:
            failures.append(check.Failure("exception", params.get("pair"), "the add-on raised:\n%s" % ex))
        except Exception:
            failures.append(_exception_failure(name, params))
        finally:
            try:
                world.to_object_mode()
            except Exception:
                pass
        if not failures:
            try:
                claimed = world.claims()
                failures += check.check_refusals(out, claimed)
                failures += check.check_pairs(self.stats if self.counting else None)
            except Exception:
                failures.append(_exception_failure("the check", params))
            if self.counting:
                self.stats["refusals"] += len(out.refusals)
        err = self.tee.take()
        if "Traceback" in err:
            failures.append(check.Failure("exception", params.get("pair"), "a traceback on stderr (a handler?):\n%s"
                                          % err[-3000:]))
        if opx.pushes_undo and state == "ok":
            try:
                bpy.ops.ed.undo_push(message="soak %d %s" % (i, name))
            except RuntimeError:
                pass
        dt = time.perf_counter() - t0
        self.states.append(state)
        if self.counting:
            if state == "ok":
                v = variant(name, params)
                self.stats["variants"][v] = self.stats["variants"].get(v, 0) + 1
            key = "applied" if state == "ok" else "not_applicable"
            self.stats[key][name] = self.stats[key].get(name, 0) + 1
            self.stats["seconds"][name] = round(self.stats["seconds"].get(name, 0.0) + dt, 3)
            self.stats["steps"] += 1
        self.journal.write(ev="checked", i=i, op=name, state=state, failures=[str(f) for f in failures],
                           refusals=out.refusals, notes=out.notes)
        return failures

    # ----------------------------------------------------------------------------------------- random sessions

    def random_session(self, seed, n_steps, deadline=None):
        """(config, steps, [(failure, step index, the steps up to it)]): a scene drawn from seed, then random steps
        until n_steps, the deadline, or MAX_FAILURES failures."""
        rng = random.Random(seed)
        config = scenes.make_config(rng)
        self.journal.write(ev="session", seed=seed, config=config)
        self.reset(config)
        self.counting = True
        try:
            return self._random_steps(rng, config, n_steps, deadline)
        finally:
            self.counting = False

    def _random_steps(self, rng, config, n_steps, deadline):
        steps = []
        found = []  # (failure, its step index, the steps up to it)

        def take(name, params):
            steps.append([name, params])
            i = len(steps) - 1
            f = self.step(i, name, params)
            if not f:
                return True
            found.append((f[0], i, list(steps)))
            # Go on without the failing pair (deleting it is a step of the session, so replays see it too), unless
            # the failure is not about one pair, or the session has found enough.
            pid = f[0].pair
            if pid is None or f[0].kind == "tester" or len(found) >= MAX_FAILURES or None in world.pair(pid):
                return False
            steps.append(["delete", {"pair": pid}])
            return not self.step(len(steps) - 1, "delete", {"pair": pid})

        # Skinlab on most meshes first, as a user trying it on a character would.
        for pid in sorted(world.full_pairs()):
            if rng.random() < 0.85 and not take("skin_add", {"pair": pid, "via": "api"}):
                return config, steps, found
        names = sorted(ops.OPS)
        weights = [ops.OPS[n].weight for n in names]
        misses = 0
        while len(steps) < n_steps and (deadline is None or time.time() < deadline):
            if not world.full_pairs():
                break
            name = rng.choices(names, weights)[0]
            try:
                params = ops.OPS[name].gen(ops.Gen(rng, self))
            except Exception:
                if steps:  # reported at the last step taken, whose state the draw read
                    found.append((_exception_failure(name + " (drawing its step)", {}), len(steps) - 1,
                                  list(steps)))
                else:
                    traceback.print_exc()
                break
            if params is None:
                misses += 1
                if misses > 1000:
                    break
                continue
            params = json.loads(json.dumps(params))  # what a replay gets: plain JSON
            if not take(name, params):
                break
        return config, steps, found

    # ------------------------------------------------------------------------------------------- replays

    def replay(self, config, steps, stop_at_failure=True, pair=False):
        """Replay steps on config's scene; the list of (index, Failure) seen: up to the first failure (with
        stop_at_failure), or up to the first failure of that pair (with pair= an id or None), or all."""
        self.journal.write(ev="replay", config=config)
        self.reset(config)
        seen = []
        for i, (name, params) in enumerate(steps):
            f = self.step(i, name, params)
            for x in f:
                seen.append((i, x))
                if pair is not False and (x.pair == pair or x.pair is None):
                    return seen
            if f and stop_at_failure and pair is False:
                break
        return seen

    def still_fails(self, config, sig, pair):
        """fails(candidate) for the shrinker: the index of the step where the candidate first fails on that pair,
        if it fails there with signature sig (kind, op), else None. Failures of other pairs before it do not
        count: a session goes on after a failure without that pair."""
        def fails(cand):
            seen = self.replay(config, cand, stop_at_failure=False, pair=pair)
            if seen and (seen[-1][1].pair == pair or seen[-1][1].pair is None):
                i, f = seen[-1]
                if (f.kind, cand[i][0]) == tuple(sig):
                    return i
            return None
        return fails

    def shrink_case(self, case, deadline=None, log=print):
        """Shrink case["steps"] (and then the scene) while it fails with the same signature; updates case."""
        sig = cases.signature(case)
        config, steps = case["config"], case["steps"]
        self.journal.write(ev="shrink", signature=list(sig), steps=len(steps))
        first = shrinking.focus(steps, case.get("pair"), config) if case.get("pair") is not None else None
        steps, trials = shrinking.shrink(steps, self.still_fails(config, sig, case.get("pair")), deadline, log,
                                         first)
        # Then the scene: a rig or a mesh less while it still fails.
        smaller = True
        while smaller and (deadline is None or time.time() < deadline):
            smaller = False
            for c in cases.smaller_configs(config):
                trials += 1
                k = self.still_fails(c, sig, case.get("pair"))(steps)
                if k is not None:
                    config, steps, smaller = c, steps[:k + 1], True
                    break
        if len(steps) > 1 and (deadline is None or time.time() < deadline):
            steps, more = shrinking.shrink(steps, self.still_fails(config, sig, case.get("pair")), deadline, log)
            trials += more
        case.update(config=config, steps=steps, trials=case.get("trials", 0) + trials,
                    shrunk=deadline is None or time.time() < deadline)
        # The final failure text, from the shrunk sequence.
        seen = self.replay(config, steps, stop_at_failure=False, pair=case.get("pair"))
        if seen and (seen[-1][1].kind, steps[seen[-1][0]][0]) == tuple(sig):
            case["message"] = seen[-1][1].message
            case["pair"] = seen[-1][1].pair
        self.journal.write(ev="shrunk", signature=list(sig), steps=len(steps), trials=trials)
        return case


def _exception_failure(what, params):
    """The exception being handled, as a failure: "exception" if it came from the add-on's code, else "tester"."""
    tb = traceback.format_exc()
    frames = traceback.extract_tb(sys.exc_info()[2])
    kind = "exception" if any(os.sep + "skinlab" + os.sep in fr.filename for fr in frames) else "tester"
    return check.Failure(kind, params.get("pair"), "%s raised:\n%s" % (what, tb))


VARIANT_KEYS = ("via", "mode", "action", "type", "where", "option", "to", "linked", "redo", "method", "show",
                "detach")


def variant(name, params):
    """An operation with the parameters that choose what it does (not the values): "edit_mesh:subdivide",
    "modifier_add:first:SMOOTH", ...; the figures count distinct variants besides operation kinds."""
    parts = [name]
    for k in VARIANT_KEYS:
        if k in params and not (name == "bone_rename" and k == "to") and not (name == "vgroup_rename" and k == "to"):
            parts.append(str(params[k]))
    for k in ("loc", "scale", "mute", "frame"):
        if k in params and name in ("pose_edit", "shapekey_value", "object_transform"):
            parts.append(k)
    return ":".join(parts)


def blender_version():
    return "%d.%d.%d" % bpy.app.version[:3]
