"""The random user operations, each done to both sides of a pair where it makes sense.

An operation is a name, a weight, gen(g) and run(params). gen draws concrete parameters from the session's random
generator and the scene as it is (None: it cannot apply now). run(params) does it and refers to everything by pair
id, rig id, bone, group or modifier name, so a step can be replayed on its own (the shrinker drops the steps around
it); where its target is gone it raises NotApplicable and changes nothing. The skin side gets what a user does with
Skinlab there (Add, Remove, Rebind, its method, its eye icon, Apply of its modifier); the twin gets the same done
to Blender's own Armature modifier. Skinlab is called through its public API (skinlab.add, remove, status) and its
operators only.
"""
import os

import bmesh
import bpy
from mathutils import Quaternion, Vector

import check
import scene as scenes
import world

OPS = {}


class NotApplicable(Exception):
    """The step's target is not there (in a shrunk replay): the step is skipped, nothing changed."""


class AddonException(Exception):
    """The add-on raised something other than SkinlabError: a bug, reported with its traceback."""


def op(name, weight, pushes_undo=True):
    def deco(cls):
        cls.name, cls.weight, cls.pushes_undo = name, weight, pushes_undo
        OPS[name] = cls()
        return cls
    return deco


class Outcome:
    def __init__(self):
        self.refusals = []  # (pair id, message) of Skinlab refusals (SkinlabError at Add, Rebind, Remove)
        self.notes = []


class Gen:
    """What gen() draws from: the random generator and the scene now."""

    def __init__(self, rng, session):
        self.rng = rng
        self.session = session
        self.pairs = world.full_pairs()
        self.rigs = world.rigs()

    def pick(self, seq):
        seq = list(seq)
        return self.rng.choice(seq) if seq else None

    def vec(self, s):
        return [round(self.rng.uniform(-s, s), 4) for _ in range(3)]

    def quat(self, max_angle):
        axis = Vector(self.vec(1.0))
        if axis.length < 1e-3:
            axis = Vector((0.0, 0.0, 1.0))
        q = Quaternion(axis.normalized(), self.rng.uniform(-max_angle, max_angle))
        return [round(x, 5) for x in q]

    def editable_pairs(self):
        return {k: v for k, v in self.pairs.items() if world.mesh_editable(v[0]) and world.mesh_editable(v[1])}

    def pairs_of_rig(self, rid):
        return {k: v for k, v in self.pairs.items() if world.rig_of(v[0]) == rid}


def both(pid):
    s, t = world.pair(pid)
    if s is None or t is None:
        raise NotApplicable("pair %s is gone" % pid)
    return s, t


def both_editable(pid):
    s, t = both(pid)
    if not (world.mesh_editable(s) and world.mesh_editable(t)):
        raise NotApplicable("pair %s is linked" % pid)
    return s, t


def rig_obj(rid, editable=False):
    r = world.rig(rid)
    if r is None:
        raise NotApplicable("rig %s is gone" % rid)
    if editable and (r.data is None or r.data.library is not None):
        raise NotApplicable("rig %s is linked" % rid)
    return r


def method_of(twin):
    m = world.armature_modifier(twin)
    return 'DQS' if m is not None and m.use_deform_preserve_volume else 'LBS'


def skinlab():
    sk = world.addon()
    if sk is None:
        raise NotApplicable("the add-on is disabled")
    return sk


def call(out, pid, fn, *args, **kw):
    """Call the add-on; a SkinlabError is a refusal (recorded), anything else a bug."""
    sk = skinlab()
    try:
        return fn(*args, **kw)
    except sk.SkinlabError as ex:
        out.refusals.append((pid, str(ex)))
        return None
    except Exception:
        import traceback
        raise AddonException(traceback.format_exc())


def run_operator(fn, obj, out, pid):
    """An add-on operator on obj (active and selected). An ERROR report (bpy.ops raises it as RuntimeError) is a
    refusal, recorded with its text; a Python traceback inside the operator is a bug."""
    try:
        with world.override(obj):
            return fn()
    except RuntimeError as ex:
        text = str(ex)
        if "poll()" in text:
            raise NotApplicable(text)
        if "Traceback" in text:
            raise AddonException("operator %s raised:\n%s" % (fn.idname_py() if hasattr(fn, "idname_py") else fn,
                                                               text))
        out.refusals.append((pid, text.replace("Error: ", "", 1).strip()))
        return {'CANCELLED'}


# ---------------------------------------------------------------------------------------------- Skinlab itself

@op("skin_add", 6)
class SkinAdd:
    def gen(self, g):
        pid = g.pick(k for k, (s, t) in g.pairs.items()
                     if not world.skinlab_active(s) and world.armature_modifier(s) is not None)
        if pid is None:
            return None
        return {"pair": pid, "via": g.rng.choice(("api", "api", "operator"))}

    def run(self, p, out):
        s, t = both(p["pair"])
        sk = skinlab()
        if world.skinlab_active(s):
            raise NotApplicable("already on")
        method = method_of(t)
        if p["via"] == "api":
            call(out, p["pair"], sk.add, s, method=method)
        else:
            s.skinlab.method = method
            run_operator(bpy.ops.skinlab.add, s, out, p["pair"])


