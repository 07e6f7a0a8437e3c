# SPDX-License-Identifier: GPL-3.0-or-later
"""Arrays back to Blender: the "skinlab_position" attribute, the "Skinlab" Geometry Nodes modifier that moves the
points there, and the Armature modifier it stands in for.

There is no Python modifier API: the add-on writes the deformed positions into a POINT FLOAT_VECTOR attribute and a
Geometry Nodes modifier (Set Position from Named Attribute) applies them. The mesh's own coordinates are never
written, so removing Skinlab loses nothing.

Where the attribute lives (Target): on the object's own mesh; or, when that mesh is linked from a library (a
library-overridden character keeps its mesh linked, and an attribute written there never reaches the overridden
object's evaluated mesh), on the mesh of a local helper object, whose attribute the modifier reads through Object
Info and Sample Index (index for index). The helper has vertices only, so it draws and renders nothing.
"""
from array import array

import bpy

from ..core.native import SkinlabError

ATTRIBUTE = "skinlab_position"
MODIFIER = "Skinlab"
NODE_GROUP = "Skinlab"
_MARK = "skinlab_node_group"  # custom property that tells our node group from a user's one with the same name
_AFFINE_MARK = "skinlab_affine_node_group"  # the same for stack.py's node group (the AFFINE output mode)
_HELPER_MARK = "skinlab_helper"  # on a helper's node group: the helper object's name
_OWNER = "skinlab_owner"  # on a helper object: the name of the object whose result it holds
_MESH_OWNER = "skinlab_mesh_owner"  # on a shared mesh: the object whose result its own attribute holds

# What a modifier before Skinlab does to the mesh (stack.py reads the stack with these): one that moves vertices is
# skinned as Blender skins it; one that edits weights would change what Skinlab reads from the vertex groups; any
# other may change the vertex count, and Skinlab's attributes would no longer line up with the points.
MOVES_VERTICES = frozenset((
    'ARMATURE', 'CAST', 'CURVE', 'DISPLACE', 'HOOK', 'LAPLACIANDEFORM', 'LATTICE', 'MESH_DEFORM', 'SHRINKWRAP',
    'SIMPLE_DEFORM', 'SMOOTH', 'CORRECTIVE_SMOOTH', 'LAPLACIANSMOOTH', 'SURFACE_DEFORM', 'WARP', 'WAVE', 'MESH_CACHE',
    'SOFT_BODY', 'CLOTH',
))
EDITS_WEIGHTS = frozenset(('VERTEX_WEIGHT_EDIT', 'VERTEX_WEIGHT_MIX', 'VERTEX_WEIGHT_PROXIMITY', 'DATA_TRANSFER'))
HARMLESS = frozenset(('NORMAL_EDIT', 'WEIGHTED_NORMAL', 'UV_PROJECT', 'UV_WARP'))
DEFORM_ONLY = MOVES_VERTICES | EDITS_WEIGHTS | HARMLESS  # the vertex count is the same after these


def new_geometry_socket(ng, name, in_out):
    if hasattr(ng, "interface"):  # 4.0+
        ng.interface.new_socket(name=name, in_out=in_out, socket_type='NodeSocketGeometry')
    elif in_out == 'INPUT':  # 3.x
        ng.inputs.new('NodeSocketGeometry', name)
    else:
        ng.outputs.new('NodeSocketGeometry', name)


def vector_output(node):
    # 3.4's Named Attribute node has five outputs named "Attribute"; the enabled VECTOR one is ours.
    for sock in node.outputs:
        if sock.type == 'VECTOR' and sock.enabled:
            return sock
    return node.outputs[0]


def _valid_group(ng):
    """One of Skinlab's node groups: the positions one (node_group()) or stack.py's affine one."""
    return (ng is not None and ng.bl_idname == 'GeometryNodeTree'
            and (ng.get(_MARK) == 1 or ng.get(_AFFINE_MARK) == 1))


