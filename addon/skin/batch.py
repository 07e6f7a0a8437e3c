# SPDX-License-Identifier: GPL-3.0-or-later
"""The frame driver: every skin of the scene deformed by one library call a frame.

A shot has one rig and many meshes. Skinned one by one, each mesh pays its own pose read (one RNA access a bone),
its own checks and its own trip through the library. Here, a frame:
1. each armature's pose is read once, from the evaluated armature, with one foreach_get of its pose bones' matrices,
   and compared with the last frame's;
2. each skin on the fast path is checked cheaply (its modifier's visibility, its mode, its method, its modifier
   count, its placement against the armature) and joins the batch if its rig or placement moved;
3. one skl_deform_batch call composes each skin's bone matrices from the shared pose (bit for bit what mathutils
   gives: csrc/include/skinlab.h) and deforms every skin on the library's threads;
4. each skin writes its attribute; one whose item failed (a NaN pose, a bad size) reports its own error and leaves
   the fast path, and the others are written.

A skin joins the fast path after driver.update (Skin.update) has run its full checks on it (modifier stack,
armature, shared meshes, bind signature) and deformed it; it leaves it whenever something could change those
checks: a depsgraph update touching the object or its mesh, undo, redo, loading a file, a mode change, a different
modifier count, a new placement, a pose with another bone count, an armature whose rest or Deform flags changed.
Skins the fast path does not take (Skin.batchable) go through Skin.update every frame, as before: B-Bones, a
placement that is no similarity, meshes shared by several objects, BLEND or COR binds that are not ready, DQS binds
waiting for a rest-frame rebuild.

Extension points: a skin joins the batch only where Skin.batchable says so (its input and output mode among them),
and every skinlab.skins.AFTER_WRITE hook runs after a batched skin's write, as after Skin.update's (the live
difference view, compare/live.py).
"""
import ctypes
import time
from array import array

from . import diagnose, output, skins
from ..core import native

# Last frame's figures, for the panel and the benchmark (skinlab.frame_stats()).
# ordered: batched skins deformed again after their lazy bind was given some vertices' group order.
stats = {"skins": 0, "fast": 0, "slow": 0, "unchanged": 0, "failed": 0, "ordered": 0, "c_ms": None,
         "frame_ms": None}

_plans = {}  # skin key -> Plan
_arms = {}   # armature key -> _Arm
_items = None  # ctypes array of BatchItem, grown as needed
_batch = []    # the plans in _items, in order, as of the last call


class _Arm:
    """One armature's pose this frame: matrices of every pose bone (column-major 16 floats each)."""
    __slots__ = ("key", "n_pose", "buf", "last", "changed", "error", "frame_id", "arm_world", "world", "rest",
                 "deform", "rest_last")

    def __init__(self, key, n_pose):
        self.key = key
        self.n_pose = n_pose
        self.buf = array('f', bytes(64 * n_pose))
        self.last = None
        self.changed = True
        self.error = None
        self.frame_id = -1
        self.arm_world = self.world = None
        self.rest = array('f', bytes(64 * n_pose))
        self.deform = array('b', bytes(n_pose))
        self.rest_last = None


