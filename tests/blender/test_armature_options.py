"""The Armature modifier's own options on the modifier Skinlab stands in for: the vertex-group mask and Invert, Multi
Modifier, Bone Envelopes (with and without vertex groups, bones that multiply their groups by the envelope), and the
options that make a vertex's weights depend on where the modifiers before leave it (envelopes and B-Bones after a
Displace). Blender's own stack on the same frames is the reference (stackref.check): LBS within 1e-5, DQS within 1e-4
of the diagonal, every frame, after showing that the option changes Blender's result.

Checked in Blender's source (armature_deform.cc) and by these tests on 3.4.1, 4.3.2 and 5.2.2:
- the mask weight m (1 - m with Invert) scales the modifier's offset: out = in + m (skin(in) - in);
- Multi Modifier skins the input of the Armature modifier before it (when that one runs just before) and mixes with
  the previous result by the mask: 3.4 out = m prev + (1 - m) skin(first input), no mask group meaning m = 1;
  4.x out = (1 - m) prev + m skin(first input), no group meaning skin(first input);
- envelopes weigh each deform bone by its distance from the modifier's input position (rest frames in armature
  space), for vertices that have no group of a deform bone (all of them with vertex groups off); a bone with
  "Multiply Vertex Group by Envelope" scales its group's weight by that factor even with envelopes off;
- the B-Bone segment split is measured from the input position too.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import unittest  # noqa: E402

import bpy  # noqa: E402

import stackref  # noqa: E402
from stackref import displace, envelopes, mask_group, other_rig, ramp, setter  # noqa: E402

skinlab = None


class ArmatureOptions(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        global skinlab
        skinlab = common.enable_addon()

    def test_mask(self):
        obj, arm = stackref.tube()
        mask_group(obj)
        mod = obj.modifiers["Armature"]
        mod.vertex_group = "Mask"
        stackref.check(self, skinlab, obj, arm, "mask group", setter(mod, "vertex_group", ""), held=())

    def test_mask_invert(self):
        obj, arm = stackref.tube()
        mask_group(obj)
        mod = obj.modifiers["Armature"]
        mod.vertex_group = "Mask"
        mod.invert_vertex_group = True
        stackref.check(self, skinlab, obj, arm, "mask group, Invert", setter(mod, "invert_vertex_group", False),
                       held=())

    def test_mask_with_deformer_before(self):
        obj, arm = stackref.tube()
        mask_group(obj)
        mod = obj.modifiers["Armature"]
        mod.vertex_group = "Mask"
        mod.invert_vertex_group = True
        d = displace(obj)
        stackref.check(self, skinlab, obj, arm, "mask, Invert, Displace before", setter(d, "show_viewport", False))

    def test_multi_modifier_with_mask(self):
        obj, arm = stackref.tube()
        mask_group(obj)
        other_rig(obj, arm)
        mod = obj.modifiers["Armature"]
        mod.use_multi_modifier = True
        mod.vertex_group = "Mask"
        stackref.check(self, skinlab, obj, arm, "Multi Modifier after another rig, mask",
                       setter(mod, "use_multi_modifier", False))

    def test_multi_modifier_invert(self):
        obj, arm = stackref.tube()
        mask_group(obj)
        other_rig(obj, arm)
        mod = obj.modifiers["Armature"]
        mod.use_multi_modifier = True
        mod.vertex_group = "Mask"
        mod.invert_vertex_group = True
        stackref.check(self, skinlab, obj, arm, "Multi Modifier, mask, Invert",
                       setter(mod, "invert_vertex_group", False))

    def test_multi_modifier_without_mask(self):
        obj, arm = stackref.tube()
        other_rig(obj, arm)
        mod = obj.modifiers["Armature"]
        mod.use_multi_modifier = True
        # 3.4: with no mask group the modifier leaves the previous result as it is (so Preserve Volume changes
        # nothing); 4.x: it skins the first input alone (so the other rig's animation on the held frames shows not).
        old = bpy.app.version < (4, 0, 0)
        stackref.check(self, skinlab, obj, arm, "Multi Modifier, no mask group",
                       setter(mod, "use_multi_modifier", False), methods=('LBS',) if old else ('LBS', 'DQS'),
                       held=stackref.HELD if old else ())

    def test_envelopes_only(self):
        obj, arm = stackref.tube()
        envelopes(arm)
        mod = obj.modifiers["Armature"]
        mod.use_vertex_groups = False
        mod.use_bone_envelopes = True
        stackref.check(self, skinlab, obj, arm, "envelopes, vertex groups off",
                       setter(mod, "use_vertex_groups", True), held=())

    def test_envelopes_with_vertex_groups(self):
        obj, arm = stackref.tube()
        envelopes(arm)
        # The first four rings have no group at all, the next one only a group without a bone, and a few vertices a
        # zero weight in a bone's group: the first two use the envelopes, the third stays where it is.
        first = list(range(0, 48))
        for g in obj.vertex_groups:
            g.remove(first + list(range(48, 60)))
        obj.vertex_groups["NoSuchBone"].add(list(range(48, 60)), 0.5, 'REPLACE')
        obj.vertex_groups["B0"].add([60, 61, 62], 0.0, 'REPLACE')
        mod = obj.modifiers["Armature"]
        mod.use_bone_envelopes = True
        stackref.check(self, skinlab, obj, arm, "envelopes and vertex groups",
                       setter(mod, "use_bone_envelopes", False), held=())

    def test_envelopes_follow_the_object_moved(self):
        # Envelope weights are measured in armature space: scaling or moving the mesh against its rig weighs every
        # vertex anew, on Skinlab's side too (soak: the CI soak's object_transform at seed 6 on 5.2.2). The twin:
        # the same mesh under Blender's own modifier, moved the same way.
        obj, arm = stackref.tube()
        envelopes(arm)
        mod = obj.modifiers["Armature"]
        mod.use_vertex_groups = False
        mod.use_bone_envelopes = True
        twin = obj.copy()
        twin.data = obj.data.copy()
        bpy.context.scene.collection.objects.link(twin)
        bpy.context.scene.frame_set(4)
        skinlab.add(obj, method='LBS', armature=arm)
        diag = stackref.ref.bbox_diagonal(stackref.ref.rest_positions(obj))
        before = stackref.ref.evaluated_positions(twin)
        for o in (obj, twin):
            o.location = (0.3, -0.2, 0.1)
            o.scale = (1.4, 1.4, 1.4)
        bpy.context.view_layer.update()
        want = stackref.ref.evaluated_positions(twin)
        self.assertGreater(stackref.ref.max_distance(want, before)[0] / diag, 1e-2)
        err = stackref.ref.max_distance(stackref.ref.evaluated_positions(obj), want)[0] / diag
        self.assertLessEqual(err, stackref.TOL['LBS'], "moved and scaled: %.3g of the diagonal off Blender's" % err)

    def test_envelope_multiply(self):
        obj, arm = stackref.tube()
        envelopes(arm, head=0.2, tail=0.2, dist=0.3)
        for name in ("B1", "B2"):
            arm.data.bones[name].use_envelope_multiply = True

        def without(on):
            for name in ("B1", "B2"):
                arm.data.bones[name].use_envelope_multiply = on
        stackref.check(self, skinlab, obj, arm, "Multiply Vertex Group by Envelope", without, held=())

    def test_envelopes_mesh_without_vertex_groups(self):
        obj, arm = stackref.tube()
        envelopes(arm)
        obj.vertex_groups.clear()
        mod = obj.modifiers["Armature"]
        mod.use_bone_envelopes = True
        stackref.check(self, skinlab, obj, arm, "envelopes, a mesh with no vertex groups",
                       setter(mod, "use_bone_envelopes", False), held=())

    def test_envelopes_after_a_deformer(self):
        obj, arm = stackref.tube()
        envelopes(arm)
        mod = obj.modifiers["Armature"]
        mod.use_vertex_groups = False
        mod.use_bone_envelopes = True
        d = displace(obj)
        stackref.check(self, skinlab, obj, arm, "envelopes, Displace before", setter(d, "show_viewport", False))

    def test_bbones_after_a_deformer(self):
        obj, arm = stackref.tube()
        for b in arm.data.bones:
            b.bbone_segments = 4
        for pb in arm.pose.bones:
            for name, value in (("bbone_curveinx", 0.3), ("bbone_curveoutx", -0.4), ("bbone_curveiny", 0.2),
                                ("bbone_curveinz", 0.2), ("bbone_curveoutz", 0.3)):
                if hasattr(pb, name):
                    setattr(pb, name, value)
        d = obj.modifiers.new("Displace", 'DISPLACE')
        d.direction = 'Z'
        d.mid_level = 0.0
        stackref.before_armature(obj, d)
        stackref.key_values(obj, 'modifiers["Displace"].strength', ramp(0.05, 0.3))
        stackref.check(self, skinlab, obj, arm, "B-Bones, Displace along them before",
                       setter(d, "show_viewport", False))

    def test_multi_modifier_after_the_stood_in_one(self):
        # Skinlab stands in for the first Armature modifier; the next one has Multi Modifier on and mixes with what
        # comes into the first. Skinlab either matches or refuses it with a message (it is never silently wrong).
        obj, arm = stackref.tube()
        mask_group(obj)
        m = other_rig(obj, arm)
        stackref.move_to(obj, m, 1)
        m.use_multi_modifier = True
        m.vertex_group = "Mask"
        stack = [(x.name, x.show_viewport, getattr(x, "object", None)) for x in obj.modifiers]
        try:
            skinlab.add(obj, armature=arm)
        except skinlab.SkinlabError as ex:
            self.assertIn("Multi Modifier", str(ex))
            self.assertIn("'First'", str(ex))
            self.assertEqual([(x.name, x.show_viewport, getattr(x, "object", None)) for x in obj.modifiers], stack)
            print("\n  refused: %s" % ex)
            return
        skinlab.remove(obj)
        stackref.check(self, skinlab, obj, arm, "Multi Modifier after the stood-in one", held=())


if __name__ == "__main__":
    common.main()