def _enabled_input(node, name, kind):
    # 3.4's Sample Index has one Value input a data type; the enabled one of the kind is the one in use.
    for sock in node.inputs:
        if sock.name == name and sock.type == kind and sock.enabled:
            return sock
    return node.inputs[name]


def _enabled_output(node, kind):
    for sock in node.outputs:
        if sock.type == kind and sock.enabled:
            return sock
    return node.outputs[0]


def helper_node_group(helper):
    """The node group of an object whose attribute lives on helper: Group Input -> Set Position (Position = Sample
    Index (Object Info (helper), Named Attribute, Index)) -> Group Output. One a helper, named after it."""
    for ng in bpy.data.node_groups:
        if (ng.bl_idname == 'GeometryNodeTree' and ng.get(_MARK) == 1 and ng.library is None  # not stack.py's
                and ng.get(_HELPER_MARK) == helper.name):
            info = ng.nodes.get("Helper")
            if info is not None and info.inputs[0].default_value == helper:
                return ng
    ng = bpy.data.node_groups.new(NODE_GROUP + " " + helper.name, 'GeometryNodeTree')
    ng[_MARK] = 1
    ng[_HELPER_MARK] = helper.name
    new_geometry_socket(ng, "Geometry", 'INPUT')
    new_geometry_socket(ng, "Geometry", 'OUTPUT')
    if hasattr(ng, "is_modifier"):
        ng.is_modifier = True
    nodes, links = ng.nodes, ng.links
    gin = nodes.new('NodeGroupInput')
    gout = nodes.new('NodeGroupOutput')
    setpos = nodes.new('GeometryNodeSetPosition')
    info = nodes.new('GeometryNodeObjectInfo')
    info.name = "Helper"
    info.transform_space = 'ORIGINAL'
    info.inputs[0].default_value = helper
    attr = nodes.new('GeometryNodeInputNamedAttribute')
    attr.data_type = 'FLOAT_VECTOR'
    attr.inputs["Name"].default_value = ATTRIBUTE
    index = nodes.new('GeometryNodeInputIndex')
    sample = nodes.new('GeometryNodeSampleIndex')
    sample.data_type = 'FLOAT_VECTOR'
    sample.domain = 'POINT'
    for node, loc in ((gin, (-600, 0)), (info, (-600, -150)), (attr, (-600, -350)), (index, (-600, -450)),
                      (sample, (-350, -150)), (setpos, (-100, 0)), (gout, (150, 0))):
        node.location = loc
    links.new(gin.outputs[0], setpos.inputs["Geometry"])
    links.new(info.outputs["Geometry"], sample.inputs["Geometry"])
    links.new(vector_output(attr), _enabled_input(sample, "Value", 'VECTOR'))
    links.new(index.outputs[0], sample.inputs["Index"])
    links.new(_enabled_output(sample, 'VECTOR'), setpos.inputs["Position"])
    links.new(setpos.outputs["Geometry"], gout.inputs[0])
    return ng


def mesh_is_linked(obj):
    """obj's mesh comes from a library (as a library override leaves it): no attribute of ours can live there."""
    mesh = obj.data
    return mesh.library is not None or getattr(mesh, "override_library", None) is not None


def shares_attribute(obj):
    """Another skinned object without a helper keeps its result in obj's mesh's own attribute, and it comes first:
    it is the one that last wrote the shared mesh (_MESH_OWNER, kept by claim_mesh), or, with none such, it is
    skinned while obj is not (yet), or its name sorts before obj's (the original before its linked duplicates,
    which are named after it)."""
    mesh = obj.data
    if mesh.users <= 1:
        return False
    others = [o.name_full for o in bpy.data.objects if o != obj and o.type == 'MESH' and o.data == mesh
              and find_modifier(o) is not None and helper_of(o) is None]
    if not others:
        return False
    owner = mesh.get(_MESH_OWNER)
    if owner == obj.name_full:
        return False
    if owner in others:
        return True  # e.g. a plain Duplicate that left the copy on the old shared mesh: the newcomer yields
    if find_modifier(obj) is None:
        return True
    return any(name < obj.name_full for name in others)


