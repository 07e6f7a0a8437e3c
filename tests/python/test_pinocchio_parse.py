#!/usr/bin/env python3
"""The Pinocchio parser (addon/core/pinocchio.py) from a plain python3: no Blender, no bpy.

Standalone: `python3 tests/python/test_pinocchio_parse.py` prints `N passed, 0 failed` and exits 1 on a failure.
It reads the real rig in data/pinocchio/cesiumman and malformed copies written to build/test-scratch/python/.
"""
import importlib
import os
import shutil
import sys
import traceback
import types

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
ADDON = os.path.join(REPO, "addon")
RIG = os.path.join(REPO, "data", "pinocchio", "cesiumman")
OBJ = os.path.join(RIG, "cesiumman_pinocchio_frame.obj")
SCRATCH = os.path.join(REPO, "build", "test-scratch", "python", "pinocchio")

sys.dont_write_bytecode = True  # nothing is written into the source folders
# The package's __init__ needs Blender; a bare package object lets the parser's relative imports work without it.
if "skinlab" not in sys.modules:
    pkg = types.ModuleType("skinlab")
    pkg.__path__ = [ADDON]
    sys.modules["skinlab"] = pkg
pin = importlib.import_module("skinlab.core.pinocchio")

with open(OBJ) as f:
    OBJ_TEXT = f.read().splitlines(True)
with open(os.path.join(RIG, "skeleton.out")) as f:
    SKEL_TEXT = f.read().splitlines(True)
with open(os.path.join(RIG, "attachment.out")) as f:
    ATT_TEXT = f.read().splitlines(True)


def write_rig(name, obj=None, skel=None, att=None):
    """A copy of the real rig in its own folder with some files replaced; returns the OBJ's path."""
    folder = os.path.join(SCRATCH, name)
    if os.path.isdir(folder):
        shutil.rmtree(folder)
    os.makedirs(folder)
    for fname, lines in (("rig.obj", obj or OBJ_TEXT), ("skeleton.out", skel or SKEL_TEXT),
                         ("attachment.out", att or ATT_TEXT)):
        with open(os.path.join(folder, fname), "w") as f:
            f.writelines(lines)
    return os.path.join(folder, "rig.obj")


def replace_line(lines, number, text):
    out = list(lines)
    out[number - 1] = text
    return out


def first_line(lines, prefix):
    return next(i for i, t in enumerate(lines, 1) if t.startswith(prefix))


def expect_error(obj_path, fname, line, words=()):
    try:
        pin.read_rig(obj_path)
    except pin.PinocchioError as e:
        msg = str(e)
        assert msg.startswith("%s, line %d:" % (fname, line)) if line else msg.startswith(fname), msg
        assert e.line == line, (e.line, line, msg)
        for w in words:
            assert w in msg, (w, msg)
        return msg
    raise AssertionError("no error for %s" % obj_path)


# ---- tests -------------------------------------------------------------------------------------------------------

def test_real_rig_counts():
    rig = pin.read_rig(OBJ)
    assert len(rig.vertices) == 2338, len(rig.vertices)
    assert len(rig.faces) == 4672, len(rig.faces)
    assert len(rig.joints) == 18 and rig.bone_count == 17
    assert len(rig.weights) == 2338 and all(len(r) == 17 for r in rig.weights)
    assert rig.bone_names[0] == "back" and rig.bone_names[16] == "rhand", rig.bone_names
    assert len(set(rig.bone_names)) == 17
    assert rig.warnings == [], rig.warnings


def test_real_rig_weights_renormalised():
    raw, _ = pin.read_attachment(os.path.join(RIG, "attachment.out"), 17)
    sums = [sum(r) for r in raw]
    assert max(abs(s - 1.0) for s in sums) > 1e-4  # the data is rounded: this test checks something
    rig = pin.read_rig(OBJ)
    for row in rig.weights:
        assert abs(sum(row) - 1.0) < 1e-12, sum(row)
    # Relative weights are kept: the largest weight of a row stays the largest.
    for r, n in zip(raw, rig.weights):
        assert r.index(max(r)) == n.index(max(n))


