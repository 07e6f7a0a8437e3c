"""DQS's sign rule, in the add-on: Blender's (each bone's quaternion signed against the running sum, in the order of
the vertex's own groups) is the default, so Skinlab DQS equals Preserve Volume on a real rig even where a vertex's
bones turn more than 180 degrees apart; the order-independent strongest-influence rule is the option
(obj.skinlab.dq_sign = 'STRONGEST', the panel's Sign Rule, skinlab.add(dq_sign=...)), and a change of it rebinds.

The rig: CesiumMan walking, a Damped Track turning one bone far from its neighbours (as in
test_reference_setups.py). Run with `-- --report FILE.md` to write where the two rules part (docs/dqs_sign_rules.md
is written so).
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import math  # noqa: E402
import unittest  # noqa: E402

import bpy  # noqa: E402

import reference as ref  # noqa: E402

skinlab = common.enable_addon()


def setup():
    meshes, arm = ref.import_gltf("CesiumMan.glb")
    obj = meshes[0]
    frames = ref.play_clip(arm, ref.clips(arm)[0])[::4]
    target = bpy.data.objects.new("Target", None)
    bpy.context.scene.collection.objects.link(target)
    for f in frames:
        target.location = (0.5 * (f % 3), 1.0, 0.03 * f)
        target.keyframe_insert("location", frame=f)
    pb = arm.pose.bones[len(arm.pose.bones) // 2]
    pb.constraints.new('DAMPED_TRACK').target = target
    return obj, arm, frames, pb.name


def measure(obj, arm, frames):
    """Per frame: Blender's Preserve Volume, Skinlab under each rule; where and by how much the rules part."""
    diag = ref.bbox_diagonal(ref.rest_positions(obj))
    blender = ref.armature_frames(obj, frames, ('DQS',))['DQS']
    rows = []
    skinlab.add(obj, method='DQS', armature=arm)
    try:
        for f, theirs in zip(frames, blender):
            bpy.context.scene.frame_set(f)
            got = {}
            for rule in ('BLENDER', 'STRONGEST'):
                obj.skinlab.dq_sign = rule
                bpy.context.view_layer.update()
                got[rule] = ref.evaluated_positions(obj)
            parted = []
            worst = {'BLENDER': 0.0, 'STRONGEST': 0.0}
            for i in range(len(theirs) // 3):
                j = 3 * i
                for rule in worst:
                    d = math.sqrt(sum((got[rule][j + k] - theirs[j + k]) ** 2 for k in range(3))) / diag
                    worst[rule] = max(worst[rule], d)
                    if rule == 'STRONGEST' and d > 1e-5:
                        parted.append((d, i))
            rows.append({"frame": f, "blender_rule": worst['BLENDER'], "strongest_rule": worst['STRONGEST'],
                         "parted": len(parted), "worst_vertex": max(parted)[1] if parted else None})
        obj.skinlab.dq_sign = 'BLENDER'
    finally:
        skinlab.remove(obj)
    return rows


def groups_of(obj, i):
    return ", ".join("%s %.2f" % (obj.vertex_groups[g.group].name, g.weight) for g in obj.data.vertices[i].groups)


def write_report(path, obj, bone, rows):
    parted = [r for r in rows if r["parted"]]
    with open(path, "w") as f:
        f.write("# Where DQS's two sign rules part on a real rig\n\n")
        f.write("Written by `tools/blender.sh run sid --background --factory-startup --python "
                "tests/blender/test_dqs_sign.py -- --report docs/dqs_sign_rules.md` (Blender %s). Rig: CesiumMan "
                "(%d vertices) walking, every fourth frame, with a Damped Track turning bone `%s` far from its "
                "neighbours. Distances are the largest over the vertices, as a share of the rest bounding-box "
                "diagonal, against Blender's Preserve Volume on the same frame.\n\n"
                % (bpy.app.version_string, len(obj.data.vertices), bone))
        f.write("| frame | Blender's rule (the default) | strongest-influence rule | vertices where the rules part "
                "by more than 1e-5 |\n|---|---|---|---|\n")
        for r in rows:
            f.write("| %d | %.2g | %.2g | %d |\n" % (r["frame"], r["blender_rule"], r["strongest_rule"],
                                                   r["parted"]))
        f.write("\nThe rules part on %d of %d frames. Blender's rule equals Preserve Volume on every vertex of every "
                "frame (at most %.2g); the strongest-influence rule is off by up to %.2g there, on the vertices where "
                "the two rules sign a bone's quaternion differently, such as vertex %s (%s). A user switching from "
                "Preserve Volume to Skinlab DQS sees no jump with the default; the option keeps the "
                "order-independent rule for those who want the result not to depend on the order of the vertex "
                "groups.\n"
                % (len(parted), len(rows), max(r["blender_rule"] for r in rows),
                   max(r["strongest_rule"] for r in rows),
                   parted[0]["worst_vertex"] if parted else "-",
                   groups_of(obj, parted[0]["worst_vertex"]) if parted else "-"))


class SignRuleTest(unittest.TestCase):
    def test_default_is_blenders_and_the_option_parts(self):
        obj, arm, frames, bone = setup()
        self.assertEqual(obj.skinlab.dq_sign, 'BLENDER')
        rows = measure(obj, arm, frames)
        print("\n".join("  frame %(frame)d: Blender's rule %(blender_rule).3g, strongest %(strongest_rule).3g, "
                        "%(parted)d vertices part" % r for r in rows))
        self.assertLessEqual(max(r["blender_rule"] for r in rows), ref.TOL['DQS'])
        self.assertGreater(sum(r["parted"] for r in rows), 0, "the set-up must make the rules part")
        self.assertGreater(max(r["strongest_rule"] for r in rows), ref.TOL['DQS'])

    def test_switching_rebinds(self):
        obj, arm, frames, bone = setup()
        skinlab.add(obj, method='DQS', dq_sign='STRONGEST')
        self.assertEqual(obj.skinlab.dq_sign, 'STRONGEST')
        n = skinlab.status(obj)["bind_count"]
        obj.skinlab.dq_sign = 'BLENDER'
        bpy.context.view_layer.update()
        self.assertEqual(skinlab.status(obj)["bind_count"], n + 1)
        with self.assertRaisesRegex(skinlab.SkinlabError, "sign rule"):
            skinlab.add(obj, dq_sign='LARGEST')


if __name__ == "__main__":
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if "--report" in argv:
        o, a, fr, b = setup()
        write_report(argv[argv.index("--report") + 1], o, b, measure(o, a, fr))
    else:
        common.main()