def claim_mesh(obj):
    """obj writes its result into its own mesh, which other objects share: remember it there (shares_attribute)."""
    mesh = obj.data
    if mesh.users > 1 and mesh.library is None and mesh.get(_MESH_OWNER) != obj.name_full:
        mesh[_MESH_OWNER] = obj.name_full


def needs_helper(obj):
    """True when obj's mesh cannot hold obj's own result: it is linked (from a library, as an override leaves it),
    or another skinned object sharing it (linked duplicates, each posed as its own object) keeps its result there
    (shares_attribute). So one of the objects that share a mesh keeps the mesh's attribute, the original of a
    linked duplicate, which never changes: nothing has to be made for it when an undo brings back the state right
    after the duplicate (Blender 4.3 and 5.2 crash at the next undo or redo after a node group was made and used
    since the last undo push). Each other one has a helper, and keeps it."""
    if mesh_is_linked(obj):
        return True
    if obj.data.users <= 1:
        return False
    return helper_of(obj) is not None or shares_attribute(obj)


def helper_of(obj):
    """obj's own helper object, or None. A copy of obj (Duplicate Linked) copies the pointer too: the helper belongs
    to the object named in it, and a copy makes its own."""
    h = obj.skinlab.helper
    if h is None or h.type != 'MESH':
        return None
    if h.library is not None or h.data.library is not None:
        # A helper linked from a library (the character was written to it skinned, and its override points at the
        # library's helper): this file cannot write its mesh, so obj makes a local one of its own.
        return None
    owner = h.get(_OWNER)
    if owner != obj.name:
        claimed = bpy.data.objects.get(owner) if owner else None
        if claimed is not None and claimed != obj and claimed.skinlab.helper == h:
            return None  # the original's
        mod = find_modifier(obj)
        if mod is None or mod.node_group is None or mod.node_group.get(_HELPER_MARK) != h.name:
            return None  # a copy's pointer to a helper it does not read (its original deleted since)
        h[_OWNER] = obj.name  # obj was renamed: still its own
    return h


def ensure_helper(obj, rest):
    """obj's helper object, made (or remade at the mesh's vertex count) and linked to the scenes obj is in; its
    attribute starts at rest (array('f') 3N)."""
    n = len(rest) // 3
    helper = fit_helper(obj, n)
    if helper is None:
        me = bpy.data.meshes.new(obj.name + " (Skinlab)")
        me.vertices.add(n)
        helper = bpy.data.objects.new(obj.name + " (Skinlab)", me)
        helper[_OWNER] = obj.name
        helper.hide_select = True
        helper.hide_render = True  # it renders nothing anyway (no faces); keep it out of the way
        for scene in obj.users_scene:
            scene.collection.objects.link(helper)
        obj.skinlab.helper = helper
    write_positions(helper.data, rest)
    return helper


def fit_helper(obj, n):
    """obj's helper, its mesh given n vertices where it has another count (vertices added or deleted in Edit Mode
    of the shared or linked mesh), in place: the same helper object and node group, so that nothing is made (see
    needs_helper). None if obj has no helper."""
    helper = helper_of(obj)
    if helper is not None and len(helper.data.vertices) != n:
        me = helper.data
        me.clear_geometry()  # its attributes go with the points; the write that follows makes them again
        me.vertices.add(n)
        me.update_tag()
    return helper


def use_helper(obj, rest):
    """Switch obj to its own helper (its mesh became shared, or it is a copy of a skinned object)."""
    ensure_helper(obj, rest)
    mod = find_modifier(obj)
    if mod is not None:
        mod.node_group = helper_node_group(helper_of(obj))


