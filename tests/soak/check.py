"""The check after every step: each Skinlab mesh against its twin, Blender's own Armature modifier.

For every pair:
- the evaluated meshes agree within the reference tolerances (LBS 1e-5, DQS 1e-4 of the rest mesh's bounding-box
  diagonal), or Skinlab is in a reported error state whose message names a cause present in this setup;
- skinlab.status says it is skinning only when the result is right;
- the rest coordinates (and shape keys) of the skin side equal the twin's: Skinlab never writes them;
- a refusal (SkinlabError) names a cause present in the setup, and not one the code under test claims to support.

A cause is a setup the tester can see on the pair (shape keys, a deformer before the skinning, an Armature option,
a linked mesh, ...), each with the words a message about it uses. Claims come from skinlab.SUPPORTS
(world.claims()): once the add-on says it supports shape keys, "mesh has shape keys" is no longer an excuse.
"""
import math
import re
from array import array

import bpy

import world

TOL = {'LBS': 1e-5, 'DQS': 1e-4}

# Modifiers after the skinning whose result depends on the normals of what comes in: a Displace along the normals
# turns the float rounding between Skinlab's skin and Blender's (3e-7 of the diagonal) into 1e-5 and more (a
# normal is a difference of positions over an edge's length). Where only they part the two sides, by no more than
# LOOSE of the diagonal, the skinning is compared with them off on both sides; a real divergence (Skinlab in the
# wrong place of the stack, a wrong pose) is far above LOOSE, or shows with them off too.
AMPLIFIERS = frozenset(('DISPLACE',))
LOOSE = 1e-3

# Modifier kinds that only move vertices or edit weights (the vertex count stays).
DEFORM_ONLY = frozenset((
    'ARMATURE', 'CAST', 'CURVE', 'DISPLACE', 'HOOK', 'LAPLACIANDEFORM', 'LATTICE', 'MESH_DEFORM', 'SHRINKWRAP',
    'SIMPLE_DEFORM', 'SMOOTH', 'CORRECTIVE_SMOOTH', 'LAPLACIANSMOOTH', 'SURFACE_DEFORM', 'WARP', 'WAVE', 'MESH_CACHE',
    'VERTEX_WEIGHT_EDIT', 'VERTEX_WEIGHT_MIX', 'VERTEX_WEIGHT_PROXIMITY'))
# Of those, the ones that edit weights rather than move vertices ("deformers_before" does not claim them).
WEIGHT_EDITORS = frozenset(('VERTEX_WEIGHT_EDIT', 'VERTEX_WEIGHT_MIX', 'VERTEX_WEIGHT_PROXIMITY'))
HARMLESS = frozenset(('NORMAL_EDIT', 'WEIGHTED_NORMAL', 'UV_PROJECT', 'UV_WARP'))

# Causes: (word, regex of a message about it). A word in claims() may not excuse a refusal; "always" causes are
# setups Skinlab may refuse for good (Blender itself leaves such a mesh at rest, or the setup is broken).
CAUSES = {
    "shape_keys": r"shape.?key",
    "deformers_before": r"before (the )?skin|comes before|deform(s|ing)? .*before|before .*(armature|skinlab)",
    "armature_options": r"mask|invert|envelope|multi.?modifier|vertex groups? (off|disabled)|does not use the vertex",
    "library_override": r"link|librar|override",
    "linked_duplicates": r"shared|single.?user|pose it differently|linked duplicate",
    "dqs_blender_sign": r"$^",
    # Words no code claims yet: a weight-editing modifier before the skinning; weights measured from the input
    # positions (envelopes, multiply, B-Bones over shape keys or deformers) with a vertex-count changer after.
    "weights_before": r"edits? (the )?weights",
    "topology_after": r"changes the vertices|vertex count|below",
}
ALWAYS = {
    "topology_before": r"vertex count|topology|vertices? (are|were) (added|removed)|changes? the (mesh|geometry)",
    "no_weights": r"vertex group|no deform bone|names? (a|no) (deform )?bone|weight",
    "no_armature": r"armature|no rig|gone|deleted",
    "no_vertices": r"no vertices|empty",
    "bad_parent": r"parent",
    "shared_mesh": r"shared|single.?user|pose it differently|linked duplicate",
    # An Armature modifier with vertex groups and envelopes both off: Blender leaves the mesh at rest.
    "deforms_nothing": r"neither vertex groups nor (bone )?envelopes|deforms nothing",
}