@op("skin_remove", 3)
class SkinRemove:
    def gen(self, g):
        pid = g.pick(k for k, (s, t) in g.pairs.items() if world.skinlab_active(s))
        return None if pid is None else {"pair": pid, "via": g.rng.choice(("api", "operator"))}

    def run(self, p, out):
        s, t = both(p["pair"])
        sk = skinlab()
        if not world.skinlab_active(s):
            raise NotApplicable("not on")
        if p["via"] == "api":
            call(out, p["pair"], sk.remove, s)
        else:
            run_operator(bpy.ops.skinlab.remove, s, out, p["pair"])


@op("skin_rebind", 2)
class SkinRebind:
    def gen(self, g):
        pid = g.pick(k for k, (s, t) in g.pairs.items() if world.skinlab_active(s))
        return None if pid is None else {"pair": pid}

    def run(self, p, out):
        s, t = both(p["pair"])
        skinlab()
        if not world.skinlab_active(s):
            raise NotApplicable("not on")
        run_operator(bpy.ops.skinlab.rebind, s, out, p["pair"])


@op("method_switch", 4)
class MethodSwitch:
    """LBS <-> DQS: Skinlab's method on the skin side (and its stood-in Armature modifier's Preserve Volume, so
    that Remove gives back the same); Preserve Volume on the twin."""

    def gen(self, g):
        pid = g.pick(k for k, (s, t) in g.pairs.items() if world.armature_modifier(t) is not None)
        if pid is None:
            return None
        return {"pair": pid, "method": 'LBS' if method_of(g.pairs[pid][1]) == 'DQS' else 'DQS'}

    def run(self, p, out):
        s, t = both(p["pair"])
        tm, sm = world.armature_modifier(t), world.armature_modifier(s)
        if tm is None:
            raise NotApplicable("no Armature modifier")
        dqs = p["method"] == 'DQS'
        if world.addon() is not None:
            s.skinlab.method = p["method"]
        if sm is not None:
            sm.use_deform_preserve_volume = dqs
        tm.use_deform_preserve_volume = dqs


@op("skinning_toggle", 1.5)
class SkinningToggle:
    """The eye icon of the skinning: Skinlab's modifier on the skin side (Blender's when Skinlab is off), the
    Armature modifier on the twin."""

    def gen(self, g):
        pid = g.pick(k for k, (s, t) in g.pairs.items() if world.armature_modifier(t) is not None)
        if pid is None:
            return None
        return {"pair": pid, "show": not world.armature_modifier(g.pairs[pid][1]).show_viewport}

    def run(self, p, out):
        s, t = both(p["pair"])
        tm = world.armature_modifier(t)
        sm = world.skinlab_modifier(s) if world.skinlab_active(s) else world.armature_modifier(s)
        if tm is None or sm is None:
            raise NotApplicable("no skinning modifier")
        sm.show_viewport = p["show"]
        tm.show_viewport = p["show"]


@op("preference_detach", 0.5)
class PreferenceDetach:
    def gen(self, g):
        prefs = world.preferences()
        if prefs is None or not hasattr(prefs, "detach_armature"):
            return None
        return {"detach": not prefs.detach_armature}

    def run(self, p, out):
        prefs = world.preferences()
        if prefs is None or not hasattr(prefs, "detach_armature"):
            raise NotApplicable("no such preference")
        prefs.detach_armature = p["detach"]


# --------------------------------------------------------------------------------------------- pose and time

def _max_angle():
    # Rotations more than 180 degrees apart at one vertex make DQS depend on the sign rule; Blender's own rule
    # (running sum in weight-entry order) is claimed as "dqs_blender_sign". Without it stay well inside.
    return 2.6 if "dqs_blender_sign" in world.claims() else 0.8


@op("pose_edit", 14)
class PoseEdit:
    def gen(self, g):
        rid = g.pick(g.rigs)
        if rid is None:
            return None
        r = g.rigs[rid]
        bone = g.pick(pb.name for pb in r.pose.bones)
        if bone is None:
            return None
        p = {"rig": rid, "bone": bone, "rot": g.quat(_max_angle())}
        if g.rng.random() < 0.3:
            p["loc"] = g.vec(0.2)
        # Scaled bones: Blender 4.3+ and Skinlab split a scaled bone alike for DQS; 3.4 does it otherwise by design.
        if world.VERSION >= (4, 3, 0) and g.rng.random() < 0.15:
            if g.rng.random() < 0.5:
                s = round(g.rng.uniform(0.8, 1.25), 4)
                p["scale"] = [s, s, s]
            else:
                p["scale"] = [round(g.rng.uniform(0.8, 1.25), 4) for _ in range(3)]
        return p

    def run(self, p, out):
        r = rig_obj(p["rig"])
        pb = r.pose.bones.get(p["bone"])
        if pb is None:
            raise NotApplicable("no bone %s" % p["bone"])
        pb.rotation_mode = 'QUATERNION'
        pb.rotation_quaternion = p["rot"]
        if "loc" in p:
            pb.location = p["loc"]
        if "scale" in p:
            pb.scale = p["scale"]


@op("keyframe", 4)
class Keyframe:
    def gen(self, g):
        rid = g.pick(g.rigs)
        if rid is None:
            return None
        bone = g.pick(pb.name for pb in g.rigs[rid].pose.bones)
        if bone is None:
            return None
        return {"rig": rid, "bone": bone, "frame": g.rng.randint(1, 30), "rot": g.quat(_max_angle())}

    def run(self, p, out):
        r = rig_obj(p["rig"])
        pb = r.pose.bones.get(p["bone"])
        if pb is None:
            raise NotApplicable("no bone %s" % p["bone"])
        pb.rotation_mode = 'QUATERNION'
        pb.rotation_quaternion = p["rot"]
        pb.keyframe_insert("rotation_quaternion", frame=p["frame"])


