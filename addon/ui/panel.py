# SPDX-License-Identifier: GPL-3.0-or-later
"""The Skinlab panel in Properties > Object, laid out as Blender's own (property split, no decorators): on a mesh its
settings and state; on an armature the state of every mesh it deforms. Long lines are wrapped to the panel's
width, never cut."""
import blf
import bpy

from ..skin import inputs, output


# Pixels a label line loses to the panel's margins and its icon, at UI scale 1.
MARGIN = 60


def ui_scale():
    """The UI scale (0 in a background session, which has no window: measured as 1 there)."""
    return bpy.context.preferences.system.ui_scale or 1.0


def text_width(text):
    """The width in pixels of text in the UI's label font (11 points at the UI scale)."""
    scale = ui_scale()
    try:
        blf.size(0, 11.0 * scale)
    except TypeError:  # Blender 3.x: size(fontid, size, dpi)
        blf.size(0, 11, int(72 * scale))
    return blf.dimensions(0, text)[0]


def lines(text, width):
    """text broken between words into lines that fit a panel width pixels wide."""
    room = width - MARGIN * ui_scale()
    out, line = [], ""
    for word in text.split():
        longer = word if not line else line + " " + word
        if line and text_width(longer) > room:
            out.append(line)
            line = word
        else:
            line = longer
    out.append(line)
    return out


def wrap(layout, text, width, icon='NONE'):
    """text as labels that fit width pixels, broken between words; the first line carries the icon."""
    col = layout.column(align=True)
    for i, ln in enumerate(lines(text, width)):
        col.label(text=ln, icon=icon if i == 0 else 'BLANK1')


def state(obj):
    """(short state, icon, is an error) of a mesh, for a list line."""
    if output.find_modifier(obj) is None:
        return "Armature modifier" if any(m.type == 'ARMATURE' for m in obj.modifiers) else "Not skinned", \
            'MOD_ARMATURE', False
    s = obj.skinlab
    if s.status_error:
        return "Error: select it", 'ERROR', True
    return "Skinlab %s" % s.method, 'CHECKMARK', False


class OBJECT_PT_skinlab(bpy.types.Panel):
    bl_label = "Skinlab"
    bl_space_type = 'PROPERTIES'
    bl_region_type = 'WINDOW'
    bl_context = "object"

    @classmethod
    def poll(cls, context):
        return context.object is not None and context.object.type in ('MESH', 'ARMATURE')

    def draw(self, context):
        if context.object.type == 'ARMATURE':
            self.draw_armature(context)
        else:
            self.draw_mesh(context)

    def draw_mesh(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        width = context.region.width
        obj = context.object
        s = obj.skinlab
        active = output.find_modifier(obj) is not None

        col = layout.column()
        col.prop(s, "method")
        if s.method != 'LBS':
            col.prop(s, "dq_sign")
        if s.method == 'BLEND':
            col.prop_search(s, "blend_group", obj, "vertex_groups")
            sub = col.row()
            sub.active = not (s.blend_group and s.blend_group in obj.vertex_groups)
            sub.prop(s, "blend_factor")
        col.prop(s, "armature")

        row = layout.row(align=True)
        if active:
            row.operator("skinlab.rebind", icon='FILE_REFRESH')
            row.operator("skinlab.remove", icon='X')
        else:
            row.operator("skinlab.add", icon='ADD')

        if active:
            wrap(layout, s.status, width, 'ERROR' if s.status_error else 'INFO')
            if s.armature_modifier:
                wrap(layout, "Replaces \"%s\" (off until Remove)" % s.armature_modifier, width, 'MOD_ARMATURE')
            col = layout.column(align=True)
            col.enabled = False
            col.prop(s, "vertices")
            col.prop(s, "bones")
            col.prop(s, "last_deform_ms", text="Deform ms")
            col.prop(s, "deform_count")
            if s.method == 'COR':
                col.prop(s, "cor_ms", text="Centres ms")

    def draw_armature(self, context):
        layout = self.layout
        meshes = inputs.deformed_meshes(context.scene, context.object)
        if not meshes:
            wrap(layout, "No mesh of this scene is deformed by this armature", context.region.width, 'INFO')
            return
        col = layout.column(align=True)
        for obj in meshes:
            text, icon, _ = state(obj)
            row = col.row(align=True)
            row.label(text=obj.name, icon='MESH_DATA')
            row.label(text=text, icon=icon)
        row = layout.row(align=True)
        row.operator("skinlab.add", text="Add to All", icon='ADD')
        row.operator("skinlab.rebind", text="Rebind", icon='FILE_REFRESH')
        row.operator("skinlab.remove", text="Remove", icon='X')


def register():
    bpy.utils.register_class(OBJECT_PT_skinlab)


def unregister():
    bpy.utils.unregister_class(OBJECT_PT_skinlab)
