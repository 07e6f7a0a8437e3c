"""The soak scene: a few characters, each a rig with several meshes; every mesh twice (skin side and twin).

make_config(rng) draws a scene description (plain data, kept in every reproducer); build(config) makes it from
bpy.data alone. Each rig and mesh draws its numbers from its own seed, so dropping one of them from a config (the
shrinker does) leaves the others exactly as they were.

A character: a chain of deform bones along z, maybe an arm branching off and a bone with Deform off, keyframed over
frames 1-30, in its own collection "Char<rig id>". Its meshes: tubes along the chain or the arm, or a blob around
the chain; vertex groups made in a shuffled order (Blender's DQS signs follow it), some unnormalised, one naming no
bone; some with shape keys, a deform modifier before the Armature modifier, or a Subdivision Surface after it.
"""
import math
import random

import bpy
from mathutils import Quaternion, Vector

import world

DEFORMERS = ("DISPLACE", "SIMPLE_DEFORM", "SMOOTH", "CAST")


def make_config(rng):
    rigs = []
    mid = 0
    for r in range(rng.randint(2, 3)):
        meshes = []
        for _ in range(rng.randint(2, 3)):
            meshes.append({
                "id": mid,
                "kind": rng.choice(("tube", "tube", "arm", "blob")),
                "method": rng.choice(("LBS", "DQS")),
                "shape_keys": rng.choice((0, 0, 0, 0, 0, 0, 1, 2)),
                "deformer": rng.choice(DEFORMERS) if rng.random() < 0.25 else None,
                "after": rng.choice((None, None, None, "SUBSURF")),
                "parent": rng.random() < 0.4,
                "seed": rng.randrange(1 << 30),
            })
            mid += 1
        rigs.append({"id": r, "bones": rng.randint(3, 5), "arm": rng.random() < 0.7, "helper": rng.random() < 0.5,
                     "keys": rng.randint(0, 3), "seed": rng.randrange(1 << 30), "meshes": meshes})
    return {"rigs": rigs}


def _bone_layout(cfg):
    """[(name, head, tail, parent name or None, deform)] of a rig config, in rig space."""
    rng = random.Random(cfg["seed"])
    out = []
    z = 0.0
    prev = None
    for b in range(cfg["bones"]):
        length = rng.uniform(0.6, 1.0)
        head = (0.0, 0.0, z)
        tail = (rng.uniform(-0.08, 0.08), rng.uniform(-0.08, 0.08), z + length)
        out.append(("Bone%d" % b, head, tail, prev, True))
        prev = "Bone%d" % b
        z += length
    if cfg["arm"]:
        start = out[1][2]  # the second bone's tail
        x = start[0]
        prev = "Bone1"
        for a in range(2):
            length = rng.uniform(0.5, 0.8)
            out.append(("Arm%d" % a, (x, start[1], start[2]), (x + length, start[1] + 0.05, start[2] - 0.05 * a), prev,
                        True))
            prev = "Arm%d" % a
            x += length
    if cfg["helper"]:
        out.append(("Helper", (0.6, 0.0, 0.0), (0.6, 0.0, 0.5), None, False))
    return out


def _build_rig(cfg, coll):
    rid = cfg["id"]
    rng = random.Random(cfg["seed"] + 1)
    data = bpy.data.armatures.new("Rig%dData" % rid)
    arm = bpy.data.objects.new("Rig%d" % rid, data)
    coll.objects.link(arm)
    arm["soak_rig"] = rid
    arm.location = (4.0 * rid, rng.uniform(-0.5, 0.5), rng.uniform(-0.3, 0.3))
    arm.rotation_euler = (rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-0.5, 0.5))
    world.mode_set(arm, 'EDIT')
    ebs = {}
    for i, (name, head, tail, parent, deform) in enumerate(_bone_layout(cfg)):
        eb = data.edit_bones.new(name)
        eb.head, eb.tail = head, tail
        eb.roll = rng.uniform(-1.0, 1.0)
        eb.use_deform = deform
        if parent is not None:
            eb.parent = ebs[parent]
            eb.use_connect = False
        ebs[name] = eb
    world.mode_set(arm, 'OBJECT')
    for pb in arm.pose.bones:
        pb.rotation_mode = 'QUATERNION'
    # Keyframes over 1-30 on a few bones, so that frame changes move the pose.
    names = [pb.name for pb in arm.pose.bones if pb.bone.use_deform]
    for name in rng.sample(names, min(cfg["keys"], len(names))):
        pb = arm.pose.bones[name]
        for frame in (1, 12, 24):
            axis = Vector((rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)))
            pb.rotation_quaternion = Quaternion(axis.normalized() if axis.length > 1e-3 else Vector((1, 0, 0)),
                                                rng.uniform(-0.7, 0.7))
            pb.keyframe_insert("rotation_quaternion", frame=frame)
    # A pose of its own on the bones without keys.
    for pb in arm.pose.bones:
        if arm.animation_data is None or pb.name not in _keyed(arm):
            axis = Vector((rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)))
            pb.rotation_quaternion = Quaternion(axis.normalized() if axis.length > 1e-3 else Vector((0, 0, 1)),
                                                rng.uniform(-0.6, 0.6))
    return arm