def test_skeleton_tree():
    joints, parents = pin.read_skeleton(os.path.join(RIG, "skeleton.out"))
    assert parents[0] == -1 and parents[1] == 0 and parents[17] == 16
    assert abs(joints[3][1] - 1.33567) < 1e-9  # head, Y-up


def test_z_up():
    assert pin.z_up((1.0, 2.0, 3.0)) == (1.0, -3.0, 2.0)


def test_generic_names_when_not_18_joints():
    skel = SKEL_TEXT[:4]  # joints 0-3: three bones
    att = [" ".join(l.split()[:3]) + " \n" for l in ATT_TEXT]
    path = write_rig("four_joints", skel=skel, att=att)
    rig = pin.read_rig(path)
    assert rig.bone_names == ["bone_00", "bone_01", "bone_02"], rig.bone_names
    # Rows that now sum to much less than 1 are renormalised and the user is told.
    assert any("renormalised" in w for w in rig.warnings), rig.warnings
    assert all(abs(sum(r) - 1.0) < 1e-12 for r in rig.weights if sum(r) > 0)


def test_unreferenced_vertex_dropped_in_order():
    # An extra vertex no face uses, in the middle: Pinocchio's rows skip it, so the importer must too.
    at = first_line(OBJ_TEXT, "v ") + 1000
    obj = OBJ_TEXT[:at] + ["v 9 9 9\n"] + OBJ_TEXT[at:]
    new = sum(1 for t in OBJ_TEXT[:at] if t.startswith("v ")) + 1  # its 1-based index
    # Faces refer to 1-based indices: those from the new vertex on move up by one.
    fixed = []
    for t in obj:
        if t.startswith("f "):
            idx = [int(x) for x in t.split()[1:]]
            t = "f " + " ".join(str(i + 1 if i >= new else i) for i in idx) + "\n"
        fixed.append(t)
    path = write_rig("unreferenced", obj=fixed)
    rig = pin.read_rig(path)
    assert len(rig.vertices) == 2338
    assert (9.0, 9.0, 9.0) not in rig.vertices
    ref = pin.read_rig(OBJ)
    assert rig.vertices == ref.vertices and rig.faces == ref.faces
    assert any("dropped" in w for w in rig.warnings), rig.warnings


def test_obj_face_forms():
    path = os.path.join(SCRATCH, "forms.obj")
    os.makedirs(SCRATCH, exist_ok=True)
    with open(path, "w") as f:
        f.write("v 0 0 0\nv 1 0 0\nv 1 1 0 1.0\nv 0 1 0 0.5 0.5 0.5\nvt 0 0\nvn 0 0 1\n"
                "f 1/1/1 2/1/1 3/1/1\nf -4//1 -2//1 -1//1\nf 1/1 3/1 4/1 2/1\n")
    verts, faces = pin.read_obj(path)
    assert verts[2] == (1.0, 1.0, 0.0)
    assert faces == [(0, 1, 2), (0, 2, 3), (0, 2, 3, 1)], faces


def test_malformed_skeleton_columns():
    path = write_rig("skel_columns", skel=replace_line(SKEL_TEXT, 5, "4 -0.06 0.68 2\n"))
    expect_error(path, "skeleton.out", 5, ["5 columns", "found 4"])


def test_malformed_skeleton_not_a_number():
    path = write_rig("skel_nan_text", skel=replace_line(SKEL_TEXT, 7, "6 -0.078 abc -0.0018 5\n"))
    expect_error(path, "skeleton.out", 7, ["'abc'", "not a number"])


def test_malformed_skeleton_nan():
    path = write_rig("skel_nan", skel=replace_line(SKEL_TEXT, 3, "2 nan 0.716 -0.00145 1\n"))
    expect_error(path, "skeleton.out", 3, ["nan"])


def test_malformed_parent_out_of_range():
    path = write_rig("skel_parent", skel=replace_line(SKEL_TEXT, 10, "9 0.08 0.36 0.046 23\n"))
    expect_error(path, "skeleton.out", 10, ["parent 23", "out of range"])


def test_malformed_cycle():
    skel = replace_line(SKEL_TEXT, 5, "4 -0.0625 0.6885 -0.00085 6\n")  # 4 -> 6 -> 5 -> 4
    path = write_rig("skel_cycle", skel=skel)
    expect_error(path, "skeleton.out", 5, ["cycle"])