def positions(obj, dg):
    ob = obj.evaluated_get(dg)
    me = ob.to_mesh()
    try:
        buf = array('f', bytes(12 * len(me.vertices)))
        me.vertices.foreach_get("co", buf)
    finally:
        ob.to_mesh_clear()
    return buf


def rest(obj):
    me = obj.data
    buf = array('f', bytes(12 * len(me.vertices)))
    me.vertices.foreach_get("co", buf)
    keys = []
    if me.shape_keys is not None:
        for kb in me.shape_keys.key_blocks:
            k = array('f', bytes(12 * len(kb.data)))
            kb.data.foreach_get("co", k)
            keys.append((kb.name, k))
    return buf, keys


def diagonal(pos):
    if not len(pos):
        return 0.0
    lo = [min(pos[i::3]) for i in range(3)]
    hi = [max(pos[i::3]) for i in range(3)]
    return math.sqrt(sum((h - l) ** 2 for h, l in zip(hi, lo)))


def world_points(obj, pos):
    m = obj.matrix_world
    rows = [[float(m[i][j]) for j in range(4)] for i in range(3)]
    out = []
    for i in range(0, len(pos), 3):
        x, y, z = pos[i], pos[i + 1], pos[i + 2]
        out.extend(r[0] * x + r[1] * y + r[2] * z + r[3] for r in rows)
    return out


def max_distance(a, b):
    worst, where = 0.0, -1
    for i in range(0, len(a), 3):
        d = (a[i] - b[i]) ** 2 + (a[i + 1] - b[i + 1]) ** 2 + (a[i + 2] - b[i + 2]) ** 2
        if d > worst or d != d:
            worst, where = d, i // 3
    return math.sqrt(worst), where


def same_matrix(a, b, tol=1e-6):
    return all(abs(a[i][j] - b[i][j]) <= tol * (1.0 + abs(a[i][j])) for i in range(4) for j in range(4))


def setup_causes(s, t):
    """The causes a refusal of pair (s, t) may name, as {word: regex}."""
    out = {}
    me = s.data
    mods = list(s.modifiers)
    arm = world.armature_modifier(s)
    sk = world.skinlab_modifier(s)
    if me.shape_keys is not None and len(me.shape_keys.key_blocks):
        out["shape_keys"] = CAUSES["shape_keys"]
    # What comes before the skinning (the Armature modifier, or Skinlab's where it is first).
    first = min([mods.index(m) for m in (arm, sk) if m is not None] or [len(mods)])
    for m in mods[:first]:
        if not (m.show_viewport or m.show_render) or m.type in HARMLESS:
            continue
        if m.type in WEIGHT_EDITORS:
            out["weights_before"] = CAUSES["weights_before"]
        elif m.type in DEFORM_ONLY:
            out["deformers_before"] = CAUSES["deformers_before"]
        else:
            out["topology_before"] = ALWAYS["topology_before"]
    if sk is not None and arm is not None and mods.index(sk) > mods.index(arm) + 1:
        for m in mods[mods.index(arm) + 1:mods.index(sk)]:
            if m.type in WEIGHT_EDITORS:
                out["weights_before"] = CAUSES["weights_before"]
            elif m.type in DEFORM_ONLY:
                out["deformers_before"] = CAUSES["deformers_before"]
            elif m.type not in HARMLESS:
                out["topology_before"] = ALWAYS["topology_before"]
    last = max([mods.index(m) for m in (arm, sk) if m is not None] or [len(mods)])
    changers_after = any(m.type not in DEFORM_ONLY and m.type not in HARMLESS and (m.show_viewport or m.show_render)
                         for m in mods[last + 1:])
    for m in [x for x in mods if x.type == 'ARMATURE']:
        if m.vertex_group or m.use_multi_modifier or m.use_bone_envelopes or not m.use_vertex_groups:
            out["armature_options"] = CAUSES["armature_options"]
        if not m.use_vertex_groups and not m.use_bone_envelopes:
            out["deforms_nothing"] = ALWAYS["deforms_nothing"]
    if len([x for x in mods if x.type == 'ARMATURE']) > 1:
        out["deformers_before"] = CAUSES["deformers_before"]
    if world.is_override(s) or me.library is not None or s.library is not None:
        out["library_override"] = CAUSES["library_override"]
    if me.users > 1:
        out["linked_duplicates"] = CAUSES["linked_duplicates"]
        out["shared_mesh"] = ALWAYS["shared_mesh"]
    r = world.rig(world.rig_of(s))
    target = arm.object if arm is not None else None
    parented = s.parent is not None and s.parent.type == 'ARMATURE'
    if r is None or (arm is not None and target is None and not world.skinlab_active(s)) or (
            arm is None and not parented and not world.skinlab_active(s)):
        out["no_armature"] = ALWAYS["no_armature"]
    if r is not None and changers_after and (me.shape_keys is not None or "deformers_before" in out) and (
            any(m.use_bone_envelopes for m in mods if m.type == 'ARMATURE')
            or any(b.use_envelope_multiply or b.bbone_segments > 1 for b in r.data.bones)):
        out["topology_after"] = CAUSES["topology_after"]
    if r is not None:
        deform = {b.name for b in r.data.bones if b.use_deform}
        if not deform or not any(vg.name in deform for vg in s.vertex_groups):
            out["no_weights"] = ALWAYS["no_weights"]
    if not len(me.vertices):
        out["no_vertices"] = ALWAYS["no_vertices"]
    if s.parent is not None and s.parent_type == 'ARMATURE':
        out["bad_parent"] = ALWAYS["bad_parent"]
    return out


