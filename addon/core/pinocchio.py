# SPDX-License-Identifier: GPL-3.0-or-later
"""The Pinocchio rig parser (Baran and Popovic 2007): an OBJ, skeleton.out and attachment.out beside it. No bpy:
a plain python3 tests it (tests/python/test_pinocchio_parse.py); io_pinocchio.py builds the Blender data from it.

Frame: Pinocchio's files are Y-up. By default mesh and skeleton both go to Blender's Z-up, (x, y, z) -> (x, -z, y),
the same conversion as Blender's OBJ importer (forward -Z, up Y), so a character facing +Z faces -Y (Front view).

Bones: bone b goes from joint parent[b+1] to joint b+1 and is named after joint b+1 (the joint it ends at), since
column b of attachment.out belongs to that joint. The root joint has no bone.
"""
import math
import os

from .native import SkinlabError

# Joint names of Pinocchio's built-in human skeleton (HumanSkeleton in its skeleton.cpp), in joint order.
HUMAN_JOINT_NAMES = (
    "shoulders", "back", "hips", "head",
    "lthigh", "lknee", "lankle", "lfoot",
    "rthigh", "rknee", "rankle", "rfoot",
    "lshoulder", "lelbow", "lhand",
    "rshoulder", "relbow", "rhand",
)
SKELETON_NAME = "skeleton.out"
ATTACHMENT_NAME = "attachment.out"
# Pinocchio rounds weights to 1e-4, so a row sums to 1 only within about 5e-4; beyond this we say so.
ROW_SUM_TOLERANCE = 1e-2
# Blender deletes zero-length bones when it leaves edit mode: give coincident joints a tiny bone instead.
MIN_BONE_LENGTH = 1e-4


class PinocchioError(SkinlabError):
    """A malformed or inconsistent Pinocchio file. The message names the file and, where there is one, the line."""

    def __init__(self, path, line, message):
        where = os.path.basename(path) if line is None else "%s, line %d" % (os.path.basename(path), line)
        super().__init__("%s: %s" % (where, message))
        self.path = path
        self.line = line


class Rig:
    """What the three files say, checked and in Pinocchio's own (OBJ) frame.

    vertices: [(x, y, z)], faces: [(i, j, k, ...)] 0-based into vertices, joints: [(x, y, z)], parents: [int]
    (-1 for the root, joint 0), weights: one row per vertex of joints-1 floats, renormalised to sum to 1
    (an all-zero row stays zero), bone_names: one per bone, warnings: [str] for the user.
    """

    def __init__(self):
        self.vertices = []
        self.faces = []
        self.joints = []
        self.parents = []
        self.weights = []
        self.bone_names = []
        self.warnings = []

    @property
    def bone_count(self):
        return len(self.joints) - 1


def _float(text, path, line, what):
    try:
        value = float(text)
    except ValueError:
        raise PinocchioError(path, line, "%s %r is not a number" % (what, text)) from None
    if not math.isfinite(value):
        raise PinocchioError(path, line, "%s is %s" % (what, text))
    return value


def _int(text, path, line, what):
    try:
        return int(text)
    except ValueError:
        raise PinocchioError(path, line, "%s %r is not an integer" % (what, text)) from None


def _lines(path):
    """(line number, stripped text) for every line. A NUL byte means a binary file: an error, not a crash. Text
    that is not UTF-8 (a Latin-1 comment, say) is read as Latin-1; a leading BOM is dropped."""
    try:
        with open(path, "rb") as f:
            for number, raw in enumerate(f, 1):
                if b"\0" in raw:
                    raise PinocchioError(path, number, "not a text file (it holds NUL bytes)")
                try:
                    text = raw.decode("utf-8")
                except UnicodeDecodeError:
                    text = raw.decode("latin-1")
                if number == 1:
                    text = text.lstrip("\ufeff")
                yield number, text.strip()
    except OSError as e:
        raise PinocchioError(path, None, "cannot read it (%s)" % (e.strerror or e)) from None


