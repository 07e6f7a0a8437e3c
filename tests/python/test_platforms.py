#!/usr/bin/env python3
"""Which library file the ctypes loader (addon/core/native.py) takes on each (sys.platform, machine), what it says
where a package has none for the computer, and the packages of ./build.sh dist laid out as the loader expects.

Standalone: `python3 tests/python/test_platforms.py`; also run by tests/python/run.py.
"""
import importlib.util
import os
import re
import shutil
import sys
import tempfile
import unittest
import zipfile

sys.dont_write_bytecode = True
HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
import test_dist  # noqa: E402  (its table of the shipped files)

spec = importlib.util.spec_from_file_location("skinlab_native_platforms", os.path.join(REPO, "addon", "core",
                                                                                      "native.py"))
native = importlib.util.module_from_spec(spec)
spec.loader.exec_module(native)

# (sys.platform, platform.machine(), pointer bits) -> Blender's platform name, or None: what each OS and Python
# report (Windows: AMD64 or ARM64, also to a 32-bit Python on a 64-bit CPU; Linux on Arm: aarch64; macOS: arm64,
# or x86_64 under Rosetta).
CASES = [
    ("linux", "x86_64", 64, "linux-x64"),
    ("linux", "aarch64", 64, "linux-arm64"),
    ("win32", "AMD64", 64, "windows-x64"),
    ("win32", "ARM64", 64, "windows-arm64"),
    ("darwin", "arm64", 64, "macos-arm64"),
    ("darwin", "x86_64", 64, "macos-x64"),
    ("win32", "AMD64", 32, None),
    ("win32", "x86", 32, None),
    ("linux", "i686", 32, None),
    ("linux", "armv7l", 32, None),
    ("linux", "riscv64", 64, None),
    ("linux", "ppc64le", 64, None),
    ("freebsd14", "amd64", 64, None),
    ("cygwin", "x86_64", 64, None),
    ("linux", "", 64, None),
]


def blender_platform(sys_platform, machine):
    """Blender's own formula (bl_pkg's platform_from_this_system): platform.system() and platform.machine(),
    lower case, with darwin -> macos, x86_64/amd64 -> x64, aarch64 -> arm64."""
    system = {"win32": "windows"}.get(sys_platform, sys_platform)
    system = {"darwin": "macos"}.get(system, system)
    machine = machine.lower()
    return "%s-%s" % (system, {"x86_64": "x64", "amd64": "x64", "aarch64": "arm64"}.get(machine, machine))


class PlatformChoiceTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="skinlab-platforms-")
        self.addCleanup(shutil.rmtree, self.tmp, True)

    def carry(self, *tags):
        for t in tags:
            path = native.library_path(t, self.tmp)
            os.makedirs(os.path.dirname(path), exist_ok=True)
            open(path, "wb").close()

    def test_platform_tags(self):
        for sys_platform, machine, bits, want in CASES:
            with self.subTest(sys_platform=sys_platform, machine=machine, bits=bits):
                self.assertEqual(native.platform_tag(sys_platform, machine, bits), want)
                if want is not None:
                    self.assertEqual(want, blender_platform(sys_platform, machine))

    def test_each_platform_loads_its_own_file(self):
        self.carry(*native.PLATFORMS)
        names = {"linux": "libskinlab.so", "windows": "skinlab.dll", "macos": "libskinlab.dylib"}
        for sys_platform, machine, bits, want in CASES:
            with self.subTest(sys_platform=sys_platform, machine=machine, bits=bits):
                path, problem = native.choose(sys_platform, machine, bits, self.tmp)
                if want is None:
                    self.assertIsNone(path)
                    self.assertIn("cannot run on this computer", problem)
                    self.assertIn(machine or "unknown CPU", problem)
                    for tag in native.PLATFORMS:  # the message lists every platform the package carries
                        self.assertIn(native.PLATFORMS[tag][1], problem)
                else:
                    self.assertIsNone(problem)
                    self.assertEqual(path, os.path.join(self.tmp, want, names[want.split("-")[0]]))

    def test_package_for_another_platform(self):
        # an extension zip for Windows, copied by hand onto a Linux machine
        self.carry("windows-x64")
        path, problem = native.choose("linux", "x86_64", 64, self.tmp)
        self.assertIsNone(path)
        self.assertEqual(problem, "Skinlab cannot run on this computer, Linux (x64): this package carries its C "
                                  "library for Windows (x64) only. Install the Skinlab package for Linux (x64) (its "
                                  "file name ends in -linux_x64.zip), or the one for all platforms.")
        self.carry("linux-x64")
        self.assertEqual(native.choose("linux", "x86_64", 64, self.tmp),
                         (native.library_path("linux-x64", self.tmp), None))

    def test_unsupported_computer_lists_what_is_carried(self):
        self.carry("linux-x64", "macos-arm64")
        path, problem = native.choose("linux", "riscv64", 64, self.tmp)
        self.assertIsNone(path)
        self.assertIn("Linux (riscv64, 64-bit)", problem)
        self.assertIn("carries its C library for macOS on Apple Silicon (arm64), Linux (x64);", problem)

    def test_nothing_carried_is_a_source_checkout(self):
        path, problem = native.choose("linux", "x86_64", 64, self.tmp)
        self.assertIsNone(path)
        self.assertIn(native.library_path("linux-x64", self.tmp), problem)
        self.assertIn("./build.sh builds it", problem)
        with self.assertRaises(native.LibraryError):
            saved = native.LIB_DIR
            native.LIB_DIR = self.tmp
            try:
                native.load()
            finally:
                native.LIB_DIR = saved

    def test_tables_agree(self):
        # the loader, the dist checks, the manifest and package.sh name the same platforms and files
        self.assertEqual({t: f for t, (f, _) in native.PLATFORMS.items()},
                         {t: f for t, (f, _, _) in test_dist.PLATFORMS.items()})
        with open(os.path.join(REPO, "blender_manifest.toml")) as f:
            listed = re.search(r"^platforms = \[(.*)\]", f.read(), re.M).group(1)
        self.assertEqual(re.findall(r'"([^"]+)"', listed), list(native.PLATFORMS))
        with open(os.path.join(REPO, "tools", "package.sh")) as f:
            self.assertIn('PLATFORMS="%s"' % " ".join(native.PLATFORMS), f.read())


class BuiltPackagesTest(unittest.TestCase):
    def test_staged_addon_loads_this_machines_build(self):
        staged = os.path.join(REPO, "build", "skinlab", "core", "lib")
        if not os.path.isdir(staged):
            test_dist.missing("build/skinlab (./build.sh)")
        path, problem = native.choose(lib_dir=staged)
        self.assertIsNone(problem)
        self.assertEqual(os.path.relpath(path, staged).split(os.sep)[0], native.platform_tag())

    def test_dist_zips(self):
        with open(os.path.join(REPO, "blender_manifest.toml")) as f:
            version = re.search(r'^version = "([^"]+)"', f.read(), re.M).group(1)
        zips = {t: os.path.join(test_dist.DIST, "skinlab-%s-%s.zip" % (version, t.replace("-", "_")))
                for t in native.PLATFORMS}
        zips[None] = os.path.join(test_dist.DIST, "skinlab-%s.zip" % version)
        for tag, path in zips.items():
            with self.subTest(zip=os.path.basename(path)):
                if not os.path.isfile(path):
                    test_dist.missing(os.path.relpath(path, REPO))
                with zipfile.ZipFile(path) as z:
                    names = set(z.namelist())
                    manifest = z.read("skinlab/blender_manifest.toml").decode()
                want = list(native.PLATFORMS) if tag is None else [tag]
                libs = sorted(n for n in names if n.startswith("skinlab/core/lib/"))
                self.assertEqual(libs, sorted("skinlab/core/lib/%s/%s" % (t, native.PLATFORMS[t][0]) for t in want))
                listed = re.search(r"^platforms = \[(.*)\]", manifest, re.M).group(1)
                self.assertEqual(re.findall(r'"([^"]+)"', listed), want)
                for n in ("__init__.py", "core/native.py", "ui/unsupported.py"):
                    self.assertIn("skinlab/" + n, names)
                self.assertFalse([n for n in names if n.endswith(".pyc") or "__pycache__" in n])


if __name__ == "__main__":
    result = unittest.main(exit=False, verbosity=2).result
    failed = len(result.failures) + len(result.errors)
    print("%d passed, %d failed" % (result.testsRun - failed - len(result.skipped), failed))
    sys.exit(1 if failed else 0)
