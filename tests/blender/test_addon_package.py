"""The zip installs: as an extension on 4.2+ (extension validate, install-file into a throwaway user folder), as a
legacy add-on on older Blenders (preferences.addon_install into a throwaway scripts folder); then it enables and
deforms in a fresh Blender. Each install runs in its own Blender process so this one's preferences stay clean."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import glob  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import unittest  # noqa: E402

import bpy  # noqa: E402

ZIPS = sorted(glob.glob(os.path.join(common.BUILD, "skinlab-*.zip")))

# Run in the installed Blender: enable check, a one-bone rig, deform() and add().
CHECK = r'''
import sys, importlib, bpy, addon_utils
name = sys.argv[sys.argv.index("--") + 1]
if name == "skinlab" and "skinlab" not in bpy.context.preferences.addons:
    print("INSTALL", bpy.ops.preferences.addon_install(filepath=sys.argv[-1], overwrite=True))
    print("ENABLE", bpy.ops.preferences.addon_enable(module="skinlab"))
mod = importlib.import_module(name)
print("MODULE", mod.__file__)
print("ENABLED", name in bpy.context.preferences.addons)
print("PREFS", type(bpy.context.preferences.addons[name].preferences).bl_idname == name)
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
print("DEFORM %.4f %.4f %s" % (out[2], out[5], mod.status(ob)["status"]))
'''


def run(args, env=None):
    e = dict(os.environ)
    e.update(env or {})
    p = subprocess.run([bpy.app.binary_path] + args, env=e, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       universal_newlines=True, timeout=300)
    return p.returncode, p.stdout


class PackageTest(unittest.TestCase):
    def setUp(self):
        self.assertTrue(ZIPS, "no build/skinlab-*.zip: run ./build.sh")
        self.zip = ZIPS[-1]
        # A folder of its own: runs of this file by other people or Blenders must not share (or delete) it.
        self.tmp = tempfile.mkdtemp(prefix="package-", dir=common.SCRATCH)
        self.addCleanup(shutil.rmtree, self.tmp, True)
        self.script = os.path.join(self.tmp, "check.py")
        with open(self.script, "w") as f:
            f.write(CHECK)

    def check_output(self, out):
        self.assertIn("ENABLED True", out, out)
        self.assertIn("PREFS True", out, out)  # preferences found under the package's own name
        # The bone moves 0.5 along its own y, which is the armature's z.
        self.assertIn("DEFORM 0.5000 1.5000 Skinning 3 vertices with 1 bones (DQS)", out, out)

    def test_installs(self):
        # Extensions start at 4.2; before that, Install from Disk. The same zip serves both.
        if bpy.app.version >= (4, 2, 0):
            self.extension()
        else:
            self.legacy_addon()

    def extension(self):
        rc, out = run(["--command", "extension", "validate", self.zip])
        self.assertEqual(rc, 0, out)
        env = {"BLENDER_USER_RESOURCES": os.path.join(self.tmp, "resources")}
        rc, out = run(["--command", "extension", "install-file", "-r", "user_default", "-e", self.zip], env)
        self.assertEqual(rc, 0, out)
        self.assertIn("Installed", out)
        rc, out = run(["-b", "--python-exit-code", "1", "--python", self.script, "--", "bl_ext.user_default.skinlab"],
                      env)
        self.assertEqual(rc, 0, out)
        self.assertIn(os.path.join("extensions", "user_default", "skinlab"), out)
        self.check_output(out)

    def legacy_addon(self):
        env = {"BLENDER_USER_SCRIPTS": os.path.join(self.tmp, "scripts")}
        rc, out = run(["-b", "--factory-startup", "--python-exit-code", "1", "--python", self.script, "--",
                       "skinlab", self.zip], env)
        self.assertEqual(rc, 0, out)
        self.assertIn("INSTALL {'FINISHED'}", out)
        self.assertIn(os.path.join("scripts", "addons", "skinlab", "__init__.py"), out)
        self.check_output(out)

    def test_zip_layout(self):
        import zipfile
        with zipfile.ZipFile(self.zip) as z:
            names = set(z.namelist())
        for n in ("__init__.py", "core/native.py", "blender_manifest.toml", "core/libskinlab.so"):
            self.assertIn("skinlab/" + n, names)
        self.assertFalse([n for n in names if n.endswith(".pyc") or "__pycache__" in n])


if __name__ == "__main__":
    common.main()
