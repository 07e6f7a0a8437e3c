# SPDX-License-Identifier: GPL-3.0-or-later
"""Add, Remove and Rebind, with undo; failures are reported, never raised."""
import bpy

from .. import api
from ..core.native import SkinlabError
from ..skin import output, skins


def _mesh_poll(cls, context):
    obj = context.object
    if obj is None or obj.type != 'MESH':
        if hasattr(cls, "poll_message_set"):  # 3.0+
            cls.poll_message_set("Select a mesh object")
        return False
    return True


class SKINLAB_OT_add(bpy.types.Operator):
    """Deform this mesh with Skinlab instead of its Armature modifier"""
    bl_idname = "skinlab.add"
    bl_label = "Add Skinlab"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return _mesh_poll(cls, context)

    def execute(self, context):
        obj = context.object
        try:
            api.add(obj, method=obj.skinlab.method, armature=obj.skinlab.armature)
        except (SkinlabError, ReferenceError, RuntimeError) as ex:
            self.report({'ERROR'}, "Skinlab: %s" % ex)
            return {'CANCELLED'}
        st = skins.get(obj).status
        if st.error:
            self.report({'WARNING'}, "Skinlab: %s" % st.text)
        else:
            self.report({'INFO'}, "Skinlab: %d vertices, %d bones" % (st.vertices, st.bones))
        return {'FINISHED'}


class SKINLAB_OT_remove(bpy.types.Operator):
    """Remove Skinlab from this mesh and give the Armature modifier back"""
    bl_idname = "skinlab.remove"
    bl_label = "Remove Skinlab"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return _mesh_poll(cls, context) and output.find_modifier(context.object) is not None

    def execute(self, context):
        try:
            api.remove(context.object)
        except (SkinlabError, ReferenceError, RuntimeError) as ex:
            self.report({'ERROR'}, "Skinlab: %s" % ex)
            return {'CANCELLED'}
        return {'FINISHED'}


class SKINLAB_OT_rebind(bpy.types.Operator):
    """Read the weights and rest positions again (after editing them outside Weight Paint or Edit Mode)"""
    bl_idname = "skinlab.rebind"
    bl_label = "Rebind"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return _mesh_poll(cls, context) and output.find_modifier(context.object) is not None

    def execute(self, context):
        obj = context.object
        try:
            api.rebind(obj)
        except (SkinlabError, ReferenceError, RuntimeError) as ex:
            self.report({'ERROR'}, "Skinlab: %s" % ex)
            return {'CANCELLED'}
        st = skins.get(obj).status
        self.report({'INFO'}, "Skinlab: rebound %d vertices, %d bones" % (st.vertices, st.bones))
        return {'FINISHED'}


_CLASSES = (SKINLAB_OT_add, SKINLAB_OT_remove, SKINLAB_OT_rebind)


def register():
    for cls in _CLASSES:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(_CLASSES):
        bpy.utils.unregister_class(cls)
