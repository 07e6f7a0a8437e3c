# SPDX-License-Identifier: GPL-3.0-or-later
"""What the Armature modifier Skinlab stands in for does around the skinning, read from the object's modifier stack,
and the output mode for a stack whose input Skinlab cannot read.

Blender's Armature modifier (armature_deform.cc, MOD_armature.cc; checked on 3.4.1, 4.3.2 and 5.2.2):
- skins the positions that come into it: after the shape keys and every modifier before it;
- masks its effect by a vertex group: out = in + m (skin(in) - in), m the weight (1 - weight with Invert); a group
  name that the mesh lacks means no mask;
- Multi Modifier, when the Armature modifier just before it runs: skins what came into the first Armature modifier
  of that chain instead, and mixes with the previous result: 4.x out = (1 - m) prev + m skin(first), no mask group
  meaning m = 1; 3.4 out = m prev + (1 - m) skin(first), no group meaning m = 1 (the modifier then does nothing);
- Bone Envelopes: a vertex with no group of a deform bone (every vertex, with vertex groups off) is weighed by each
  deform bone's envelope at the vertex's input position; a bone with "Multiply Vertex Group by Envelope" scales its
  group's weights the same way, envelopes on or off.

So the skin's input is either the mesh's own coordinates (plus the shape keys): REST, which Skinlab reads and skins
itself (absolute positions, written as today), or what the modifiers before leave: STACK, which exists only inside
Blender's evaluation. For STACK, and for every Multi Modifier mix (the previous result is Blender's), Skinlab writes
each vertex's affine map instead (the C library measures it: skl_deform_affine), and a second node group applies it
to whatever positions come in. Deformers that animate on their own then stay exact with no work from Skinlab: only
a pose change rewrites the maps.

Envelope and B-Bone weights depend on the input position too: with a REST input they are made at bind time from the
rest (skl_envelope_weights, bbone.expand). With a STACK input ("readback") the AFFINE node group also keeps what
came in as an attribute of the evaluated mesh; each update reads it back, and when it moved the bind is made again
at those positions (weights and B-Bone split as Blender measures them), its maps exact there. That needs the
modifiers after Skinlab to leave the vertices as they are (deform-only ones); a Subdivision after is refused.

A mesh that cannot hold the object's own result (linked from a library, as an override leaves it, or shared by
linked duplicates) keeps the maps on the object's helper (output.py) like the positions; the AFFINE node group
then reads them through Object Info and Sample Index.
"""
import bpy

from . import output
from ..core import native
from ..core.native import SkinlabError

REST, STACK = 'REST', 'STACK'
ABSOLUTE, AFFINE = 'ABSOLUTE', 'AFFINE'

# Multi Modifier's mix changed between 3.4 and 4.x (see above); 3.5 and 3.6 are not checked here.
MULTI_RULE_NEW = (4, 0, 0)
MULTI_RULE_OLD_BEFORE = (3, 5, 0)

AFFINE_NODE_GROUP = "Skinlab Affine"
AFFINE_ATTRIBUTES = ("skinlab_affine_x", "skinlab_affine_y", "skinlab_affine_z", "skinlab_affine_t")
INPUT_ATTRIBUTE = "skinlab_input"  # on the evaluated mesh only: what came into Skinlab's modifier
SHAPE_KEYS = "<shape keys>"  # Plan.moved_by when the shape keys are what moves the input (see Plan)


