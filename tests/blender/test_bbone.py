"""B-Bones through Skinlab against Blender's Armature modifier, on a small rig made in code.

The tube rig of reference.py (a chain of 4 bones), with B1 and B2 made B-Bones: B1 has 5 segments, its start handle
an absolute custom handle bone and a rest shape that is curved already (edit-mode curve and ease, so the rest
segment frames are not the bone's own); B2 has 6 segments and a tangent custom handle at its end. Every frame poses
all bones at random (the handles too), and the B-Bone curve, roll and ease pose properties. LBS must match within
1e-5 of the rest diagonal, DQS within 1e-4, through the modifier and through skinlab.deform(); then a changed segment
count, after add(), must still match (the bind is redone). test_bbone_curved.py: the Curved mapping of 4.x+.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import unittest  # noqa: E402

import bpy  # noqa: E402

import reference as ref  # noqa: E402

skinlab = None


def _set(owner, names_values):
    """Set the first property of each (names, value) that owner has (3.x calls the second axis y, 4.x z)."""
    for names, value in names_values:
        for n in names:
            if hasattr(owner, n):
                setattr(owner, n, value)
                break


def build_rig(curved=False, seed=5):
    bpy.ops.wm.read_homefile(use_empty=True)
    obj, arm = ref.build_tube_rig(n_bones=4, rings=32, sides=10)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode='EDIT')
    ebs = arm.data.edit_bones
    h1 = ebs.new("HandleStart")
    h1.head, h1.tail = (0.3, 0.0, 0.8), (0.3, 0.0, 1.3)
    h1.use_deform = False
    h2 = ebs.new("HandleEnd")
    h2.head, h2.tail = (-0.2, 0.1, 3.2), (-0.2, 0.3, 3.6)
    h2.use_deform = False
    b1, b2 = ebs["B1"], ebs["B2"]
    b1.bbone_segments = 5
    b1.bbone_handle_type_start = 'ABSOLUTE'
    b1.bbone_custom_handle_start = h1
    # A curved rest shape: the rest segment frames differ from the bone's own.
    _set(b1, ((("bbone_curveinx",), 0.15), (("bbone_curveinz", "bbone_curveiny"), -0.1), (("bbone_easein",), 0.6),
              (("bbone_easeout",), 1.4), (("bbone_rollin",), 0.2)))
    b2.bbone_segments = 6
    b2.bbone_handle_type_end = 'TANGENT'
    b2.bbone_custom_handle_end = h2
    bpy.ops.object.mode_set(mode='OBJECT')
    if curved:
        arm.data.bones["B1"].bbone_mapping_mode = 'CURVED'
    frames = list(range(1, 9))
    ref.keyframe_random_poses(arm, frames, seed=seed, scale=False, max_angle=0.7)
    import random
    rnd = random.Random(seed)
    for f in frames:
        for name in ("B1", "B2"):
            pb = arm.pose.bones[name]
            _set(pb, ((("bbone_curveinx",), rnd.uniform(-0.5, 0.5)), (("bbone_curveoutx",), rnd.uniform(-0.5, 0.5)),
                      (("bbone_curveinz", "bbone_curveiny"), rnd.uniform(-0.5, 0.5)),
                      (("bbone_curveoutz", "bbone_curveouty"), rnd.uniform(-0.5, 0.5)),
                      (("bbone_rollin",), rnd.uniform(-0.8, 0.8)), (("bbone_rollout",), rnd.uniform(-0.8, 0.8)),
                      (("bbone_easein",), rnd.uniform(-0.5, 0.8)), (("bbone_easeout",), rnd.uniform(-0.5, 0.8))))
            for path in ("bbone_curveinx", "bbone_curveoutx", "bbone_curveinz", "bbone_curveiny", "bbone_curveoutz",
                         "bbone_curveouty", "bbone_rollin", "bbone_rollout", "bbone_easein", "bbone_easeout"):
                if hasattr(pb, path):
                    pb.keyframe_insert(path, frame=f)
        arm.pose.bones["HandleStart"].location = (rnd.uniform(-0.3, 0.3), rnd.uniform(-0.3, 0.3), 0.0)
        arm.pose.bones["HandleStart"].keyframe_insert("location", frame=f)
    return obj, arm, frames


def plain_bones_reference(obj, arm, frames):
    """Blender's result with every bone at one segment: what skinning the B-Bones as plain bones would give."""
    segs = {b.name: b.bbone_segments for b in arm.data.bones}
    for b in arm.data.bones:
        b.bbone_segments = 1
    out = ref.armature_frames(obj, frames, ('LBS',))['LBS']
    for b in arm.data.bones:
        b.bbone_segments = segs[b.name]
    return out


