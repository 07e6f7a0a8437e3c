# SPDX-License-Identifier: GPL-3.0-or-later
"""One mesh object's skin: it reads its inputs from Blender, binds them in the C library, gathers the pose,
deforms, and writes the result where Skinlab's modifier reads it.

    skin = skins.get(obj)                      # the object's Skin (made empty on first use)
    skin.update(obj, depsgraph)                # the whole frame: prepare, pose, deform, write (never raises)
    skin.prepare(obj, arm)                     # a valid bind for the object as it is now (reads what is stale)
    matrices = skin.pose(obj, arm, depsgraph)  # the bones' matrices for this frame
    out = skin.deform_frame(obj, method, matrices, depsgraph)  # array('f') of 3N mesh-local positions: the
                                               # skin of the frame's input (the rest, or the shape-key mix)
    x = skin.input_positions(obj, depsgraph)   # that input: None (the rest) or array('f') 3N (the mix)
    out = skin.deform(obj, method, matrices, positions=x)  # the same, from positions given

A Skin holds no Blender data, only flat arrays and the library's bind, and it is keyed by the object's full name,
which survives undo, save and reload (an Object pointer does not). Every use re-validates the sizes against the
mesh as it is now, so a bind of the wrong size never reaches C.

What prepare() reads again, and when:
- the topology signature changed (vertex, edge, face or loop count, vertex group names, deform bones, armature,
  B-Bone layout): the inputs, then a new bind;
- invalidate(WEIGHTS) (after Weight Paint, Edit Mode, Sculpt Mode, undo, reload): the inputs and the shape keys,
  and a new bind only if they differ;
- invalidate(REST) (the mesh's geometry changed under us, and not by our own write): the rest positions, one bulk
  read, compared; a new bind and the shape keys again only if they moved;
- invalidate(ARMATURE) (the armature was edited, undo, reload): the bones' rest inverses;
- the objects moved relative to each other: the bones' rest frames in mesh space. A new bind only when the space
  changes: a placement that is no similarity (non-uniform scale or shear between mesh and armature) binds in
  armature space, as Blender computes, and maps the result back; B-Bones split their weights by the rest in
  armature space, so they bind again too. Otherwise the frames wait in Space.bone_rest until a DQS, BLEND or COR
  pose has a scaled bone, the one case the library reads them in.
"""
import time
from array import array

from mathutils import Matrix

from . import bbone, diagnose, groups, inputs, methods, output, shapes, stack
from ..core import mathutil, native
from ..core.native import SkinlabError

# What invalidate() marks stale.
WEIGHTS = "weights"    # rest positions, vertex-group weights and shape keys: read again, bind again only if changed
REST = "rest"          # the rest positions only (a script or a tool moved them): one read, compared
GROUPS = "groups"      # the weights may have been set by a script: read in bulk (groups.py), compared with the
                       # bind's, bound again only if they differ (the driver reads them before the update)
ARMATURE = "armature"  # the armature's rest: the bones' rest inverses again


class Inputs:
    """What a bind is made from, as read from Blender: the deform bones' names, rest positions (array('f') 3N) and
    CSR influences over those bones (offsets array('I') N+1, bones array('I'), weights array('f')). ordered: the
    influences are in each vertex's own order (`vertex.groups`), which Blender's DQS sign rule follows; False when
    they came from the bulk read (groups.py), in group order."""
    __slots__ = ("bone_names", "rest", "offsets", "bones", "weights", "ordered")

    def __init__(self, bone_names, rest, offsets, bones, weights, ordered=True):
        self.bone_names, self.rest, self.offsets, self.bones, self.weights = (bone_names, rest, offsets, bones,
                                                                               weights)
        self.ordered = ordered

    def __eq__(self, other):
        """The same bones, rest and influences. A bulk read (group order) and a loop's read (each vertex's own
        order) of the same groups are equal when each vertex has the same influences in either order: the lazy
        bind made from the first asks for the order where it matters."""
        if not isinstance(other, Inputs):
            return False
        if self.bone_names != other.bone_names or self.rest != other.rest or self.offsets != other.offsets:
            return False
        if self.bones == other.bones and self.weights == other.weights:
            return True
        if self.ordered == other.ordered:
            return False
        o, b1, w1, b2, w2 = self.offsets, self.bones, self.weights, other.bones, other.weights
        for v in range(len(o) - 1):
            s, e = o[v], o[v + 1]
            if (b1[s:e] != b2[s:e] or w1[s:e] != w2[s:e]) and \
                    sorted(zip(b1[s:e], w1[s:e])) != sorted(zip(b2[s:e], w2[s:e])):
                return False
        return True

    @staticmethod
    def read(obj, arm, bulk_ok=True, envelopes=False):
        """Read from Blender; bulk_ok: take the influences groups.prefetch() read for this object, if any.
        envelopes: the Armature modifier also weighs by bone envelopes, so a mesh needs no group of a bone."""
        mesh = obj.data
        bone_names = inputs.deform_bone_names(arm)
        if not bone_names:
            raise SkinlabError("armature '%s' has no deform bones" % arm.name)
        gmap = inputs.group_bone_map(obj, bone_names)
        if all(b < 0 for b in gmap) and not envelopes:
            raise SkinlabError("no vertex group of '%s' names a deform bone of '%s'" % (obj.name, arm.name))
        rest = inputs.rest_positions(mesh)
        bulk = groups.take(obj, gmap) if bulk_ok else None
        if bulk is not None:
            return Inputs(bone_names, rest, *bulk, ordered=False)
        offsets, bones, weights = inputs.influences(mesh, gmap)
        return Inputs(bone_names, rest, offsets, bones, weights)


class Space:
    """Where the bones sit relative to the mesh: the bones' rest inverses (armature space), the placement they were
    made for (armature space to mesh space, as a tuple), to_mesh when the bind is in armature space (that placement,
    a mathutils Matrix; None when it is in mesh space), and the bones' rest frames for that placement."""

    def __init__(self):
        self.rest_inv = None
        self.placement = None
        self.to_mesh = None
        self.bone_rest = None


