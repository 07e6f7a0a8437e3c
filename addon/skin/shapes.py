# SPDX-License-Identifier: GPL-3.0-or-later
"""Shape keys, as the skin's input: the mesh's relative keys, mixed by the C library (core/native.Shapes) as
Blender mixes them before its Armature modifier deforms the result (key.cc):

- the mix starts from the reference key ("Basis"), not from the mesh's own coordinates;
- each other key whose value is not 0 and that is not muted adds value * weight * (key - its Relative To key),
  weight from the key's vertex group (a name naming no group: weight 1);
- the values come from the evaluated Key, so animation and drivers are in, clamped to each key's slider range as
  Blender stores them;
- the pinned key (the object's Shape Key Lock, show_only_shape_key) shows that key alone at full value, by its
  vertex group, and the Basis when that key is muted.

Absolute keys (Relative off) are refused with a message. What a key holds is read at bind time and again after
Edit Mode, Sculpt Mode, Weight Paint, undo and Rebind; the values are read every frame.
"""
from array import array

from . import diagnose, inputs
from ..core import native
from ..core.native import SkinlabError


def key_of(mesh):
    """The mesh's Key with at least one key block, or None."""
    key = mesh.shape_keys
    return key if key is not None and len(key.key_blocks) > 0 else None


def check(obj):
    """Why obj's shape keys cannot be skinned, or None."""
    key = key_of(obj.data)
    if key is not None and not key.use_relative:
        return ("mesh '%s' uses absolute shape keys (Relative is off in its Shape Keys panel): Skinlab mixes "
                "relative keys only; turn Relative on, or keep Blender's Armature modifier" % obj.data.name)
    return None


def structure(obj):
    """What decides how the keys are read, besides their positions: a tuple, cheap to compare."""
    key = key_of(obj.data)
    if key is None:
        return None
    ref = key.reference_key
    return (ref.name,) + tuple((kb.name, kb.relative_key.name, kb.vertex_group) for kb in key.key_blocks)


def _positions(kb, n):
    co = array('f', bytes(12 * n))
    kb.data.foreach_get('co', co)
    return co


class ShapeKeys:
    """A mesh's relative shape keys in the C library: one library key for each key block but the reference key.

    names: the key blocks' names in library order; blocks: their indices in key_blocks."""

    def __init__(self, obj, basis):
        mesh = obj.data
        key = key_of(mesh)
        n = len(mesh.vertices)
        self.structure = structure(obj)
        ref = key.reference_key
        blocks = [i for i, kb in enumerate(key.key_blocks) if kb != ref]
        self.blocks = blocks
        self.names = [key.key_blocks[i].name for i in blocks]
        for kb in key.key_blocks:
            if len(kb.data) != n:
                raise SkinlabError("shape key '%s' of mesh '%s' has %d points for %d vertices"
                                   % (kb.name, mesh.name, len(kb.data), n))
        # The keys' vertex groups in one pass over the vertices; each key's positions (and its reference's) read
        # as the library takes it, kept only as the library's sparse differences.
        weights = inputs.group_weights(obj, {kb.vertex_group for kb in key.key_blocks if kb.vertex_group})
        try:
            self.shapes = native.Shapes(basis, len(blocks))
        except SkinlabError as ex:
            if not diagnose.is_value_error(ex):
                raise
            raise diagnose.explain(ex, diagnose.rest_problem(obj, basis)) from None
        self.moved = 0
        for j, i in enumerate(blocks):
            kb = key.key_blocks[i]
            co, ref = _positions(kb, n), _positions(kb.relative_key, n)
            try:
                self.moved += self.shapes.set_key(j, co, ref, weights.get(kb.vertex_group))
            except SkinlabError as ex:
                if not diagnose.is_value_error(ex):
                    raise
                raise diagnose.explain(ex, diagnose.key_problem(obj, self.names, key_positions=co, key_name=kb.name)
                                       or diagnose.key_problem(obj, self.names, key_positions=ref,
                                                               key_name=kb.relative_key.name)) from None
        self.basis = basis
        self._pinned = None  # (key name, positions) of the last pinned key shown

    def values(self, key_eval):
        """array('f') of each library key's value in key_eval (the evaluated Key): 0 for a muted key."""
        kbs = key_eval.key_blocks
        return array('f', [0.0 if kbs[i].mute else kbs[i].value for i in self.blocks])

    def pinned_positions(self, obj, key_eval):
        """The positions of the object's pinned key shown alone (Blender's Shape Key Lock)."""
        kbs = key_eval.key_blocks
        index = obj.active_shape_key_index
        kb = kbs[index] if 0 <= index < len(kbs) else kbs[0]
        if kb.mute:
            kb = key_eval.reference_key
        if self._pinned is not None and self._pinned[0] == kb.name:
            return self._pinned[1]
        n = len(self.basis) // 3
        co = _positions(obj.data.shape_keys.key_blocks[kb.name], n)
        w = inputs.group_weights(obj, (kb.vertex_group,)).get(kb.vertex_group) if kb.vertex_group else None
        if w is not None:
            # basis + w * (key - basis), Blender's cp_key with weights: a one-key mix at value 1
            one = native.Shapes(self.basis, 1)
            try:
                one.set_key(0, co, self.basis, w)
                co = one.mix(native.context(), array('f', [1.0]))
            finally:
                one.close()
        self._pinned = (kb.name, co)
        return co

    def frame_state(self, obj, depsgraph):
        """What the mix of depsgraph's frame depends on: ("PIN", positions) for a pinned key, else ("MIX", values).
        Cheap (one read a key); equal states give equal mixes."""
        key = key_of(obj.data)
        try:
            key_eval = key.evaluated_get(depsgraph)
        except (RuntimeError, ReferenceError):
            key_eval = key
        if obj.show_only_shape_key:
            return ("PIN", self.pinned_positions(obj, key_eval))
        return ("MIX", self.values(key_eval))

    def positions(self, state, out=None):
        """The input positions for a frame_state(): array('f') of 3N (a pinned key's own array, or out, made if
        None, holding the mix)."""
        kind, data = state
        if kind == "PIN":
            return data
        return self.shapes.mix(native.context(), data, out)

    def close(self):
        self.shapes.close()