class BBoneReference(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        global skinlab
        skinlab = common.enable_addon()

    def match(self, obj, arm, frames, label):
        # The segments must matter, or the comparison could not fail.
        bent = ref.armature_frames(obj, frames, ('LBS',))['LBS']
        straight = plain_bones_reference(obj, arm, frames)
        diag = ref.bbox_diagonal(ref.rest_positions(obj))
        effect = max(ref.max_distance(a, b)[0] for a, b in zip(bent, straight)) / diag
        print("\n  %s: the segments move Blender's result by %.3g of the diagonal" % (label, effect))
        self.assertGreater(effect, 1e-2)
        report, over = ref.compare_frames(skinlab, obj, arm, frames, ('LBS', 'DQS'), label)
        print("\n".join("  " + l for l in report))
        self.assertEqual(over, [], "over tolerance:\n" + "\n".join(over))

    def test_straight_mapping(self):
        obj, arm, frames = build_rig()
        self.match(obj, arm, frames, "B-Bones 5+6 segments, handles")

    def test_moving_armature_object(self):
        # The segment search reads the rest in armature space: moving the armature object against the mesh moves
        # which joints a vertex follows (Blender's premat), so the expansion is made again.
        obj, arm, frames = build_rig(seed=17)
        for f in frames:
            arm.location = (0.3 * (f % 3), -0.2 * f, 0.1 * f)
            arm.rotation_euler = (0.1 * f, -0.05 * f, 0.2 * f)
            arm.keyframe_insert("location", frame=f)
            arm.keyframe_insert("rotation_euler", frame=f)
        self.match(obj, arm, frames, "B-Bones, armature object moving")

    def test_status_has_no_warning(self):
        obj, arm, frames = build_rig()
        skinlab.add(obj, method='LBS')
        st = skinlab.status(obj)
        self.assertFalse(st["error"], st["status"])
        self.assertNotIn("plain bones", st["status"])
        # 5 deform bones of which B1 (6 joints) and B2 (7 joints) are expanded: 2 + 6 + 7 slots.
        self.assertEqual(st["bones"], 2 + 6 + 7)

    def test_segment_count_change_after_add(self):
        obj, arm, frames = build_rig(seed=13)
        skinlab.add(obj, method='DQS')
        arm.data.bones["B2"].bbone_segments = 3
        arm.data.bones["B0"].bbone_segments = 4
        bpy.context.view_layer.update()
        skinlab.remove(obj)
        self.match(obj, arm, frames, "segments changed after add")
        skinlab.add(obj, method='LBS')
        bpy.context.scene.frame_set(frames[2])
        before = skinlab.deform(obj)
        arm.data.bones["B2"].bbone_segments = 8
        bpy.context.view_layer.update()
        after = skinlab.deform(obj)
        mod = ref.armature_modifier(obj)
        skinlab.remove(obj)
        mod.use_deform_preserve_volume = False
        bpy.context.scene.frame_set(frames[2])
        want = ref.evaluated_positions(obj)
        diag = ref.bbox_diagonal(ref.rest_positions(obj))
        self.assertGreater(ref.max_distance(before, want)[0] / diag, 1e-4, "8 segments must differ from 3")
        err = ref.max_distance(after, want)[0] / diag
        print("\n  segments 3 -> 8 while skinned: LBS error %.3g of the diagonal" % err)
        self.assertLessEqual(err, ref.TOL['LBS'])


if __name__ == "__main__":
    common.main()
