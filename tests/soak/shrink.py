"""Shrinking a failing sequence: drop steps while it still fails the same way (no bpy; the driver and the Blender
side both use it).

fails(candidate) -> None when the candidate passes (or fails another way), else the index of its failing step; the
candidate is then cut after that step. Chunks of steps are dropped first, from halves down to single steps, until no
single step can go (a 1-minimal sequence, as in Zeller's ddmin), or the time is up.
"""
import time


def shrink(steps, fails, deadline=None, log=None):
    steps = list(steps)
    trials = 0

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