def judge_refusal(message, causes, claimed):
    """None if message is a fair refusal for this setup, else why not."""
    if not message or not message.strip():
        return "an empty message"
    low = message.lower()
    named = [w for w, rx in causes.items() if re.search(rx, low)]
    if not named:
        return "it names no cause present in this setup (setup: %s)" % (", ".join(sorted(causes)) or "plain")
    fair = [w for w in named if w not in claimed]
    if not fair:
        return "the add-on claims to support it (%s)" % ", ".join(sorted(named))
    return None


class Failure(Exception):
    def __init__(self, kind, pair, message):
        super().__init__("%s (pair %s): %s" % (kind, pair, message))
        self.kind, self.pair, self.message = kind, pair, message


def check_refusals(outcome, claimed):
    out = []
    for pid, msg in outcome.refusals:
        s, t = world.pair(pid)
        if s is None or t is None:
            continue
        why = judge_refusal(msg, setup_causes(s, t), claimed)
        if why:
            out.append(Failure("refusal", pid, "Skinlab refused %r: %s" % (msg, why)))
    return out


def _error(s, t, ps, pt):
    if len(ps) != len(pt):
        return float("inf"), -1
    if same_matrix(s.matrix_world, t.matrix_world):
        return max_distance(ps, pt)
    return max_distance(world_points(s, ps), world_points(t, pt))


def _amplifiers_after(obj, skinning):
    mods = list(obj.modifiers)
    if skinning is None or skinning not in mods:
        return None
    return [m for m in mods[mods.index(skinning) + 1:] if m.type in AMPLIFIERS and m.show_viewport]


def _without_amplifiers(s, t):
    """The error between the two sides with the AMPLIFIERS after the skinning off on both (each side's skinning:
    Skinlab's modifier, else its Armature modifier; the twin's Armature modifier), or None where the two sides have
    not the same such modifiers."""
    sk = world.skinlab_modifier(s) if world.skinlab_active(s) else world.armature_modifier(s)
    a_s = _amplifiers_after(s, sk)
    a_t = _amplifiers_after(t, world.armature_modifier(t))
    if not a_s or a_s is None or a_t is None or [m.name for m in a_s] != [m.name for m in a_t]:
        return None
    off = a_s + a_t
    try:
        for m in off:
            m.show_viewport = False
        world.update()
        dg = bpy.context.evaluated_depsgraph_get()
        return _error(s, t, positions(s, dg), positions(t, dg))[0]
    finally:
        for m in off:
            m.show_viewport = True
        world.update()