class Plan:
    """What one evaluation of the stack asks of Skinlab.

    skin_input: REST or STACK (what the skinning itself deforms); output: ABSOLUTE or AFFINE; mix: native.MIX_*;
    mask_group: the stood-in modifier's mask group when the mesh has it ("" = no mask), invert: its Invert;
    use_groups / use_envelopes: the modifier's Bind To options; multiply: names of deform bones whose groups are
    scaled by their envelope; by_position: the bind's weights depend on the input position (envelopes, multiply,
    B-Bones); moved_by: the first modifier before that moves vertices ("" for none); readback: the bind is made at
    the positions that come in, read back from the evaluated mesh (by_position with a STACK input). key: all of it,
    to compare."""
    __slots__ = ("skin_input", "output", "mix", "mask_group", "invert", "use_groups", "use_envelopes", "multiply",
                 "by_position", "moved_by", "readback", "key")
    # moved_by is SHAPE_KEYS where nothing before moves vertices but the shape keys do and the weights depend on
    # where they leave them (envelopes, multiply, B-Bones): Blender measures those from the key mix, so Skinlab
    # reads it back as for a deformer.

    def __init__(self):
        self.skin_input, self.output, self.mix = REST, ABSOLUTE, native.MIX_MASK
        self.mask_group, self.invert = "", False
        self.use_groups, self.use_envelopes = True, False
        self.multiply = ()
        self.by_position = False
        self.moved_by = ""
        self.readback = False
        self.key = None

    @property
    def envelopes(self):
        """True when skl_envelope_weights makes the bind's weights: envelopes, a bone that multiplies, or vertex
        groups off (with envelopes off too, every vertex then keeps what comes in, as in Blender)."""
        return self.use_envelopes or bool(self.multiply) or not self.use_groups

    @property
    def groups_optional(self):
        """The mesh needs no vertex group of a bone: the modifier does not read them, or envelopes stand in."""
        return self.use_envelopes or not self.use_groups

    def why_affine(self):
        """Why skinlab.deform() has no result yet for this stack: what comes into Skinlab's modifier is read from
        its evaluated result, and there is none (before Add, or before the first evaluation after it)."""
        what = ("the result of the Armature modifier before it (Multi Modifier)" if self.mix != native.MIX_MASK
                else "where the shape keys leave the mesh" if self.moved_by == SHAPE_KEYS
                else "where modifier '%s' leaves the mesh" % self.moved_by)
        return ("the skinning's input is %s, which Skinlab reads from its own modifier's evaluated result, and it "
                "has none yet: add Skinlab, or let the scene update, first" % what)


class BoneFacts:
    """What plan() reads of the armature's bones (rest data, changed only by editing the armature, or by its own
    animation): the deform bones that multiply their groups by their envelope, and whether a deform bone is a
    B-Bone. Reading them is a loop over every bone, so a Skin keeps them until the armature changes."""
    __slots__ = ("multiply", "bbones")

    def __init__(self, arm):
        bones = arm.data.bones
        self.multiply = tuple(b.name for b in bones if b.use_deform and b.use_envelope_multiply)
        self.bbones = any(b.use_deform and b.bbone_segments > 1 for b in bones)


def _shown(m, render):
    return m.show_render if render else m.show_viewport


def _runs(m, render):
    """Does modifier m run in this evaluation? An Armature modifier without an armature does not."""
    if not _shown(m, render):
        return False
    if m.type == 'ARMATURE':
        return m.object is not None and m.object.type == 'ARMATURE'
    return True


def _multi_rule():
    v = tuple(bpy.app.version)
    if v >= MULTI_RULE_NEW:
        return native.MIX_MULTI
    if v < MULTI_RULE_OLD_BEFORE:
        return native.MIX_MULTI_OLD
    return None


def _refuse_before(m):
    if m.type in output.MOVES_VERTICES:
        return None
    if m.type in output.EDITS_WEIGHTS:
        return ("modifier '%s' (%s) comes before Skinlab and edits weights, which Skinlab reads from the vertex "
                "groups: apply it or move it below" % (m.name, m.type))
    return ("modifier '%s' (%s) comes before Skinlab and may change the vertex count: move it below the Armature "
            "modifier" % (m.name, m.type))