@op("frame_change", 8)
class FrameChange:
    def gen(self, g):
        return {"frame": g.rng.randint(1, 30)}

    def run(self, p, out):
        bpy.context.scene.frame_set(p["frame"])


@op("scrub", 3)
class Scrub:
    def gen(self, g):
        f = g.rng.randint(1, 25)
        return {"frames": [f + i for i in range(g.rng.randint(2, 6))]}

    def run(self, p, out):
        for f in p["frames"]:
            bpy.context.scene.frame_set(f)


# ---------------------------------------------------------------------------------------------------- bones

@op("bone_rename", 3)
class BoneRename:
    def gen(self, g):
        rid = g.pick(k for k, r in g.rigs.items() if r.data.library is None)
        if rid is None:
            return None
        r = g.rigs[rid]
        bone = g.pick(b.name for b in r.data.bones)
        if bone is None:
            return None
        taken = {b.name for b in r.data.bones}
        cands = ["%s.R" % bone, "Renamed%d" % g.rng.randint(0, 99), "Stray"]
        new = g.pick(c for c in cands if c not in taken)
        return None if new is None else {"rig": rid, "bone": bone, "to": new}

    def run(self, p, out):
        r = rig_obj(p["rig"], editable=True)
        b = r.data.bones.get(p["bone"])
        if b is None or p["to"] in r.data.bones:
            raise NotApplicable("no bone %s, or %s taken" % (p["bone"], p["to"]))
        b.name = p["to"]


@op("bone_delete", 1.5)
class BoneDelete:
    def gen(self, g):
        rid = g.pick(k for k, r in g.rigs.items() if r.data.library is None and len(r.data.bones) > 1)
        if rid is None:
            return None
        return {"rig": rid, "bone": g.pick(b.name for b in g.rigs[rid].data.bones)}

    def run(self, p, out):
        r = rig_obj(p["rig"], editable=True)
        if p["bone"] not in r.data.bones:
            raise NotApplicable("no bone %s" % p["bone"])
        world.mode_set(r, 'EDIT')
        try:
            eb = r.data.edit_bones.get(p["bone"])
            r.data.edit_bones.remove(eb)
        finally:
            world.mode_set(r, 'OBJECT')


@op("bone_add", 1.5)
class BoneAdd:
    """A new deform bone under an existing one, and a vertex group of its name with weights on each pair of the
    rig (the same on both sides)."""

    def gen(self, g):
        rid = g.pick(k for k, r in g.rigs.items() if r.data.library is None and len(r.data.bones))
        if rid is None:
            return None
        r = g.rigs[rid]
        parent = g.pick(b.name for b in r.data.bones)
        name = "New%d" % g.rng.randint(0, 999)
        if name in r.data.bones:
            return None
        weights = {}
        for pid, (s, t) in g.pairs_of_rig(rid).items():
            if not world.mesh_editable(s):
                continue
            n = len(s.data.vertices)
            if n:
                idx = sorted(g.rng.sample(range(n), min(n, g.rng.randint(5, 40))))
                weights[str(pid)] = [[i, round(g.rng.uniform(0.1, 1.0), 4)] for i in idx]
        return {"rig": rid, "bone": name, "parent": parent, "offset": g.vec(0.4), "length": round(
            g.rng.uniform(0.3, 0.8), 3), "weights": weights}

    def run(self, p, out):
        r = rig_obj(p["rig"], editable=True)
        if p["bone"] in r.data.bones:
            raise NotApplicable("bone %s exists" % p["bone"])
        world.mode_set(r, 'EDIT')
        try:
            parent = r.data.edit_bones.get(p["parent"])
            eb = r.data.edit_bones.new(p["bone"])
            base = Vector(parent.tail) if parent is not None else Vector((0.0, 0.0, 0.0))
            eb.head = base + Vector(p["offset"])
            eb.tail = eb.head + Vector((0.0, 0.0, p["length"]))
            eb.parent = parent
        finally:
            world.mode_set(r, 'OBJECT')
        pb = r.pose.bones.get(p["bone"])
        if pb is not None:
            pb.rotation_mode = 'QUATERNION'
        for key, entries in p["weights"].items():
            sides = world.pair(int(key))
            if None in sides or not all(world.mesh_editable(o) for o in sides):
                continue
            for o in sides:
                vg = o.vertex_groups.new(name=p["bone"])
                n = len(o.data.vertices)
                for i, w in entries:
                    if i < n:
                        vg.add([i], w, 'REPLACE')


# ------------------------------------------------------------------------------------- vertex groups and weights

def _group(pid, index):
    s, t = both_editable(pid)
    if index >= len(s.vertex_groups) or index >= len(t.vertex_groups):
        raise NotApplicable("no group %d" % index)
    return s, t


@op("vgroup_rename", 2)
class VGroupRename:
    def gen(self, g):
        pid = g.pick(k for k, (s, t) in g.editable_pairs().items() if len(s.vertex_groups))
        if pid is None:
            return None
        s = g.pairs[pid][0]
        index = g.rng.randrange(len(s.vertex_groups))
        r = world.rig(world.rig_of(s))
        bones = [b.name for b in r.data.bones] if r is not None else []
        new = g.pick(bones + ["Group%d" % g.rng.randint(0, 99)])
        return {"pair": pid, "group": index, "to": new}

    def run(self, p, out):
        s, t = _group(p["pair"], p["group"])
        for o in (s, t):
            o.vertex_groups[p["group"]].name = p["to"]


