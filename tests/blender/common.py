"""Shared set-up for the headless Blender tests.

Each tests/blender/test_*.py is a standalone script:
    blender --background --factory-startup --python-exit-code 1 --python tests/blender/test_x.py
It starts with
    import os, sys; sys.path.insert(0, os.path.dirname(os.path.abspath(__file__))); import common
then defines unittest.TestCase classes and ends with `common.main()`.
"""
import os
import sys
import unittest

TESTS = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(TESTS))
BUILD = os.path.join(REPO, "build")
DATA = os.path.join(REPO, "data")
# Scratch files of a run (saved .blend files, renders); one folder a Blender version so runs do not collide.
import bpy  # noqa: E402

SCRATCH = os.path.join(BUILD, "test-scratch", "blender-%d.%d" % bpy.app.version[:2])
os.makedirs(SCRATCH, exist_ok=True)


def enable_addon():
    """Enable the built add-on (build/skinlab, made by ./build.sh) and return the skinlab module."""
    import addon_utils
    if BUILD not in sys.path:
        sys.path.insert(0, BUILD)
    mod = addon_utils.enable("skinlab", default_set=True, handle_error=None)
    if mod is None:
        raise RuntimeError("could not enable the skinlab add-on from %s" % BUILD)
    return mod


# tests/blender/run.sh passes CI=true in as SKINLAB_CI (a chroot keeps only SKINLAB_* variables).
IN_CI = os.environ.get("SKINLAB_CI", os.environ.get("CI", "")) == "true"


def main():
    """Run the calling script's test cases; exit 1 if any failed (Blender then exits 1 too).

    In CI a skipped case fails the run too: a skip names a missing tool, and CI must have every tool.
    sys.exit(1) here does make Blender exit 1 (checked on 3.4.1, 4.3.2 and 5.2.2)."""
    import __main__
    suite = unittest.defaultTestLoader.loadTestsFromModule(__main__)
    result = unittest.TextTestRunner(verbosity=2, stream=sys.stdout).run(suite)
    ok = result.wasSuccessful() and result.testsRun > 0
    if IN_CI and result.skipped:
        print("common.main: %d test case(s) skipped in CI, which counts as a failure" % len(result.skipped))
        ok = False
    sys.stdout.flush()
    sys.exit(0 if ok else 1)