def read_obj(path):
    """The OBJ's v and f lines: ([(x, y, z)], [face as 0-based vertex indices]). Other lines are ignored."""
    vertices = []
    faces = []
    face_lines = []
    for number, text in _lines(path):
        if not text or text[0] == "#":
            continue
        tokens = text.split()
        if tokens[0] == "v":
            # v x y z [w] or v x y z r g b: the position is always the first three.
            if len(tokens) < 4:
                raise PinocchioError(path, number, "a vertex needs 3 coordinates, this one has %d" % (len(tokens) - 1))
            vertices.append(tuple(_float(t, path, number, "coordinate") for t in tokens[1:4]))
        elif tokens[0] == "f":
            if len(tokens) < 4:
                raise PinocchioError(path, number, "a face needs at least 3 vertices, this one has %d"
                                     % (len(tokens) - 1))
            face = []
            for token in tokens[1:]:
                # v, v/vt, v/vt/vn or v//vn; negative indices count back from the last vertex read so far.
                index = _int(token.split("/")[0], path, number, "vertex index")
                if index > 0:
                    index -= 1
                elif index < 0:
                    index += len(vertices)
                else:
                    raise PinocchioError(path, number, "vertex index 0 (OBJ indices start at 1)")
                face.append(index)
            faces.append(face)
            face_lines.append(number)
    for face, number in zip(faces, face_lines):
        for index in face:
            if not 0 <= index < len(vertices):
                raise PinocchioError(path, number, "vertex index %d is out of range (%d vertices)"
                                     % (index + 1, len(vertices)))
    if not vertices:
        raise PinocchioError(path, None, "no vertices (v lines)")
    if not faces:
        raise PinocchioError(path, None, "no faces (f lines)")
    return vertices, [tuple(f) for f in faces]


def read_skeleton(path):
    """skeleton.out: one line a joint, `index x y z parent`. Returns ([(x, y, z)], [parent]); joint 0 is the root."""
    joints = []
    parents = []
    line_of = []
    for number, text in _lines(path):
        if not text:
            continue
        tokens = text.split()
        if len(tokens) != 5:
            raise PinocchioError(path, number, "expected 5 columns (index x y z parent), found %d" % len(tokens))
        index = _int(tokens[0], path, number, "joint index")
        if index != len(joints):
            raise PinocchioError(path, number, "joint index %d where %d was expected (joints are numbered in order)"
                                 % (index, len(joints)))
        joints.append(tuple(_float(t, path, number, "coordinate") for t in tokens[1:4]))
        parents.append(_int(tokens[4], path, number, "parent index"))
        line_of.append(number)
    if len(joints) < 2:
        raise PinocchioError(path, None, "needs at least 2 joints (one bone), found %d" % len(joints))
    n = len(joints)
    if parents[0] != -1:
        raise PinocchioError(path, line_of[0], "joint 0 is the root and must have parent -1, not %d" % parents[0])
    for j in range(1, n):
        p = parents[j]
        if p == -1:
            raise PinocchioError(path, line_of[j], "joint %d is a second root (parent -1); only joint 0 may be" % j)
        if not 0 <= p < n:
            raise PinocchioError(path, line_of[j], "parent %d is out of range (%d joints, 0 to %d)" % (p, n, n - 1))
        if p == j:
            raise PinocchioError(path, line_of[j], "joint %d is its own parent" % j)
    # Every joint must reach the root; a walk up that meets itself has gone round a cycle.
    reaches_root = [False] * n
    reaches_root[0] = True
    for j in range(1, n):
        chain = []
        k = j
        while not reaches_root[k]:
            if k in chain:
                loop = chain[chain.index(k):] + [k]
                raise PinocchioError(path, line_of[j], "joint %d's parents form a cycle (%s)"
                                     % (j, " -> ".join(str(c) for c in loop)))
            chain.append(k)
            k = parents[k]
        for c in chain:
            reaches_root[c] = True
    return joints, parents