class Status:
    """What the panel, skinlab.status() and the benchmarks show about a skin in this session."""

    def __init__(self):
        self.text = "Not bound yet"
        self.error = False
        self.vertices = self.bones = self.influences = 0
        self.last_ms = 0.0
        self.deform_count = 0
        self.bind_count = 0
        self.order_reads = 0    # vertices whose own group order a lazy bind read (Skin.give_order)

    def set(self, text, error=False):
        self.text, self.error = text, error


class Skin:
    def __init__(self, key):
        self.key = key
        self.token = None       # identity() of the object this skin was read from
        self.signature = None   # signature() the inputs were read for
        self.bone_list = None   # the armature's bone names when the signature was taken (for renames)
        self.inputs = None      # Inputs
        self.stale = {WEIGHTS, ARMATURE}
        self.space = Space()
        self.bbone = None       # bbone.Expansion when an influence is on a B-Bone: the bind's bones are its slots
        self.blend = methods.BlendFactors()
        self.cor = methods.Centres()
        self.keys = None        # shapes.ShapeKeys while the mesh has shape keys: the input is their mix
        self.bind = None        # native.Bind
        self.bind_rest = None   # the rest positions the bind was made with (mesh or armature space)
        self.bind_bone_rest = None  # the bone rest frames the bind was made with
        # The stack around the skinning (stack.py): the plan for this evaluation, the armature's bone facts it was
        # read with (kept until the armature changes), the mask weights (array('f') or None) and the plan they were
        # read for, the influences the bind is made of (envelopes applied) and the envelope table they were made
        # with, the (output mode, node group) Skinlab's modifier was last seen with.
        self.plan = stack.Plan()
        self.facts = None
        self.mask = None
        self.mask_for = None
        self.bind_weights = None
        self.envelope_key = None
        self.group = None
        # Where the weights depend on the positions that come in (a Plan with readback): those positions, read back
        # from the evaluated mesh, and the ones the bind was made at (None: the rest).
        self.input_x = None
        self.bind_x = None
        self.depsgraph = None   # the depsgraph of the update running now (AFFINE deforms read their input there)
        self.bind_dq_sign = None    # the DQS sign rule the bind was made with (obj.skinlab.dq_sign)
        self.out = self.tmp = self.maps = None  # output buffers, reused frame to frame
        self.last_mode = None
        # (matrices, method, input state, plan key) of the last write: the same frame is not written twice
        self.last = None
        # Why the weights are not known to be the vertex groups' own now (a geometry update of the mesh that could
        # not be checked: a shape-key change with it, a render), or None; the status says so until a check.
        self.unchecked = None
        self.key_state = None   # the shape keys' frame_state() at the last write (None without keys)
        self.given = {}         # vertex -> its bones in its own group order, as given to a lazy bind (give_order)
        self.weight_checks = 0  # how often the weights were read back and compared (tests, the benchmark)
        self.mix = None         # the shape-key mix's buffer
        self._posed = None      # (mesh, armature) of the last pose(), evaluated: only to explain an error
        self.status = Status()

    # -- the steps --------------------------------------------------------------------------------------------

    def invalidate(self, *what):
        """Mark WEIGHTS, REST and / or ARMATURE stale: the next prepare() reads them again."""
        self.stale.update(what)

    def prepare(self, obj, arm, mesh_eval=None, arm_eval=None):
        """Make the bind valid for obj (original object) skinned by arm (original armature); returns self.

        mesh_eval / arm_eval: the evaluated objects whose transforms place the bones (defaults: the originals)."""
        check_mesh(obj, self.plan.groups_optional)
        self._posed = (mesh_eval or obj, arm_eval or arm)  # for an error's message (diagnose.py)
        token = identity(obj)
        if token != self.token:
            # Another object under the same name (deleted and made again), or the same one after undo: re-read once.
            self.stale.add(WEIGHTS)
            self.token = token
        # A geometry update of the mesh (GROUPS): a script may have set weights, the mask group's among them.
        groups_check = GROUPS in self.stale
        rebind = self._read_inputs(obj, arm)
        rebind = self.blend.refresh(obj, WEIGHTS in self.stale or rebind) or rebind
        x = self.input_x if self.plan.readback else None
        if (x is None) != (self.bind_x is None) or (x is not None and x != self.bind_x):
            rebind = True  # the bind is made at the positions that came in
        mask_for = (self.plan.mask_group, self.plan.invert)
        if WEIGHTS in self.stale or groups_check or mask_for != self.mask_for or self.bind is None:
            mask = stack.mask_weights(obj, self.plan)
            if mask != self.mask:
                self.last = None  # the same pose, a new mask: write again
            self.mask, self.mask_for = mask, mask_for
        rebind = rebind or obj.skinlab.dq_sign != self.bind_dq_sign
        self.stale.discard(WEIGHTS)
        src_mesh, src_arm = mesh_eval or obj, arm_eval or arm
        rebind = self._place(src_mesh, src_arm, arm, rebind) or rebind
        if rebind or self.bind is None:
            self._make_bind(obj)
        if self.bind.vertex_count != len(obj.data.vertices) or self.bind.bone_count != self.n_slots:
            # Cannot happen unless the mesh changed under us between the signature and now; never hand C a bad size.
            self.free()
            raise SkinlabError("the bind of '%s' no longer matches its mesh: rebind" % obj.name)
        return self

    @property
    def input(self):
        """What the bones deform: 'REST' (the bind's rest positions), 'SHAPES' (the shape-key mix, which Skinlab
        mixes) or 'STACK' (what comes into Skinlab's modifier, in Blender's evaluation only: stack.py)."""
        if self.plan.skin_input == stack.STACK:
            return 'STACK'
        return 'REST' if self.keys is None else 'SHAPES'

    def input_state(self, obj, depsgraph):
        """What this frame's input positions depend on (None for the rest): equal states, equal inputs."""
        return None if self.input != 'SHAPES' else self.keys.frame_state(obj, depsgraph)

    def input_positions(self, obj, depsgraph, state=None):
        """The positions the bones deform on depsgraph's frame: None (the bind's rest, or a STACK input, which
        only Blender's evaluation holds) or array('f') of 3N."""
        if self.input != 'SHAPES':
            return None
        if state is None:
            state = self.keys.frame_state(obj, depsgraph)
        n = 3 * self.bind.vertex_count
        if self.mix is None or len(self.mix) != n:
            self.mix = array('f', bytes(4 * n))
        return self.keys.positions(state, self.mix)

    def pose(self, obj, arm, depsgraph):
        """The bones' (or B-Bone slots') matrices for depsgraph's frame, rest mesh space to posed mesh space:
        array('f') of 12 a bone. Prepares the bind first (the bones' order and space come from it)."""
        try:
            mesh_eval = obj.evaluated_get(depsgraph)
            arm_eval = arm.evaluated_get(depsgraph)
        except (RuntimeError, ReferenceError) as ex:
            raise SkinlabError("cannot evaluate '%s' / '%s': %s" % (obj.name, arm.name, ex)) from None
        self.prepare(obj, arm, mesh_eval, arm_eval)
        names, rest_inv = self.inputs.bone_names, self.space.rest_inv
        armature_space = self.space.to_mesh is not None
        if self.bbone is not None:  # B-Bones: one matrix a segment joint (bbone.py)
            return bbone.pose_matrices(mesh_eval, arm_eval, names, self.bbone, rest_inv, armature_space)
        return inputs.pose_matrices(mesh_eval, arm_eval, names, rest_inv, armature_space)

    def deform_frame(self, obj, method, matrices, depsgraph, out=None, state=None):
        """The skin of depsgraph's frame: deform() of this frame's input (the rest, or the shape-key mix, which
        the library mixes and skins in one call where it can). state: input_state(), if already read."""
        limit_threads(depsgraph)
        if state is None:
            state = self.input_state(obj, depsgraph)
        if (state is not None and state[0] == "MIX" and self.space.to_mesh is None and self.mask is None
                and self.plan.output == stack.ABSOLUTE):
            return self.deform(obj, method, matrices, out, values=state[1], depsgraph=depsgraph)
        return self.deform(obj, method, matrices, out, self.input_positions(obj, depsgraph, state),
                           depsgraph=depsgraph)

    def deform(self, obj, method, matrices, out=None, positions=None, values=None, depsgraph=None):
        """Skin with the bind into out (array('f') of 3N, made if None), in mesh space whatever space the bind is
        in. obj: the original object (BLEND's factors and COR's triangles are read from it when needed).
        positions: the input positions (input_positions()), None for the bind's rest; values: instead of
        positions, the shape-key values of a mesh-space bind (the library mixes the keys and skins the mix).
        depsgraph: where an AFFINE plan's deform finds what came into Skinlab's modifier (default: the one of the
        update running now)."""
        self._ready(obj, method, matrices)
        try:
            return self._deform(obj, method, matrices, out, positions, values, depsgraph)
        except SkinlabError as ex:
            if not diagnose.is_value_error(ex):
                raise
            raise diagnose.explain(ex, self._explain(obj, matrices, positions, values)) from None

    def give_order(self, obj, method, matrices):
        """A lazy bind (influences read in bulk, in group order) before a deform by this pose: read the own order
        of the vertices Blender's DQS sign rule needs it of (where bones meet nearly 180 degrees apart: usually a
        handful; none for most poses) from `vertex.groups`, and give it to the bind. Bound again from a full read
        if the weights changed since the bind."""
        b = self.bind
        if b is None or not b.lazy_order or method == 'LBS':
            return
        try:
            need = b.order_needed(native.context(), method, matrices)
        except SkinlabError as ex:
            if diagnose.is_value_error(ex):
                return  # a bad pose (NaN, huge): the deform itself refuses it, naming the bone (diagnose.py)
            raise
        if not need:
            return
        gmap = inputs.group_bone_map(obj, self.inputs.bone_names)
        n_groups = len(gmap)
        verts = obj.data.vertices
        if len(verts) != b.vertex_count:
            raise SkinlabError("'%s' has %d vertices, its bind %d: rebind" % (obj.name, len(verts), b.vertex_count))
        orders = [own_order(verts[v], gmap, n_groups) for v in need]
        self.status.order_reads += len(need)
        if not self._set_orders(need, orders):
            # The weights moved since the bind (a script's vg.add, say): read them all again, in each vertex's order.
            self.inputs = Inputs.read(obj, armature_of(obj), bulk_ok=False, envelopes=self.plan.use_envelopes)
            self._make_bind(obj, keep_rest=True)
            if method == 'COR':
                self.cor.ensure(self.bind, obj.data, native.context())

    def _set_orders(self, vertices, orders):
        """Give the lazy bind these vertices' own orders (tuples of bone indices, as own_order() reads them) and
        remember them; False if the bind refuses (the weights changed since it was made)."""
        offsets, bones = [0], []
        for o in orders:
            bones.extend(o)
            offsets.append(len(bones))
        try:
            with native.context().lock:
                self.bind.set_order(native.uint_array(vertices), native.uint_array(offsets), native.uint_array(bones))
        except SkinlabError:
            return False
        self.given.update(zip(vertices, orders))
        return True

    def _orders_moved(self, obj, gmap, loop):
        """A lazy bind knows the own order of the vertices give_order gave it, and no other: where a script changed
        only the order of such a vertex's groups (a group removed and added again goes to the end), which no weight
        compare sees, give the bind the new order. loop: the influences just read vertex by vertex, or None (read
        those vertices here). True if an order changed (bound again if the bind refused it)."""
        if not self.given or self.bind is None or not self.bind.lazy_order:
            return False
        verts, n_groups = obj.data.vertices, len(gmap)
        moved, orders = [], []
        for v, was in self.given.items():
            if loop is not None:
                off, bones = loop[0], loop[1]
                now = tuple(bones[off[v]:off[v + 1]])
            else:
                now = own_order(verts[v], gmap, n_groups)
            if now != was:
                moved.append(v)
                orders.append(now)
        if not moved:
            return False
        if not self._set_orders(moved, orders):
            self.inputs = Inputs.read(obj, armature_of(obj), bulk_ok=False, envelopes=self.plan.groups_optional)
            self._make_bind(obj, keep_rest=True)
        self.last = None
        return True

    def deform_maps(self, obj, method, matrices, depsgraph=None, state=None):
        """Each vertex's affine map from the positions that come into Skinlab's modifier to its result (the
        AFFINE output, stack.py): four array('f') of 3N, mesh space, reused from frame to frame. A Multi
        Modifier's first input is the shape-key mix where the mesh has keys."""
        self._ready(obj, method, matrices)
        p = self.plan
        first = None
        if p.mix != native.MIX_MASK:
            first = self.input_positions(obj, depsgraph or self.depsgraph, state)
        to_mesh = mathutil.matrix34(self.space.to_mesh) if self.space.to_mesh is not None else None
        if self.maps is not None and len(self.maps[0]) != 3 * self.bind.vertex_count:
            self.maps = None  # the vertex count changed (Edit Mode): new buffers
        self.maps = self.bind.deform_affine(native.context(), method, matrices, mask=self.mask, mix=p.mix,
                                            first=first, to_mesh=to_mesh, outs=self.maps)
        return self.maps

    def result(self, obj, method, matrices, depsgraph, state=None):
        """What write() takes for this frame: positions (ABSOLUTE) or the maps (AFFINE)."""
        if self.plan.output == stack.AFFINE:
            return self.deform_maps(obj, method, matrices, depsgraph, state)
        n = 3 * self.bind.vertex_count
        if self.out is None or len(self.out) != n:
            self.out = array('f', bytes(4 * n))
        return self.deform_frame(obj, method, matrices, depsgraph, self.out, state)

    def _ready(self, obj, method, matrices):
        """What a deform with this method and pose needs of the bind beyond prepare()."""
        if method != 'LBS' and not self.inputs.ordered and not (self.bind is not None and self.bind.lazy_order):
            # Read in bulk, in group order: Blender's DQS sign rule needs each vertex's own order (groups.py); a
            # lazy bind asks for it where a pose needs it (give_order), a B-Bone expansion reads it all again.
            # (Envelope weights come from inputs read in vertex order already: see _read_inputs.)
            self.inputs = Inputs.read(obj, armature_of(obj), bulk_ok=False, envelopes=self.plan.groups_optional)
            self._make_bind(obj, keep_rest=True)
        if method == 'BLEND' and not self.blend.in_bind:
            # First BLEND on a bind made without the blend options (deform(method='BLEND') on another method's
            # object): read the factors and bind again from the inputs already read.
            self.blend.wanted = True
            self.blend.refresh(obj, True)
            self._make_bind(obj, keep_rest=True)
        if method != 'LBS' and self.bind_bone_rest != self.space.bone_rest and mathutil.any_scaled(matrices):
            self._make_bind(obj, keep_rest=True)  # DQS, BLEND and COR split a scaled bone in its rest frame
        if method == 'COR':
            self.cor.ensure(self.bind, obj.data, native.context())
        self.give_order(obj, method, matrices)

    def _explain(self, obj, matrices, positions, values):
        """Which bone, object, vertex or shape key holds the number the library refused."""
        mesh_eval, arm_eval = self._posed if self._posed is not None else (obj, armature_of(obj))
        names = self.inputs.bone_names
        slots = self.bbone.slots if self.bbone is not None else None
        msg = diagnose.pose_problem(obj, arm_eval, lambda i: names[slots[i][0] if slots else i], matrices, mesh_eval)
        if msg is None and values is not None:
            msg = diagnose.key_problem(obj, self.keys.names, values) or diagnose.mix_problem(obj, self.keys, values)
        if msg is None and positions is not None:
            if self.keys is None:
                msg = diagnose.rest_problem(obj, positions)
            else:
                values = self.keys.values(obj.data.shape_keys)
                msg = (diagnose.key_problem(obj, self.keys.names, values) or diagnose.rest_problem(obj, positions)
                       or diagnose.mix_problem(obj, self.keys, values))
        return msg

    def _deform(self, obj, method, matrices, out, positions, values, depsgraph):
        p = self.plan
        if p.output == stack.AFFINE or self.mask is not None:
            # What comes into the modifier is only in Blender's evaluation (where the AFFINE node group keeps it);
            # the mask and the Multi Modifier's mix: the library mixes, in mesh space.
            first = None
            if p.output == stack.AFFINE:
                depsgraph = depsgraph or self.depsgraph
                prev = stack.captured_input(obj, depsgraph) if depsgraph is not None else None
                if prev is None:
                    raise SkinlabError(p.why_affine())
                if p.mix != native.MIX_MASK:
                    first = positions  # the chain's first input: the shape-key mix (None: the rest)
            else:
                prev = positions  # the mask mixes what comes in (the rest, or the key mix) with its skin
            to_mesh = mathutil.matrix34(self.space.to_mesh) if self.space.to_mesh is not None else None
            if values is not None and prev is None:
                prev = self.keys.positions(("MIX", values), self.mix)
            return self.bind.deform_stack(native.context(), method, matrices, input=prev, mask=self.mask,
                                          first=first, to_mesh=to_mesh, out=out, mix=p.mix)
        if values is not None:
            return self.bind.deform_shapes(native.context(), method, matrices, self.keys.shapes, values, out)
        if self.space.to_mesh is None:
            return self.bind.deform(native.context(), method, matrices, out, positions)
        n = 3 * self.bind.vertex_count
        self.tmp = self.tmp if self.tmp is not None and len(self.tmp) == n else array('f', bytes(4 * n))
        if positions is not None:  # into the bind's armature space
            positions = native.transform_points(positions, mathutil.matrix34(self.space.to_mesh.inverted_safe()),
                                                self.tmp)
        self.tmp = self.bind.deform(native.context(), method, matrices, self.tmp, positions)
        return native.transform_points(self.tmp, mathutil.matrix34(self.space.to_mesh), out)

    def write(self, obj, result):
        """Put result() where Skinlab's modifier reads it: positions, or an AFFINE plan's maps. A write from a
        handler (depsgraph update, frame change) is evaluated by Blender's second pass of that same update, which
        runs no handler, so it never comes back as an edit; any other (Add, Rebind, a file opened, undo) is seen
        at the next update, after whatever a script did in between, and that update is checked as an edit (its
        rest, weights and shape keys read back), never taken on trust."""
        mesh = output.target_mesh(obj)  # obj's own, or its helper's (a linked or shared mesh)
        if mesh != obj.data and len(mesh.vertices) != len(obj.data.vertices):
            output.fit_helper(obj, len(obj.data.vertices))  # vertices added or deleted in Edit Mode
        elif mesh == obj.data:
            output.claim_mesh(obj)  # a shared mesh: the others sharing it take helpers (output.shares_attribute)
        if self.plan.output == stack.AFFINE:
            stack.write_maps(mesh, result)
        else:
            output.write_positions(mesh, result)

    def update(self, obj, depsgraph, force=False, written=None):
        """The frame step for obj (an original mesh object with a Skinlab modifier): prepare, pose, deform and
        write for depsgraph's frame. Never raises for bad input: the reason goes to the status. Returns True if
        it wrote. written: a set of mesh pointers already written this round (linked duplicates that agree)."""
        mod = output.find_modifier(obj)
        if mod is None:
            return False
        self.catch_up_renames(obj)
        mode = obj.mode
        if mode == 'EDIT':
            self.invalidate(WEIGHTS)
            self.last = None
            self.status.set("Paused in Edit Mode")
            return False
        if obj.data.is_editmode and output.helper_of(obj) is None:
            # A linked duplicate has the shared mesh in Edit Mode: its attributes are out of reach until it leaves
            # (Blender shows the edit mesh, with the attribute as last written); the rest and weights are read then.
            self.invalidate(WEIGHTS)
            self.last = None
            self.status.set("Paused while its mesh is in Edit Mode (shared with another object)")
            return False
        if self.last_mode in ('EDIT', 'WEIGHT_PAINT', 'SCULPT') and mode != self.last_mode:
            self.invalidate(WEIGHTS)
        self.last_mode = mode
        if not (mod.show_render if is_render(depsgraph) else mod.show_viewport):
            self.last = None  # deform when it is shown again
            return False
        mesh = output.target_mesh(obj)
        if (written is not None and mesh.as_pointer() in written
                and not (output.needs_helper(obj) and output.helper_of(obj) is None)):
            return False  # a linked duplicate that agrees was just written (one that needs a helper goes on)
        t0 = time.perf_counter()
        self.depsgraph = depsgraph
        try:
            method = obj.skinlab.method
            arm = armature_of(obj)
            if self.facts is None or ARMATURE in self.stale or arm.data.animation_data is not None:
                self.facts = stack.BoneFacts(arm)
            self.plan = stack.plan(obj, arm, mod, render=is_render(depsgraph), facts=self.facts)
            if self.plan.readback:
                # The weights depend on where the modifiers before (or the shape keys) leave the vertices: read
                # that back from this evaluation (the AFFINE node group keeps it). Before the group has run once
                # there is nothing to read: the rest stands in for one update, and the write below makes the next
                # one exact.
                self.input_x = stack.captured_input(obj, depsgraph) if stack.valid_group(mod.node_group) else None
                if self.input_x is None:
                    force = True
            matrices = self.pose(obj, arm, depsgraph)
            state = self.input_state(obj, depsgraph)
            frame = (matrices, method, state, self.plan.key)
            if not force and self.last == frame:
                return False
            if output.needs_helper(obj) and output.helper_of(obj) is None:
                output.use_helper(obj, self.inputs.rest)  # its mesh became shared: a result of its own
                mesh = output.target_mesh(obj)
            self.write(obj, self.result(obj, method, matrices, depsgraph, state))
            group = (self.plan.output, mod.node_group)
            if group != self.group:  # the node group of the output mode, checked only when either changes
                stack.use_output(obj, mod, self.plan.output)
                self.group = (self.plan.output, mod.node_group)
            for hook in AFTER_WRITE:  # e.g. the live difference view (compare/live.py)
                hook(self, obj, matrices, method, depsgraph)
        except SkinlabError as ex:
            self.status.set(str(ex), error=True)
            self.last = None
            return False
        except (ReferenceError, RuntimeError) as ex:  # Blender data freed or refused under us
            self.status.set("Blender refused: %s" % ex, error=True)
            self.last = None
            return False
        self.last = frame
        self.key_state = state if self.input == 'SHAPES' else (
            self.keys.frame_state(obj, depsgraph) if self.keys is not None else None)
        st = self.status
        st.last_ms = (time.perf_counter() - t0) * 1000.0
        st.deform_count += 1
        if self.unchecked:
            # Never claim what was not seen: a script may have set weights then (see driver.py).
            st.set("Weights and shape keys not checked since %s: skinning %d vertices with %d bones (%s); Rebind if "
                   "a script set weights or key points" % (self.unchecked, st.vertices, st.bones, method))
        else:
            st.set("Skinning %d vertices with %d bones (%s)" % (st.vertices, st.bones, method))
        if written is not None:
            written.add(mesh.as_pointer())
        return True

    def _close_bind(self):
        if self.bind is not None:
            self.bind.close()
        self.bind = None

    def free(self):
        self._close_bind()
        if self.keys is not None:
            self.keys.close()
        self.keys = None

    def batchable(self, obj, method):
        """Can the frame driver's batch (batch.py) deform this skin, as update() just left it? Not: B-Bones, a bind
        in armature space, a mesh shared by several objects, inputs in group order under a DQS method, a DQS pose
        that would need the bind made again with new rest frames, BLEND or COR binds not ready."""
        if self.bind is None or self.inputs is None or self.space.rest_inv is None or self.bbone is not None:
            return False
        # Only the rest as input and positions as output (other inputs or output modes write their own way), and
        # no mask (the batch deforms plainly; envelope weights are in the bind already).
        if getattr(self, "input", 'REST') != 'REST' or self.plan.output != stack.ABSOLUTE or self.mask is not None:
            return False
        if self.space.to_mesh is not None or obj.data.users > 1 or self.status.error:
            return False
        if len(self.space.rest_inv) != len(self.inputs.bone_names) or self.bind.bone_count != self.n_slots:
            return False
        if method != 'LBS' and ((not self.inputs.ordered and not self.bind.lazy_order)
                                or self.bind_bone_rest != self.space.bone_rest):
            return False
        if method == 'BLEND' and not self.blend.in_bind:
            return False
        if method == 'COR' and (not self.bind.has_centers or self.cor.check):
            return False
        return True

    # -- inside prepare() -------------------------------------------------------------------------------------

    @property
    def n_slots(self):
        """The bind's bone count: the deform bones, or the B-Bone expansion's slots."""
        return len(self.inputs.bone_names) if self.bbone is None else self.bbone.n_slots

    def follow_renames(self, obj, arm):
        """Rename obj's vertex groups after the bones renamed since the last look, as Blender does for a mesh whose
        Armature modifier uses the armature (Skinlab clears that modifier's armature, which keeps Blender from
        doing it). A rename is a bone whose name changed in place while the others kept theirs. Where the new name
        is a group's already, Blender's versions differ: that rename is Blender's own (output.rename_as_blender).
        True if it renamed a group."""
        names = [b.name for b in arm.data.bones]
        old, self.bone_list = self.bone_list, names
        if old is None or old == names or len(old) != len(names):
            return False
        arm_mod = output.stood_in_modifier(obj)
        if arm_mod is not None and arm_mod.object == arm:
            return False  # not detached: Blender renamed the groups itself
        old_set, new_set = set(old), set(names)
        renamed = False
        for was, now in zip(old, names):
            if was != now and was not in new_set and now not in old_set:
                vg = obj.vertex_groups.get(was)
                if vg is None:
                    continue
                if obj.vertex_groups.get(now) is None:
                    vg.name = now
                elif arm_mod is not None and arm_mod.object is None:
                    output.rename_as_blender(obj, arm_mod, arm, was, now)
                else:
                    continue  # no detached Armature modifier: Blender renames nothing here
                renamed = True
        return renamed

    def catch_up_renames(self, obj):
        """follow_renames() with obj's armature, before anything that may fail (a skin in an error state must
        still follow the renames: Remove gives the groups back to Blender's modifier) or hand obj to Blender."""
        try:
            arm = obj.skinlab.armature
            if arm is not None and arm.type == 'ARMATURE' and arm.data is not None and arm.mode != 'EDIT':
                return self.follow_renames(obj, arm)
        except (AttributeError, ReferenceError, RuntimeError):
            pass
        return False

    def _read_inputs(self, obj, arm):
        """Read the inputs if the signature changed or WEIGHTS or REST is stale, and the shape keys with them;
        True if the bind must be made again."""
        sig = signature(obj, arm)
        if sig != self.signature or self.bone_list is None:
            if self.follow_renames(obj, arm):
                sig = signature(obj, arm)
        rebind = keys = False
        if sig != self.signature or self.inputs is None:
            self.inputs = Inputs.read(obj, arm, bulk_ok=not self.plan.envelopes, envelopes=self.plan.groups_optional)
            self.signature = sig
            rebind = keys = True
            self.stale.discard(GROUPS)
            self.unchecked = None
        elif WEIGHTS in self.stale:
            new = Inputs.read(obj, arm, bulk_ok=not self.plan.envelopes, envelopes=self.plan.groups_optional)
            self.cor.check = True
            keys = True
            if new != self.inputs:
                self.inputs = new
                rebind = True
            self.stale.discard(GROUPS)
            self.unchecked = None
        elif REST in self.stale:
            rest = inputs.rest_positions(obj.data)
            if rest != self.inputs.rest:
                self.inputs.rest = rest
                self.cor.check = True
                rebind = keys = True
            else:  # a key's Relative To or vertex group may have changed (the panel tags the mesh so)
                keys = self.keys is not None and self.keys.structure != shapes.structure(obj)
        self.stale.discard(REST)
        if GROUPS in self.stale:
            self.stale.discard(GROUPS)
            differ, loop = self._weights_differ(obj)
            self.weight_checks += 1
            if differ is None:
                self.unchecked = "a geometry update whose weights could not be read back"
            else:
                self.unchecked = None
            if differ:
                # A script set weights: take them as a bind reads them (vertex order, zero weights kept).
                if loop is not None:
                    self.inputs = Inputs(self.inputs.bone_names, inputs.rest_positions(obj.data), *loop)
                else:
                    self.inputs = Inputs.read(obj, arm, bulk_ok=False, envelopes=self.plan.use_envelopes)
                self.cor.check = True
                rebind = keys = True
            elif differ is not None:
                self._orders_moved(obj, inputs.group_bone_map(obj, self.inputs.bone_names), loop)
            # A script may have moved a key's points (key_blocks[...].data[i].co, then mesh.update()): that tags
            # the mesh as a weight edit does, so the keys are read again with the weights (the values alone are
            # read every frame).
            keys = keys or self.keys is not None
        if keys or (self.keys is None) != (shapes.key_of(obj.data) is None):
            self._read_keys(obj)
        return rebind

    def _weights_differ(self, obj):
        """(differ, influences): do obj's vertex groups now differ from the bind's weights? Compared with what the
        driver read in bulk (groups.prefetch, for a big mesh with few groups), else read here vertex by vertex
        (cheaper than the bulk read for most meshes, and no evaluation), then also returned to bind from.
        differ is None where nothing could be read (not in Object Mode). The compare is the library's
        (native.influences_differ): as sets a vertex where the bind's inputs came in group order (a bulk read, whose
        own orders the lazy bind asks for where it needs them: _orders_moved), in sequence where they came in each
        vertex's own order (the bind follows that order under Blender's DQS sign rule, so a change of it counts).
        The driver reads in bulk only for binds of the first kind (_check_weights)."""
        x = self.inputs
        if obj.data.library is not None:
            return False, None  # a linked mesh's weights come from its library: nothing in this file sets them
        gmap = inputs.group_bone_map(obj, x.bone_names)
        if not any(b >= 0 for b in gmap):
            return False, None
        mine = (x.offsets, x.bones, x.weights)
        bulk = groups.take(obj, gmap)
        if bulk is not None:
            return native.influences_differ(bulk, mine, len(x.bone_names), ordered=x.ordered) is not None, None
        if obj.mode != 'OBJECT':
            return None, None
        loop = inputs.influences(obj.data, gmap)
        return native.influences_differ(loop, mine, len(x.bone_names), ordered=x.ordered) is not None, loop

    def keys_moved(self, obj, depsgraph):
        """Have the shape-key values changed since the last write? (A geometry update of the mesh then may be
        theirs alone: Blender lists the mesh as changed either way.)"""
        if self.keys is None or self.last is None:
            return False
        try:
            return self.keys.frame_state(obj, depsgraph) != self.key_state
        except (RuntimeError, ReferenceError):
            return True

    def _read_keys(self, obj):
        if self.keys is not None:
            self.keys.close()
            self.keys = None
        self.last = None
        if shapes.key_of(obj.data) is not None:
            self.keys = shapes.ShapeKeys(obj, self.inputs.rest)

    def _place(self, src_mesh, src_arm, arm, rebind):
        """Bring the bones' rest into the objects' placement now; True if the bind must be made again."""
        sp, names = self.space, self.inputs.bone_names
        if rebind or ARMATURE in self.stale or sp.rest_inv is None or arm.mode == 'EDIT':
            sp.rest_inv = inputs.rest_inverses(src_arm, names)
            sp.placement = None
            self.stale.discard(ARMATURE)
        a, _ = inputs.to_mesh_space(src_mesh, src_arm)
        placement = tuple(a[0]) + tuple(a[1]) + tuple(a[2])
        # Envelopes (and bones that multiply their groups by them): a change of a radius, a distance, a weight or
        # an option weighs the vertices again.
        p = self.plan
        table, envelope_key = stack.envelope_table(src_arm, names, p) if p.envelopes else ([], None)
        envelope_key = (p.use_groups, p.use_envelopes, envelope_key)
        reweigh = envelope_key != self.envelope_key
        if placement == sp.placement and not rebind and not reweigh and self.bind is not None:
            return False
        if mathutil.is_similarity(a):
            sp.bone_rest = inputs.bone_rest_matrices(a, src_arm, names)
            to_mesh = None
        else:
            sp.bone_rest = inputs.bone_rest_matrices(Matrix.Identity(4), src_arm, names)
            to_mesh = a
        # Another space, or the rest in armature space moved: bind again.
        rebind = (to_mesh is None) != (sp.to_mesh is None) or to_mesh is not None
        sp.to_mesh = to_mesh
        sp.placement = placement
        # Envelope weights and the B-Bone split depend on the position in armature space (the rest, or what came
        # in), so they are made again whenever the placement, that position or the weights change.
        x = self.inputs
        at = self.input_x if (p.readback and self.input_x is not None) else x.rest
        weights = (x.offsets, x.bones, x.weights)
        if p.envelopes:
            weights = stack.weights_at(at, mathutil.matrix34(a.inverted_safe()), x, src_arm, p, table)
            # Measured in armature space: moving or scaling the mesh against its rig weighs it anew, and the bind
            # must take the new weights (it kept the old ones when only the placement had changed).
            if self.bind_weights is None or tuple(weights) != tuple(self.bind_weights):
                reweigh = True
        self.bind_weights, self.envelope_key = weights, envelope_key
        self.bbone = bbone.expand(src_arm, names, at, *weights, a.inverted_safe())
        if self.bbone is not None:
            sp.bone_rest = bbone.bone_rest_matrices(a if to_mesh is None else Matrix.Identity(4), src_arm, names,
                                                    self.bbone)
            rebind = True
        return rebind or reweigh

    def _make_bind(self, obj, keep_rest=False):
        x, sp = self.inputs, self.space
        if not keep_rest or self.bind_rest is None:
            at = self.input_x if (self.plan.readback and self.input_x is not None) else None
            rest = x.rest if at is None else at
            self.bind_rest = (rest if sp.to_mesh is None
                              else native.transform_points(rest, mathutil.matrix34(sp.to_mesh.inverted_safe())))
            self.bind_x = at
        self._close_bind()  # the bind only: the shape keys stay (their basis is the inputs' rest, not the bind)
        self.last = None
        offsets, bones, weights = ((self.bind_weights or (x.offsets, x.bones, x.weights)) if self.bbone is None else
                                   (self.bbone.offsets, self.bbone.bones, self.bbone.weights))
        # Influences read in bulk come in group order, not each vertex's own: the bind then asks for the vertices
        # whose order Blender's DQS sign rule needs, pose by pose (give_order). A B-Bone expansion reads it all.
        lazy = not x.ordered and self.bbone is None
        try:
            self.bind = native.Bind(self.bind_rest, offsets, bones, weights, self.n_slots, sp.bone_rest,
                                    dq_sign=obj.skinlab.dq_sign, lazy_order=lazy, **self.blend.bind_options())
        except SkinlabError as ex:
            if not diagnose.is_value_error(ex):
                raise
            mesh_eval, arm_eval = self._posed if self._posed is not None else (obj, armature_of(obj))
            raise diagnose.explain(ex, diagnose.rest_problem(obj, x.rest) or diagnose.weights_problem(
                obj, x.bone_names, x.offsets, x.bones, x.weights) or diagnose.transform_problem(
                (mesh_eval, arm_eval))) from None
        self.bind_bone_rest = sp.bone_rest
        self.bind_dq_sign = obj.skinlab.dq_sign
        self.given = {}
        st = self.status
        st.bind_count += 1
        st.vertices, st.bones, st.influences = (self.bind.vertex_count, self.bind.bone_count,
                                                self.bind.influence_count)


