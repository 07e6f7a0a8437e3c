"""Shrinking a failing sequence: drop steps while it still fails the same way (no bpy; the driver and the Blender
side both use it).

fails(candidate) -> None when the candidate passes (or fails another way), else the index of its failing step; the
candidate is then cut after that step. Chunks of steps are dropped first, from halves down to single steps, until no
single step can go (a 1-minimal sequence, as in Zeller's ddmin), or the time is up.
"""
import time


def focus(steps, pair, config):
    """The steps that can touch pair: its own, those of the pair it was duplicated from, its rig's, and the ones
    without a pair or rig (frames, undo, files, the add-on). A first guess the shrinker tries before ddmin."""
    pairs = {pair}
    for name, p in reversed(steps):
        if name == "duplicate" and p.get("new") in pairs:
            pairs.add(p.get("pair"))
    rig_of = {m["id"]: r["id"] for r in config["rigs"] for m in r["meshes"]}
    rigs = {rig_of.get(x) for x in pairs} - {None}
    out = []
    for name, p in steps:
        if "pair" in p:
            keep = p["pair"] in pairs
        elif "rig" in p:
            keep = p["rig"] in rigs
        else:
            keep = True
        if keep:
            out.append([name, p])
    return out


def shrink(steps, fails, deadline=None, log=None, first=None):
    """first: a smaller candidate to try before anything else (focus())."""
    steps = list(steps)
    trials = 0
    if first is not None and len(first) < len(steps):
        trials += 1
        k = fails(first)
        if k is not None:
            steps = list(first)[:k + 1]
            if log:
                log("shrink: %d steps (the failing pair's own)" % len(steps))

    def out_of_time():
        return deadline is not None and time.time() > deadline

    n = 2
    while len(steps) > 1 and not out_of_time():
        size = max(1, (len(steps) + n - 1) // n)
        progressed = False
        start = 0
        while start < len(steps) and not out_of_time():
            cand = steps[:start] + steps[start + size:]
            trials += 1
            k = fails(cand) if cand else None
            if k is not None:
                steps = cand[:k + 1]
                progressed = True
                if log:
                    log("shrink: %d steps (dropped %d at %d)" % (len(steps), size, start))
                # Stay at this granularity and go on from the same place.
                continue
            start += size
        if progressed:
            n = max(2, n - 1)
        elif size == 1:
            break
        else:
            n = min(len(steps), 2 * n)
    return steps, trials
