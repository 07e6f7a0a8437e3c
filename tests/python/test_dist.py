#!/usr/bin/env python3
"""The libraries `./build.sh dist` builds for each platform (build/dist/PLATFORM/), read byte by byte (binfmt.py):

- every one: the right format and CPU, a shared library, exporting exactly the functions of skinlab.h;
- Linux: no glibc symbol version above 2.28 (the baseline of Blender's Linux builds), only glibc's own libraries;
- Windows: the import table names system DLLs only, so no runtime DLL (winpthreads, libgcc) ships beside it;
- macOS: macOS as the platform, 11.0 as the minimum version (Blender 4.2+ needs 11.2), and on arm64 a valid ad-hoc
  code signature: Apple Silicon refuses to load unsigned code, and a signature whose page hashes do not match the
  file is refused too.
Each check is also run against a file that must fail it (a tampered copy, the host's own build).

Standalone: `python3 tests/python/test_dist.py`; also run by tests/python/run.py.
"""
import os
import re
import shutil
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
DIST = os.path.join(REPO, "build", "dist")
sys.path.insert(0, HERE)
import binfmt  # noqa: E402

# platform -> (file, format, CPU as the format names it)
PLATFORMS = {
    "linux-x64": ("libskinlab.so", "ELF", "x86_64"),
    "linux-arm64": ("libskinlab.so", "ELF", "aarch64"),
    "windows-x64": ("skinlab.dll", "PE", "x86_64"),
    "windows-arm64": ("skinlab.dll", "PE", "aarch64"),
    "macos-x64": ("libskinlab.dylib", "Mach-O", "x86_64"),
    "macos-arm64": ("libskinlab.dylib", "Mach-O", "arm64"),
}
GLIBC_MAX = (2, 28)
GLIBC_LIBS = {"libc.so.6", "libm.so.6", "libpthread.so.0"}
MACOS_MIN = (11, 0, 0)
BLENDER_MACOS_MIN = (11, 2, 0)  # Blender 4.2 LTS and later
WINDOWS_SYSTEM_DLLS = {"kernel32.dll", "msvcrt.dll", "ucrtbase.dll", "ntdll.dll"}


def abi_functions():
    """The SKL_API functions of csrc/include/skinlab.h."""
    with open(os.path.join(REPO, "csrc", "include", "skinlab.h")) as f:
        return set(re.findall(r"^SKL_API\b[^(]*?\b(skl_\w+)\s*\(", f.read(), re.M))


def glibc_problems(info):
    """Symbol versions above GLIBC_MAX (or not glibc's), and libraries other than glibc's."""
    bad = ["needs %s" % lib for lib in info["needed"] if lib not in GLIBC_LIBS]
    for lib, versions in sorted(info["versions"].items()):
        for v in sorted(versions):
            m = re.fullmatch(r"GLIBC_(\d+)\.(\d+)(?:\.\d+)?", v)
            if not m or (int(m.group(1)), int(m.group(2))) > GLIBC_MAX:
                bad.append("%s from %s" % (v, lib))
    return bad


def windows_problems(info):
    return ["imports %s" % d for d in info["imports"]
            if d.lower() not in WINDOWS_SYSTEM_DLLS and not d.lower().startswith("api-ms-win-crt-")]


def signature_problems(info):
    sig = info["signature"]
    if sig is None:
        return ["no code signature"]
    bad = []
    if not sig["adhoc"]:
        bad.append("not ad hoc")
    if sig["bad_pages"]:
        bad.append("page hashes do not match: %s" % sig["bad_pages"][:5])
    if sig["code_limit"] != sig["dataoff"]:
        bad.append("signs %d bytes of %d" % (sig["code_limit"], sig["dataoff"]))
    return bad


def missing(what):
    """Under CI every library must be there; elsewhere a missing one skips, naming what builds it."""
    msg = "%s is missing: ./build.sh dist builds it (needs zig, mingw-w64, the aarch64 cross gcc, lld)" % what
    if os.environ.get("CI") == "true":
        raise AssertionError(msg)
    raise unittest.SkipTest(msg)


