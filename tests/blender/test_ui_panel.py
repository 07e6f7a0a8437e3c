"""The panel in a real UI, under Xvfb: a file saved with Skinlab opened in Blender's interface with the add-on
installed. Its status says what the mesh is doing from the moment the file opens (not "Not bound yet" beside a
skinned, posed mesh), and no line of it is wider than the Properties editor at the default layout (Blender cuts such
a line to "Stands in for m...off until Remove)"). The screenshot is kept in the scratch folder."""
# skinlab-blender: <4.0
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402
import test_addon_rig as rig  # noqa: E402

import json  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import unittest  # noqa: E402

import bpy  # noqa: E402

skinlab = common.enable_addon()

# Runs in the UI Blender once the file is open: measure the panel's lines, take the screenshot, quit.
UI = r'''
import bpy, json, sys
OUT = sys.argv[sys.argv.index("--") + 1]

def measure():
    import skinlab
    from skinlab.ui import panel
    obj = bpy.data.objects["Rig"]
    area = next(a for a in bpy.context.screen.areas if a.type == 'PROPERTIES')
    area.spaces[0].context = 'OBJECT'
    region = next(r for r in area.regions if r.type == 'WINDOW')
    s = obj.skinlab
    texts = [s.status, "Replaces \"%s\" (off until Remove)" % s.armature_modifier]
    rows = [ln for t in texts for ln in panel.lines(t, region.width)]
    room = region.width - panel.MARGIN * bpy.context.preferences.system.ui_scale
    result = {"status": s.status, "error": s.status_error, "width": region.width, "room": room,
              "lines": [[ln, panel.text_width(ln)] for ln in rows]}
    with open(OUT + ".json", "w") as f:
        json.dump(result, f)
    with bpy.context.temp_override(window=bpy.context.window_manager.windows[0], area=area):
        bpy.ops.screen.screenshot(filepath=OUT + ".png")
    bpy.ops.wm.quit_blender()

bpy.app.timers.register(measure, first_interval=2.0)
'''


class PanelInUiTest(unittest.TestCase):
    def test_panel_in_a_real_ui(self):
        xvfb = shutil.which("xvfb-run")
        if xvfb is None:
            self.skipTest("xvfb-run is not installed (Debian package xvfb)")
        rig.clear_scene()
        obj, arm = rig.build_rig()
        skinlab.add(obj, method='DQS')
        rig.pose_rig(arm, 1.0)
        bpy.context.view_layer.objects.active = obj
        path = os.path.join(common.SCRATCH, "ui_panel.blend")
        bpy.ops.wm.save_as_mainfile(filepath=path)
        tmp = tempfile.mkdtemp(prefix="ui-", dir=common.SCRATCH)
        scripts = os.path.join(tmp, "scripts")
        os.makedirs(os.path.join(scripts, "addons"))
        os.symlink(os.path.join(common.BUILD, "skinlab"), os.path.join(scripts, "addons", "skinlab"))
        script = os.path.join(tmp, "ui.py")
        with open(script, "w") as f:
            f.write(UI)
        out = os.path.join(common.SCRATCH, "ui_panel")
        # The add-on installed as a user's would be (not --factory-startup, which skips user scripts), with a
        # configuration folder of its own so that no preference of this machine's user gets in.
        env = dict(os.environ, BLENDER_USER_SCRIPTS=scripts, BLENDER_USER_CONFIG=os.path.join(tmp, "config"))
        p = subprocess.run([xvfb, "-a", "-s", "-screen 0 1600x1000x24", bpy.app.binary_path,
                            "--addons", "skinlab", path, "--python", script, "--", out], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True, timeout=300)
        self.assertTrue(os.path.isfile(out + ".json"), p.stdout[-3000:])
        with open(out + ".json") as f:
            got = json.load(f)
        self.assertTrue(got["status"].startswith("Skinning"), got["status"])
        self.assertFalse(got["error"])
        self.assertGreaterEqual(len(got["lines"]), 2)
        for line, width in got["lines"]:
            self.assertLessEqual(width, got["room"], "%r is %d px, the panel has %d" % (line, width, got["room"]))
        self.assertTrue(os.path.getsize(out + ".png") > 10000)


if __name__ == "__main__":
    common.main()