def _keyed(arm):
    ad = arm.animation_data
    if ad is None or ad.action is None:
        return set()
    out = set()
    for fc in action_fcurves(ad):
        p = fc.data_path
        if p.startswith('pose.bones["'):
            out.add(p[len('pose.bones["'):p.index('"]')])
    return out


def action_fcurves(ad):
    """The F-curves of an object's action (5.x keeps them in layers and slots; action.fcurves is gone there)."""
    act = ad.action
    if act is None:
        return []
    if hasattr(act, "fcurves") and not hasattr(act, "layers"):
        return list(act.fcurves)
    out = []
    try:
        for layer in act.layers:
            for strip in layer.strips:
                for bag in strip.channelbags:
                    out.extend(bag.fcurves)
    except AttributeError:
        out = list(getattr(act, "fcurves", ()))
    return out


def _tube(bones, rings_per_bone, sides, radius):
    """Vertices and quads of a tube through the bones' heads and tails (a polyline), and each ring's (bone index,
    position along the bones in bone units)."""
    pts = [bones[0][1]] + [b[2] for b in bones]
    verts, faces, rings = [], [], []
    n_rings = rings_per_bone * len(bones) + 1
    for r in range(n_rings):
        t = r / rings_per_bone  # in bone units
        k = min(int(t), len(bones) - 1)
        f = t - k
        a, b = Vector(pts[k]), Vector(pts[k + 1])
        c = a.lerp(b, f)
        d = (b - a).normalized()
        u = d.orthogonal().normalized()
        v = d.cross(u)
        for s in range(sides):
            ang = 2.0 * math.pi * s / sides
            verts.append(tuple(c + radius * (math.cos(ang) * u + math.sin(ang) * v)))
        rings.append(t)
    for r in range(n_rings - 1):
        for s in range(sides):
            i, j = r * sides + s, r * sides + (s + 1) % sides
            faces.append((i, j, j + sides, i + sides))
    return verts, faces, rings


def _blob(center, radius, rng):
    verts, faces = [], []
    lat, lon = 6, 8
    verts.append((center[0], center[1], center[2] + radius))
    for i in range(1, lat):
        th = math.pi * i / lat
        for j in range(lon):
            ph = 2.0 * math.pi * j / lon
            rr = radius * rng.uniform(0.9, 1.1)
            verts.append((center[0] + rr * math.sin(th) * math.cos(ph), center[1] + rr * math.sin(th) * math.sin(ph),
                          center[2] + rr * math.cos(th)))
    verts.append((center[0], center[1], center[2] - radius))
    top, bottom = 0, len(verts) - 1
    for j in range(lon):
        faces.append((top, 1 + j, 1 + (j + 1) % lon))
    for i in range(lat - 2):
        for j in range(lon):
            a = 1 + i * lon + j
            b = 1 + i * lon + (j + 1) % lon
            faces.append((a, a + lon, b + lon, b))
    base = 1 + (lat - 2) * lon
    for j in range(lon):
        faces.append((base + j, bottom, base + (j + 1) % lon))
    return verts, faces