@op("vgroup_remove", 1.5)
class VGroupRemove:
    def gen(self, g):
        pid = g.pick(k for k, (s, t) in g.editable_pairs().items() if len(s.vertex_groups))
        if pid is None:
            return None
        return {"pair": pid, "group": g.rng.randrange(len(g.pairs[pid][0].vertex_groups))}

    def run(self, p, out):
        s, t = _group(p["pair"], p["group"])
        for o in (s, t):
            o.vertex_groups.remove(o.vertex_groups[p["group"]])


@op("weight_edit", 4)
class WeightEdit:
    """Weights set or removed from a script in Object Mode, or in Weight Paint Mode (a round trip, as a brush
    stroke would leave it)."""

    def gen(self, g):
        pid = g.pick(k for k, (s, t) in g.editable_pairs().items() if len(s.vertex_groups) and len(s.data.vertices))
        if pid is None:
            return None
        s = g.pairs[pid][0]
        n = len(s.data.vertices)
        entries = [[i, round(g.rng.uniform(0.0, 1.0), 4) if g.rng.random() < 0.8 else -1]
                   for i in sorted(g.rng.sample(range(n), min(n, g.rng.randint(1, 20))))]
        return {"pair": pid, "group": g.rng.randrange(len(s.vertex_groups)), "weights": entries,
                "mode": g.rng.choice(("OBJECT", "WEIGHT_PAINT", "WEIGHT_PAINT"))}

    def run(self, p, out):
        s, t = _group(p["pair"], p["group"])
        for o in (s, t):
            if p["mode"] != 'OBJECT':
                world.mode_set(o, p["mode"])
            try:
                vg = o.vertex_groups[p["group"]]
                n = len(o.data.vertices)
                for i, w in p["weights"]:
                    if i >= n:
                        continue
                    if w < 0:
                        vg.remove([i])
                    else:
                        vg.add([i], w, 'REPLACE')
                if p["mode"] != 'OBJECT':
                    o.data.update()  # what a brush stroke leaves: the mesh tagged
                    world.update()
            finally:
                if p["mode"] != 'OBJECT':
                    world.mode_set(o, 'OBJECT')


# ----------------------------------------------------------------------------------- mesh edits and shape keys

@op("edit_mesh", 4)
class EditMesh:
    """An Edit Mode round trip on both meshes: move, subdivide (new vertices with interpolated weights), add a
    loose vertex, or delete vertices."""

    def gen(self, g):
        pid = g.pick(k for k, (s, t) in g.editable_pairs().items() if len(s.data.vertices) > 8)
        if pid is None:
            return None
        me = g.pairs[pid][0].data
        n, ne = len(me.vertices), len(me.edges)
        action = g.rng.choice(("move", "move", "subdivide", "add", "delete"))
        p = {"pair": pid, "action": action}
        if action == "move":
            p["verts"] = sorted(g.rng.sample(range(n), min(n, g.rng.randint(1, 12))))
            p["d"] = g.vec(0.15)
        elif action == "subdivide":
            if not ne:
                return None
            p["edges"] = sorted(g.rng.sample(range(ne), min(ne, g.rng.randint(1, 4))))
        elif action == "add":
            p["co"] = g.vec(1.0)
        else:
            p["verts"] = sorted(g.rng.sample(range(n), min(n - 4, g.rng.randint(1, 6))))
        return p

    def run(self, p, out):
        s, t = both_editable(p["pair"])
        for o in (s, t):
            n, ne = len(o.data.vertices), len(o.data.edges)
            if any(i >= n for i in p.get("verts", ())) or any(i >= ne for i in p.get("edges", ())):
                raise NotApplicable("index out of range")
        for o in (s, t):
            world.mode_set(o, 'EDIT')
            try:
                bm = bmesh.from_edit_mesh(o.data)
                bm.verts.ensure_lookup_table()
                bm.edges.ensure_lookup_table()
                a = p["action"]
                if a == "move":
                    d = Vector(p["d"])
                    for i in p["verts"]:
                        bm.verts[i].co += d
                elif a == "subdivide":
                    bmesh.ops.subdivide_edges(bm, edges=[bm.edges[i] for i in p["edges"]], cuts=1,
                                              use_grid_fill=False)
                elif a == "add":
                    bm.verts.new(p["co"])
                else:
                    bmesh.ops.delete(bm, geom=[bm.verts[i] for i in p["verts"]], context='VERTS')
                bmesh.update_edit_mesh(o.data)
            finally:
                world.mode_set(o, 'OBJECT')


@op("rest_edit", 2)
class RestEdit:
    """Rest coordinates changed from a script: vertex by vertex or with foreach_set, in Object or Sculpt Mode."""

    def gen(self, g):
        pid = g.pick(k for k, (s, t) in g.editable_pairs().items() if len(s.data.vertices))
        if pid is None:
            return None
        n = len(g.pairs[pid][0].data.vertices)
        return {"pair": pid, "moves": [[i] + g.vec(0.1) for i in sorted(g.rng.sample(range(n), min(n, g.rng.randint(
            1, 15))))], "via": g.rng.choice(("co", "foreach")), "mode": g.rng.choice(("OBJECT", "OBJECT", "SCULPT"))}

    def run(self, p, out):
        s, t = both_editable(p["pair"])
        from array import array
        for o in (s, t):
            me = o.data
            n = len(me.vertices)
            if p["mode"] != 'OBJECT':
                world.mode_set(o, p["mode"])
            try:
                if p["via"] == "co":
                    for i, dx, dy, dz in p["moves"]:
                        if i < n:
                            c = me.vertices[i].co
                            me.vertices[i].co = (c[0] + dx, c[1] + dy, c[2] + dz)
                else:
                    buf = array('f', bytes(12 * n))
                    me.vertices.foreach_get("co", buf)
                    for i, dx, dy, dz in p["moves"]:
                        if i < n:
                            buf[3 * i] += dx
                            buf[3 * i + 1] += dy
                            buf[3 * i + 2] += dz
                    me.vertices.foreach_set("co", buf)
                    me.update()
            finally:
                if p["mode"] != 'OBJECT':
                    world.mode_set(o, 'OBJECT')


