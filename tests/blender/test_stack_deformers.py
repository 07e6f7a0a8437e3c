"""Deform-only modifiers before the Armature modifier that Skinlab stands in for: Blender skins what they leave, and
so must Skinlab, on every frame, while both the pose and the modifiers' own inputs animate.

One test a modifier type (Simple Deform, Displace, Lattice, Hook, Smooth, Corrective Smooth, Mesh Deform, Surface
Deform, a second Armature modifier), each on the reference tube rig with a random pose on frames 1-8 and the pose
held on frames 9-12, where only the modifier's own animation (a strength, a hook, a cage, a target, another rig)
moves the mesh. stackref.check compares with Blender's stack: LBS within 1e-5, DQS within 1e-4 of the diagonal, and
shows first that the modifier changes Blender's result (so a Skinlab that ignored it would fail). A modifier that
changes the vertex count before the skinning stays refused, with the message it had.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import math  # noqa: E402
import unittest  # noqa: E402

import bpy  # noqa: E402

import reference as ref  # noqa: E402
import stackref  # noqa: E402
from stackref import FRAMES, ramp  # noqa: E402

skinlab = None


def toggler(*mods):
    """A stackref.check `without` for these modifiers: viewport visibility off and on."""
    def without(on):
        for m in mods:
            m.show_viewport = on
    return without


def link(obj):
    bpy.context.scene.collection.objects.link(obj)
    return obj


def cage_mesh(name, size=(1.3, 1.3, 4.8), center=(0.0, 0.0, 2.0), cuts=2):
    """A closed box mesh object around the tube (subdivided, so it has inner vertices to move)."""
    import bmesh
    me = bpy.data.meshes.new(name)
    bm = bmesh.new()
    bmesh.ops.create_cube(bm, size=1.0)
    bmesh.ops.subdivide_edges(bm, edges=bm.edges[:], cuts=cuts, use_grid_fill=True)
    for v in bm.verts:
        v.co.x = v.co.x * size[0] + center[0]
        v.co.y = v.co.y * size[1] + center[1]
        v.co.z = v.co.z * size[2] + center[2]
    bm.to_mesh(me)
    bm.free()
    return link(bpy.data.objects.new(name, me))


def shape_key_bulge(obj, amount, name="Bulge"):
    """A shape key on obj that pushes its upper vertices outwards; returns the key block (value 0)."""
    obj.shape_key_add(name="Basis")
    kb = obj.shape_key_add(name=name)
    for v, k in zip(obj.data.vertices, kb.data):
        if v.co.z > 2.0:
            k.co = (v.co.x * (1.0 + amount), v.co.y * (1.0 + amount), v.co.z + 0.3 * amount)
    kb.value = 0.0
    return kb


class StackDeformers(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        global skinlab
        skinlab = common.enable_addon()

    def test_simple_deform(self):
        obj, arm = stackref.tube()
        m = obj.modifiers.new("SimpleDeform", 'SIMPLE_DEFORM')
        m.deform_method = 'TWIST'
        m.deform_axis = 'Z'
        stackref.before_armature(obj, m)
        stackref.key_values(obj, 'modifiers["SimpleDeform"].angle', ramp(0.2, 1.4))
        stackref.check(self, skinlab, obj, arm, "Simple Deform (twist, animated angle)", toggler(m))

    def test_displace(self):
        obj, arm = stackref.tube()
        m = obj.modifiers.new("Displace", 'DISPLACE')
        m.texture = bpy.data.textures.new("Noise", 'CLOUDS')
        m.texture.noise_scale = 0.6
        m.direction = 'NORMAL'
        m.texture_coords = 'LOCAL'
        stackref.before_armature(obj, m)
        stackref.key_values(obj, 'modifiers["Displace"].strength', ramp(0.05, 0.35))
        stackref.check(self, skinlab, obj, arm, "Displace (noise, animated strength)", toggler(m))

    def test_lattice(self):
        obj, arm = stackref.tube()
        lat = bpy.data.lattices.new("Lattice")
        lat.points_u, lat.points_v, lat.points_w = 3, 3, 4
        lo = link(bpy.data.objects.new("Lattice", lat))
        lo.location = (0.0, 0.0, 2.0)
        lo.scale = (1.2, 1.2, 4.6)
        for p in lat.points:
            x, y, z = p.co
            p.co_deform = (x * (1.0 + 0.6 * z), y, z + 0.05 * x)
        m = obj.modifiers.new("Lattice", 'LATTICE')
        m.object = lo
        stackref.before_armature(obj, m)
        stackref.key_values(lo, "location", [(0.1 * math.sin(k), 0.0, 2.0 + 0.1 * k) for k in range(len(FRAMES))])
        stackref.check(self, skinlab, obj, arm, "Lattice (deformed, the lattice moving)", toggler(m))

    def test_hook(self):
        obj, arm = stackref.tube()
        empty = link(bpy.data.objects.new("HookTarget", None))
        empty.location = (0.0, 0.0, 3.0)
        bpy.context.view_layer.update()
        m = obj.modifiers.new("Hook", 'HOOK')
        m.object = empty
        m.center = (0.0, 0.0, 3.0)
        m.falloff_type = 'SMOOTH'
        m.falloff_radius = 1.5
        m.matrix_inverse = empty.matrix_world.inverted()
        m.vertex_indices_set([i for i, v in enumerate(obj.data.vertices) if v.co.z > 2.0])
        stackref.before_armature(obj, m)
        stackref.key_values(empty, "location", [(0.3 * math.sin(0.7 * k), 0.2 * math.cos(0.5 * k), 3.0 + 0.05 * k)
                                                for k in range(len(FRAMES))])
        stackref.check(self, skinlab, obj, arm, "Hook (an empty moving)", toggler(m))

    def test_smooth(self):
        obj, arm = stackref.tube()
        # Something for the Smooth to smooth: a Displace first (fixed), then the Smooth with an animated factor.
        d = obj.modifiers.new("Displace", 'DISPLACE')
        d.texture = bpy.data.textures.new("Noise", 'CLOUDS')
        d.strength = 0.3
        m = obj.modifiers.new("Smooth", 'SMOOTH')
        m.iterations = 3
        stackref.before_armature(obj, d)
        stackref.before_armature(obj, m)
        stackref.key_values(obj, 'modifiers["Smooth"].factor', ramp(0.1, 1.0))
        stackref.check(self, skinlab, obj, arm, "Displace + Smooth (animated factor)", toggler(m))

    def test_corrective_smooth(self):
        obj, arm = stackref.tube()
        d = obj.modifiers.new("Displace", 'DISPLACE')
        d.texture = bpy.data.textures.new("Noise", 'CLOUDS')
        m = obj.modifiers.new("CorrectiveSmooth", 'CORRECTIVE_SMOOTH')
        m.rest_source = 'ORCO'
        m.iterations = 4
        stackref.before_armature(obj, d)
        stackref.before_armature(obj, m)
        stackref.key_values(obj, 'modifiers["Displace"].strength', ramp(0.1, 0.4))
        stackref.key_values(obj, 'modifiers["CorrectiveSmooth"].factor', ramp(0.2, 0.9))
        stackref.check(self, skinlab, obj, arm, "Displace + Corrective Smooth (animated)", toggler(m))

    def test_mesh_deform(self):
        obj, arm = stackref.tube()
        cage = cage_mesh("Cage")
        kb = shape_key_bulge(cage, 0.5)
        m = obj.modifiers.new("MeshDeform", 'MESH_DEFORM')
        m.object = cage
        m.precision = 4
        stackref.before_armature(obj, m)
        bpy.context.view_layer.objects.active = obj
        with bpy.context.temp_override(object=obj, active_object=obj):
            bpy.ops.object.meshdeform_bind(modifier=m.name)
        bpy.context.view_layer.update()
        self.assertTrue(m.is_bound, "Mesh Deform did not bind")
        stackref.key_values(kb, "value", ramp(0.0, 1.0))
        stackref.check(self, skinlab, obj, arm, "Mesh Deform (the cage's shape key animated)", toggler(m))

    def test_surface_deform(self):
        obj, arm = stackref.tube()
        target = cage_mesh("Target", size=(1.0, 1.0, 4.4))
        kb = shape_key_bulge(target, 0.4)
        m = obj.modifiers.new("SurfaceDeform", 'SURFACE_DEFORM')
        m.target = target
        stackref.before_armature(obj, m)
        bpy.context.view_layer.objects.active = obj
        with bpy.context.temp_override(object=obj, active_object=obj):
            bpy.ops.object.surfacedeform_bind(modifier=m.name)
        bpy.context.view_layer.update()
        self.assertTrue(m.is_bound, "Surface Deform did not bind")
        stackref.key_values(kb, "value", ramp(0.0, 1.0))
        stackref.check(self, skinlab, obj, arm, "Surface Deform (the target's shape key animated)", toggler(m))

    def test_second_armature(self):
        # Another rig's Armature modifier first (a different armature object over the same bone names, posed on
        # its own, also on the held frames), then the one Skinlab stands in for.
        obj, arm = stackref.tube()
        arm2 = arm.copy()
        arm2.data = arm.data.copy()
        arm2.animation_data_clear()
        arm2.name = "OtherRig"
        link(arm2)
        ref.keyframe_random_poses(arm2, FRAMES, seed=5, scale=False, max_angle=0.3)
        m = obj.modifiers.new("OtherArmature", 'ARMATURE')
        m.object = arm2
        stackref.before_armature(obj, m)
        stackref.check(self, skinlab, obj, arm, "second Armature modifier before", toggler(m))

    def test_chain_and_subdivision_after(self):
        # Several deformers before (a Hook-free chain: Simple Deform bend, then Smooth), and a Subdivision Surface
        # after the skinning, which Skinlab must leave after it.
        obj, arm = stackref.tube()
        b = obj.modifiers.new("Bend", 'SIMPLE_DEFORM')
        b.deform_method = 'BEND'
        b.deform_axis = 'Z'
        s = obj.modifiers.new("Smooth", 'SMOOTH')
        stackref.before_armature(obj, b)
        stackref.before_armature(obj, s)
        obj.modifiers.new("Subdivision", 'SUBSURF').levels = 1
        stackref.key_values(obj, 'modifiers["Bend"].angle', ramp(0.1, 0.8))
        stackref.check(self, skinlab, obj, arm, "Simple Deform + Smooth, Subdivision after", toggler(b, s))

    def test_bake_with_a_deformer_before(self):
        # skinlab.bake.bake_pc2 records what Skinlab's modifier shows, a Displace before included, and the Mesh
        # Cache that plays it back gives Blender's stack on every frame.
        obj, arm = stackref.tube()
        m = obj.modifiers.new("Displace", 'DISPLACE')
        m.texture = bpy.data.textures.new("Noise", 'CLOUDS')
        m.direction = 'NORMAL'
        stackref.before_armature(obj, m)
        stackref.key_values(obj, 'modifiers["Displace"].strength', ramp(0.05, 0.35))
        arm_mod = obj.modifiers["Armature"]
        refs = stackref.blender_frames(obj, arm_mod, FRAMES, 'DQS')
        diag = ref.bbox_diagonal(ref.rest_positions(obj))
        skinlab.add(obj, method='DQS', armature=arm)
        path = os.path.join(common.SCRATCH, "stack_bake.pc2")
        skinlab.bake.bake_pc2(obj, path, FRAMES[0], FRAMES[-1])
        got = []
        for f in FRAMES:
            bpy.context.scene.frame_set(f)
            got.append(ref.evaluated_positions(obj))
        w = stackref.worst(got, refs, FRAMES, diag)
        print("\n  bake with a Displace before, DQS: max error / diagonal %s" % w)
        self.assertLessEqual(w.err, stackref.TOL['DQS'])

    def test_vertex_count_changers_stay_refused(self):
        obj, arm = stackref.tube()
        m = obj.modifiers.new("Subdivision", 'SUBSURF')
        stackref.before_armature(obj, m)
        stack = [(x.name, x.type, x.show_viewport) for x in obj.modifiers]
        with self.assertRaisesRegex(skinlab.SkinlabError, r"modifier 'Subdivision' \(SUBSURF\) comes before Skinlab "
                                    r"and may change the vertex count: move it below the Armature modifier"):
            skinlab.add(obj, armature=arm)
        self.assertEqual([(x.name, x.type, x.show_viewport) for x in obj.modifiers], stack)
        self.assertFalse(skinlab.status(obj)["active"])


if __name__ == "__main__":
    common.main()
