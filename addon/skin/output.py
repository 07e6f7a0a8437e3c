# SPDX-License-Identifier: GPL-3.0-or-later
"""Arrays back to Blender: the "skinlab_position" attribute, the "Skinlab" Geometry Nodes modifier that moves the
points there, and the Armature modifier it stands in for.

There is no Python modifier API: the add-on writes the deformed positions into a POINT FLOAT_VECTOR attribute and a
Geometry Nodes modifier (Set Position from Named Attribute) applies them. The mesh's own coordinates are never
written, so removing Skinlab loses nothing; the attribute keeps the last pose for a file opened without the add-on.
"""
import bpy

from ..core.native import SkinlabError

ATTRIBUTE = "skinlab_position"
MODIFIER = "Skinlab"
NODE_GROUP = "Skinlab"
_MARK = "skinlab_node_group"  # custom property that tells our node group from a user's one with the same name
_AFFINE_MARK = "skinlab_affine_node_group"  # the same for stack.py's node group (the AFFINE output mode)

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


def node_group():
    """Our node group: Group Input -> Set Position (Position = Named Attribute) -> Group Output."""
    for ng in bpy.data.node_groups:
        if ng.bl_idname == 'GeometryNodeTree' and ng.get(_MARK) == 1 and ng.library is None:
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
    """obj's Skinlab modifier, or None."""
    for mod in obj.modifiers:
        if mod.type == 'NODES' and _valid_group(mod.node_group):
            return mod
    mod = obj.modifiers.get(MODIFIER)
    return mod if mod is not None and mod.type == 'NODES' else None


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
    the Armature modifier (a Subdivision Surface, say) still run after the skinning."""
    mod = find_modifier(obj)
    if mod is None:
        mod = obj.modifiers.new(MODIFIER, 'NODES')
    if mod.node_group is None or not _valid_group(mod.node_group):
        mod.node_group = node_group()
    if arm_mod is not None:
        mods = list(obj.modifiers)
        target = mods.index(arm_mod) + 1
        if mods.index(mod) < target:
            target -= 1
        move_modifier(obj, mod, target)
    return mod


def stood_in_modifier(obj):
    """The Armature modifier Skinlab stands in for on obj, or None."""
    name = obj.skinlab.armature_modifier
    mod = obj.modifiers.get(name) if name else None
    return mod if mod is not None and mod.type == 'ARMATURE' else None


def stand_in(obj, arm_mod, detach=True):
    """Turn arm_mod off while Skinlab stands in for it, remembering its visibility. detach: also clear its
    object (remembered too): a disabled modifier still ties the mesh to the armature in the depsgraph, so every
    pose change would evaluate the mesh once for nothing before Skinlab's write evaluates it again."""
    s = obj.skinlab
    if arm_mod is None:
        restore(obj)
        return
    if s.armature_modifier != arm_mod.name:
        restore(obj)
        s.armature_modifier = arm_mod.name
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


def remove_modifier(obj):
    mod = find_modifier(obj)
    if mod is not None:
        obj.modifiers.remove(mod)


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
