"""The bugs the soak tester found, kept as regression tests: each reproducer in tests/soak/found/ replays its shrunk
steps on its scene, checked after every step against Blender's own Armature modifier (tests/soak/README.md).

A reproducer's docstring says what it found, on which Blender and seed. Every step of it must still apply (a step
whose target is gone would make the test pass for nothing), and no check may fail.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import importlib.util  # noqa: E402
import unittest  # noqa: E402

SOAK = os.path.join(common.REPO, "tests", "soak")
FOUND = os.path.join(SOAK, "found")
sys.path.insert(0, SOAK)
import session as sessions  # noqa: E402


def _load(path):
    spec = importlib.util.spec_from_file_location("soak_found_" + os.path.basename(path)[:-3].replace("-", "_"),
                                                  path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


class SoakRegressions(unittest.TestCase):
    session = None

    @classmethod
    def setUpClass(cls):
        cls.session = sessions.Session()

    def replay(self, path):
        mod = _load(path)
        s = self.session
        s.states = []
        seen = s.replay(mod.SCENE, mod.STEPS, stop_at_failure=False)
        self.assertEqual(["%d %s" % (i, f) for i, f in seen], [], "%s (found as %s)" % (
            os.path.basename(path), " at ".join(mod.EXPECT)))
        skipped = [i for i, st in enumerate(s.states) if st != "ok"]
        self.assertEqual(skipped, [], "steps that no longer apply: the reproducer tests nothing there")


def _make(path):
    def test(self):
        self.replay(path)
    test.__doc__ = os.path.basename(path)
    return test


for _f in sorted(os.listdir(FOUND)) if os.path.isdir(FOUND) else ():
    if _f.endswith(".py"):
        setattr(SoakRegressions, "test_" + _f[:-3].replace("-", "_").replace(".", "_"),
                _make(os.path.join(FOUND, _f)))


common.main()