def remove_helper(obj):
    helper = helper_of(obj)
    obj.skinlab.helper = None
    if helper is None:
        return
    for ng in list(bpy.data.node_groups):
        if ng.get(_HELPER_MARK) == helper.name and ng.library is None and ng.users == 0:
            bpy.data.node_groups.remove(ng)
    me = helper.data
    bpy.data.objects.remove(helper)
    if me.users == 0:
        bpy.data.meshes.remove(me)


def target_mesh(obj):
    """The mesh whose attribute Skinlab's modifier on obj reads: obj's own, or its helper's."""
    helper = helper_of(obj)
    return helper.data if helper is not None else obj.data


def node_group():
    """Our node group: Group Input -> Set Position (Position = Named Attribute) -> Group Output."""
    for ng in bpy.data.node_groups:
        if (ng.bl_idname == 'GeometryNodeTree' and ng.get(_MARK) == 1 and ng.library is None
                and ng.get(_HELPER_MARK) is None):
            return ng
    ng = bpy.data.node_groups.new(NODE_GROUP, 'GeometryNodeTree')
    ng[_MARK] = 1
    new_geometry_socket(ng, "Geometry", 'INPUT')
    new_geometry_socket(ng, "Geometry", 'OUTPUT')
    if hasattr(ng, "is_modifier"):
        ng.is_modifier = True
    nodes, links = ng.nodes, ng.links
    gin = nodes.new('NodeGroupInput')
    gout = nodes.new('NodeGroupOutput')
    setpos = nodes.new('GeometryNodeSetPosition')
    attr = nodes.new('GeometryNodeInputNamedAttribute')
    attr.data_type = 'FLOAT_VECTOR'
    attr.inputs["Name"].default_value = ATTRIBUTE
    gin.location, attr.location, setpos.location, gout.location = (-400, 0), (-400, -150), (-150, 0), (100, 0)
    links.new(gin.outputs[0], setpos.inputs["Geometry"])
    links.new(vector_output(attr), setpos.inputs["Position"])
    if "Exists" in attr.outputs:  # 3.5+: points without the attribute keep their position
        links.new(attr.outputs["Exists"], setpos.inputs["Selection"])
    links.new(setpos.outputs["Geometry"], gout.inputs[0])
    return ng


def find_modifier(obj):
    """obj's Skinlab modifier, or None (also while Remove left it off in a library override: dormant_modifier)."""
    mod = _any_modifier(obj)
    return None if mod is not None and _is_dormant(obj, mod) else mod


def _any_modifier(obj):
    for mod in obj.modifiers:
        if mod.type == 'NODES' and _valid_group(mod.node_group):
            return mod
    mod = obj.modifiers.get(MODIFIER)
    return mod if mod is not None and mod.type == 'NODES' else None


def from_library(obj, mod):
    """Does mod come from the library of obj, a library override? (Skinlab was added in the library file.) An
    override cannot delete such a modifier: a file saved without it opens with its stack mangled (a copy of the
    modifier after it added, the deleted one back; checked on 3.4.1 and 5.2.2)."""
    return obj.override_library is not None and bool(getattr(mod, "is_override_data", False))


def _is_dormant(obj, mod):
    return from_library(obj, mod) and obj.skinlab.dormant


def dormant_modifier(obj):
    """The Skinlab modifier of obj's library that Remove turned off (it cannot delete it), or None."""
    mod = _any_modifier(obj)
    return mod if mod is not None and _is_dormant(obj, mod) else None


def put_to_sleep(obj, mod):
    """Remove for a Skinlab modifier from obj's library: it stays, off, reading no helper, until Add turns it on
    again; Skinlab is off for obj (find_modifier says None)."""
    mod.show_viewport = mod.show_render = False
    if mod.node_group is not None and mod.node_group.get(_HELPER_MARK) is not None:
        mod.node_group = node_group()  # the helper goes: its node group may go with it
    obj.skinlab.dormant = True
    remove_helper(obj)