# -- what every skin checks of its object ---------------------------------------------------------------------

# Called by Skin.update after a skin wrote its positions: hook(skin, obj, matrices, method, depsgraph). A hook may
# deform again with the same matrices (skin.deform) and write its own attributes; it raises SkinlabError only.
AFTER_WRITE = []


def own_order(vertex, gmap, n_groups):
    """vertex's deform bones (indices through gmap, the group -> bone map) in the order of its own entries
    (`vertex.groups`), which Blender's DQS sign rule follows; zero weights kept, as inputs.influences keeps them."""
    out = []
    for g in vertex.groups:
        gi = g.group
        b = gmap[gi] if gi < n_groups else -1
        if b >= 0:
            out.append(b)
    return tuple(out)


def is_render(depsgraph):
    return getattr(depsgraph, "mode", 'VIEWPORT') == 'RENDER'


def limit_threads(depsgraph):
    """Blender's own thread setting (Render > Performance > Threads, which `blender -t` sets) caps the library's
    pool, as it caps Blender's."""
    scene = getattr(depsgraph, "scene", None)
    if scene is not None:
        native.limit_threads(scene.render.threads)


def identity(obj):
    """What tells one object from another that took its name: session_uid (4.x+), else the address."""
    uid = getattr(obj, "session_uid", None)
    return ("uid", uid) if uid is not None else ("ptr", obj.as_pointer())