def read_attachment(path, bone_count):
    """attachment.out: one row a vertex of bone_count weights. Returns the rows as read (not yet normalised)."""
    rows = []
    row_lines = []
    for number, text in _lines(path):
        if not text:
            continue
        tokens = text.split()
        if len(tokens) != bone_count:
            raise PinocchioError(path, number, "expected %d weights (one a bone), found %d"
                                 % (bone_count, len(tokens)))
        row = [_float(t, path, number, "weight") for t in tokens]
        for b, w in enumerate(row):
            if w < 0.0:
                raise PinocchioError(path, number, "weight %s for bone %d is negative" % (tokens[b], b))
        rows.append(row)
        row_lines.append(number)
    return rows, row_lines


def read_rig(obj_path, skeleton_path=None, attachment_path=None):
    """Read and cross-check the three files (skeleton.out and attachment.out default to the OBJ's folder)."""
    folder = os.path.dirname(os.path.abspath(obj_path))
    skeleton_path = skeleton_path or os.path.join(folder, SKELETON_NAME)
    attachment_path = attachment_path or os.path.join(folder, ATTACHMENT_NAME)
    for p in (obj_path, skeleton_path, attachment_path):
        if not os.path.isfile(p):
            raise PinocchioError(p, None, "file not found (looked at %s)" % p)

    rig = Rig()
    vertices, faces = read_obj(obj_path)
    rig.joints, rig.parents = read_skeleton(skeleton_path)
    rows, row_lines = read_attachment(attachment_path, rig.bone_count)

    # Pinocchio drops vertices no face uses, so its rows may follow only the referenced vertices, in OBJ order.
    referenced = sorted(set(i for f in faces for i in f))
    if len(rows) == len(vertices):
        rig.vertices, rig.faces = vertices, faces
    elif len(rows) == len(referenced):
        remap = {old: new for new, old in enumerate(referenced)}
        rig.vertices = [vertices[i] for i in referenced]
        rig.faces = [tuple(remap[i] for i in f) for f in faces]
        rig.warnings.append("%d OBJ vertices are used by no face; dropped them as Pinocchio does"
                            % (len(vertices) - len(referenced)))
    else:
        counts = "%d vertices" % len(vertices)
        if len(referenced) != len(vertices):
            counts += " (%d used by faces)" % len(referenced)
        if len(rows) > len(vertices):
            raise PinocchioError(attachment_path, row_lines[len(vertices)],
                                 "row %d is one too many: %s has %s" % (len(vertices) + 1,
                                                                      os.path.basename(obj_path), counts))
        line = (row_lines[-1] + 1) if row_lines else 1
        raise PinocchioError(attachment_path, line, "the file ends after %d rows (one a vertex), but %s has %s"
                             % (len(rows), os.path.basename(obj_path), counts))

    unweighted = 0
    off = 0
    lo, hi = float("inf"), 0.0
    for row in rows:
        s = sum(row)
        if s <= 0.0:
            unweighted += 1
            rig.weights.append(row)
            continue
        lo, hi = min(lo, s), max(hi, s)
        if abs(s - 1.0) > ROW_SUM_TOLERANCE:
            off += 1
        rig.weights.append([w / s for w in row])
    if unweighted:
        rig.warnings.append("%d vertices have no weight at all and will not move" % unweighted)
    if off:
        rig.warnings.append("%d weight rows sum far from 1 (row sums from %.4g to %.4g); renormalised them"
                            % (off, lo, hi))

    names = HUMAN_JOINT_NAMES if len(rig.joints) == len(HUMAN_JOINT_NAMES) else None
    rig.bone_names = [names[b + 1] if names else "bone_%02d" % b for b in range(rig.bone_count)]
    return rig


def z_up(p):
    """Y-up (Pinocchio, OBJ) to Blender's Z-up: a +90 degree turn about X."""
    return (p[0], -p[2], p[1])