def move_modifier(obj, mod, index):
    """Move mod to position index in obj's stack (3.4 has no modifiers.move)."""
    mods = obj.modifiers
    current = list(mods).index(mod)
    if current == index:
        return
    if hasattr(mods, "move"):  # 4.0+
        mods.move(current, index)
        return
    with bpy.context.temp_override(object=obj, active_object=obj):
        bpy.ops.object.modifier_move_to_index(modifier=mod.name, index=index)


def add_modifier(obj, arm_mod):
    """Add (or find) the Skinlab modifier, placed just after arm_mod when there is one, so that the modifiers after
    the Armature modifier (a Subdivision Surface, say) still run after the skinning. With a helper object its node
    group reads the helper's attribute."""
    mod = find_modifier(obj)
    if mod is None:
        mod = dormant_modifier(obj)
        if mod is not None:  # the library's own, which Remove turned off: on again
            obj.skinlab.dormant = False
            mod.show_viewport = mod.show_render = True
    if mod is None:
        mod = obj.modifiers.new(MODIFIER, 'NODES')
    helper = helper_of(obj)
    want = helper_node_group(helper) if helper is not None else None
    if want is not None:
        if mod.node_group != want:
            mod.node_group = want
    elif mod.node_group is None or not _valid_group(mod.node_group) or mod.node_group.get(_HELPER_MARK) is not None:
        mod.node_group = node_group()
    if arm_mod is not None and not from_library(obj, mod):  # the library's stays where the library put it
        mods = list(obj.modifiers)
        target = mods.index(arm_mod) + 1
        if mods.index(mod) < target:
            target -= 1
        move_modifier(obj, mod, target)
    return mod


def stood_in_modifier(obj, shown=False):
    """The Armature modifier Skinlab stands in for on obj, or None. Found by name; a modifier renamed since is found
    by its persistent id (Blender 4.2+) or, before that, by its place in the stack, and the name is updated.
    shown: the modifier may show (a file handed over to it, hand_over): then the one found by id or place must
    deform by the rig Skinlab took from it instead."""
    s = obj.skinlab
    name = s.armature_modifier
    if not name:
        return None
    mod = obj.modifiers.get(name)
    if mod is not None and mod.type == 'ARMATURE':
        if not s.armature_modifier_uid:
            i = obj.modifiers.find(name)
            if i != s.armature_modifier_index:
                s.armature_modifier_index = i  # its place now (a modifier added before it moved it)
        return mod
    found = None
    if s.armature_modifier_uid:  # set where Blender has persistent ids
        found = next((m for m in obj.modifiers if getattr(m, "persistent_uid", 0) == s.armature_modifier_uid), None)
    else:
        if 0 <= s.armature_modifier_index < len(obj.modifiers):
            found = obj.modifiers[s.armature_modifier_index]
        if found is None or found.type != 'ARMATURE':
            # Moved and renamed with no look in between: Add put Skinlab's modifier right after it.
            mods = list(obj.modifiers)
            own = find_modifier(obj)
            i = mods.index(own) if own is not None else 0
            found = mods[i - 1] if i > 0 else None
    if found is None or found.type != 'ARMATURE':
        return None
    if shown:
        rigs = {r for r in (s.saved_object, s.armature) if r is not None}
        if found.object is not None and found.object not in rigs:
            return None  # another rig's modifier took its place
    elif found.show_viewport or found.show_render:
        return None  # an Armature modifier that shows is not the one Skinlab turned off
    s.armature_modifier = found.name
    return found


_TMP_BONE = "__skinlab_rename__"