def test_malformed_second_root():
    path = write_rig("skel_root", skel=replace_line(SKEL_TEXT, 4, "3 0.0012 1.3356 0.0096 -1\n"))
    expect_error(path, "skeleton.out", 4, ["second root"])


def test_malformed_attachment_columns():
    path = write_rig("att_columns", att=replace_line(ATT_TEXT, 100, "0.5 0.5\n"))
    expect_error(path, "attachment.out", 100, ["17 weights", "found 2"])


def test_malformed_attachment_not_a_number():
    row = ATT_TEXT[41].split()
    row[3] = "x0.1"
    path = write_rig("att_text", att=replace_line(ATT_TEXT, 42, " ".join(row) + " \n"))
    expect_error(path, "attachment.out", 42, ["'x0.1'"])


def test_malformed_attachment_nan():
    row = ATT_TEXT[1999].split()
    row[0] = "NaN"
    path = write_rig("att_nan", att=replace_line(ATT_TEXT, 2000, " ".join(row) + " \n"))
    expect_error(path, "attachment.out", 2000, ["NaN"])


def test_malformed_attachment_negative():
    row = ATT_TEXT[9].split()
    row[5] = "-0.2"
    path = write_rig("att_negative", att=replace_line(ATT_TEXT, 10, " ".join(row) + " \n"))
    expect_error(path, "attachment.out", 10, ["negative"])


def test_malformed_attachment_too_few_rows():
    path = write_rig("att_short", att=ATT_TEXT[:-1])
    expect_error(path, "attachment.out", 2338, ["2337 rows", "2338 vertices"])


def test_malformed_attachment_too_many_rows():
    path = write_rig("att_long", att=ATT_TEXT + [ATT_TEXT[0]])
    expect_error(path, "attachment.out", 2339, ["too many", "2338 vertices"])


def test_malformed_obj_vertex():
    n = first_line(OBJ_TEXT, "v ") + 10
    path = write_rig("obj_vertex", obj=replace_line(OBJ_TEXT, n, "v 0.1 zz 0.3\n"))
    expect_error(path, "rig.obj", n, ["'zz'"])


def test_malformed_obj_face_index():
    n = first_line(OBJ_TEXT, "f ") + 3
    path = write_rig("obj_face", obj=replace_line(OBJ_TEXT, n, "f 1 2 99999\n"))
    expect_error(path, "rig.obj", n, ["99999", "out of range"])


def test_missing_file():
    path = write_rig("missing")
    os.remove(os.path.join(os.path.dirname(path), "attachment.out"))
    expect_error(path, "attachment.out", None, ["not found"])


def test_binary_file():
    path = write_rig("binary")
    with open(os.path.join(os.path.dirname(path), "skeleton.out"), "wb") as f:
        f.write(b"\xff\xfe\x00\x81garbage")
    expect_error(path, "skeleton.out", 1, ["not a text file"])


def test_bom_and_latin1_comment():
    obj = ["\ufeff" + OBJ_TEXT[1]] + ["# caf\xe9 au lait\n"] + OBJ_TEXT[2:]  # drop the first comment line
    path = write_rig("bom", obj=obj)
    with open(path, "w", encoding="latin-1") as f:
        f.write(obj[0].replace("\ufeff", ""))
        f.writelines(obj[1:])
    with open(path, "rb") as f:
        data = f.read()
    with open(path, "wb") as f:
        f.write(b"\xef\xbb\xbf" + data)
    rig = pin.read_rig(path)
    assert len(rig.vertices) == 2338


def main():
    tests = [(n, f) for n, f in sorted(globals().items()) if n.startswith("test_") and callable(f)]
    passed = failed = 0
    for name, fn in tests:
        try:
            fn()
            passed += 1
            print("ok   %s" % name)
        except Exception:
            failed += 1
            print("FAIL %s" % name)
            traceback.print_exc(file=sys.stdout)
    print("%d passed, %d failed" % (passed, failed))
    return 0 if failed == 0 and passed > 0 else 1


if __name__ == "__main__":
    sys.exit(main())
