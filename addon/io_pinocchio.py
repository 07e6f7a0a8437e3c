# SPDX-License-Identifier: GPL-3.0-or-later
"""File > Import > Pinocchio Rig: the mesh, its vertex groups and the armature from a Pinocchio rig (Baran and
Popovic 2007), parsed by core/pinocchio.py.

Frame: Pinocchio's files are Y-up. By default mesh and skeleton both go to Blender's Z-up, (x, y, z) -> (x, -z, y),
the same conversion as Blender's OBJ importer (forward -Z, up Y), so a character facing +Z faces -Y (Front view).
"""
import math
import os

import bpy
from bpy.props import BoolProperty, EnumProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from . import api
from .core.native import SkinlabError
from .core.pinocchio import MIN_BONE_LENGTH, PinocchioError, read_rig, z_up  # noqa: F401 (PinocchioError: the API's)

def build(rig, name, convert_axes=True, collection=None):
    """Make the mesh and armature objects from a Rig; returns (mesh_obj, arm_obj). On failure nothing is left."""
    conv = z_up if convert_axes else (lambda p: p)
    created = []
    try:
        mesh = bpy.data.meshes.new(name)
        created.append(mesh)
        mesh.from_pydata([conv(v) for v in rig.vertices], [], [list(f) for f in rig.faces])
        if mesh.validate(verbose=False):
            rig.warnings.append("the OBJ's faces needed repairs (degenerate or duplicate faces removed)")
        mesh.update()
        if len(mesh.vertices) != len(rig.vertices):
            raise SkinlabError("the mesh has %d vertices after import, expected %d"
                               % (len(mesh.vertices), len(rig.vertices)))

        arm_data = bpy.data.armatures.new(name + "_rig")
        created.append(arm_data)
        arm_obj = bpy.data.objects.new(name + "_rig", arm_data)
        created.append(arm_obj)
        mesh_obj = bpy.data.objects.new(name, mesh)
        created.append(mesh_obj)
        collection = collection or bpy.context.scene.collection
        collection.objects.link(arm_obj)
        collection.objects.link(mesh_obj)
        if not arm_obj.visible_get():
            # The active collection is excluded or hidden: edit mode, needed to make bones, would refuse.
            for o in (arm_obj, mesh_obj):
                collection.objects.unlink(o)
                bpy.context.scene.collection.objects.link(o)
            rig.warnings.append("the active collection '%s' is hidden or excluded: imported into the scene's "
                                "collection" % collection.name)

        _build_bones(rig, arm_obj, conv)

        # One vertex group a bone, named as the bone, so Blender's Armature modifier (and Skinlab) find them.
        bone_groups = [mesh_obj.vertex_groups.new(name=n) for n in rig.bone_names]
        if [g.name for g in bone_groups] != rig.bone_names or set(arm_data.bones.keys()) != set(rig.bone_names):
            raise SkinlabError("vertex group names do not match the bone names")
        # Vertex groups have no bulk API: one add() a weight, the slow part of a large import.
        wm = bpy.context.window_manager
        wm.progress_begin(0, len(rig.weights))
        try:
            for v, row in enumerate(rig.weights):
                for b, w in enumerate(row):
                    if w > 0.0:
                        bone_groups[b].add([v], w, 'REPLACE')
                if v % 4096 == 0:
                    wm.progress_update(v)
        finally:
            wm.progress_end()

        mod = mesh_obj.modifiers.new("Armature", 'ARMATURE')
        mod.object = arm_obj
        mod.use_vertex_groups = True
        mod.use_bone_envelopes = False
        mesh_obj.parent = arm_obj
        return mesh_obj, arm_obj
    except Exception:
        for block in reversed(created):
            try:
                if isinstance(block, bpy.types.Object):
                    bpy.data.objects.remove(block)
                elif isinstance(block, bpy.types.Mesh):
                    bpy.data.meshes.remove(block)
                elif isinstance(block, bpy.types.Armature):
                    bpy.data.armatures.remove(block)
            except ReferenceError:
                pass
        raise