def rename_as_blender(obj, arm_mod, arm, was, now):
    """arm's bone `was` became `now`, and obj already has a vertex group `now`: rename obj's groups as Blender
    would have through arm_mod, the Armature modifier Skinlab detached. Blender 3.4.1 and 4.3.2 give the group
    `was` the name `now` too (two groups of one name, both the bone's: no script can make that), 5.2.2 leaves the
    groups and warns (checked on the three; the versions between not). So Blender itself renames a bone `was` to
    `now` once more, in a copy of the armature that only arm_mod uses for that moment. Its own two renames before,
    through a name nothing refers to, rename no animation path (Blender renames a path only where the new one
    resolves)."""
    data = arm.data.copy()
    tmp = None
    try:
        data.bones[now].name = _TMP_BONE
        data.bones[_TMP_BONE].name = was
        tmp = bpy.data.objects.new(_TMP_BONE, data)
        arm_mod.object = tmp
        data.bones[was].name = now
    finally:
        arm_mod.object = None
        if tmp is not None:
            bpy.data.objects.remove(tmp)
        bpy.data.armatures.remove(data)


def _remember(obj, arm_mod):
    s = obj.skinlab
    s.armature_modifier = arm_mod.name
    s.armature_modifier_uid = getattr(arm_mod, "persistent_uid", 0)
    s.armature_modifier_index = list(obj.modifiers).index(arm_mod)


def stand_in(obj, arm_mod, detach=True):
    """Turn arm_mod off while Skinlab stands in for it, remembering its visibility. detach: also clear its
    object (remembered too): a disabled modifier still ties the mesh to the armature in the depsgraph, so every
    pose change would evaluate the mesh once for nothing before Skinlab's write evaluates it again."""
    s = obj.skinlab
    if arm_mod is None:
        restore(obj)
        return
    if stood_in_modifier(obj) != arm_mod:
        restore(obj)
        _remember(obj, arm_mod)
        s.saved_show_viewport = arm_mod.show_viewport
        s.saved_show_render = arm_mod.show_render
    arm_mod.show_viewport = False
    arm_mod.show_render = False
    if detach and arm_mod.object is not None:
        s.saved_object = arm_mod.object
        arm_mod.object = None
    elif not detach and arm_mod.object is None and s.saved_object is not None:
        arm_mod.object = s.saved_object
        s.saved_object = None


def restore(obj):
    """Give the Armature modifier back the visibility (and object) it had before Skinlab."""
    s = obj.skinlab
    arm_mod = stood_in_modifier(obj)
    if arm_mod is not None:
        arm_mod.show_viewport = s.saved_show_viewport
        arm_mod.show_render = s.saved_show_render
        if arm_mod.object is None and s.saved_object is not None:
            arm_mod.object = s.saved_object
    s.saved_object = None
    s.armature_modifier = ""
    s.handed_over = False


def forget_stand_in(obj):
    """After Skinlab's modifier was applied: what applying the Armature modifier would leave, that modifier gone
    (the mesh already holds the skinned positions)."""
    arm_mod = stood_in_modifier(obj)
    if arm_mod is not None:
        obj.modifiers.remove(arm_mod)
    s = obj.skinlab
    s.saved_object = None
    s.armature_modifier = ""
    s.handed_over = False
    remove_helper(obj)
    if obj.data.library is None and obj.mode != 'EDIT':
        remove_attribute(obj.data)


def was_applied(obj, rest=None):
    """Skinlab's modifier is gone: was it applied (the mesh's coordinates now hold what it showed) rather than
    deleted? One read of the coordinates and of the attribute, only when the modifier went. rest: the rest
    positions the skin was bound with, if known."""
    mesh = obj.data
    attr = mesh.attributes.get(ATTRIBUTE)
    if attr is None or mesh.library is not None or attr.domain != 'POINT' or attr.data_type != 'FLOAT_VECTOR':
        return False
    n = len(mesh.vertices)
    co, shown = array('f', bytes(12 * n)), array('f', bytes(12 * n))
    mesh.vertices.foreach_get('co', co)
    attr.data.foreach_get('vector', shown)
    if co != shown:
        return False  # deleted: the coordinates are still the rest
    if rest is not None and co != rest:
        return True  # the coordinates moved to what the modifier showed
    # The pose was the rest, so the coordinates tell nothing: only the last operator does. Keep the Armature
    # modifier unless it says Apply (either way nothing moves now).
    ops = bpy.context.window_manager.operators
    return len(ops) > 0 and ops[-1].bl_idname == 'OBJECT_OT_modifier_apply'