def _keys(o):
    k = o.data.shape_keys
    return k.key_blocks if k is not None else []


@op("shapekey_add", 2)
class ShapeKeyAdd:
    def gen(self, g):
        pid = g.pick(k for k, (s, t) in g.editable_pairs().items() if len(s.data.vertices))
        if pid is None:
            return None
        n = len(g.pairs[pid][0].data.vertices)
        return {"pair": pid, "name": "Key%d" % g.rng.randint(10, 99), "value": round(g.rng.uniform(0.2, 1.0), 4),
                "moves": [[i] + g.vec(0.1) for i in sorted(g.rng.sample(range(n), min(n, g.rng.randint(1, 30))))]}

    def run(self, p, out):
        s, t = both_editable(p["pair"])
        for o in (s, t):
            if not len(_keys(o)):
                o.shape_key_add(name="Basis", from_mix=False)
            kb = o.shape_key_add(name=p["name"], from_mix=False)
            n = len(kb.data)
            for i, dx, dy, dz in p["moves"]:
                if i < n:
                    c = kb.data[i].co
                    kb.data[i].co = (c[0] + dx, c[1] + dy, c[2] + dz)
            kb.value = p["value"]


@op("shapekey_edit", 2)
class ShapeKeyEdit:
    def gen(self, g):
        pid = g.pick(k for k, (s, t) in g.editable_pairs().items() if len(_keys(s)))
        if pid is None:
            return None
        keys = _keys(g.pairs[pid][0])
        n = len(keys[0].data)
        if not n:
            return None
        return {"pair": pid, "key": g.rng.randrange(len(keys)),
                "moves": [[i] + g.vec(0.1) for i in sorted(g.rng.sample(range(n), min(n, g.rng.randint(1, 20))))]}

    def run(self, p, out):
        s, t = both_editable(p["pair"])
        if p["key"] >= len(_keys(s)) or p["key"] >= len(_keys(t)):
            raise NotApplicable("no key %d" % p["key"])
        for o in (s, t):
            kb = _keys(o)[p["key"]]
            n = len(kb.data)
            for i, dx, dy, dz in p["moves"]:
                if i < n:
                    c = kb.data[i].co
                    kb.data[i].co = (c[0] + dx, c[1] + dy, c[2] + dz)
            o.data.update()


@op("shapekey_value", 3)
class ShapeKeyValue:
    def gen(self, g):
        pid = g.pick(k for k, (s, t) in g.editable_pairs().items() if len(_keys(s)) > 1)
        if pid is None:
            return None
        keys = _keys(g.pairs[pid][0])
        p = {"pair": pid, "key": g.rng.randrange(1, len(keys)), "value": round(g.rng.uniform(0.0, 1.0), 4)}
        u = g.rng.random()
        if u < 0.15:
            p["mute"] = g.rng.random() < 0.5
        elif u < 0.3:
            p["frame"] = g.rng.randint(1, 30)  # keyframe the value there
        return p

    def run(self, p, out):
        s, t = both_editable(p["pair"])
        if p["key"] >= len(_keys(s)) or p["key"] >= len(_keys(t)):
            raise NotApplicable("no key %d" % p["key"])
        for o in (s, t):
            kb = _keys(o)[p["key"]]
            kb.value = p["value"]
            if "mute" in p:
                kb.mute = p["mute"]
            if "frame" in p:
                kb.keyframe_insert("value", frame=p["frame"])


# ---------------------------------------------------------------------------------------------------- modifiers

ADD_BEFORE = ("DISPLACE", "SIMPLE_DEFORM", "SMOOTH", "CAST", "WAVE", "SUBSURF", "VERTEX_WEIGHT_EDIT", "UV_WARP")
ADD_AFTER = ("SUBSURF", "DISPLACE", "SMOOTH", "TRIANGULATE", "CAST")


@op("modifier_add", 2.5)
class ModifierAdd:
    def gen(self, g):
        pid = g.pick(k for k, (s, t) in g.pairs.items() if s.library is None)
        if pid is None:
            return None
        s = g.pairs[pid][0]
        where = "first" if g.rng.random() < 0.5 and not world.is_override(s) else "last"
        kind = g.pick(ADD_BEFORE if where == "first" else ADD_AFTER)
        name = "Mod%d" % g.rng.randint(0, 999)
        if name in s.modifiers:
            return None
        return {"pair": pid, "type": kind, "where": where, "name": name, "u": round(g.rng.random(), 4)}

    def run(self, p, out):
        s, t = both(p["pair"])
        if p["name"] in s.modifiers or p["name"] in t.modifiers:
            raise NotApplicable("name taken")
        if p["where"] == "first" and (world.is_override(s) or world.is_override(t)):
            raise NotApplicable("an override's own modifiers stay first")
        for o in (s, t):
            scenes.add_modifier(o, p["type"], p["name"], p["u"])
            if p["where"] == "first":
                world.move_modifier(o, p["name"], 0)