def key_of(obj):
    return getattr(obj, "name_full", obj.name)


def signature(obj, arm):
    mesh = obj.data
    key = shapes.key_of(mesh)
    return (len(mesh.vertices), len(mesh.edges), len(mesh.polygons), len(mesh.loops),
            tuple(vg.name for vg in obj.vertex_groups),
            tuple(inputs.deform_bone_names(arm)), key_of(arm), bbone.layout_key(arm),
            0 if key is None else len(key.key_blocks))


def check_mesh(obj, envelopes=False):
    """Inputs Skinlab refuses, with the reason; raises SkinlabError. envelopes: the Armature modifier weighs by
    bone envelopes too, so the mesh needs no vertex group."""
    mesh = obj.data
    if len(mesh.vertices) == 0:
        raise SkinlabError("mesh '%s' has no vertices" % mesh.name)
    problem = shapes.check(obj)
    if problem:
        raise SkinlabError(problem)
    if (obj.parent is not None and obj.parent_type == 'ARMATURE'
            and any(m.type == 'ARMATURE' for m in obj.modifiers)):
        raise SkinlabError("'%s' is parented to '%s' with Armature Deform and also has an Armature modifier, so "
                           "Blender deforms it twice (the parent's deform, then the modifier's): parent it with "
                           "Object (Keep Transform), or remove the Armature modifier" % (obj.name, obj.parent.name))
    if len(obj.vertex_groups) == 0 and not envelopes:
        raise SkinlabError("object '%s' has no vertex groups: nothing to skin it with" % obj.name)