def hand_over(obj):
    """For a file being written: Blender's own Armature modifier shows the pose in it, as where the add-on is not
    installed, and Skinlab's modifier is off; handed_over says so in the file. Returns True if obj changed."""
    s = obj.skinlab
    mod = find_modifier(obj)
    arm_mod = stood_in_modifier(obj)
    if mod is None or arm_mod is None or s.handed_over:
        return False
    s.live_show_viewport, s.live_show_render = mod.show_viewport, mod.show_render
    arm_mod.show_viewport, arm_mod.show_render = mod.show_viewport, mod.show_render
    if arm_mod.object is None and s.saved_object is not None:
        arm_mod.object = s.saved_object
        s.detached = True
    mod.show_viewport = mod.show_render = False
    s.handed_over = True
    return True


def take_back(obj):
    """After the file was written, or when a file written so is opened with the add-on: Skinlab's modifier shows
    again and the Armature modifier is off (and detached, if it was) as before."""
    s = obj.skinlab
    mod = find_modifier(obj)
    arm_mod = stood_in_modifier(obj, shown=True)
    if not s.handed_over or mod is None:
        return False
    if arm_mod is not None:
        # Its eye is the skinning's while handed over: hand_over gave it Skinlab's (live_show_*) and turned
        # Skinlab's off. The eye the user changed since wins: the Armature modifier's if it differs from what it
        # was given, else Skinlab's if the user turned that on; never one the user turned off shown again.
        mod.show_viewport = _eye_since(arm_mod.show_viewport, s.live_show_viewport, mod.show_viewport)
        mod.show_render = _eye_since(arm_mod.show_render, s.live_show_render, mod.show_render)
    else:
        mod.show_viewport, mod.show_render = s.live_show_viewport, s.live_show_render
    if arm_mod is not None:
        arm_mod.show_viewport = arm_mod.show_render = False
        if s.detached and arm_mod.object is not None:
            s.saved_object = arm_mod.object
            arm_mod.object = None
    s.detached = False
    s.handed_over = False
    return True


def _eye_since(arm_eye, given, own_eye):
    if arm_eye != given:
        return arm_eye  # set on the Armature modifier since the hand-over
    return arm_eye or own_eye  # Skinlab's, off since the hand-over, turned on since


def remove_modifier(obj):
    mod = find_modifier(obj)
    if mod is not None:
        obj.modifiers.remove(mod)
    remove_helper(obj)


def attribute(mesh):
    """The positions attribute (POINT, FLOAT_VECTOR), made when missing or of the wrong kind."""
    attr = mesh.attributes.get(ATTRIBUTE)
    if attr is not None and (attr.domain != 'POINT' or attr.data_type != 'FLOAT_VECTOR'):
        mesh.attributes.remove(attr)
        attr = None
    if attr is None:
        attr = mesh.attributes.new(ATTRIBUTE, 'FLOAT_VECTOR', 'POINT')
    return attr


def remove_attribute(mesh):
    attr = mesh.attributes.get(ATTRIBUTE)
    if attr is not None:
        mesh.attributes.remove(attr)


def write_positions(mesh, positions):
    """Write 3N floats into the attribute and tag the mesh so the modifier reads them."""
    if len(positions) != 3 * len(mesh.vertices):
        raise SkinlabError("%d position floats for %d vertices of '%s'" % (len(positions), len(mesh.vertices),
                                                                           mesh.name))
    attribute(mesh).data.foreach_set('vector', positions)
    mesh.update_tag()