def check_pairs(stats=None):
    """Failures of the scene as it is now (a list of Failure)."""
    world.update()
    dg = bpy.context.evaluated_depsgraph_get()
    sk = world.addon()
    claimed = world.claims()
    out = []
    for pid, (s, t) in sorted(world.pairs().items()):
        if s is None or t is None:
            out.append(Failure("asymmetry", pid, "one side of the pair is gone: skin %r, twin %r" % (s, t)))
            continue
        method = 'DQS' if (world.armature_modifier(t) is not None and
                           world.armature_modifier(t).use_deform_preserve_volume) else 'LBS'
        rs, rkeys_s = rest(s)
        rt, rkeys_t = rest(t)
        diag = max(diagonal(rt), 1e-6)
        tol = TOL[method] * diag
        # The rest: the same edits were made to both meshes, and Skinlab must not write them.
        if len(rs) != len(rt):
            out.append(Failure("rest", pid, "skin mesh has %d vertices, twin %d" % (len(rs) // 3, len(rt) // 3)))
            continue
        d, v = max_distance(rs, rt)
        if d > tol:
            out.append(Failure("rest", pid, "rest coordinates differ from the twin's by %.3g of the diagonal "
                                            "(vertex %d)" % (d / diag, v)))
        if [k for k, _ in rkeys_s] != [k for k, _ in rkeys_t] or any(
                len(a) != len(b) or max_distance(a, b)[0] > tol for (_, a), (_, b) in zip(rkeys_s, rkeys_t)):
            out.append(Failure("rest", pid, "shape keys differ from the twin's"))
        ps, pt = positions(s, dg), positions(t, dg)
        err, where = _error(s, t, ps, pt)
        if err > tol:
            # Blender itself may show the twin stale: a script's edit (a vertex group removed, say) tags nothing,
            # and Blender's own modifier then shows the old weights until something re-evaluates the mesh. Skinlab
            # may show either: what Blender shows now, or what it shows once the twin is evaluated afresh.
            t.data.update_tag()
            t.update_tag()
            if sk is None or not world.skinlab_active(s):
                # Skinlab off: the skin side is Blender's own modifier too, as stale as the twin may be.
                s.data.update_tag()
                s.update_tag()
            world.update()
            dg = bpy.context.evaluated_depsgraph_get()
            ps, pt = positions(s, dg), positions(t, dg)
            err, where = _error(s, t, ps, pt)
        active = sk is not None and world.skinlab_active(s)
        if tol < err <= LOOSE * diag:
            e2 = _without_amplifiers(s, t)
            if e2 is not None and e2 <= tol:
                if stats is not None:
                    stats["amplified"] = stats.get("amplified", 0) + 1
                err = e2
        st = sk.status(s) if active else None
        if stats is not None:
            stats["compared"] = stats.get("compared", 0) + 1
            if active:
                stats["compared_skinlab"] = stats.get("compared_skinlab", 0) + 1
        if err <= tol:
            if stats is not None and active and not st.get("error"):
                stats["skinning_checked"] = stats.get("skinning_checked", 0) + 1
            continue
        what = ("%d vs %d evaluated vertices" % (len(ps) // 3, len(pt) // 3) if err == float("inf") else
                "%.3g of the diagonal off the twin (vertex %d, %s)" % (err / diag, where, method))
        if active and st.get("error"):
            why = judge_refusal(st.get("status", ""), setup_causes(s, t), claimed)
            if why:
                out.append(Failure("refusal", pid, "%s while Skinlab reports %r: %s" % (what, st.get("status"),
                                                                                      why)))
            elif stats is not None:
                stats["reported"] = stats.get("reported", 0) + 1
            continue
        if active:
            said = st.get("status", "")
            lie = said.lower().startswith("skinning")
            out.append(Failure("divergence", pid, "%s; status %r%s" % (what, said, " (says skinning: a status that "
                                                                              "lies)" if lie else "")))
        else:
            out.append(Failure("divergence", pid, "%s with Skinlab off (the skin side should be Blender's own "
                                                  "skinning again)" % what))
    return out