def armature_of(obj):
    """The armature that skins obj: obj.skinlab.armature, else its Armature modifier's object, else its parent."""
    arm = obj.skinlab.armature or obj.skinlab.saved_object
    if arm is None:
        arm, _ = inputs.find_armature(obj)
    if arm is None:
        if obj.skinlab.armature_modifier:
            raise SkinlabError("the armature of '%s' is gone (deleted?): pick one in the Skinlab panel and Rebind"
                               % obj.name)
        raise SkinlabError("'%s' has no armature: pass armature=, add an Armature modifier, or parent it to an "
                           "armature" % obj.name)
    if arm.type != 'ARMATURE':
        raise SkinlabError("'%s' is a %s, not an armature" % (arm.name, arm.type.lower()))
    return arm


# -- every skin of this session -------------------------------------------------------------------------------

_skins = {}


def peek(obj):
    """obj's Skin, or None; never makes one. obj may be an evaluated object."""
    return _skins.get(key_of(obj.original if hasattr(obj, "original") else obj))


def get(obj):
    """obj's Skin, made empty when missing."""
    k = key_of(obj)
    s = _skins.get(k)
    if s is None:
        s = _skins[k] = Skin(k)
    return s


def catch_up_renames(obj):
    """The bone renames obj's skin (if any) has not followed yet, followed now (before Remove or a hand-over)."""
    s = peek(obj)
    return s.catch_up_renames(obj) if s is not None else False


def drop(obj):
    s = _skins.pop(key_of(obj), None)
    if s is not None:
        s.free()


def invalidate_all():
    """After undo, redo or loading a file: every skin reads its weights and armature rest again (cheap when
    nothing changed)."""
    for s in _skins.values():
        s.invalidate(WEIGHTS, ARMATURE)
        s.last = None
        # Undo gives the bones and the vertex groups back together: a bone name that differs from the last look is
        # not a rename to follow (following it renamed the groups back after Blender restored them).
        s.bone_list = None


def clear():
    for s in _skins.values():
        s.free()
    _skins.clear()


def keys():
    return list(_skins)
