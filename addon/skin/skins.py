# SPDX-License-Identifier: GPL-3.0-or-later
"""One mesh object's skin: it reads its inputs from Blender, binds them in the C library, gathers the pose,
deforms, and writes the result where Skinlab's modifier reads it.

    skin = skins.get(obj)                      # the object's Skin (made empty on first use)
    skin.update(obj, depsgraph)                # the whole frame: prepare, pose, deform, write (never raises)
    skin.prepare(obj, arm)                     # a valid bind for the object as it is now (reads what is stale)
    matrices = skin.pose(obj, arm, depsgraph)  # the bones' matrices for this frame
    out = skin.deform(obj, method, matrices)   # array('f') of 3N mesh-local positions

A Skin holds no Blender data, only flat arrays and the library's bind, and it is keyed by the object's full name,
which survives undo, save and reload (an Object pointer does not). Every use re-validates the sizes against the
mesh as it is now, so a bind of the wrong size never reaches C.

What prepare() reads again, and when:
- the topology signature changed (vertex, edge, face or loop count, vertex group names, deform bones, armature,
  B-Bone layout): the inputs, then a new bind;
- invalidate(WEIGHTS) (after Weight Paint, Edit Mode, undo, reload): the inputs, and a new bind only if they
  differ;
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

from . import bbone, groups, inputs, methods, output, stack
from ..core import mathutil, native
from ..core.native import SkinlabError

# What invalidate() marks stale.
WEIGHTS = "weights"    # rest positions and vertex-group weights: read again, bind again only if they changed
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
        return isinstance(other, Inputs) and all(getattr(self, k) == getattr(other, k) for k in self.__slots__)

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

    def set(self, text, error=False):
        self.text, self.error = text, error


class Skin:
    def __init__(self, key):
        self.key = key
        self.token = None       # identity() of the object this skin was read from
        self.signature = None   # signature() the inputs were read for
        self.inputs = None      # Inputs
        self.stale = {WEIGHTS, ARMATURE}
        self.space = Space()
        self.bbone = None       # bbone.Expansion when an influence is on a B-Bone: the bind's bones are its slots
        self.blend = methods.BlendFactors()
        self.cor = methods.Centres()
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
        self.out = self.tmp = self.maps = None  # output buffers, reused frame to frame
        self.last_mode = None
        self.last = None        # (matrices, method, plan) of the last write: the same pose is not written twice
        self.status = Status()

    # -- the steps --------------------------------------------------------------------------------------------

    def invalidate(self, *what):
        """Mark WEIGHTS and / or ARMATURE stale: the next prepare() reads them again."""
        self.stale.update(what)

    def prepare(self, obj, arm, mesh_eval=None, arm_eval=None):
        """Make the bind valid for obj (original object) skinned by arm (original armature); returns self.

        mesh_eval / arm_eval: the evaluated objects whose transforms place the bones (defaults: the originals)."""
        check_mesh(obj, self.plan.use_envelopes)
        token = identity(obj)
        if token != self.token:
            # Another object under the same name (deleted and made again), or the same one after undo: re-read once.
            self.stale.add(WEIGHTS)
            self.token = token
        rebind = self._read_inputs(obj, arm)
        rebind = self.blend.refresh(obj, WEIGHTS in self.stale or rebind) or rebind
        x = self.input_x if self.plan.readback else None
        if (x is None) != (self.bind_x is None) or (x is not None and x != self.bind_x):
            rebind = True  # the bind is made at the positions that came in
        mask_for = (self.plan.mask_group, self.plan.invert)
        if WEIGHTS in self.stale or mask_for != self.mask_for or self.bind is None:
            self.mask, self.mask_for = stack.mask_weights(obj, self.plan), mask_for
        self.stale.discard(WEIGHTS)
        src_mesh, src_arm = mesh_eval or obj, arm_eval or arm
        rebind = self._place(src_mesh, src_arm, arm, rebind) or rebind
        if rebind or self.bind is None:
            self._make_bind()
        if self.bind.vertex_count != len(obj.data.vertices) or self.bind.bone_count != self.n_slots:
            # Cannot happen unless the mesh changed under us between the signature and now; never hand C a bad size.
            self.free()
            raise SkinlabError("the bind of '%s' no longer matches its mesh: rebind" % obj.name)
        return self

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

    def deform(self, obj, method, matrices, out=None, depsgraph=None):
        """Skin with the bind into out (array('f') of 3N, made if None), in mesh space whatever space the bind is
        in. obj: the original object (BLEND's factors and COR's triangles are read from it when needed).
        depsgraph: where an AFFINE plan's deform finds what came into Skinlab's modifier (default: the one of the
        update running now)."""
        self._ready(obj, method, matrices)
        p = self.plan
        if p.output == stack.AFFINE or self.mask is not None:
            # What comes into the modifier is only in Blender's evaluation (where the AFFINE node group keeps it);
            # the mask and the Multi Modifier's mix: the library mixes, in mesh space.
            prev = None
            if p.output == stack.AFFINE:
                depsgraph = depsgraph or self.depsgraph
                prev = stack.captured_input(obj, depsgraph) if depsgraph is not None else None
                if prev is None:
                    raise SkinlabError(p.why_affine())
            to_mesh = mathutil.matrix34(self.space.to_mesh) if self.space.to_mesh is not None else None
            return self.bind.deform_stack(native.context(), method, matrices, input=prev, mask=self.mask,
                                          to_mesh=to_mesh, out=out, mix=p.mix)
        if self.space.to_mesh is None:
            return self.bind.deform(native.context(), method, matrices, out)
        n = 3 * self.bind.vertex_count
        self.tmp = self.bind.deform(native.context(), method, matrices,
                                    self.tmp if self.tmp is not None and len(self.tmp) == n else None)
        return native.transform_points(self.tmp, mathutil.matrix34(self.space.to_mesh), out)

    def deform_maps(self, obj, method, matrices):
        """Each vertex's affine map from the positions that come into Skinlab's modifier to its result (the
        AFFINE output, stack.py): four array('f') of 3N, mesh space, reused from frame to frame."""
        self._ready(obj, method, matrices)
        p = self.plan
        to_mesh = mathutil.matrix34(self.space.to_mesh) if self.space.to_mesh is not None else None
        self.maps = self.bind.deform_affine(native.context(), method, matrices, mask=self.mask, mix=p.mix,
                                            to_mesh=to_mesh, outs=self.maps)
        return self.maps

    def result(self, obj, method, matrices):
        """What write() takes for this frame: positions (ABSOLUTE) or the maps (AFFINE)."""
        if self.plan.output == stack.AFFINE:
            return self.deform_maps(obj, method, matrices)
        n = 3 * self.bind.vertex_count
        if self.out is None or len(self.out) != n:
            self.out = array('f', bytes(4 * n))
        return self.deform(obj, method, matrices, self.out)

    def _ready(self, obj, method, matrices):
        """What a deform with this method and pose needs of the bind beyond prepare()."""
        if method != 'LBS' and not self.inputs.ordered:
            # Read in bulk, in group order: Blender's DQS sign rule needs each vertex's own order (groups.py).
            # (Envelope weights come from inputs read in vertex order already: see _read_inputs.)
            self.inputs = Inputs.read(obj, armature_of(obj), bulk_ok=False, envelopes=self.plan.use_envelopes)
            self._make_bind(keep_rest=True)
        if method == 'BLEND' and not self.blend.in_bind:
            # First BLEND on a bind made without the blend options (deform(method='BLEND') on another method's
            # object): read the factors and bind again from the inputs already read.
            self.blend.wanted = True
            self.blend.refresh(obj, True)
            self._make_bind(keep_rest=True)
        if method != 'LBS' and self.bind_bone_rest != self.space.bone_rest and mathutil.any_scaled(matrices):
            self._make_bind(keep_rest=True)  # DQS, BLEND and COR split a scaled bone in its rest frame
        if method == 'COR':
            self.cor.ensure(self.bind, obj.data, native.context())

    def write(self, obj, result):
        """Put result() where Skinlab's modifier reads it: positions, or an AFFINE plan's maps."""
        if self.plan.output == stack.AFFINE:
            stack.write_maps(obj.data, result)
        else:
            output.write_positions(obj.data, result)

    def update(self, obj, depsgraph, force=False, written=None):
        """The frame step for obj (an original mesh object with a Skinlab modifier): prepare, pose, deform and
        write for depsgraph's frame. Never raises for bad input: the reason goes to the status. Returns True if
        it wrote. written: a set of mesh pointers already written this round (linked duplicates that agree)."""
        mod = output.find_modifier(obj)
        if mod is None:
            return False
        mode = obj.mode
        if mode == 'EDIT':
            self.invalidate(WEIGHTS)
            self.last = None
            self.status.set("Paused in Edit Mode")
            return False
        if self.last_mode in ('EDIT', 'WEIGHT_PAINT') and mode != self.last_mode:
            self.invalidate(WEIGHTS)
        self.last_mode = mode
        if not (mod.show_render if is_render(depsgraph) else mod.show_viewport):
            self.last = None  # deform when it is shown again
            return False
        mesh = obj.data
        if written is not None and mesh.as_pointer() in written:
            return False  # a linked duplicate that agrees was just written
        t0 = time.perf_counter()
        self.depsgraph = depsgraph
        try:
            method = obj.skinlab.method
            arm = armature_of(obj)
            if self.facts is None or ARMATURE in self.stale or arm.data.animation_data is not None:
                self.facts = stack.BoneFacts(arm)
            self.plan = stack.plan(obj, arm, mod, render=is_render(depsgraph), facts=self.facts)
            if self.plan.readback:
                # The weights depend on where the modifiers before leave the vertices: read that back from this
                # evaluation (the AFFINE node group keeps it). Before the group has run once there is nothing to
                # read: the rest stands in for one update, and the write below makes the next one exact.
                self.input_x = stack.captured_input(obj, depsgraph) if stack.valid_group(mod.node_group) else None
                if self.input_x is None:
                    force = True
            check_shared_mesh(obj, arm, method)
            matrices = self.pose(obj, arm, depsgraph)
            if not force and self.last == (matrices, method, self.plan.key):
                return False
            self.write(obj, self.result(obj, method, matrices))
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
        self.last = (matrices, method, self.plan.key)
        st = self.status
        st.last_ms = (time.perf_counter() - t0) * 1000.0
        st.deform_count += 1
        st.set("Skinning %d vertices with %d bones (%s)" % (st.vertices, st.bones, method))
        if written is not None:
            written.add(mesh.as_pointer())
        return True

    def free(self):
        if self.bind is not None:
            self.bind.close()
        self.bind = None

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
        if method != 'LBS' and (not self.inputs.ordered or self.bind_bone_rest != self.space.bone_rest):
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

    def _read_inputs(self, obj, arm):
        """Read the inputs if the signature changed or WEIGHTS is stale; True if the bind must be made again."""
        sig = signature(obj, arm)
        if sig != self.signature or self.inputs is None:
            self.inputs = Inputs.read(obj, arm, bulk_ok=not self.plan.envelopes, envelopes=self.plan.use_envelopes)
            self.signature = sig
            return True
        if WEIGHTS in self.stale:
            new = Inputs.read(obj, arm, bulk_ok=not self.plan.envelopes, envelopes=self.plan.use_envelopes)
            self.cor.check = True
            if new != self.inputs:
                self.inputs = new
                return True
        return False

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
        self.bind_weights, self.envelope_key = weights, envelope_key
        self.bbone = bbone.expand(src_arm, names, at, *weights, a.inverted_safe())
        if self.bbone is not None:
            sp.bone_rest = bbone.bone_rest_matrices(a if to_mesh is None else Matrix.Identity(4), src_arm, names,
                                                    self.bbone)
            rebind = True
        return rebind or reweigh

    def _make_bind(self, keep_rest=False):
        x, sp = self.inputs, self.space
        if not keep_rest or self.bind_rest is None:
            at = self.input_x if (self.plan.readback and self.input_x is not None) else None
            rest = x.rest if at is None else at
            self.bind_rest = (rest if sp.to_mesh is None
                              else native.transform_points(rest, mathutil.matrix34(sp.to_mesh.inverted_safe())))
            self.bind_x = at
        self.free()
        self.last = None
        offsets, bones, weights = ((self.bind_weights or (x.offsets, x.bones, x.weights)) if self.bbone is None else
                                   (self.bbone.offsets, self.bbone.bones, self.bbone.weights))
        self.bind = native.Bind(self.bind_rest, offsets, bones, weights, self.n_slots, sp.bone_rest,
                                **self.blend.bind_options())
        self.bind_bone_rest = sp.bone_rest
        st = self.status
        st.bind_count += 1
        st.vertices, st.bones, st.influences = (self.bind.vertex_count, self.bind.bone_count,
                                                self.bind.influence_count)


# -- what every skin checks of its object ---------------------------------------------------------------------

# Called by Skin.update after a skin wrote its positions: hook(skin, obj, matrices, method, depsgraph). A hook may
# deform again with the same matrices (skin.deform) and write its own attributes; it raises SkinlabError only.
AFTER_WRITE = []


def is_render(depsgraph):
    return getattr(depsgraph, "mode", 'VIEWPORT') == 'RENDER'


def identity(obj):
    """What tells one object from another that took its name: session_uid (4.x+), else the address."""
    uid = getattr(obj, "session_uid", None)
    return ("uid", uid) if uid is not None else ("ptr", obj.as_pointer())


def key_of(obj):
    return getattr(obj, "name_full", obj.name)


def signature(obj, arm):
    mesh = obj.data
    return (len(mesh.vertices), len(mesh.edges), len(mesh.polygons), len(mesh.loops),
            tuple(vg.name for vg in obj.vertex_groups),
            tuple(inputs.deform_bone_names(arm)), key_of(arm), bbone.layout_key(arm))


def check_mesh(obj, envelopes=False):
    """Inputs Skinlab refuses, with the reason; raises SkinlabError. envelopes: the Armature modifier weighs by
    bone envelopes too, so the mesh needs no vertex group."""
    mesh = obj.data
    if len(mesh.vertices) == 0:
        raise SkinlabError("mesh '%s' has no vertices" % mesh.name)
    if mesh.shape_keys is not None and len(mesh.shape_keys.key_blocks) > 0:
        raise SkinlabError("mesh '%s' has shape keys: Skinlab deforms the base mesh only, so it would drop them; "
                           "apply or remove the shape keys, or use Blender's Armature modifier" % mesh.name)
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


def check_shared_mesh(obj, arm, method):
    """The attribute lives on the mesh: objects sharing it must pose it alike (same armature, method and relative
    transform), or one would overwrite the other's pose."""
    import bpy
    mesh = obj.data
    if mesh.users <= 1:
        return
    rel = obj.matrix_world.inverted_safe() @ arm.matrix_world
    for other in bpy.data.objects:
        if other == obj or other.data != mesh or output.find_modifier(other) is None:
            continue
        other_arm = other.skinlab.armature or inputs.find_armature(other)[0]
        same = (other_arm == arm and other.skinlab.method == method)
        if same:
            orel = other.matrix_world.inverted_safe() @ other_arm.matrix_world
            same = all(abs(rel[i][j] - orel[i][j]) <= 1e-6 * (1.0 + abs(rel[i][j]))
                       for i in range(4) for j in range(4))
        if not same:
            raise SkinlabError("mesh '%s' is shared by '%s' and '%s', which pose it differently: make it single "
                               "user (Object > Relations > Make Single User)" % (mesh.name, obj.name, other.name))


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


def clear():
    for s in _skins.values():
        s.free()
    _skins.clear()


def keys():
    return list(_skins)