class DistLibraryTest(unittest.TestCase):
    def read(self, platform):
        path = os.path.join(DIST, platform, PLATFORMS[platform][0])
        if not os.path.isfile(path):
            missing(os.path.relpath(path, REPO))
        return binfmt.read(path)

    def test_format_cpu_and_exports(self):
        want = abi_functions()
        self.assertGreaterEqual(len(want), 17)
        for platform, (_, fmt, cpu) in PLATFORMS.items():
            with self.subTest(platform=platform):
                info = self.read(platform)
                self.assertEqual(info["format"], fmt)
                self.assertEqual(info.get("machine", info.get("cpu")), cpu)
                exports = info["exports"]
                if fmt == "Mach-O":
                    exports = {n[1:] if n.startswith("_") else n for n in exports}
                    self.assertEqual(info["filetype"], binfmt.MH_DYLIB)
                elif fmt == "PE":
                    self.assertTrue(info["dll"])
                else:
                    self.assertEqual(info["type"], 3)  # ET_DYN
                self.assertEqual(exports, want, "exports beyond or short of skinlab.h")

    def test_linux_glibc_2_28(self):
        for platform in ("linux-x64", "linux-arm64"):
            with self.subTest(platform=platform):
                info = self.read(platform)
                self.assertIn("libc.so.6", info["versions"])
                self.assertEqual(glibc_problems(info), [])

    def test_glibc_check_fails_on_a_new_glibc_build(self):
        # The host's own build (gcc against Debian 12's glibc 2.36) needs pthread_create@GLIBC_2.34.
        host = os.path.join(REPO, "build", "lib", "libskinlab.so")
        if not os.path.isfile(host):
            missing("build/lib/libskinlab.so")
        self.assertIn("GLIBC_2.34 from libc.so.6", glibc_problems(binfmt.read(host)))

    def test_windows_imports_system_dlls_only(self):
        for platform in ("windows-x64", "windows-arm64"):
            with self.subTest(platform=platform):
                info = self.read(platform)
                self.assertIn("KERNEL32.dll".lower(), [d.lower() for d in info["imports"]])
                self.assertEqual(windows_problems(info), [])
        # and the check names a runtime DLL when one is imported
        self.assertEqual(windows_problems({"imports": ["KERNEL32.dll", "libwinpthread-1.dll"]}),
                         ["imports libwinpthread-1.dll"])

    def test_macos_version_and_signature(self):
        for platform in ("macos-x64", "macos-arm64"):
            with self.subTest(platform=platform):
                info = self.read(platform)
                self.assertEqual(info["platform"], 1)  # PLATFORM_MACOS
                self.assertEqual(info["minos"], MACOS_MIN)
                self.assertLessEqual(info["minos"], BLENDER_MACOS_MIN)
                if platform == "macos-arm64":
                    self.assertEqual(signature_problems(info), [])
                    self.assertFalse(info["signature"]["cms"])  # ad hoc: no certificate
                    self.assertEqual(info["signature"]["hash"], "sha256")

    def test_signature_check_finds_a_changed_page(self):
        path = os.path.join(DIST, "macos-arm64", "libskinlab.dylib")
        if not os.path.isfile(path):
            missing(os.path.relpath(path, REPO))
        tmp = tempfile.mkdtemp(prefix="skinlab-dist-")
        self.addCleanup(shutil.rmtree, tmp, True)
        copy = os.path.join(tmp, "libskinlab.dylib")
        with open(path, "rb") as f:
            data = bytearray(f.read())
        data[0x5000] ^= 0xFF  # a byte inside the code the signature covers
        with open(copy, "wb") as f:
            f.write(data)
        info = binfmt.read(copy)
        problems = signature_problems(info)
        self.assertEqual(problems, ["page hashes do not match: [%d]" % (0x5000 // info["signature"]["page_size"])])


if __name__ == "__main__":
    result = unittest.main(exit=False, verbosity=2).result
    failed = len(result.failures) + len(result.errors)
    print("%d passed, %d failed" % (result.testsRun - failed - len(result.skipped), failed))
    sys.exit(1 if failed else 0)
