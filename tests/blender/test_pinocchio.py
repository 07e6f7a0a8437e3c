"""The Pinocchio rig importer (addon/io_pinocchio.py) in Blender: File > Import > Pinocchio Rig and
skinlab.io_pinocchio.load().

The real rig (data/pinocchio/cesiumman) must import with 2338 vertices and 17 bones, weights summing to 1; posing a
bone must move the vertices it weights and leave the others, with Blender's Armature modifier and with Skinlab; each
malformed copy (written to common.SCRATCH) must be refused with a report naming the file and line, creating nothing.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

import math  # noqa: E402
import shutil  # noqa: E402
import unittest  # noqa: E402

import bpy  # noqa: E402
from mathutils import Quaternion, Vector  # noqa: E402

skinlab = common.enable_addon()
from skinlab import io_pinocchio  # noqa: E402

RIG = os.path.join(common.DATA, "pinocchio", "cesiumman")
OBJ = os.path.join(RIG, "cesiumman_pinocchio_frame.obj")
BAD = os.path.join(common.SCRATCH, "pinocchio_bad")


def read_lines(name):
    with open(os.path.join(RIG, name)) as f:
        return f.read().splitlines(True)


# Read independently of the importer, to check what it made.
SKEL = [l.split() for l in read_lines("skeleton.out") if l.strip()]
JOINTS = [tuple(float(t) for t in row[1:4]) for row in SKEL]
ATT = [[float(t) for t in l.split()] for l in read_lines("attachment.out") if l.strip()]
NAMES = ["back", "hips", "head", "lthigh", "lknee", "lankle", "lfoot", "rthigh", "rknee", "rankle", "rfoot",
         "lshoulder", "lelbow", "lhand", "rshoulder", "relbow", "rhand"]


def z_up(p):
    return Vector((p[0], -p[2], p[1]))


def clear_scene():
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)
    for m in list(bpy.data.meshes):
        bpy.data.meshes.remove(m)
    for a in list(bpy.data.armatures):
        bpy.data.armatures.remove(a)


def import_real():
    clear_scene()
    result = bpy.ops.skinlab.import_pinocchio(filepath=OBJ)
    assert result == {'FINISHED'}, result
    mesh_obj = bpy.context.view_layer.objects.active
    return mesh_obj, mesh_obj.parent


def evaluated_coords(obj):
    dg = bpy.context.evaluated_depsgraph_get()
    me = obj.evaluated_get(dg).to_mesh()
    try:
        return [v.co.copy() for v in me.vertices]
    finally:
        obj.evaluated_get(dg).to_mesh_clear()


class ImportRealRig(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.mesh_obj, cls.arm_obj = import_real()

    def test_counts(self):
        self.assertEqual(self.mesh_obj.type, 'MESH')
        self.assertEqual(len(self.mesh_obj.data.vertices), 2338)
        self.assertEqual(len(self.mesh_obj.data.polygons), 4672)
        self.assertEqual(self.arm_obj.type, 'ARMATURE')
        self.assertEqual(len(self.arm_obj.data.bones), 17)
        self.assertEqual(sorted(g.name for g in self.mesh_obj.vertex_groups), sorted(NAMES))
        self.assertEqual(sorted(self.arm_obj.data.bones.keys()), sorted(NAMES))

    def test_armature_modifier_and_parent(self):
        mods = [m for m in self.mesh_obj.modifiers if m.type == 'ARMATURE']
        self.assertEqual(len(mods), 1)
        self.assertEqual(mods[0].object, self.arm_obj)
        self.assertTrue(mods[0].use_vertex_groups)
        self.assertEqual(self.mesh_obj.parent, self.arm_obj)

    def test_weights_sum_to_one_and_match_file(self):
        groups = {g.index: g.name for g in self.mesh_obj.vertex_groups}
        col = {n: b for b, n in enumerate(NAMES)}
        worst_sum = worst_w = 0.0
        for v in self.mesh_obj.data.vertices:
            worst_sum = max(worst_sum, abs(sum(g.weight for g in v.groups) - 1.0))
            raw = ATT[v.index]
            s = sum(raw)
            got = {col[groups[g.group]]: g.weight for g in v.groups}
            for b, w in enumerate(raw):
                worst_w = max(worst_w, abs(got.get(b, 0.0) - w / s))
        self.assertLess(worst_sum, 1e-5)  # float32 weights
        self.assertLess(worst_w, 1e-6)
        # The file's rows are off by up to ~5e-4: had the importer not renormalised, worst_sum would show it.
        self.assertGreater(max(abs(sum(r) - 1.0) for r in ATT), 1e-4)

    def test_bones_z_up_from_joints(self):
        bones = self.arm_obj.data.bones
        parents = [int(row[4]) for row in SKEL]
        for b, name in enumerate(NAMES):
            bone = bones[name]
            self.assertLess((bone.head_local - z_up(JOINTS[parents[b + 1]])).length, 1e-5, name)
            self.assertLess((bone.tail_local - z_up(JOINTS[b + 1])).length, 1e-5, name)
            p = parents[b + 1]
            self.assertEqual(bone.parent.name if bone.parent else None, NAMES[p - 1] if p > 0 else None, name)
        # The character stands along +Z: its height is the largest extent.
        zs = [v.co.z for v in self.mesh_obj.data.vertices]
        ys = [v.co.y for v in self.mesh_obj.data.vertices]
        self.assertGreater(max(zs) - min(zs), 3 * (max(ys) - min(ys)))


class PoseMovesWeightedVertices(unittest.TestCase):
    """Rotate the left upper arm (bone 'lelbow': lshoulder -> lelbow); its child 'lhand' follows."""

    @classmethod
    def setUpClass(cls):
        cls.mesh_obj, cls.arm_obj = import_real()
        cls.rest = [v.co.copy() for v in cls.mesh_obj.data.vertices]
        col = {n: b for b, n in enumerate(NAMES)}
        arm_w = [(r[col["lelbow"]] + r[col["lhand"]]) / sum(r) for r in ATT]
        cls.arm_vertices = [i for i, w in enumerate(arm_w) if w > 0.9]
        cls.still_vertices = [i for i, w in enumerate(arm_w) if w == 0.0]
        pb = cls.arm_obj.pose.bones["lelbow"]
        pb.rotation_mode = 'QUATERNION'
        pb.rotation_quaternion = Quaternion((1.0, 0.0, 0.0), math.radians(50.0))
        bpy.context.view_layer.update()

    @classmethod
    def tearDownClass(cls):
        if skinlab.status(cls.mesh_obj)["active"]:
            skinlab.remove(cls.mesh_obj)

    def check_moves(self, coords, label):
        self.assertEqual(len(coords), 2338)
        self.assertGreater(len(self.arm_vertices), 20)
        self.assertGreater(len(self.still_vertices), 500)
        moved = min((coords[i] - self.rest[i]).length for i in self.arm_vertices)
        still = max((coords[i] - self.rest[i]).length for i in self.still_vertices)
        self.assertGreater(moved, 0.01, label)  # every arm vertex moved at least 1 cm
        self.assertLess(still, 1e-5, label)    # vertices the arm bones do not weight stay put
        return coords

    def test_armature_modifier(self):
        self.check_moves(evaluated_coords(self.mesh_obj), "Armature modifier")

    def test_skinlab_lbs_and_dqs(self):
        reference = evaluated_coords(self.mesh_obj)
        skinlab.add(self.mesh_obj, method='LBS', armature=self.arm_obj)
        try:
            for method in ('LBS', 'DQS'):
                flat = skinlab.deform(self.mesh_obj, method=method)
                coords = [Vector(flat[3 * i:3 * i + 3]) for i in range(len(flat) // 3)]
                self.check_moves(coords, "Skinlab " + method)
                if method == 'LBS':
                    # Same weights, same bones: Blender's LBS and ours agree.
                    worst = max((a - b).length for a, b in zip(coords, reference))
                    self.assertLess(worst, 1e-4)
            # The Skinlab modifier on the evaluated mesh gives the LBS result too.
            live = evaluated_coords(self.mesh_obj)
            self.check_moves(live, "Skinlab modifier")
            self.assertLess(max((a - b).length for a, b in zip(live, reference)), 1e-4)
        finally:
            skinlab.remove(self.mesh_obj)


def write_variant(name, obj=None, skel=None, att=None):
    folder = os.path.join(BAD, name)
    if os.path.isdir(folder):
        shutil.rmtree(folder)
    os.makedirs(folder)
    for fname, lines in (("rig.obj", obj), ("skeleton.out", skel), ("attachment.out", att)):
        dst = os.path.join(folder, fname)
        if lines is None:
            shutil.copyfile(os.path.join(RIG, "cesiumman_pinocchio_frame.obj" if fname == "rig.obj" else fname), dst)
        else:
            with open(dst, "w") as f:
                f.writelines(lines)
    return os.path.join(folder, "rig.obj")


def replaced(lines, number, text):
    out = list(lines)
    out[number - 1] = text
    return out


def att_row_with(number, column, value):
    row = read_lines("attachment.out")[number - 1].split()
    row[column] = value
    return replaced(read_lines("attachment.out"), number, " ".join(row) + " \n")


class MalformedFilesAreRefused(unittest.TestCase):
    def setUp(self):
        clear_scene()

    def check_refused(self, path, where, words=()):
        counts = (len(bpy.data.objects), len(bpy.data.meshes), len(bpy.data.armatures))
        with self.assertRaises(RuntimeError) as ctx:  # an operator's ERROR report, as the UI shows it
            bpy.ops.skinlab.import_pinocchio(filepath=path)
        msg = str(ctx.exception)
        self.assertIn(where, msg)
        for w in words:
            self.assertIn(w, msg)
        with self.assertRaises(io_pinocchio.PinocchioError) as ctx2:
            io_pinocchio.load(path)
        self.assertIn(where, str(ctx2.exception))
        self.assertIsInstance(ctx2.exception, skinlab.SkinlabError)
        # Nothing half-made is left behind.
        self.assertEqual((len(bpy.data.objects), len(bpy.data.meshes), len(bpy.data.armatures)), counts)

    def test_wrong_column_count(self):
        path = write_variant("columns", att=replaced(read_lines("attachment.out"), 100, "0.5 0.5 \n"))
        self.check_refused(path, "attachment.out, line 100:", ["17 weights", "found 2"])

    def test_not_a_number(self):
        path = write_variant("text", skel=replaced(read_lines("skeleton.out"), 7, "6 -0.078 abc -0.0018 5\n"))
        self.check_refused(path, "skeleton.out, line 7:", ["'abc'"])

    def test_parent_out_of_range(self):
        path = write_variant("parent", skel=replaced(read_lines("skeleton.out"), 10, "9 0.08 0.36 0.046 18\n"))
        self.check_refused(path, "skeleton.out, line 10:", ["parent 18", "out of range"])

    def test_cycle(self):
        path = write_variant("cycle", skel=replaced(read_lines("skeleton.out"), 5, "4 -0.0625 0.6885 -0.0008 6\n"))
        self.check_refused(path, "skeleton.out, line 5:", ["cycle"])

    def test_row_count(self):
        path = write_variant("rows", att=read_lines("attachment.out")[:2000])
        self.check_refused(path, "attachment.out, line 2001:", ["2000 rows", "2338 vertices"])

    def test_nan(self):
        path = write_variant("nan", att=att_row_with(1234, 4, "nan"))
        self.check_refused(path, "attachment.out, line 1234:", ["nan"])

    def test_obj_face_out_of_range(self):
        lines = read_lines("cesiumman_pinocchio_frame.obj")
        n = next(i for i, t in enumerate(lines, 1) if t.startswith("f ")) + 5
        path = write_variant("face", obj=replaced(lines, n, "f 1 2 5000\n"))
        self.check_refused(path, "rig.obj, line %d:" % n, ["5000", "out of range"])

    def test_missing_skeleton(self):
        path = write_variant("missing")
        os.remove(os.path.join(os.path.dirname(path), "skeleton.out"))
        self.check_refused(path, "skeleton.out", ["not found"])


class LoadApi(unittest.TestCase):
    def setUp(self):
        clear_scene()

    def test_load_returns_objects_and_names_them(self):
        mesh_obj, arm_obj = io_pinocchio.load(OBJ, name="Cesium")
        self.assertEqual(mesh_obj.name, "Cesium")
        self.assertEqual(mesh_obj.parent, arm_obj)
        self.assertEqual(len(arm_obj.data.bones), 17)

    def test_keep_y_up(self):
        mesh_obj, arm_obj = io_pinocchio.load(OBJ, convert_axes=False)
        head = arm_obj.data.bones["head"]
        self.assertLess((head.tail_local - Vector(JOINTS[3])).length, 1e-5)

    def test_undo_and_redo(self):
        self.assertIn('UNDO', io_pinocchio.SKINLAB_OT_import_pinocchio.bl_options)
        bpy.ops.ed.undo_push(message="before import")
        self.assertEqual(bpy.ops.skinlab.import_pinocchio(filepath=OBJ), {'FINISHED'})
        bpy.ops.ed.undo_push(message="Import Pinocchio Rig")  # what the UI does after an UNDO operator
        self.assertEqual(len(bpy.data.objects), 2)
        bpy.ops.ed.undo()
        self.assertEqual(len(bpy.data.objects), 0)
        bpy.ops.ed.redo()
        mesh_obj = bpy.data.objects["cesiumman_pinocchio_frame"]
        self.assertEqual(len(mesh_obj.data.vertices), 2338)
        self.assertEqual(len(mesh_obj.parent.data.bones), 17)

    def test_operator_can_add_skinlab(self):
        self.assertEqual(bpy.ops.skinlab.import_pinocchio(filepath=OBJ, skinning='DQS'), {'FINISHED'})
        mesh_obj = bpy.data.objects["cesiumman_pinocchio_frame"]
        self.assertTrue(skinlab.status(mesh_obj)["active"])
        self.assertEqual(mesh_obj.skinlab.method, 'DQS')
        self.assertEqual(len(skinlab.deform(mesh_obj)), 3 * 2338)
        skinlab.remove(mesh_obj)

    def test_hidden_active_collection(self):
        coll = bpy.data.collections.new("Hidden")
        bpy.context.scene.collection.children.link(coll)
        layer_coll = bpy.context.view_layer.layer_collection.children[coll.name]
        bpy.context.view_layer.active_layer_collection = layer_coll
        layer_coll.exclude = True
        try:
            self.assertEqual(bpy.ops.skinlab.import_pinocchio(filepath=OBJ), {'FINISHED'})
            mesh_obj = bpy.data.objects["cesiumman_pinocchio_frame"]
            self.assertEqual(len(mesh_obj.parent.data.bones), 17)
            self.assertIn(mesh_obj.name, bpy.context.scene.collection.objects)
        finally:
            bpy.data.collections.remove(coll)

    def test_generic_names_and_unreferenced_vertex(self):
        # Four joints (three bones) and an OBJ with one extra vertex no face uses, placed first: the rows follow
        # the referenced vertices only, as Pinocchio writes them.
        obj = read_lines("cesiumman_pinocchio_frame.obj")
        out = ["v 5 5 5\n"]
        for t in obj:
            if t.startswith("f "):
                t = "f " + " ".join(str(int(x) + 1) for x in t.split()[1:]) + "\n"
            out.append(t)
        skel = read_lines("skeleton.out")[:4]
        att = [" ".join(l.split()[:3]) + " \n" for l in read_lines("attachment.out")]
        path = write_variant("generic", obj=out, skel=skel, att=att)
        mesh_obj, arm_obj = io_pinocchio.load(path)
        self.assertEqual(sorted(arm_obj.data.bones.keys()), ["bone_00", "bone_01", "bone_02"])
        self.assertEqual(len(mesh_obj.data.vertices), 2338)
        self.assertTrue(any("dropped" in w for w in io_pinocchio.load.last_warnings))
        # Vertex 0 is the OBJ's second vertex, not the dropped one.
        first = [float(t) for t in next(l for l in obj if l.startswith("v ")).split()[1:4]]
        self.assertLess((mesh_obj.data.vertices[0].co - z_up(first)).length, 1e-6)


if __name__ == "__main__":
    common.main()
