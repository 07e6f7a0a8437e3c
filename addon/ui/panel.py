# SPDX-License-Identifier: GPL-3.0-or-later
"""The Skinlab panel in Properties > Object, laid out as Blender's own (property split, no decorators)."""
import bpy

from ..skin import output


class OBJECT_PT_skinlab(bpy.types.Panel):
    bl_label = "Skinlab"
    bl_space_type = 'PROPERTIES'
    bl_region_type = 'WINDOW'
    bl_context = "object"

    @classmethod
    def poll(cls, context):
        return context.object is not None and context.object.type == 'MESH'

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        obj = context.object
        s = obj.skinlab
        active = output.find_modifier(obj) is not None

        col = layout.column()
        col.prop(s, "method")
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
            col = layout.column(align=True)
            col.label(text=s.status, icon='ERROR' if s.status_error else 'INFO')
            if s.armature_modifier:
                col.label(text="Stands in for modifier \"%s\" (off until Remove)" % s.armature_modifier,
                          icon='MOD_ARMATURE')
            col = layout.column(align=True)
            col.enabled = False
            col.prop(s, "vertices")
            col.prop(s, "bones")
            col.prop(s, "last_deform_ms", text="Last Deform (ms)")
            col.prop(s, "deform_count")
            if s.method == 'COR':
                col.prop(s, "cor_ms", text="COR Precompute (ms)")


def register():
    bpy.utils.register_class(OBJECT_PT_skinlab)


def unregister():
    bpy.utils.unregister_class(OBJECT_PT_skinlab)