def plan(obj, arm, mod=None, arm_mod=None, render=False, facts=None):
    """The Plan for obj skinned by arm, Skinlab's modifier mod (None before Add) standing in for arm_mod (None: the
    one it stands in for now, or none). facts: BoneFacts(arm), if known. Raises SkinlabError with what to change
    where Skinlab cannot do what Blender does."""
    p = Plan()
    mods = list(obj.modifiers)
    stood = arm_mod if arm_mod is not None else output.stood_in_modifier(obj)
    end = mods.index(stood) if stood is not None else (mods.index(mod) if mod is not None else len(mods))
    # Between the stood-in modifier and Skinlab's nothing may move vertices: Blender runs it after the skinning.
    if stood is not None and mod is not None and mods.index(mod) > end:
        for m in mods[end + 1:mods.index(mod)]:
            if m.type not in output.HARMLESS and _shown(m, render):
                if m.type in output.MOVES_VERTICES:
                    raise SkinlabError("modifier '%s' (%s) sits between the Armature modifier '%s' and Skinlab: "
                                       "Blender runs it after the skinning; move it below Skinlab"
                                       % (m.name, m.type, stood.name))
                raise SkinlabError(_refuse_before(m))
    moved = []  # (index, modifier) of the modifiers before that move vertices
    for i, m in enumerate(mods[:end]):
        if m.type in output.HARMLESS or not _shown(m, render):
            continue
        problem = _refuse_before(m)
        if problem:
            raise SkinlabError(problem)
        if _runs(m, render):
            moved.append((i, m))
    if stood is not None:
        _options(p, obj, facts or BoneFacts(arm), stood, mod, mods, end, moved, render)
    elif moved:
        p.skin_input, p.moved_by = STACK, moved[0][1].name
    if (p.skin_input == REST and p.by_position and p.mix == native.MIX_MASK and obj.data.shape_keys is not None
            and len(obj.data.shape_keys.key_blocks) > 1):
        p.skin_input, p.moved_by = STACK, SHAPE_KEYS  # weights measured from the key mix (see Plan)
    if p.skin_input == STACK and p.by_position:
        # The weights depend on where the modifiers before leave each vertex: Skinlab reads that back from its own
        # modifier's result, which the modifiers after it must leave vertex for vertex.
        after = mods[mods.index(mod) + 1:] if mod is not None else mods[end + 1:]
        for m in after:
            if _shown(m, render) and m.type not in output.DEFORM_ONLY:
                what = ("bone envelopes" if p.use_envelopes else "B-Bone segments" if not p.multiply
                        else "'Multiply Vertex Group by Envelope' (bone '%s')" % p.multiply[0])
                if p.moved_by == SHAPE_KEYS:
                    raise SkinlabError("the Armature modifier '%s' measures %s from where the shape keys leave each "
                                       "vertex; Skinlab reads that from its own result, and modifier '%s' (%s) after "
                                       "it changes the vertices: move '%s' below, or keep Blender's Armature "
                                       "modifier" % (stood.name if stood else "", what, m.name, m.type, m.name))
                raise SkinlabError("the Armature modifier '%s' measures %s from where modifier '%s' leaves each "
                                   "vertex; Skinlab reads that from its own result, and modifier '%s' (%s) after it "
                                   "changes the vertices: move '%s' below the Armature modifier, or keep Blender's "
                                   "Armature modifier" % (stood.name if stood else "", what, p.moved_by, m.name,
                                                          m.type, p.moved_by))
        p.readback = True
    p.output = AFFINE if (p.skin_input == STACK or p.mix != native.MIX_MASK) else ABSOLUTE
    p.key = (p.skin_input, p.output, p.mix, p.mask_group, p.invert, p.use_groups, p.use_envelopes, p.multiply,
             p.by_position, p.moved_by, p.readback)
    return p