class Plan:
    """A skin on the fast path: what the batch needs of it, made once from its bind entry."""
    __slots__ = ("key", "entry", "bind", "obj", "mesh", "arm", "arm_key", "mod_name", "method", "mode",
                 "n_modifiers", "placement", "render", "bone_map", "rest_inv", "to_mesh", "to_arm", "matrices", "out",
                 "source", "item", "status", "n_vertices", "target", "world", "arm_world")

    def __init__(self, key, entry, obj, arm, mod, method, render):
        self.key = key
        self.entry = entry  # the Skin
        self.bind = entry.bind
        self.obj = obj
        self.mesh = obj.data
        self.arm = arm
        self.arm_key = skins.key_of(arm)
        self.mod_name = mod.name
        self.method = method
        self.mode = obj.mode
        self.n_modifiers = len(obj.modifiers)
        self.placement = None
        # The placement's inputs as last seen (the object's and the armature's world matrices, as rows of floats):
        # equal to this frame's, the placement is the same, with no product or inverse taken (_check).
        self.world = self.arm_world = None
        self.render = render
        # Where the write goes: obj's mesh, or its helper's (a linked mesh). A helper comes or goes only in the full
        # update or in add / remove, which take the skin off the fast path first.
        self.target = output.target_mesh(obj)
        names = [pb.name for pb in arm.pose.bones]
        index = {n: i for i, n in enumerate(names)}
        bone_names = entry.inputs.bone_names
        self.bone_map = native.uint_array(index[n] for n in bone_names)
        self.rest_inv = array('f', [x for m in entry.space.rest_inv for row in m for x in row])
        self.to_mesh = array('f', bytes(64))
        self.to_arm = array('f', bytes(64))
        nb = len(bone_names)
        self.matrices = array('f', bytes(48 * nb))
        n = entry.bind.vertex_count
        self.n_vertices = n
        if entry.out is None or len(entry.out) != 3 * n:
            entry.out = array('f', bytes(12 * n))
        self.out = entry.out
        self.source = native.PoseSource()
        self.item = native.BatchItem()
        it = self.item
        it.bind = entry.bind._handle
        it.bone_matrices = None
        it.pose = ctypes.pointer(self.source)
        it.out_matrices = native.address(self.matrices)
        it.out_positions = native.address(self.out)
        it.out_normals = None
        it.n_bones = nb
        it.n_vertices = n
        it.method = native.METHODS[method]
        self.status = "Skinning %d vertices with %d bones (%s)" % (entry.status.vertices, entry.status.bones, method)

    def bind_arm(self, a):
        s = self.source
        s.pose = native.address(a.buf)
        s.n_pose = a.n_pose
        s.bone_map = native.address(self.bone_map, "I")
        s.rest_inv = native.address(self.rest_inv)
        s.to_mesh = native.address(self.to_mesh)
        s.to_armature = native.address(self.to_arm)


_generation = 0
_skins = {}  # scene key -> (generation, object count, [objects with a Skinlab modifier])


def changed():
    """Something may have added or removed a skin (a depsgraph update, add, remove): list the skins again."""
    global _generation
    _generation += 1


def reset():
    """Forget every plan (undo, redo, a new file, unregister): the next frame re-checks each skin in full."""
    _plans.clear()
    _arms.clear()
    _skins.clear()
    del _batch[:]
    changed()


def _skinned(scene, driver):
    """The scene's skinned objects, listed again only after changed() or when the scene's object count moved."""
    key = scene.name_full
    n = len(scene.objects)
    c = _skins.get(key)
    if c is None or c[0] != _generation or c[1] != n:
        c = _skins[key] = (_generation, n, driver.skinned_objects(scene))
    return c[2]


def skinned(scene):
    """The scene's objects with a Skinlab modifier (the list the frame goes over; see _skinned)."""
    from . import driver
    return _skinned(scene, driver)


def forget(key):
    """Take one skin off the fast path (its object, mesh or armature data changed)."""
    _plans.pop(key, None)


def _pose(arm, depsgraph, frame_id):
    """The armature's _Arm for this frame, its pose read (once a frame)."""
    key = skins.key_of(arm)
    a = _arms.get(key)
    if a is not None and a.frame_id == frame_id:
        return a
    try:
        arm_eval = arm.evaluated_get(depsgraph)
        bones = arm_eval.pose.bones
        n = len(bones)
        if a is None or a.n_pose != n:
            a = _arms[key] = _Arm(key, n)
            for p in list(_plans.values()):
                if p.arm_key == key:
                    del _plans[p.key]  # their pose source pointed at the old buffer
        bones.foreach_get("matrix", a.buf)
        a.error = None
        a.arm_world = arm_eval.matrix_world.copy()  # a copy: the evaluated armature's own goes with it
        a.world = tuple(r[:] for r in a.arm_world)
        # The rest (bone.matrix_local) and the Deform flags, from the original armature: edited outside Edit Mode
        # (a script, a driver), they change the skins' rest inverses and bones: those skins take the full path.
        data_bones = arm.data.bones
        if len(data_bones) == n:
            data_bones.foreach_get("matrix_local", a.rest)
            data_bones.foreach_get("use_deform", a.deform)
            r = a.rest.tobytes() + a.deform.tobytes()
        else:
            r = None
        if r != a.rest_last or r is None:
            if a.rest_last is not None:
                for p in list(_plans.values()):
                    if p.arm_key == key:
                        p.entry.invalidate(skins.ARMATURE)
                        del _plans[p.key]
            a.rest_last = r
    except (AttributeError, ReferenceError, RuntimeError, TypeError) as ex:
        if a is None:
            a = _arms[key] = _Arm(key, 0)
        a.error = "cannot read the pose of '%s': %s" % (getattr(arm, "name", "?"), ex)
    b = a.buf.tobytes()
    a.changed = b != a.last
    a.last = b
    a.frame_id = frame_id
    return a


_frame_id = 0


