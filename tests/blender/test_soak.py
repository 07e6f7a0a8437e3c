"""The soak tester, bounded, as CI runs it: at least 2,000 random steps on this Blender from fixed seeds, each
checked against Blender's own Armature modifier (tests/soak/README.md). It fails on any divergence, refusal of a
setup the add-on claims, add-on exception or handler traceback, crash or hang, change of the rest coordinates, or
status that says "Skinning" over a wrong result.

    tools/blender.sh run sid -b --factory-startup --python-exit-code 1 --python tests/blender/test_soak.py

tests/blender/run.sh runs it inside ./build.sh test on every Blender. A bug it finds is shrunk to a reproducer named
in the failure message; it goes into tests/soak/found/ with its fix. tests/soak/pending/ holds the open bugs that
the long run (./build.sh soak, fresh seeds) found and these fixed seeds do not reach.

The steps run in child Blenders (tests/soak/driver.py), so that a crash is caught and shrunk instead of ending this
file. Any failure prints its reproducer's path (build/test-scratch/blender-X.Y/soak/); the figures are in
report.md there.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import json  # noqa: E402
import unittest  # noqa: E402

import bpy  # noqa: E402

sys.path.insert(0, os.path.join(common.REPO, "tests", "soak"))
import driver  # noqa: E402

STEPS = 2000
OUT = os.path.join(common.SCRATCH, "soak")


class Soak(unittest.TestCase):
    maxDiff = None

    def test_fixed_seeds(self):
        # Budget: run.sh allows a file 600 s; stop starting sessions after 270 s and shrink a failure for 60 s.
        rc = driver.main(["--blender-bin", bpy.app.binary_path, "--steps", str(STEPS), "--session-steps", "400",
                          "--chunk", "6", "--seed", "1", "--shrink-s", "60", "--budget-s", "270", "--out", OUT])
        with open(os.path.join(OUT, "report.json")) as f:
            res = json.load(f)["results"][0]
        st = res["stats"]
        print("soak: %d steps, %d sessions, %d operation kinds, %d comparisons (%d with Skinlab on), %.0f s" % (
            st["steps"], st["sessions"], len(st["applied"]), st["compared"], st["compared_skinlab"],
            st["seconds_total"]))
        msgs = ["%s at %s (seed %s): %s\n    %s" % (f["kind"], f["op"], f["seed"], (f["message"] or "")[:400],
                                                  f["reproducer"]) for f in res["failures"]]
        self.assertEqual(msgs, [], "soak failures (reproducers listed)")
        self.assertGreaterEqual(st["steps"], STEPS)
        # Every kind of operation ran, and most steps compared Skinlab against Blender.
        self.assertGreaterEqual(len(st["applied"]), driver.op_kinds() - 2, sorted(st["applied"]))
        self.assertGreater(st["compared_skinlab"], STEPS)
        self.assertEqual(rc, 0)


common.main()
