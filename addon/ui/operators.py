# SPDX-License-Identifier: GPL-3.0-or-later
"""Add, Remove and Rebind, with undo, on a whole character: every selected mesh, and from an armature every mesh it
deforms. Failures are reported (each naming its object), never raised; the others still go ahead."""
import bpy

from .. import api
from ..core.native import SkinlabError
from ..skin import inputs, output, skins


def iter_targets(context, skinned=None):
    """The meshes an operator acts on, each once: the selected meshes and the active one; an armature (selected or
    active) brings every mesh of the scene it deforms. skinned: True / False keeps only those with / without Skinlab.
    A generator, so that a poll (run at every redraw) stops at the first one instead of walking the whole scene."""
    picked = list(context.selected_objects or ())
    if context.object is not None and context.object not in picked:
        picked.append(context.object)
    seen = set()
    for obj in picked:
        found = (obj,) if obj.type == 'MESH' else (
            inputs.iter_deformed_meshes(context.scene, obj) if obj.type == 'ARMATURE' else ())
        for mesh in found:
            key = mesh.as_pointer()
            if key in seen:
                continue
            seen.add(key)
            if skinned is None or (output.find_modifier(mesh) is not None) == skinned:
                yield mesh


def targets(context, skinned=None):
    """iter_targets as a list."""
    return list(iter_targets(context, skinned))


def _poll(cls, context, skinned):
    if next(iter_targets(context, skinned), None) is not None:
        return True
    if hasattr(cls, "poll_message_set"):  # 3.0+
        cls.poll_message_set("Select a mesh, or the armature of a character" if skinned is not True
                             else "No selected mesh (or mesh of the selected armature) has Skinlab")
    return False


def _run(op, objs, fn, done):
    """fn(obj) on each of objs, each failure reported with its object's name; returns the objects that went."""
    went, failed = [], []
    for obj in objs:
        try:
            fn(obj)
            went.append(obj)
        except (SkinlabError, ReferenceError, RuntimeError) as ex:
            failed.append(obj)
            op.report({'ERROR'}, "Skinlab: %s: %s" % (obj.name, ex))
    if went:
        names = ", ".join(o.name for o in went[:6]) + (" and %d more" % (len(went) - 6) if len(went) > 6 else "")
        op.report({'INFO'}, "Skinlab: %s %s" % (done, names))
    return went, failed


class SKINLAB_OT_add(bpy.types.Operator):
    """Deform the selected meshes (or every mesh of the selected armature) with Skinlab instead of their Armature
    modifier"""
    bl_idname = "skinlab.add"
    bl_label = "Add Skinlab"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return _poll(cls, context, None)

    def execute(self, context):
        def add(obj):
            api.add(obj, method=obj.skinlab.method, armature=obj.skinlab.armature)
            st = skins.get(obj).status
            if st.error:  # added, but its first frame failed: it shows the reason
                self.report({'WARNING'}, "Skinlab: %s: %s" % (obj.name, st.text))
        went, failed = _run(self, targets(context), add, "skinning")
        return {'FINISHED'} if went else {'CANCELLED'}


class SKINLAB_OT_remove(bpy.types.Operator):
    """Remove Skinlab from the selected meshes (or every mesh of the selected armature) and give their Armature
    modifiers back"""
    bl_idname = "skinlab.remove"
    bl_label = "Remove Skinlab"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return _poll(cls, context, True)

    def execute(self, context):
        went, failed = _run(self, targets(context, skinned=True), api.remove, "removed from")
        return {'FINISHED'} if went else {'CANCELLED'}


class SKINLAB_OT_rebind(bpy.types.Operator):
    """Read the weights and rest positions of the selected skinned meshes again (after editing them outside Weight
    Paint or Edit Mode)"""
    bl_idname = "skinlab.rebind"
    bl_label = "Rebind"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return _poll(cls, context, True)

    def execute(self, context):
        went, failed = _run(self, targets(context, skinned=True), api.rebind, "rebound")
        return {'FINISHED'} if went else {'CANCELLED'}


_CLASSES = (SKINLAB_OT_add, SKINLAB_OT_remove, SKINLAB_OT_rebind)


def register():
    for cls in _CLASSES:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(_CLASSES):
        bpy.utils.unregister_class(cls)