def _options(p, obj, facts, stood, mod, mods, end, moved, render):
    """Fill p from the stood-in Armature modifier's own options and its neighbours."""
    p.use_groups, p.use_envelopes = stood.use_vertex_groups, stood.use_bone_envelopes
    if stood.vertex_group and obj.vertex_groups.get(stood.vertex_group) is not None:
        p.mask_group, p.invert = stood.vertex_group, stood.invert_vertex_group
    if p.use_groups and facts.multiply:
        p.multiply = tuple(name for name in facts.multiply if obj.vertex_groups.get(name) is not None)
    # With neither vertex groups nor envelopes every weight is 0 wherever a vertex is: nothing to measure.
    p.by_position = p.use_envelopes or bool(p.multiply) or (facts.bbones and p.use_groups)
    # The Armature modifier right after this one (past Skinlab's) with Multi Modifier would mix with what comes
    # into this one, which only an Armature modifier in this place hands on.
    for m in mods[end + 1:]:
        if m == mod or (mod is None and m.type == 'NODES' and output.find_modifier(obj) == m):
            continue
        if m.type == 'ARMATURE' and m.use_multi_modifier and _runs(m, render):
            raise SkinlabError("Armature modifier '%s' after '%s' has Multi Modifier on and mixes with what comes "
                               "into '%s', which Skinlab standing in cannot hand it: let Skinlab stand in for '%s' "
                               "(armature= its armature), or turn its Multi Modifier off" % (m.name, stood.name,
                                                                                          stood.name, m.name))
        break
    chain = _multi_chain(stood, mods, end, render) if stood.use_multi_modifier else None
    if chain is None:
        if moved:
            p.skin_input, p.moved_by = STACK, moved[0][1].name
        return
    first = mods.index(chain)
    rule = _multi_rule()
    if rule is None:
        raise SkinlabError("Armature modifier '%s' has Multi Modifier on, whose mix Blender changed between 3.4 and "
                           "4.0; Skinlab follows both but was not checked on Blender %s: keep Blender's Armature "
                           "modifier" % (stood.name, bpy.app.version_string))
    p.mix = rule
    early = [m for i, m in moved if i < first]
    if early:
        raise SkinlabError("Armature modifier '%s' (Multi Modifier) skins what comes into '%s', and modifier '%s' "
                           "before it moves vertices, which Skinlab cannot read: move '%s' below, or keep Blender's "
                           "Armature modifier" % (stood.name, chain.name, early[0].name, early[0].name))
    p.skin_input = REST


def _multi_chain(stood, mods, end, render):
    """The first Armature modifier of stood's Multi Modifier chain (whose input stood skins), or None when Multi
    Modifier has no effect here (the modifier just before is no running Armature modifier)."""
    j = end - 1
    if j < 0 or mods[j].type != 'ARMATURE' or not _runs(mods[j], render):
        return None
    # Blender hands the input on from the first Armature modifier that runs through each following Armature
    # modifier with Multi Modifier on (MOD_previous_vcos_store).
    while mods[j].use_multi_modifier and j > 0 and mods[j - 1].type == 'ARMATURE':
        if not _runs(mods[j - 1], render):
            raise SkinlabError("Armature modifier '%s' (Multi Modifier) follows a chain of Armature modifiers in "
                               "which '%s' is off: Blender then mixes with what an earlier evaluation left; turn "
                               "'%s' on or remove it" % (stood.name, mods[j - 1].name, mods[j - 1].name))
        j -= 1
    return mods[j]


# ---- what the plan needs from the mesh and the armature ------------------------------------------------------

def mask_weights(obj, p):
    """array('f') of the mask weight a vertex (Invert applied), or None for no mask. A mesh whose vertices belong to
    no group at all has no weights to mask with: Blender then leaves the modifier's effect whole."""
    if not p.mask_group:
        return None
    from array import array
    gi = obj.vertex_groups[p.mask_group].index
    mesh = obj.data
    out = array('f', bytes(4 * len(mesh.vertices)))
    any_group = False
    for v in mesh.vertices:
        groups = v.groups
        if len(groups):
            any_group = True
        for g in groups:
            if g.group == gi:
                out[v.index] = min(1.0, max(0.0, g.weight))
                break
    if not any_group:
        return None
    if p.invert:
        for i in range(len(out)):
            out[i] = 1.0 - out[i]
    return out


def envelope_table(arm_obj, bone_names, p):
    """The bind's envelopes, in the armature's pose-channel order: a list of native.Envelope, and a key of every
    value in it (the bind is made again when the key changes)."""
    index = {name: i for i, name in enumerate(bone_names)}
    multiply = set(p.multiply)
    table = []
    for pb in arm_obj.pose.bones:
        b = pb.bone
        i = index.get(b.name)
        if i is None:  # a bone with Deform off: no envelope, no groups
            continue
        flags = (native.ENVELOPE_DEFORM if p.use_envelopes else 0) | (native.ENVELOPE_MULTIPLY
                                                                       if b.name in multiply else 0)
        table.append(native.Envelope(tuple(b.head_local), tuple(b.tail_local), b.head_radius, b.tail_radius,
                                     b.envelope_distance, b.envelope_weight, i, flags))
    return table, tuple(tuple(e) for e in table)


