"""A generated Rigify human through Skinlab against Blender's Armature modifier (its deform bones are B-Bones).

Rigify ships with Blender: enable it, add the human metarig, generate the rig. The body is made in code around the
rig's DEF bones (a tube per spine, limb, hand and foot bone, all in one mesh) and bound with automatic weights
(parent_set ARMATURE_AUTO, headless). The pose: FK on for arms and legs, their FK controls, the torso, chest, hips,
neck and head turned, and (second case) the tweak bones (the DEF B-Bones' custom handles) moved, a different pose
each frame. LBS must match within 1e-5 of the rest diagonal, DQS within 1e-4, through the modifier and
skinlab.deform(); with moved tweaks (stretched, so scaled, DEF bones) DQS from Blender 4.x on only.
"""
import math
import os
import random
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import unittest  # noqa: E402

import addon_utils  # noqa: E402
import bpy  # noqa: E402
from mathutils import Euler, Vector  # noqa: E402

import reference as ref  # noqa: E402

skinlab = None

# DEF bone name prefix -> tube radius (metres).
RADII = (("DEF-spine", 0.12), ("DEF-thigh", 0.08), ("DEF-shin", 0.06), ("DEF-upper_arm", 0.05),
         ("DEF-forearm", 0.04), ("DEF-hand", 0.035), ("DEF-foot", 0.04), ("DEF-neck", 0.05))
ROTATE = ("upper_arm_fk.L", "upper_arm_fk.R", "forearm_fk.L", "forearm_fk.R", "thigh_fk.L", "thigh_fk.R",
          "shin_fk.L", "shin_fk.R", "hand_fk.L", "chest", "hips", "torso", "neck", "head")
MOVE = ("upper_arm_tweak.L.001", "forearm_tweak.L", "forearm_tweak.R.001", "thigh_tweak.L.001", "shin_tweak.R",
        "tweak_spine.001", "tweak_spine.003")


def generate():
    """(rig, body mesh object with an Armature modifier from automatic weights)."""
    addon_utils.enable("rigify", default_set=True, handle_error=None)
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.object.armature_human_metarig_add()
    meta = bpy.context.active_object
    bpy.ops.pose.rigify_generate()
    rig = [o for o in bpy.data.objects if o.type == 'ARMATURE' and o != meta][0]
    meta.hide_set(True)
    verts, faces = [], []
    sides, rings = 8, 4
    for b in rig.data.bones:
        if not b.use_deform:
            continue
        r = next((rad for prefix, rad in RADII if b.name.startswith(prefix)), None)
        if r is None:
            continue
        head, tail = b.head_local, b.tail_local
        m = b.matrix_local
        x, z = Vector((m[0][0], m[1][0], m[2][0])), Vector((m[0][2], m[1][2], m[2][2]))
        base = len(verts)
        for k in range(rings + 1):
            c = head.lerp(tail, k / rings)
            for s in range(sides):
                a = 2 * math.pi * s / sides
                verts.append(tuple(c + r * (math.cos(a) * x + math.sin(a) * z)))
        for k in range(rings):
            for s in range(sides):
                p, q = base + k * sides + s, base + k * sides + (s + 1) % sides
                faces.append((p, q, q + sides, p + sides))
    me = bpy.data.meshes.new("Body")
    me.from_pydata(verts, [], faces)
    me.update()
    body = bpy.data.objects.new("Body", me)
    bpy.context.scene.collection.objects.link(body)
    bpy.ops.object.select_all(action='DESELECT')
    body.select_set(True)
    rig.select_set(True)
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.parent_set(type='ARMATURE_AUTO')
    return rig, body


def pose(rig, frames, seed=3, move=True):
    rnd = random.Random(seed)
    pbs = rig.pose.bones
    for name in ("upper_arm_parent.L", "upper_arm_parent.R", "thigh_parent.L", "thigh_parent.R"):
        if name in pbs and "IK_FK" in pbs[name].keys():
            pbs[name]["IK_FK"] = 1.0  # FK
    turned = [pbs[n] for n in ROTATE if n in pbs]
    moved = [pbs[n] for n in MOVE if n in pbs] if move else []
    for f in frames:
        for pb in turned:
            pb.rotation_mode = 'XYZ'
            pb.rotation_euler = Euler([rnd.uniform(-0.5, 0.5) for _ in range(3)])
            pb.keyframe_insert("rotation_euler", frame=f)
        for pb in moved:
            pb.location = [rnd.uniform(-0.03, 0.03) for _ in range(3)]
            pb.keyframe_insert("location", frame=f)
    return len(turned), len(moved)


class RigifyReference(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        global skinlab
        skinlab = common.enable_addon()

    def check(self, move, methods):
        rig, body = generate()
        mod = ref.armature_modifier(body)
        self.assertIsNotNone(mod, "automatic weights gave no Armature modifier")
        used = {vg.name for vg in body.vertex_groups}
        bb = [b.name for b in rig.data.bones if b.use_deform and b.bbone_segments > 1 and b.name in used]
        print("\n  Rigify: %d bones, %d deform, %d vertices, %d vertex groups, %d B-Bones weighted (%s ...)" % (
            len(rig.data.bones), len([b for b in rig.data.bones if b.use_deform]), len(body.data.vertices),
            len(body.vertex_groups), len(bb), ", ".join(bb[:4])))
        self.assertGreater(len(bb), 8)
        frames = [1, 2, 3, 4, 5]
        turned, moved = pose(rig, frames, move=move)
        self.assertGreaterEqual(turned, 10)
        self.assertGreaterEqual(moved, 4 if move else 0)
        # The segments must matter: Blender's result with every B-Bone at one segment differs.
        bent = ref.armature_frames(body, frames[:2], ('LBS',))['LBS']
        segs = {b.name: b.bbone_segments for b in rig.data.bones}
        for b in rig.data.bones:
            b.bbone_segments = 1
        straight = ref.armature_frames(body, frames[:2], ('LBS',))['LBS']
        for b in rig.data.bones:
            b.bbone_segments = segs[b.name]
        diag = ref.bbox_diagonal(ref.rest_positions(body))
        effect = max(ref.max_distance(a, b)[0] for a, b in zip(bent, straight)) / diag
        print("  the segments move Blender's result by %.3g of the diagonal" % effect)
        self.assertGreater(effect, 1e-3)
        label = "Rigify human, " + ("FK + tweaks moved" if move else "FK turned")
        report, over = ref.compare_frames(skinlab, body, rig, frames, methods, label)
        print("\n".join("  " + l for l in report))
        self.assertEqual(over, [], "over tolerance:\n" + "\n".join(over))

    def test_rigify_turned(self):
        self.check(False, ('LBS', 'DQS'))

    def test_rigify_tweaks_moved(self):
        # Moved tweak bones stretch the DEF bones (scaled segments). Blender 3.4's Preserve Volume handles scale
        # otherwise than 4.x+ (BLENDER-NOTES: about 2e-3 apart) and the library does it as 5.2: DQS from 4.x on.
        self.check(True, ('LBS', 'DQS') if bpy.app.version >= (4, 0, 0) else ('LBS',))


if __name__ == "__main__":
    common.main()
