"""The zips of ./build.sh dist (build/dist/) in Blender:
- 4.2+: every zip passes `extension validate`; `extension build --split-platforms` names its zips as ours are
  named; this machine's zip installs (install-file into a throwaway user folder) and deforms; a zip for another
  platform is refused; the all-platform zip installs as an extension too;
- older Blenders: the all-platform zip installs as a legacy add-on (preferences.addon_install into a throwaway
  scripts folder), enables and deforms;
- on a computer the package has no library for (platform.machine() made to say riscv64 before enabling): on 3.4-4.1
  the add-on enables with nothing but its message, which names every platform the package carries; 4.2+ refuses
  the extension itself, naming the platforms of its manifest.
Each install runs in its own Blender process so this one's preferences stay clean."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import re  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import unittest  # noqa: E402
import zipfile  # noqa: E402

import bpy  # noqa: E402

DIST = os.path.join(common.BUILD, "dist")
with open(os.path.join(common.REPO, "blender_manifest.toml")) as _f:
    VERSION = re.search(r'^version = "([^"]+)"', _f.read(), re.M).group(1)
PLATFORMS = ["windows-x64", "windows-arm64", "macos-arm64", "macos-x64", "linux-x64", "linux-arm64"]
HERE_PLATFORM = "linux-x64"  # the machine the tests run on
ALL_ZIP = os.path.join(DIST, "skinlab-%s.zip" % VERSION)


def platform_zip(p):
    return os.path.join(DIST, "skinlab-%s-%s.zip" % (VERSION, p.replace("-", "_")))


# Run in the installed Blender: enable, then a one-bone rig, deform() and add(). With --riscv, platform.machine()
# first says riscv64, as on a computer Skinlab has no library for.
CHECK = r'''
import sys, importlib, platform, bpy, addon_utils
args = sys.argv[sys.argv.index("--") + 1:]
name = args[0]
if "--riscv" in args:
    platform.machine = lambda: "riscv64"
if name == "skinlab" and "skinlab" not in bpy.context.preferences.addons:
    print("INSTALL", bpy.ops.preferences.addon_install(filepath=args[-1], overwrite=True))
if name not in bpy.context.preferences.addons:
    try:
        print("ENABLE", bpy.ops.preferences.addon_enable(module=name))
    except RuntimeError as ex:  # the operator's ERROR report
        print("ENABLE FAILED", ex)
        sys.exit(0)
mod = importlib.import_module(name)
print("MODULE", mod.__file__)
print("ENABLED", name in bpy.context.preferences.addons)
print("PREFS", type(bpy.context.preferences.addons[name].preferences).__name__)
if "--riscv" in args:
    print("OPERATORS", sorted(dir(bpy.ops.skinlab)))
    print("DISABLE", bpy.ops.preferences.addon_disable(module=name))
    sys.exit(0)
me = bpy.data.meshes.new("M"); me.from_pydata([(0, 0, 0), (0, 0, 1), (1, 0, 1)], [], [(0, 1, 2)])
ob = bpy.data.objects.new("M", me); bpy.context.scene.collection.objects.link(ob)
arm = bpy.data.objects.new("A", bpy.data.armatures.new("A")); bpy.context.scene.collection.objects.link(arm)
bpy.context.view_layer.objects.active = arm
bpy.ops.object.mode_set(mode='EDIT')
b = arm.data.edit_bones.new("Bone"); b.head, b.tail = (0, 0, 0), (0, 0, 1)
bpy.ops.object.mode_set(mode='OBJECT')
vg = ob.vertex_groups.new(name="Bone"); vg.add([0, 1, 2], 1.0, 'REPLACE')
m = ob.modifiers.new("Armature", 'ARMATURE'); m.object = arm
arm.pose.bones["Bone"].location = (0, 0.5, 0)
bpy.context.view_layer.update()
out = mod.deform(ob, method='LBS')
mod.add(ob, method='DQS')
print("LIBRARY", mod.core.native.check_platform())
print("DEFORM %.4f %.4f %s" % (out[2], out[5], mod.status(ob)["status"]))
'''

UNSUPPORTED = ("Skinlab: Skinlab cannot run on this computer, Linux (riscv64, 64-bit). This package carries its C "
               "library for Windows (x64), Windows on Arm (arm64), macOS on Apple Silicon (arm64), macOS on Intel "
               "(x64), Linux (x64), Linux (arm64); Skinlab runs on 64-bit Windows, macOS and Linux with x64 or arm64 "
               "CPUs.")


def run(args, env=None):
    e = dict(os.environ)
    e.update(env or {})
    p = subprocess.run([bpy.app.binary_path] + args, env=e, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       universal_newlines=True, timeout=300)
    return p.returncode, p.stdout


class PackageTest(unittest.TestCase):
    def setUp(self):
        for z in [ALL_ZIP] + [platform_zip(p) for p in PLATFORMS]:
            self.assertTrue(os.path.isfile(z), "no %s: run ./build.sh dist" % z)
        # A folder of its own: runs of this file by other people or Blenders must not share (or delete) it.
        self.tmp = tempfile.mkdtemp(prefix="package-", dir=common.SCRATCH)
        self.addCleanup(shutil.rmtree, self.tmp, True)
        self.script = os.path.join(self.tmp, "check.py")
        with open(self.script, "w") as f:
            f.write(CHECK)

    def check_output(self, out, platforms_dir):
        self.assertIn("ENABLED True", out, out)
        self.assertIn("PREFS SkinlabPreferences", out, out)  # preferences found under the package's own name
        self.assertIn(os.path.join(platforms_dir, "core", "lib", HERE_PLATFORM, "libskinlab.so"), out)
        # The bone moves 0.5 along its own y, which is the armature's z.
        self.assertIn("DEFORM 0.5000 1.5000 Skinning 3 vertices with 1 bones (DQS)", out, out)

    def test_installs(self):
        # Extensions start at 4.2; before that, Install from Disk of the all-platform zip.
        if bpy.app.version >= (4, 2, 0):
            self.validate_and_name()
            self.extension(platform_zip(HERE_PLATFORM))
            self.extension(ALL_ZIP)
            # Blender keeps a zip of another platform out (it reads the manifest's platforms)
            rc, out = run(["--command", "extension", "install-file", "-r", "user_default", "-e",
                           platform_zip("windows-arm64")], {"BLENDER_USER_RESOURCES": os.path.join(self.tmp, "o")})
            self.assertIn("This platform (%s) isn't one of (windows-arm64)" % HERE_PLATFORM, out)
        else:
            out = self.legacy_addon()
            self.check_output(out, os.path.join("addons", "skinlab"))

    def test_unsupported_computer(self):
        if bpy.app.version >= (4, 2, 0):
            # Blender itself refuses the extension, from the platforms of its manifest
            out = self.extension(ALL_ZIP, "--riscv")
            self.assertIn("ENABLE FAILED", out, out)
            self.assertIn("This platform (linux-riscv64) isn't one of (%s)" % ", ".join(PLATFORMS), out)
            return
        # Blender 3.4-4.1 enables any add-on: Skinlab then registers only its message
        out = self.legacy_addon("--riscv")
        self.assertIn("ENABLED True", out, out)
        self.assertIn("PREFS SkinlabUnsupportedPreferences", out, out)
        self.assertIn(UNSUPPORTED, out, out)
        self.assertIn("OPERATORS []", out, out)  # nothing else registered
        self.assertIn("DISABLE {'FINISHED'}", out, out)
        self.assertNotIn("Traceback", out, out)

    def validate_and_name(self):
        for z in [ALL_ZIP] + [platform_zip(p) for p in PLATFORMS]:
            rc, out = run(["--command", "extension", "validate", z])
            self.assertEqual(rc, 0, out)
            self.assertIn("Success parsing TOML", out)
        # Blender's own build of the all-platform folder, split by platform, names each zip as ours is named.
        out_dir = os.path.join(self.tmp, "split")
        os.makedirs(out_dir)
        rc, out = run(["--command", "extension", "build", "--split-platforms", "--source-dir",
                       os.path.join(DIST, "stage", "all", "skinlab"), "--output-dir", out_dir])
        self.assertEqual(rc, 0, out)
        self.assertEqual(sorted(os.listdir(out_dir)), sorted(os.path.basename(platform_zip(p)) for p in PLATFORMS))

    def extension(self, zip_path, *flags):
        """Install zip_path into a fresh user folder, then run the check in a new Blender; returns its output."""
        env = {"BLENDER_USER_RESOURCES": tempfile.mkdtemp(prefix="resources-", dir=self.tmp)}
        rc, out = run(["--command", "extension", "install-file", "-r", "user_default", zip_path], env)
        self.assertEqual(rc, 0, out)
        self.assertIn("Installed", out)
        rc, out = run(["-b", "--python-exit-code", "1", "--python", self.script, "--", "bl_ext.user_default.skinlab"]
                      + list(flags), env)
        self.assertEqual(rc, 0, out)
        if not flags:
            self.check_output(out, os.path.join("extensions", "user_default", "skinlab"))
        return out

    def legacy_addon(self, *flags):
        env = {"BLENDER_USER_SCRIPTS": tempfile.mkdtemp(prefix="scripts-", dir=self.tmp)}
        rc, out = run(["-b", "--factory-startup", "--python-exit-code", "1", "--python", self.script, "--",
                       "skinlab"] + list(flags) + [ALL_ZIP], env)
        self.assertEqual(rc, 0, out)
        self.assertIn("INSTALL {'FINISHED'}", out)
        self.assertIn(os.path.join("addons", "skinlab", "__init__.py"), out)
        return out

    def test_zip_layout(self):
        for p in PLATFORMS:
            with zipfile.ZipFile(platform_zip(p)) as z:
                names = set(z.namelist())
            self.assertEqual(sorted(n for n in names if "/core/lib/" in n),
                             ["skinlab/core/lib/%s/%s" % (p, {"windows": "skinlab.dll", "macos": "libskinlab.dylib",
                                                             "linux": "libskinlab.so"}[p.split("-")[0]])])
            for n in ("__init__.py", "core/native.py", "blender_manifest.toml"):
                self.assertIn("skinlab/" + n, names)
            self.assertFalse([n for n in names if n.endswith(".pyc") or "__pycache__" in n])


if __name__ == "__main__":
    common.main()