def _build_mesh(mcfg, rcfg, arm, coll):
    mid = mcfg["id"]
    rng = random.Random(mcfg["seed"])
    layout = _bone_layout(rcfg)
    chain = [b for b in layout if b[0].startswith("Bone")]
    branch = [b for b in layout if b[0].startswith("Arm")]
    kind = mcfg["kind"] if (mcfg["kind"] != "arm" or branch) else "tube"
    weights = {}  # vertex index -> {group name: weight}
    if kind in ("tube", "arm"):
        bones = branch if kind == "arm" else chain
        verts, faces, rings = _tube(bones, 3, 8, rng.uniform(0.15, 0.3))
        sides = 8
        for r, t in enumerate(rings):
            for s in range(sides):
                w = {}
                for k, b in enumerate(bones):
                    x = max(0.0, 1.0 - abs(t - (k + 0.5)) / 1.2)
                    if k == 0 and t < 0.5 or k == len(bones) - 1 and t > len(bones) - 0.5:
                        x = 1.0
                    if x > 0.0:
                        w[b[0]] = x * rng.uniform(0.7, 1.0)
                if kind == "arm" and t < 0.6:
                    w["Bone1"] = 0.5 * (1.0 - t / 0.6)
                weights[r * sides + s] = w
    else:
        k = rng.randrange(len(chain))
        h, t = Vector(chain[k][1]), Vector(chain[k][2])
        verts, faces = _blob(tuple(h.lerp(t, 0.8)), rng.uniform(0.3, 0.5), rng)
        mids = [(b[0], Vector(b[1]).lerp(Vector(b[2]), 0.5)) for b in layout if b[4]]
        for i, p in enumerate(verts):
            near = sorted(mids, key=lambda nb: (Vector(p) - nb[1]).length)[:3]
            weights[i] = {n: 1.0 / (0.05 + (Vector(p) - c).length) for n, c in near}
    me = bpy.data.meshes.new("Skin%dMesh" % mid)
    me.from_pydata(verts, [], faces)
    me.update()
    obj = bpy.data.objects.new("Skin%d" % mid, me)
    coll.objects.link(obj)
    obj["soak_pair"] = mid
    obj["soak_side"] = "skin"
    obj["soak_rig"] = rcfg["id"]
    # Groups in a shuffled order, a helper group (Deform off: ignored) and one naming no bone.
    names = sorted({n for w in weights.values() for n in w})
    if rcfg["helper"] and rng.random() < 0.7:
        names.append("Helper")
    names.append("Stray")
    rng.shuffle(names)
    groups = {n: obj.vertex_groups.new(name=n) for n in names}
    for i, w in weights.items():
        for n, x in w.items():
            groups[n].add([i], min(1.0, x), 'REPLACE')
        if "Helper" in groups and i % 4 == 0:
            groups["Helper"].add([i], 0.6, 'REPLACE')
        if i % 5 == 0:
            groups["Stray"].add([i], 0.8, 'REPLACE')
    if mcfg["shape_keys"]:
        obj.shape_key_add(name="Basis", from_mix=False)
        for s in range(mcfg["shape_keys"]):
            kb = obj.shape_key_add(name="Key%d" % (s + 1), from_mix=False)
            for i in rng.sample(range(len(verts)), max(1, len(verts) // 4)):
                c = kb.data[i].co
                kb.data[i].co = (c[0] + rng.uniform(-0.1, 0.1), c[1] + rng.uniform(-0.1, 0.1),
                                 c[2] + rng.uniform(-0.1, 0.1))
            kb.value = rng.uniform(0.3, 1.0)
    if mcfg["deformer"]:
        add_modifier(obj, mcfg["deformer"], "Before", rng.random())
    arm_mod = obj.modifiers.new("Armature", 'ARMATURE')
    arm_mod.object = arm
    arm_mod.use_deform_preserve_volume = mcfg["method"] == 'DQS'
    if mcfg["after"]:
        add_modifier(obj, mcfg["after"], "After", rng.random())
    # The placement: at the rig, or parented to it, with an offset of its own.
    obj.matrix_world = arm.matrix_world.copy()
    obj.location += Vector((rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), 0.0))
    if mcfg["parent"]:
        mw = obj.matrix_world.copy()
        obj.parent = arm
        obj.matrix_parent_inverse = arm.matrix_world.inverted()
        obj.matrix_world = mw
    twin = obj.copy()
    twin.data = me.copy()
    twin.data.name = "Twin%dMesh" % mid
    twin.name = "Twin%d" % mid
    twin["soak_side"] = "twin"
    coll.objects.link(twin)
    return obj, twin


def add_modifier(obj, kind, name, u):
    """A modifier of one of the kinds the tester uses, named NAME, set up from u in [0, 1) (same u: same
    settings). Returns it, appended at the end of the stack."""
    m = obj.modifiers.new(name, kind)
    if kind == 'DISPLACE':
        m.strength = 0.05 + 0.1 * u
    elif kind == 'SIMPLE_DEFORM':
        m.deform_method = 'TWIST' if u < 0.5 else 'BEND'
        m.deform_axis = 'Z'
        m.angle = 0.2 + 0.4 * u
    elif kind == 'SMOOTH':
        m.factor = 0.3 + 0.5 * u
        m.iterations = 1 + int(3 * u)
    elif kind == 'CAST':
        m.factor = 0.2 + 0.4 * u
    elif kind == 'WAVE':
        m.height = 0.05 + 0.1 * u
    elif kind == 'SUBSURF':
        m.levels = 1
        m.render_levels = 1
    elif kind == 'TRIANGULATE':
        # Split every quad the same way: Beauty picks each quad's diagonal from the positions that come in, so on a
        # quad near a tie (a flat one at rest) float rounding between Skinlab's skin and Blender's picks the other
        # diagonal, and a Smooth after it makes that 0.02 of the diagonal.
        m.quad_method = 'FIXED'
    elif kind == 'VERTEX_WEIGHT_EDIT':
        m.vertex_group = obj.vertex_groups[0].name if len(obj.vertex_groups) else ""
        m.use_add = True
        m.add_threshold = 0.0
        m.default_weight = 0.3 + 0.4 * u
    return m


def build(config):
    """Make the scene of config in the current (empty) file; frame 1."""
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 30
    for rcfg in config["rigs"]:
        coll = bpy.data.collections.new("Char%d" % rcfg["id"])
        scene.collection.children.link(coll)
        arm = _build_rig(rcfg, coll)
        for mcfg in rcfg["meshes"]:
            _build_mesh(mcfg, rcfg, arm, coll)
    scene.frame_set(1)
    world.update()


def clear_file():
    """Empty the current file (read_homefile would leave the undo system without a window to work in)."""
    for coll in (bpy.data.objects, bpy.data.meshes, bpy.data.armatures, bpy.data.actions, bpy.data.collections,
                 bpy.data.node_groups, bpy.data.cameras, bpy.data.lights, bpy.data.materials):
        for idb in list(coll):
            if idb.library is None:
                coll.remove(idb)
