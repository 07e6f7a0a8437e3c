"""Scenes and checks shared by the stack tests (test_stack_*.py, test_armature_options.py): deform-only
modifiers before the Armature modifier that Skinlab stands in for, and that modifier's own options.

The reference is Blender's own stack on the same frames: every modifier as the test set it up, the stood-in Armature
modifier on (Preserve Volume off for LBS, on for DQS) and no Skinlab. Skinlab must accept each set-up (a refusal
fails: Blender can do every one of them) and match on every frame: LBS within 1e-5, DQS within 1e-4 of the rest
mesh's bounding-box diagonal. Each check also proves it could fail: the feature under test moves Blender's result by
more than 1e-3 of the diagonal (so ignoring it would fail), the frames move the mesh, and Preserve Volume changes it.
Needs bpy (import it from a Blender test only).
"""
import math

import bpy

import reference as ref

TOL = ref.TOL
N_POSED = 8  # frames 1..8 have their own random pose
HELD = (9, 10, 11, 12)  # frames whose pose is frame 8's: only the deformers' own animation moves the mesh there
FRAMES = tuple(range(1, N_POSED + 1)) + HELD


def ramp(lo, hi, n=len(FRAMES)):
    """n values from lo to hi and back a little: each frame, the held ones included, gets its own value."""
    return [lo + (hi - lo) * math.sin(0.5 * math.pi * k / (n - 1)) for k in range(n)]


def mask_group(obj, name="Mask"):
    """A group whose weight rises along the tube (0 at the bottom ring, 1 at the top); every 4th vertex left out."""
    g = obj.vertex_groups.new(name=name)
    zs = [v.co.z for v in obj.data.vertices]
    lo, hi = min(zs), max(zs)
    for i, z in enumerate(zs):
        if i % 4 != 3:
            g.add([i], (z - lo) / (hi - lo), 'REPLACE')
    return g


def envelopes(arm, head=0.25, tail=0.35, dist=0.5):
    for i, b in enumerate(arm.data.bones):
        b.head_radius, b.tail_radius, b.envelope_distance = head, tail, dist
        b.envelope_weight = 1.0 - 0.15 * i


def displace(obj, lo=0.05, hi=0.3):
    d = obj.modifiers.new("Displace", 'DISPLACE')
    d.texture = bpy.data.textures.new("Noise", 'CLOUDS')
    d.direction = 'NORMAL'
    before_armature(obj, d)
    key_values(obj, 'modifiers["Displace"].strength', ramp(lo, hi))
    return d


def other_rig(obj, arm, seed=5):
    """A second armature object over the same bone names, posed on its own, with its Armature modifier first."""
    arm2 = arm.copy()
    arm2.data = arm.data.copy()
    arm2.animation_data_clear()
    arm2.name = "OtherRig"
    bpy.context.scene.collection.objects.link(arm2)
    ref.keyframe_random_poses(arm2, FRAMES, seed=seed, scale=False, max_angle=0.5)
    m = obj.modifiers.new("First", 'ARMATURE')
    m.object = arm2
    move_to(obj, m, 0)
    return m


def setter(owner, attr, off_value):
    """A stackref.check `without` that sets owner.attr to off_value (off) and back (on)."""
    on_value = getattr(owner, attr)

    def without(on):
        setattr(owner, attr, on_value if on else off_value)
    return without


def tube(seed=11, name="Tube", **kw):
    """The reference tube rig (reference.build_tube_rig) posed at random on frames 1..8 and held on 9..12."""
    bpy.ops.wm.read_homefile(use_empty=True)
    obj, arm = ref.build_tube_rig(name=name, **kw)
    key_poses(arm, seed)
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = FRAMES[0], FRAMES[-1]
    return obj, arm


def key_poses(arm, seed, max_angle=0.9):
    """Random rotations (and a root offset) on frames 1..8; frames 9..12 repeat frame 8's pose (constant keys)."""
    ref.keyframe_random_poses(arm, range(1, N_POSED + 1), seed=seed, scale=False, max_angle=max_angle)
    for f in HELD:
        for pb in arm.pose.bones:
            for path in ("rotation_quaternion", "scale", "location"):
                pb.keyframe_insert(path, frame=f)
    constant(arm)


def constant(idb):
    """Constant interpolation on every key of idb's action, so a held value stays exactly held."""
    ad = idb.animation_data
    if ad is None or ad.action is None:
        return
    for fc in fcurves(ad.action):
        for kp in fc.keyframe_points:
            kp.interpolation = 'CONSTANT'


def fcurves(action):
    """An action's F-curves (4.4+ keeps them in layers, strips and channel bags)."""
    if len(getattr(action, "layers", ())):
        out = []
        for layer in action.layers:
            for strip in layer.strips:
                for bag in getattr(strip, "channelbags", ()):
                    out.extend(bag.fcurves)
        return out
    return list(action.fcurves)


def key_values(idb, path, values, frames=FRAMES, linear=True):
    """Keyframe idb's property PATH to values[i] on frames[i]."""
    for f, v in zip(frames, values):
        set_path(idb, path, v)
        idb.keyframe_insert(path, frame=f)
    if linear:  # the F-curves live on the ID (a shape key's on its Key): match them by the property's name
        attr = path.rpartition(".")[2]
        for fc in fcurves(idb.id_data.animation_data.action):
            if fc.data_path == path or fc.data_path.endswith("." + attr):
                for kp in fc.keyframe_points:
                    kp.interpolation = 'LINEAR'


def set_path(idb, path, value):
    head, _, attr = path.rpartition(".")
    owner = idb.path_resolve(head) if head else idb
    setattr(owner, attr, value)