def _physical_order(s, logical):
    """The skin side's modifier order for a logical (twin) order: Skinlab's modifier stays right after the
    modifier it follows now (the Armature modifier it stands in for), or first."""
    sk = world.skinlab_modifier(s)
    if sk is None:
        return list(logical)
    names = [m.name for m in s.modifiers]
    i = names.index(sk.name)
    anchor = names[i - 1] if i > 0 else None
    out = list(logical)
    out.insert(out.index(anchor) + 1 if anchor in out else 0, sk.name)
    return out


@op("modifier_move", 2)
class ModifierMove:
    def gen(self, g):
        pid = g.pick(k for k, (s, t) in g.pairs.items()
                     if len(t.modifiers) > 1 and not world.is_override(s) and s.library is None)
        if pid is None:
            return None
        names = [m.name for m in g.pairs[pid][1].modifiers]
        return {"pair": pid, "name": g.pick(names), "by": g.rng.choice((-1, 1))}

    def run(self, p, out):
        s, t = both(p["pair"])
        if world.is_override(s) or world.is_override(t):
            raise NotApplicable("override")
        logical = [m.name for m in t.modifiers]
        if p["name"] not in logical or world.logical_stack(s) != logical:
            raise NotApplicable("stacks differ or no such modifier")
        i = logical.index(p["name"])
        j = i + p["by"]
        if not 0 <= j < len(logical):
            raise NotApplicable("at the end already")
        logical.insert(j, logical.pop(i))
        world.order_modifiers(s, _physical_order(s, logical))
        world.order_modifiers(t, logical)


@op("modifier_rename", 1.5)
class ModifierRename:
    def gen(self, g):
        pid = g.pick(k for k, (s, t) in g.pairs.items() if len(t.modifiers) and s.library is None)
        if pid is None:
            return None
        names = [m.name for m in g.pairs[pid][1].modifiers]
        # The Armature modifier most often: Skinlab keeps its name to give it back.
        old = "Armature" if "Armature" in names and g.rng.random() < 0.6 else g.pick(names)
        return {"pair": pid, "name": old, "to": "%s.%d" % (old.split(".")[0], g.rng.randint(0, 99))}

    def run(self, p, out):
        s, t = both(p["pair"])
        for o in (s, t):
            if p["name"] not in o.modifiers or p["to"] in o.modifiers:
                raise NotApplicable("no such modifier, or name taken")
            if o.modifiers[p["name"]].is_property_readonly("name"):
                # A library override's modifier that comes from its library: the UI does not let a user rename
                # it, and a script that does leaves a file Blender opens with the modifier twice (the twin's
                # Armature modifier too; checked on 3.4.1, 4.3.2, 5.2.2).
                raise NotApplicable("the name of a modifier from the library is read-only in an override")
        for o in (s, t):
            o.modifiers[p["name"]].name = p["to"]


@op("modifier_apply", 1.5)
class ModifierApply:
    """Apply a modifier on both sides; applying the twin's Armature modifier is applying the skinning, which on
    the skin side is Skinlab's modifier while Skinlab is on."""

    def gen(self, g):
        pid = g.pick(k for k, (s, t) in g.editable_pairs().items() if len(t.modifiers))
        if pid is None:
            return None
        t = g.pairs[pid][1]
        arm = world.armature_modifier(t)
        names = [m.name for m in t.modifiers]
        if arm is not None and g.rng.random() < 0.5:
            name = arm.name
        else:
            name = g.pick(names)
        return {"pair": pid, "name": name}

    def run(self, p, out):
        s, t = both_editable(p["pair"])
        tm = t.modifiers.get(p["name"])
        if tm is None or world.logical_stack(s) != [m.name for m in t.modifiers]:
            raise NotApplicable("no such modifier, or the stacks differ")
        skinning = tm.type == 'ARMATURE' and tm == world.armature_modifier(t)
        if skinning and [m.name for m in t.modifiers].index(tm.name) != 0:
            raise NotApplicable("apply the skinning only when it comes first (Blender then applies it alone)")
        if not tm.show_viewport:
            raise NotApplicable("disabled modifier")
        name = p["name"]
        method = method_of(t)
        if skinning and world.skinlab_active(s):
            st = skinlab().status(s)
            if st.get("error"):
                # Skinlab reports an error and shows its last good pose: applying it bakes what was shown, which
                # the twin cannot be held to.
                raise NotApplicable("Skinlab reports an error")
            name = world.skinlab_modifier(s).name
        try:
            world.apply_modifier(s, name)
        except RuntimeError as ex:
            out.notes.append("Blender refused to apply %s on the skin side: %s" % (name, ex))
            # Loud, not silent: the user saw the error. The twin stays as it is too.
            raise NotApplicable("apply refused on the skin side")
        try:
            world.apply_modifier(t, p["name"])
        except RuntimeError as ex:
            out.notes.append("apply refused on the twin only: %s" % ex)
            raise
        if skinning and name != p["name"]:
            _common_rest(s, t, method, out)