def weights_at(positions, to_armature, inputs, arm_obj, p, table):
    """(offsets, bones, weights) that Blender's modifier uses at these positions (mesh space; to_armature: a 3x4
    array('f') mesh space to armature space), from the vertex groups in inputs and the envelopes in table."""
    groups = (inputs.offsets, inputs.bones, inputs.weights) if p.use_groups else (None, None, None)
    return native.envelope_weights(positions, to_armature, groups, len(inputs.bone_names), table,
                                   p.use_envelopes)


# ---- the AFFINE output: four attributes and the node group that applies them --------------------------------

_MARK = output._AFFINE_MARK


def valid_group(ng):
    return ng is not None and ng.bl_idname == 'GeometryNodeTree' and ng.get(_MARK) == 1


def affine_node_group(helper=None):
    """Group Input -> Set Position (Position = x * P.x + y * P.y + z * P.z + t, P the incoming position, x y z t the
    four attributes) -> Group Output. helper: the maps live on that helper object's mesh (obj's own mesh is linked
    or shared: output.py), read through Object Info and Sample Index, index for index; one group a helper."""
    mark = helper.name if helper is not None else None
    for ng in bpy.data.node_groups:
        if valid_group(ng) and ng.library is None and ng.get(output._HELPER_MARK) == mark:
            info = ng.nodes.get("Helper")
            if helper is None or (info is not None and info.inputs[0].default_value == helper):
                return ng
    ng = bpy.data.node_groups.new(AFFINE_NODE_GROUP + ("" if helper is None else " " + helper.name),
                                  'GeometryNodeTree')
    ng[_MARK] = 1
    if helper is not None:
        ng[output._HELPER_MARK] = helper.name
    output.new_geometry_socket(ng, "Geometry", 'INPUT')
    output.new_geometry_socket(ng, "Geometry", 'OUTPUT')
    if hasattr(ng, "is_modifier"):
        ng.is_modifier = True
    nodes, links = ng.nodes, ng.links
    gin, gout = nodes.new('NodeGroupInput'), nodes.new('NodeGroupOutput')
    setpos = nodes.new('GeometryNodeSetPosition')
    pos = nodes.new('GeometryNodeInputPosition')
    sep = nodes.new('ShaderNodeSeparateXYZ')
    links.new(pos.outputs[0], sep.inputs[0])
    if helper is not None:
        info = nodes.new('GeometryNodeObjectInfo')
        info.name = "Helper"
        info.transform_space = 'ORIGINAL'
        info.inputs[0].default_value = helper
        index = nodes.new('GeometryNodeInputIndex')
        info.location, index.location = (-1300, -200), (-1300, -400)

    def source(socket, kind, y):
        """socket as read here: on this mesh, or the helper's value at this point's index."""
        if helper is None:
            return socket
        s = nodes.new('GeometryNodeSampleIndex')
        s.data_type = 'FLOAT_VECTOR' if kind == 'VECTOR' else 'BOOLEAN'
        s.domain = 'POINT'
        s.location = (-900, y)
        links.new(info.outputs["Geometry"], s.inputs["Geometry"])
        links.new(socket, output._enabled_input(s, "Value", kind))
        links.new(index.outputs[0], s.inputs["Index"])
        return output._enabled_output(s, kind)

    attrs, exists = [], None
    for k, name in enumerate(AFFINE_ATTRIBUTES):
        a = nodes.new('GeometryNodeInputNamedAttribute')
        a.data_type = 'FLOAT_VECTOR'
        a.inputs["Name"].default_value = name
        a.location = (-1100, -160 * k)
        attrs.append(source(output.vector_output(a), 'VECTOR', -160 * k))
        if k == 3 and "Exists" in a.outputs:  # 3.5+: points without the maps keep their position
            exists = source(a.outputs["Exists"], 'BOOLEAN', -700)
    acc = attrs[3]
    for k, comp in enumerate("XYZ"):
        sc = nodes.new('ShaderNodeVectorMath')
        sc.operation = 'SCALE'
        links.new(attrs[k], sc.inputs[0])
        links.new(sep.outputs[comp], sc.inputs["Scale"])
        add = nodes.new('ShaderNodeVectorMath')
        add.operation = 'ADD'
        links.new(acc, add.inputs[0])
        links.new(sc.outputs[0], add.inputs[1])
        sc.location, add.location = (-450, -160 * k), (-250, -160 * k)
        acc = add.outputs[0]
    # What comes in, kept on the result as an attribute: skinlab.deform() (and the weights that depend on the
    # position) read it from the evaluated mesh.
    store = nodes.new('GeometryNodeStoreNamedAttribute')
    store.data_type = 'FLOAT_VECTOR'
    store.domain = 'POINT'
    store.inputs["Name"].default_value = INPUT_ATTRIBUTE
    links.new(gin.outputs[0], store.inputs["Geometry"])
    links.new(pos.outputs[0], _value_input(store))
    store.location = (-250, 250)
    links.new(store.outputs["Geometry"], setpos.inputs["Geometry"])
    links.new(acc, setpos.inputs["Position"])
    if exists is not None:
        links.new(exists, setpos.inputs["Selection"])
    links.new(setpos.outputs["Geometry"], gout.inputs[0])
    gin.location, pos.location, sep.location, setpos.location, gout.location = ((-900, 200), (-900, 0), (-700, 200),
                                                                                 (0, 0), (200, 0))
    return ng