def move_to(obj, mod, index):
    """Move modifier mod of obj to position index in its stack."""
    mods = obj.modifiers
    if hasattr(mods, "move"):  # 4.0+
        mods.move(list(mods).index(mod), index)
    else:
        with bpy.context.temp_override(object=obj, active_object=obj):
            bpy.ops.object.modifier_move_to_index(modifier=mod.name, index=index)


def before_armature(obj, mod, arm_mod=None):
    """Put mod just before the (stood-in) Armature modifier."""
    arm_mod = arm_mod or obj.modifiers["Armature"]
    mods = list(obj.modifiers)
    target = mods.index(arm_mod)
    if mods.index(mod) < target:
        target -= 1
    move_to(obj, mod, target)


def blender_frames(obj, arm_mod, frames, method):
    """Blender's own stack on each frame: arm_mod on, Preserve Volume for DQS: [array('f') 3N per frame]."""
    saved = arm_mod.use_deform_preserve_volume
    arm_mod.use_deform_preserve_volume = (method == 'DQS')
    try:
        out = []
        for f in frames:
            bpy.context.scene.frame_set(f)
            out.append(ref.evaluated_positions(obj))
        return out
    finally:
        arm_mod.use_deform_preserve_volume = saved


def skinlab_frames(skinlab, obj, arm, frames, method):
    """Skinlab's evaluated positions on each frame (skinlab.add first, skinlab.remove after)."""
    skinlab.add(obj, method=method, armature=arm)
    try:
        out = []
        for f in frames:
            bpy.context.scene.frame_set(f)
            out.append(ref.evaluated_positions(obj))
        # Scrubbing back must give the same frame again.
        bpy.context.scene.frame_set(frames[0])
        again = ref.evaluated_positions(obj)
        return out, ref.max_distance(again, out[0])[0]
    finally:
        skinlab.remove(obj)


def worst(got, refs, frames, diag):
    w = ref.Worst()
    for f, g, r in zip(frames, got, refs):
        err, v = ref.max_distance(g, r)
        w.add(err / diag, f, v)
    return w


def check(test, skinlab, obj, arm, label, without=None, arm_mod=None, methods=('LBS', 'DQS'), frames=FRAMES,
          held=HELD, min_effect=1e-3):
    """Skinlab against Blender's stack on every frame, for each method; asserts and returns the report lines.

    without: a function(on) that turns the feature under test off (on=False) and back on (on=True): Blender's result
    must move by more than min_effect of the diagonal when it is off, on some frame. held: frames whose pose does not
    change (only the stack's own animation moves the mesh there; the reference must move between them)."""
    arm_mod = arm_mod or obj.modifiers["Armature"]
    bpy.context.view_layer.update()
    diag = ref.bbox_diagonal(ref.rest_positions(obj))
    test.assertGreater(diag, 0.0)
    refs = {m: blender_frames(obj, arm_mod, frames, m) for m in methods}
    first = refs[methods[0]]
    # The frames move the mesh: against the stack with the Armature modifier off.
    arm_mod.show_viewport = False
    still = blender_frames(obj, arm_mod, frames[:1], methods[0])[0]
    arm_mod.show_viewport = True
    motion = max(ref.max_distance(p, still)[0] for p in first) / diag
    test.assertGreater(motion, 1e-2, "%s: the frames do not move the mesh" % label)
    if len(methods) == 2:
        lbs_dqs = max(ref.max_distance(a, b)[0] for a, b in zip(refs['LBS'], refs['DQS'])) / diag
        test.assertGreater(lbs_dqs, 2 * TOL['DQS'], "%s: Preserve Volume changes too little" % label)
    if without is not None:
        without(False)
        off = blender_frames(obj, arm_mod, frames, methods[0])
        without(True)
        effect = max(ref.max_distance(a, b)[0] for a, b in zip(first, off)) / diag
        test.assertGreater(effect, min_effect, "%s: turning the feature off changes Blender's result by only %.3g"
                           % (label, effect))
    if held:
        idx = [frames.index(f) for f in held if f in frames]
        if len(idx) > 1:
            drift = max(ref.max_distance(first[i], first[j])[0] for i, j in zip(idx, idx[1:])) / diag
            test.assertGreater(drift, 1e-4, "%s: nothing animates on the held frames %s" % (label, list(held)))
    lines, over = [], []
    for m in methods:
        try:
            got, scrub = skinlab_frames(skinlab, obj, arm, frames, m)
        except skinlab.SkinlabError as ex:
            test.fail("%s: %s refused, though Blender does it: %s" % (label, m, ex))
        w = worst(got, refs[m], frames, diag)
        line = "%-44s %s %2d frames  max error / diagonal %s  (tol %g)" % (label, m, len(frames), w, TOL[m])
        lines.append(line)
        if not w.err <= TOL[m]:
            over.append(line)
        if not scrub / diag <= TOL[m]:
            over.append("%s %s: back on frame %d the result differs by %.3g" % (label, m, frames[0], scrub / diag))
    # skinlab.remove gave the stood-in modifier back: Blender's stack comes out again.
    again = blender_frames(obj, arm_mod, frames[-1:], methods[0])[0]
    err = ref.max_distance(again, first[-1])[0] / diag
    if not err <= 1e-6:
        over.append("%s: after skinlab.remove the stack gives %.3g off its own result" % (label, err))
    print("\n" + "\n".join("  " + l for l in lines))
    test.assertEqual(over, [], "over tolerance:\n" + "\n".join(over))
    return lines