def _common_rest(s, t, method, out):
    """After the skinning was applied on both sides (Skinlab's result on the skin side, Blender's on the twin):
    where the two new rests agree within the method's tolerance, the skin side takes the twin's exactly, so that
    their float difference (1e-7 of the mesh, say) is not grown by later steps into a false divergence (a Displace
    along the normals after a second Armature modifier grew 2e-7 to 3e-5 of the diagonal). Where they do not agree
    the check reports it (the rest check), as before."""
    rs, _ = check.rest(s)
    rt, _ = check.rest(t)
    if len(rs) != len(rt):
        return
    d, _ = check.max_distance(rs, rt)
    if 0.0 < d <= check.TOL[method] * max(check.diagonal(rt), 1e-6):
        s.data.vertices.foreach_set("co", rt)
        s.data.update()
        out.notes.append("the applied skinning agrees within %.3g: the skin side takes the twin's rest" % d)


@op("armature_option", 1.5)
class ArmatureOption:
    """The Armature modifier's own options, the same on both sides (on the skin side the modifier Skinlab stands
    in for): vertex-group mask and Invert, Multi Modifier, Bone Envelopes, vertex groups off; or all back off."""

    def gen(self, g):
        pid = g.pick(k for k, (s, t) in g.pairs.items() if world.armature_modifier(t) is not None)
        if pid is None:
            return None
        s = g.pairs[pid][0]
        opt = g.rng.choice(("mask", "mask", "multi", "envelopes", "no_groups", "reset", "reset"))
        p = {"pair": pid, "option": opt}
        if opt == "mask":
            p["group"] = g.pick(vg.name for vg in s.vertex_groups) or ""
            p["invert"] = g.rng.random() < 0.5
        return p

    def run(self, p, out):
        s, t = both(p["pair"])
        mods = [world.armature_modifier(o) for o in (s, t)]
        if None in mods:
            raise NotApplicable("no Armature modifier")
        for m in mods:
            o = p["option"]
            if o == "mask":
                m.vertex_group = p["group"]
                m.invert_vertex_group = p["invert"]
            elif o == "multi":
                m.use_multi_modifier = True
            elif o == "envelopes":
                m.use_bone_envelopes = True
            elif o == "no_groups":
                m.use_vertex_groups = False
            else:
                m.vertex_group = ""
                m.invert_vertex_group = False
                m.use_multi_modifier = False
                m.use_bone_envelopes = False
                m.use_vertex_groups = True


@op("armature_modifier_add", 1)
class ArmatureModifierAdd:
    """Skin a pair again after its skinning was applied: a new Armature modifier to its rig, first."""

    def gen(self, g):
        pid = g.pick(k for k, (s, t) in g.pairs.items()
                     if world.armature_modifier(t) is None and world.rig(world.rig_of(s)) is not None
                     and not world.is_override(s))
        if pid is None:
            return None
        return {"pair": pid, "dqs": g.rng.random() < 0.5}

    def run(self, p, out):
        s, t = both(p["pair"])
        r = world.rig(world.rig_of(s))
        if r is None or world.armature_modifier(t) is not None or world.armature_modifier(s) is not None:
            raise NotApplicable("no rig, or already skinned")
        if world.is_override(s) or world.is_override(t):
            raise NotApplicable("override")
        for o in (s, t):
            m = o.modifiers.new("Armature", 'ARMATURE')
            m.object = r
            m.use_deform_preserve_volume = p["dqs"]
            world.move_modifier(o, m.name, 0)


# ----------------------------------------------------------------------------------- objects, parents, copies

@op("object_transform", 4)
class ObjectTransform:
    def gen(self, g):
        if g.rng.random() < 0.4:
            target = g.pick(g.rigs)
            kind = "rig"
        else:
            target = g.pick(g.pairs)
            kind = "pair"
        if target is None:
            return None
        p = {kind: target, "loc": g.vec(1.5), "rot": g.vec(0.6)}
        u = g.rng.random()
        if u < 0.5:
            s = round(g.rng.uniform(0.6, 1.6), 4)
            p["scale"] = [s, s, s]
        elif u < 0.65:
            p["scale"] = [round(g.rng.uniform(0.6, 1.6), 4) for _ in range(3)]
        return p

    def run(self, p, out):
        if "rig" in p:
            objs = [rig_obj(p["rig"])]
            objs[0].location = Vector(p["loc"]) + Vector((4.0 * p["rig"], 0.0, 0.0))
        else:
            objs = list(both(p["pair"]))
            for o in objs:
                o.location = p["loc"]
        for o in objs:
            o.rotation_mode = 'XYZ'
            o.rotation_euler = p["rot"]
            if "scale" in p:
                o.scale = p["scale"]


@op("parent_change", 2)
class ParentChange:
    def gen(self, g):
        pid = g.pick(g.pairs)
        if pid is None:
            return None
        return {"pair": pid, "to": g.rng.choice(("rig", "rig", "clear", "clear", "rig_armature"))}

    def run(self, p, out):
        s, t = both(p["pair"])
        r = world.rig(world.rig_of(s))
        if p["to"] != "clear" and r is None:
            raise NotApplicable("no rig")
        for o in (s, t):
            mw = o.matrix_world.copy()
            if p["to"] == "clear":
                o.parent = None
            else:
                o.parent = r
                o.parent_type = 'ARMATURE' if p["to"] == "rig_armature" else 'OBJECT'
                o.matrix_parent_inverse = r.matrix_world.inverted()
            o.matrix_world = mw