def _build_bones(rig, arm_obj, conv):
    view_layer = bpy.context.view_layer
    previous_active = view_layer.objects.active
    view_layer.objects.active = arm_obj
    arm_obj.select_set(True)
    bpy.ops.object.mode_set(mode='EDIT')
    try:
        ebones = arm_obj.data.edit_bones
        made = []
        short = 0
        for b in range(rig.bone_count):
            j = b + 1
            eb = ebones.new(rig.bone_names[b])
            head = conv(rig.joints[rig.parents[j]])
            tail = conv(rig.joints[j])
            if math.dist(head, tail) < MIN_BONE_LENGTH:
                tail = (head[0], head[1], head[2] + MIN_BONE_LENGTH)
                short += 1
            eb.head = head
            eb.tail = tail
            made.append(eb)
        for b in range(rig.bone_count):
            p = rig.parents[b + 1]
            if p > 0:  # joint p is the tail of bone p-1; the root joint has no bone
                made[b].parent = made[p - 1]
                made[b].use_connect = made[b].head == made[p - 1].tail
        if short:
            rig.warnings.append("%d bones joined coincident joints; gave them a length of %g"
                                % (short, MIN_BONE_LENGTH))
    finally:
        bpy.ops.object.mode_set(mode='OBJECT')
        view_layer.objects.active = previous_active if previous_active else arm_obj
    if len(arm_obj.data.bones) != rig.bone_count:
        raise SkinlabError("the armature has %d bones, expected %d" % (len(arm_obj.data.bones), rig.bone_count))


def load(obj_path, skeleton_path=None, attachment_path=None, name=None, convert_axes=True):
    """Import a Pinocchio rig into the current scene; returns (mesh_obj, arm_obj).

    skeleton_path and attachment_path default to skeleton.out and attachment.out beside the OBJ; name defaults to
    the OBJ's file name. convert_axes turns Pinocchio's Y-up into Blender's Z-up. Raises PinocchioError (a
    SkinlabError) naming the file and line of the first problem; nothing is created then.
    """
    rig = read_rig(obj_path, skeleton_path, attachment_path)
    name = name or os.path.splitext(os.path.basename(obj_path))[0]
    active = getattr(bpy.context, "object", None)
    if active is not None and active.mode != 'OBJECT' and bpy.ops.object.mode_set.poll():
        bpy.ops.object.mode_set(mode='OBJECT')
    mesh_obj, arm_obj = build(rig, name, convert_axes, bpy.context.collection)
    for w in rig.warnings:
        print("Skinlab: Pinocchio import of %s: %s" % (os.path.basename(obj_path), w))
    load.last_warnings = list(rig.warnings)
    return mesh_obj, arm_obj


load.last_warnings = []


class SKINLAB_OT_import_pinocchio(bpy.types.Operator, ImportHelper):
    """Import a Pinocchio rig: the OBJ, with skeleton.out and attachment.out beside it"""
    bl_idname = "skinlab.import_pinocchio"
    bl_label = "Import Pinocchio Rig"
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".obj"
    filter_glob: StringProperty(default="*.obj", options={'HIDDEN'})
    convert_axes: BoolProperty(
        name="Z Up",
        description="Turn Pinocchio's Y-up frame into Blender's Z-up (mesh and skeleton alike)",
        default=True,
    )
    skinning: EnumProperty(
        name="Skinning",
        items=(("ARMATURE", "Armature Modifier", "Blender's own Armature modifier only"),
               ("LBS", "Skinlab Linear Blend", "Add Skinlab with Linear Blend Skinning"),
               ("DQS", "Skinlab Dual Quaternion", "Add Skinlab with Dual Quaternion Skinning")),
        default='ARMATURE',
        description="What deforms the imported mesh (the Armature modifier is made either way)",
    )

    def execute(self, context):
        try:
            mesh_obj, arm_obj = load(self.filepath, convert_axes=self.convert_axes)
        except SkinlabError as e:
            self.report({'ERROR'}, str(e))
            return {'CANCELLED'}
        except RuntimeError as e:  # Blender refused a step (say, the active collection is hidden)
            self.report({'ERROR'}, "Import failed: %s" % e)
            return {'CANCELLED'}
        for w in load.last_warnings:
            self.report({'WARNING'}, w)
        if self.skinning != 'ARMATURE':
            try:
                api.add(mesh_obj, method=self.skinning, armature=arm_obj)
            except SkinlabError as e:  # the rig is still usable with the Armature modifier
                self.report({'WARNING'}, "Imported, but Skinlab could not be added: %s" % e)
        for o in context.view_layer.objects:
            o.select_set(False)
        mesh_obj.select_set(True)
        arm_obj.select_set(True)
        context.view_layer.objects.active = mesh_obj
        self.report({'INFO'}, "Imported %s: %d vertices, %d bones" % (
            mesh_obj.name, len(mesh_obj.data.vertices), len(arm_obj.data.bones)))
        return {'FINISHED'}


def _menu_import(self, context):
    self.layout.operator(SKINLAB_OT_import_pinocchio.bl_idname, text="Pinocchio Rig (.obj)")


def register():
    bpy.utils.register_class(SKINLAB_OT_import_pinocchio)
    bpy.types.TOPBAR_MT_file_import.append(_menu_import)


def unregister():
    bpy.types.TOPBAR_MT_file_import.remove(_menu_import)
    bpy.utils.unregister_class(SKINLAB_OT_import_pinocchio)