def frame(scene, depsgraph, force=False, only=None):
    """Deform every skin of scene for depsgraph's pose. only: if given, a set of skin keys; other skins are left
    alone. Returns the number of skins written."""
    from . import driver  # the handlers: they call this module
    global _frame_id
    _frame_id += 1
    t0 = time.perf_counter()
    render = skins.is_render(depsgraph)
    n_skins = n_slow = n_same = 0
    todo = []
    written = set()
    for obj in _skinned(scene, driver):
        try:
            key = obj.name_full
        except ReferenceError:  # removed since the list was made
            changed()
            continue
        if only is not None and key not in only:
            continue
        n_skins += 1
        p = _plans.get(key)
        if p is not None and not force:
            state = _check(p, obj, depsgraph, render)
            if state == 'same':
                n_same += 1
                continue
            if state == 'fast':
                todo.append(p)
                continue
            if state == 'hidden':
                continue
            _plans.pop(key, None)
        else:
            _plans.pop(key, None)
        n_slow += 1
        driver.update(obj, depsgraph, force=force, written=written)
        _plan_after_refresh(obj, key, depsgraph, render)
    n_failed = 0
    c_ms = None
    stats["ordered"] = 0
    if todo:
        c_ms, n_failed = _run(todo, depsgraph)
    stats.update(skins=n_skins, fast=len(todo), slow=n_slow, unchanged=n_same, failed=n_failed, c_ms=c_ms,
                 frame_ms=1e3 * (time.perf_counter() - t0))
    return len(todo) - n_failed + n_slow


def _check(p, obj, depsgraph, render):
    """'fast' (deform it in the batch), 'same' (nothing moved), 'hidden', or 'slow' (refresh it in full).

    Called for every skin on every frame: only the cheap facts that a full update would act on are read here (its
    mesh, mode, modifier count and visibility, method, and its placement against the armature, compared as the
    matrices it is made from); anything else that could change the full checks' verdict comes with a depsgraph
    update of the object or its mesh, which takes the skin off the fast path (driver.py)."""
    e = p.entry
    # The bind the item points at must still be the skin's, and open (a rebind or remove() frees it).
    if e.bind is not p.bind or not p.bind._handle or e.out is not p.out or skins._skins.get(p.key) is not e:
        return 'slow'
    try:
        if obj.data != p.mesh:
            return 'slow'
        if obj.mode != p.mode or len(obj.modifiers) != p.n_modifiers or render != p.render:
            return 'slow'
        mod = obj.modifiers.get(p.mod_name)
        if mod is None:
            return 'slow'
        if not (mod.show_render if render else mod.show_viewport):
            e.last = None
            _plans.pop(p.key, None)  # shown again: the full update
            return 'hidden'
        if obj.skinlab.method != p.method:
            return 'slow'
        a = _arms.get(p.arm_key)
        if a is None or a.frame_id != _frame_id:
            a = _pose(p.arm, depsgraph, _frame_id)
        if a.error is not None or _plans.get(p.key) is not p:
            # (_pose drops the plans of an armature whose bone count or rest changed: their pose source pointed at
            # the old pose buffer, and their bone map at the old bones)
            return 'slow'
        mw = obj.evaluated_get(depsgraph).matrix_world
        world = (mw[0][:], mw[1][:], mw[2][:], mw[3][:])  # exact (Matrix == allows an epsilon)
        if world != p.world or a.world != p.arm_world:
            rel = mw.inverted_safe() @ a.arm_world
            if (rel[0][:], rel[1][:], rel[2][:], rel[3][:]) != p.placement:
                return 'slow'  # moved against its armature: the full path rebuilds what depends on the placement
            p.world, p.arm_world = world, a.world  # both moved together: the same placement
    except (ReferenceError, RuntimeError, AttributeError):
        return 'slow'
    return 'fast' if a.changed or e.last is None else 'same'


def _plan_after_refresh(obj, key, depsgraph, render):
    """After a full update that left obj deformed without error: put it on the fast path when it qualifies."""
    e = skins.peek(obj)
    if e is None or e.status.error or e.last is None:
        return
    mod = output.find_modifier(obj)
    if mod is None or not (mod.show_render if render else mod.show_viewport):
        return
    try:
        arm = skins.armature_of(obj)
        method = obj.skinlab.method
        if e.last[1] != method or not e.batchable(obj, method) or arm.pose is None:
            return
        p = Plan(key, e, obj, arm, mod, method, render)
        a = _pose(arm, depsgraph, _frame_id)
        if a.error is not None or any(i >= a.n_pose for i in p.bone_map):
            return
        mw = obj.evaluated_get(depsgraph).matrix_world
        rel = mw.inverted_safe() @ a.arm_world
        inv = rel.inverted_safe()
    except (native.SkinlabError, ReferenceError, RuntimeError, AttributeError, KeyError):
        return
    p.placement = (rel[0][:], rel[1][:], rel[2][:], rel[3][:])
    p.world, p.arm_world = (mw[0][:], mw[1][:], mw[2][:], mw[3][:]), a.world
    p.to_mesh[:] = array('f', [x for row in rel for x in row])
    p.to_arm[:] = array('f', [x for row in inv for x in row])
    p.bind_arm(a)
    _plans[key] = p