def _value_input(store):
    # 3.4's Store Named Attribute has one Value input a type; the enabled VECTOR one is ours.
    for sock in store.inputs:
        if sock.name == "Value" and sock.type == 'VECTOR' and sock.enabled:
            return sock
    return store.inputs["Value"]


def captured_input(obj, depsgraph):
    """What came into Skinlab's modifier in depsgraph's evaluation of obj (array('f') 3N, mesh space), read from the
    evaluated mesh, or None when it is not there (Skinlab's modifier off or not yet evaluated with the AFFINE group,
    or a modifier after it changed the vertices)."""
    from array import array
    try:
        me = obj.evaluated_get(depsgraph).data
    except (RuntimeError, ReferenceError):
        return None
    n = len(obj.data.vertices)
    attr = me.attributes.get(INPUT_ATTRIBUTE) if me is not None else None
    if attr is None or attr.domain != 'POINT' or attr.data_type != 'FLOAT_VECTOR' or len(me.vertices) != n:
        return None
    out = array('f', bytes(12 * n))
    attr.data.foreach_get('vector', out)
    return out


def use_output(obj, mod, mode):
    """Give Skinlab's modifier the node group of the output mode (ABSOLUTE: the positions, AFFINE: the maps), reading
    obj's helper object where it has one (output.py); back to ABSOLUTE, the maps go."""
    ng = mod.node_group
    helper = output.helper_of(obj)
    if (ng is not None and ng.library is None and (mode == AFFINE) == valid_group(ng)
            and ng.get(output._HELPER_MARK) == (helper.name if helper is not None else None)):
        return  # already the group of that mode (the usual case: a look at two custom properties)
    if mode == AFFINE:
        mod.node_group = affine_node_group(helper)
        return
    mod.node_group = output.helper_node_group(helper) if helper is not None else output.node_group()
    target = output.target_mesh(obj)
    meshes = [target]
    # obj's own mesh too (maps left there from before it had a helper), unless another object that shares it keeps
    # its result there: a linked duplicate whose stack no longer needs the maps must not take its original's.
    if target != obj.data and not output.shares_attribute(obj):
        meshes.append(obj.data)
    for mesh in meshes:
        if mesh.library is None:
            remove_maps(mesh)


def write_maps(mesh, maps):
    """Write the four 3N arrays of maps (x, y, z, t) into their attributes and tag the mesh."""
    n = 3 * len(mesh.vertices)
    for name, values in zip(AFFINE_ATTRIBUTES, maps):
        if len(values) != n:
            raise SkinlabError("%d floats for %d vertices of '%s'" % (len(values), n // 3, mesh.name))
        attr = mesh.attributes.get(name)
        if attr is not None and (attr.domain != 'POINT' or attr.data_type != 'FLOAT_VECTOR'):
            mesh.attributes.remove(attr)
            attr = None
        if attr is None:
            attr = mesh.attributes.new(name, 'FLOAT_VECTOR', 'POINT')
        attr.data.foreach_set('vector', values)
    mesh.update_tag()


def remove_maps(mesh):
    for name in AFFINE_ATTRIBUTES:
        attr = mesh.attributes.get(name)
        if attr is not None:
            mesh.attributes.remove(attr)
