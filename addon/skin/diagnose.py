# SPDX-License-Identifier: GPL-3.0-or-later
"""Errors that point at the cause, in a rigger's words. The library answers a bad number with a code (not finite,
or beyond SKL_MAX_ABS_VALUE); these functions find which bone, vertex, shape key or vertex group holds it, and
say its value and what to do. They run only after the library refused, never on a good frame."""
import math

from ..core import native
from ..core.native import SkinlabError

LIMIT = 1.0e15  # SKL_MAX_ABS_VALUE
NOT_FINITE, OUT_OF_RANGE = 5, 6  # SKL_ERR_NOT_FINITE, SKL_ERR_OUT_OF_RANGE
VALUE_CODES = (NOT_FINITE, OUT_OF_RANGE)


def is_value_error(ex):
    return isinstance(ex, SkinlabError) and getattr(ex, "code", None) in VALUE_CODES


def bad(x):
    """True if x is not a number, infinite or beyond what the library accepts."""
    return not (abs(x) <= LIMIT)


def number(x):
    if math.isnan(x):
        return "NaN (not a number)"
    if math.isinf(x):
        return "infinite"
    return "%.3g" % x


def _what(x):
    """"is NaN (not a number)" / "is infinite" / "is 3.2e+20, beyond the 1e+15 Skinlab accepts"."""
    if bad(x) and math.isfinite(x):
        return "is %s, beyond the %.0e Skinlab accepts" % (number(x), LIMIT)
    return "is %s" % number(x)


def first_bad(values, stride=1):
    """(index of the first group of stride values holding a bad one, that value), or (None, None)."""
    for i, x in enumerate(values):
        if bad(x):
            return i // stride, x
    return None, None


def transform_problem(objects):
    """The message for an object (mesh or armature) whose transform holds a bad value, or None."""
    for ob in objects:
        for row in ob.matrix_world:
            for x in row:
                if bad(x):
                    return ("object '%s' has a transform whose value %s: fix its location, rotation or scale (or "
                            "what drives them)" % (ob.name, _what(x)))
    return None


def pose_problem(obj, arm_eval, bone_of_slot, matrices, mesh_eval=None):
    """The message for a pose the library refused: the bone whose matrix holds the bad value (and its channel when
    the bone's own transform holds it), or an object transform. bone_of_slot(i) -> the bone name of matrix i."""
    msg = transform_problem((mesh_eval or obj, arm_eval))
    if msg:
        return msg
    slot, x = first_bad(matrices, 12)
    if slot is None:
        return None
    name = bone_of_slot(slot)
    pb = arm_eval.pose.bones.get(name) if arm_eval.pose is not None else None
    if pb is not None:
        for channel in ("location", "rotation_quaternion", "rotation_euler", "rotation_axis_angle", "scale"):
            value = getattr(pb, channel)
            for c in value:
                if bad(c):
                    label = channel.replace("_", " ")
                    return ("bone '%s' of armature '%s' has a %s value that %s: set a real pose for it (Pose > "
                            "Clear Transform, or fix its keyframe or driver)" % (name, arm_eval.name, label, _what(c)))
    return ("bone '%s' of armature '%s' ends up with a pose value that %s (from its constraints, its parents or "
            "the armature's transform): check what moves that bone" % (name, arm_eval.name, _what(x)))


def rest_problem(obj, rest, what="vertex"):
    """The message for rest positions the library refused: the first vertex out of range, with its coordinates."""
    v, x = first_bad(rest, 3)
    if v is None:
        return None
    co = ", ".join(number(c) for c in rest[3 * v:3 * v + 3])
    return ("vertex %d of mesh '%s' is at (%s): its coordinate %s. Move it back, or delete it, in Edit Mode"
            % (v, obj.data.name, co, _what(x))) if what == "vertex" else None


def key_problem(obj, names, values=None, key_positions=None, key_name=None):
    """The message for shape keys the library refused: a key whose value is bad, or a key whose data holds a bad
    coordinate (key_positions: that key's positions, key_name its name)."""
    if values is not None:
        i, x = first_bad(values)
        if i is not None:
            return ("shape key '%s' of mesh '%s' has a value that %s: set it in the Shape Keys panel, or fix its "
                    "keyframe or driver" % (names[i], obj.data.name, _what(x)))
    if key_positions is not None:
        v, x = first_bad(key_positions, 3)
        if v is not None:
            co = ", ".join(number(c) for c in key_positions[3 * v:3 * v + 3])
            return ("shape key '%s' of mesh '%s' puts vertex %d at (%s): its coordinate %s. Edit the key in Edit "
                    "Mode, or clear it" % (key_name, obj.data.name, v, co, _what(x)))
    return None


def mix_problem(obj, keys, values):
    """The shape-key mix went beyond the range (extreme values of several keys together)."""
    big = [keys.names[i] for i, x in enumerate(values) if abs(x) > 100.0]
    which = (" (%s)" % ", ".join("'%s'" % n for n in big[:4])) if big else ""
    return ("the shape keys of mesh '%s' together move a vertex beyond the %.0e Skinlab accepts: lower their "
            "values%s" % (obj.data.name, LIMIT, which))


def weights_problem(obj, group_names, offsets, bones, weights):
    """A weight the library refused (not a number, negative): its vertex and vertex group."""
    for v in range(len(offsets) - 1):
        for j in range(offsets[v], offsets[v + 1]):
            w = weights[j]
            if not (0.0 <= w <= LIMIT):
                return ("vertex %d of '%s' has a weight that %s in vertex group '%s': set it again in Weight Paint "
                        "or the vertex group panel" % (v, obj.name, _what(w) if bad(w) else "is %s" % number(w),
                                                      group_names[bones[j]]))
    return None


def explain(ex, message):
    """A SkinlabError carrying message (when there is one) instead of the library's words, with the same code."""
    if message is None:
        return ex
    return native.SkinlabError(message, getattr(ex, "code", None))