def _run(todo, depsgraph):
    """One batch over the plans; writes the results. Returns (C call ms, failed count)."""
    global _items
    n = len(todo)
    size = ctypes.sizeof(native.BatchItem)
    if _items is None or len(_items) < n:
        _items = (native.BatchItem * max(n, 2 * (len(_items) if _items is not None else 0), 16))()
    if len(_batch) != n or any(a is not b for a, b in zip(_batch, todo)):
        base = ctypes.addressof(_items)
        for k, p in enumerate(todo):
            ctypes.memmove(base + k * size, ctypes.addressof(p.item), size)
        _batch[:] = todo
    ctx = native.context()
    t0 = time.perf_counter()
    rc = native.deform_batch(ctx, _items, n)
    c_ms = 1e3 * (time.perf_counter() - t0)
    failed = 0
    total = sum(p.n_vertices for p in todo) or 1
    for k, p in enumerate(todo):
        e = p.entry
        code = _items[k].result if rc != 0 else 0
        st = e.status
        if code == native.ERR_ORDER_NEEDED:
            # A lazy bind met a pose where Blender's DQS sign rule needs some vertices' own order of groups: read
            # theirs (a handful, once: the bind keeps them) and deform this skin again, alone.
            try:
                e.give_order(p.obj, p.method, p.matrices)
                if e.bind is p.bind:
                    p.bind.deform(native.context(), p.method, p.matrices, p.out)
                else:  # bound again (the weights had moved): the full update, then the next frame plans anew
                    _plans.pop(p.key, None)
                    e.last = None
                    e.update(p.obj, depsgraph, force=True)
                    continue
                stats["ordered"] += 1
                code = 0
            except (native.SkinlabError, ReferenceError, RuntimeError) as ex:
                failed += 1
                st.set(str(ex), error=True)
                e.last = None
                _plans.pop(p.key, None)
                continue
        if code != 0:
            failed += 1
            st.set("the pose of '%s' cannot skin '%s': %s" % (p.arm.name, p.obj.name, native.result_string(code)),
                   error=True)
            e.last = None
            _plans.pop(p.key, None)
            if code in diagnose.VALUE_CODES:
                e.update(p.obj, depsgraph, force=True)  # the skin's own path names the bone or vertex and value
            continue
        try:
            _write(p)
        except (native.SkinlabError, ReferenceError, RuntimeError) as ex:
            failed += 1
            st.set(str(ex), error=True)
            e.last = None
            _plans.pop(p.key, None)
            continue
        matrices = array('f', p.matrices)
        try:
            for hook in skins.AFTER_WRITE:  # as Skin.update runs them (the live difference view)
                hook(e, p.obj, matrices, p.method, depsgraph)
        except native.SkinlabError as ex:
            failed += 1
            st.set(str(ex), error=True)
            e.last = None
            _plans.pop(p.key, None)
            continue
        e.last = (matrices, p.method, None, e.plan.key)  # as Skin.update keeps it (the batch takes rest inputs)
        st.deform_count += 1
        st.last_ms = c_ms * p.n_vertices / total  # the skin's share of the batch call
        if st.text is not p.status or st.error:
            st.set(p.status)
    if failed:
        del _batch[:]  # the failed plans left: rebuild the array next frame
    return c_ms, failed


def _write(p):
    """The skin's write (Skin.write), without what the plan already knows: the target mesh and the output mode
    (positions). foreach_set checks the size; a missing or retyped attribute goes through Skin.write, which makes
    it again."""
    mesh = p.target
    attr = mesh.attributes.get(output.ATTRIBUTE)
    try:
        if attr is None:
            raise TypeError
        attr.data.foreach_set('vector', p.out)
    except (TypeError, ValueError, AttributeError, RuntimeError):  # foreach_set's size errors differ by version
        p.entry.write(p.obj, p.out)  # checks the vertex count, makes the attribute again
        return
    mesh.update_tag()
