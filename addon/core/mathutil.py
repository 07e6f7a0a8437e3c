# SPDX-License-Identifier: GPL-3.0-or-later
"""Matrix arithmetic the skin needs on plain numbers. No bpy, no mathutils: a matrix is anything indexable as
m[row][column] (a mathutils Matrix, or nested lists), a 3x4 matrix a flat run of 12 floats, row-major."""
from array import array


def put34(m, out):
    """Append the top 3 rows of a 4x4 matrix to the list out, row-major."""
    r0, r1, r2 = m[0], m[1], m[2]
    out.extend((r0[0], r0[1], r0[2], r0[3], r1[0], r1[1], r1[2], r1[3], r2[0], r2[1], r2[2], r2[3]))


def matrix34(m):
    """A 4x4 matrix as 3x4 row-major array('f')."""
    flat = []
    put34(m, flat)
    return array('f', flat)


def unit_columns(m):
    """Scale the first three columns of m (in place) to unit length; returns m."""
    for j in range(3):
        length = (m[0][j] ** 2 + m[1][j] ** 2 + m[2][j] ** 2) ** 0.5
        if length > 0.0:
            for i in range(3):
                m[i][j] /= length
    return m


def is_similarity(m, tol=1e-6):
    """True if m's 3x3 part is a rotation times a uniform scale (no shear, no non-uniform scale): then skinning in
    mesh space gives what Blender gets in armature space, for DQS too."""
    cols = [(m[0][j], m[1][j], m[2][j]) for j in range(3)]
    sq = [c[0] * c[0] + c[1] * c[1] + c[2] * c[2] for c in cols]
    s = max(sq)
    if not s > 0.0:
        return False
    for j in range(3):
        if abs(sq[j] - s) > tol * s:
            return False
        k = (j + 1) % 3
        if abs(sum(cols[j][i] * cols[k][i] for i in range(3))) > tol * s:
            return False
    return True


def any_scaled(matrices, tol=1e-6):
    """True if a 3x4 matrix in matrices (12 floats each) has a 3x3 part that is not a rotation (scale, shear or
    reflection)."""
    for k in range(0, len(matrices), 12):
        m = matrices[k:k + 12]
        c = ((m[0], m[4], m[8]), (m[1], m[5], m[9]), (m[2], m[6], m[10]))
        for i in range(3):
            if abs(c[i][0] * c[i][0] + c[i][1] * c[i][1] + c[i][2] * c[i][2] - 1.0) > tol:
                return True
            j = (i + 1) % 3
            if abs(c[i][0] * c[j][0] + c[i][1] * c[j][1] + c[i][2] * c[j][2]) > tol:
                return True
        det = (c[0][0] * (c[1][1] * c[2][2] - c[1][2] * c[2][1]) - c[1][0] * (c[0][1] * c[2][2] - c[0][2] * c[2][1])
               + c[2][0] * (c[0][1] * c[1][2] - c[0][2] * c[1][1]))
        if det < 0.0:
            return True
    return False