@op("duplicate", 1.5)
class Duplicate:
    def gen(self, g):
        if len(g.pairs) >= 10:
            return None
        pid = g.pick(k for k, (s, t) in g.pairs.items() if s.library is None)
        if pid is None:
            return None
        new = max(world.pairs()) + 1
        return {"pair": pid, "linked": g.rng.random() < 0.4, "new": new}

    def run(self, p, out):
        s, t = both(p["pair"])
        if p["new"] in world.pairs():
            raise NotApplicable("pair id taken")
        for o in (s, t):
            before = set(bpy.data.objects)
            with world.override(o):
                bpy.ops.object.duplicate(linked=p["linked"])
            # The copy of o carries o's properties (Skinlab may copy helper objects of its own along with it).
            made = [x for x in bpy.data.objects if x not in before and x.get("soak_pair") == p["pair"]
                    and x.get("soak_side") == o.get("soak_side")]
            if len(made) != 1:
                raise RuntimeError("duplicate made %d copies of %s" % (len(made), o.name))
            made[0]["soak_pair"] = p["new"]


@op("delete", 1)
class Delete:
    def gen(self, g):
        if len(g.pairs) <= 2:
            return None
        return {"pair": g.pick(g.pairs)}

    def run(self, p, out):
        s, t = both(p["pair"])
        for o in (s, t):
            with world.override(o):
                bpy.ops.object.delete()


@op("undo", 3, pushes_undo=False)
class Undo:
    def gen(self, g):
        return {"redo": g.rng.random() < 0.25}

    def run(self, p, out):
        try:
            bpy.ops.ed.undo()
        except RuntimeError as ex:
            raise NotApplicable("nothing to undo: %s" % ex)
        if p["redo"]:
            try:
                bpy.ops.ed.redo()
            except RuntimeError:
                pass


@op("mode_roundtrip", 1)
class ModeRoundtrip:
    def gen(self, g):
        pid = g.pick(g.editable_pairs())
        if pid is None:
            return None
        return {"pair": pid, "mode": g.rng.choice(("EDIT", "SCULPT", "WEIGHT_PAINT", "VERTEX_PAINT"))}

    def run(self, p, out):
        s, t = both_editable(p["pair"])
        for o in (s, t):
            world.mode_set(o, p["mode"])
            world.update()
            world.mode_set(o, 'OBJECT')


# ------------------------------------------------------------------------------------------ files and add-on

@op("save_reload", 1)
class SaveReload:
    def gen(self, g):
        return {}

    def run(self, p, out):
        path = os.path.join(world_tmp(), "session.blend")
        bpy.ops.wm.save_as_mainfile(filepath=path, check_existing=False)
        bpy.ops.wm.open_mainfile(filepath=path)


@op("addon_toggle", 1)
class AddonToggle:
    """Disable the add-on (maybe posing the rig meanwhile) and enable it again."""

    def gen(self, g):
        if world.addon() is None:
            return None
        p = {}
        rid = g.pick(g.rigs)
        if rid is not None and g.rng.random() < 0.5:
            bone = g.pick(pb.name for pb in g.rigs[rid].pose.bones)
            if bone is not None:
                p = {"rig": rid, "bone": bone, "rot": g.quat(_max_angle())}
        return p

    def run(self, p, out):
        world.disable_addon()
        try:
            world.update()
            if p:
                r = world.rig(p["rig"])
                pb = r.pose.bones.get(p["bone"]) if r is not None else None
                if pb is not None:
                    pb.rotation_mode = 'QUATERNION'
                    pb.rotation_quaternion = p["rot"]
                    world.update()
        finally:
            world.enable_addon()


@op("link_override", 0.5)
class LinkOverride:
    """Save a character to a library file, and bring it back linked, with a library override (made editable),
    the way a shot uses a character."""

    def gen(self, g):
        rid = g.pick(k for k in g.rigs if _character(k) is not None)
        if rid is None:
            return None
        return {"rig": rid, "file": "char%d_%d.blend" % (rid, g.rng.randint(0, 9999))}

    def run(self, p, out):
        coll = _character(p["rig"])
        if coll is None:
            raise NotApplicable("character not local")
        path = os.path.join(world_tmp(), p["file"])
        name = coll.name
        bpy.data.libraries.write(path, {coll}, fake_user=True)
        for o in list(coll.objects):
            bpy.data.objects.remove(o)
        bpy.data.collections.remove(coll)
        bpy.data.orphans_purge(do_recursive=True)
        with bpy.data.libraries.load(path, link=True) as (src, dst):
            dst.collections = [name]
        linked = dst.collections[0]
        empty = bpy.data.objects.new(name, None)
        empty.instance_type = 'COLLECTION'
        empty.instance_collection = linked
        bpy.context.scene.collection.objects.link(empty)
        with world.override(empty):
            bpy.ops.object.make_override_library()
        for o in bpy.context.scene.objects:
            ol = o.override_library
            if ol is not None and getattr(ol, "is_system_override", False):
                ol.is_system_override = False  # "Make Editable"


def _character(rid):
    """The local collection Char<rid> holding the rig, when all its objects are local and it has a pair."""
    coll = bpy.data.collections.get("Char%d" % rid)
    if coll is None or coll.library is not None or coll.override_library is not None:
        return None
    objs = list(coll.objects)
    if not any(o.get("soak_rig") == rid and o.type == 'ARMATURE' for o in objs):
        return None
    if not any(o.get("soak_pair") is not None for o in objs):
        return None
    if any(o.library is not None or o.override_library is not None or (o.data is not None and o.data.library)
           for o in objs):
        return None
    return coll


_TMP = [None]


def world_tmp():
    if _TMP[0] is None:
        _TMP[0] = os.path.join(world.BUILD, "soak", "tmp", str(os.getpid()))
        os.makedirs(_TMP[0], exist_ok=True)
    return _TMP[0]
