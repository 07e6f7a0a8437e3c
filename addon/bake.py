# SPDX-License-Identifier: GPL-3.0-or-later
"""Bake Skinlab's deformation to a PC2 point cache and play it back with Blender's own Mesh Cache modifier.

A render farm then needs no add-on: the .blend and the .pc2 render the same frames on any Blender.

The file is written by core/pc2.py. Mesh Cache in FRAME mode reads sample `frame - frame_start` (times frame_scale);
it ignores the header's start frame, so we set frame_start ourselves.
"""
import os

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper

from . import api
from .core import pc2
from .core.native import SkinlabError
from .skin import output

MODIFIER = "Skinlab Bake"  # the Mesh Cache modifier's name; a re-bake reuses it
read_pc2_header = pc2.read_header  # skinlab.bake.read_pc2_header(path): the API's name


def find_bake_modifier(obj):
    mod = obj.modifiers.get(MODIFIER)
    return mod if mod is not None and mod.type == 'MESH_CACHE' else None


def _armature_modifiers(obj):
    return [m for m in obj.modifiers if m.type == 'ARMATURE']


def _check_range(scene, frame_start, frame_end):
    frame_start = scene.frame_start if frame_start is None else int(frame_start)
    frame_end = scene.frame_end if frame_end is None else int(frame_end)
    if frame_end < frame_start:
        raise SkinlabError("the frame range %d-%d is empty (the end is before the start)" % (frame_start, frame_end))
    return frame_start, frame_end


def bake_pc2(obj, filepath, frame_start=None, frame_end=None, method=None, scene=None):
    """Deform obj with Skinlab on every frame of [frame_start, frame_end] (the scene's range by default), write the
    positions to filepath as PC2, and switch obj to a Mesh Cache modifier that plays the file back, with the Skinlab
    and Armature modifiers turned off. method: 'LBS', 'DQS', 'BLEND', 'COR' or None (the object's setting).

    Returns the absolute path written. Raises SkinlabError on bad input; the scene's frame is restored and a file
    that was there before is replaced only once the whole range has baked.
    """
    if obj is None or obj.type != 'MESH':
        raise SkinlabError("bake needs a mesh object, got %s" % (obj.type if obj is not None else "nothing"))
    if not filepath:
        raise SkinlabError("bake needs a file path")
    if method not in (None, 'LBS', 'DQS', 'BLEND', 'COR'):
        raise SkinlabError("unknown method %r: use 'LBS', 'DQS', 'BLEND', 'COR' or None (the object's setting)"
                           % (method,))
    live = output.find_modifier(obj)
    if live is None:
        raise SkinlabError("'%s' has no Skinlab modifier: add Skinlab first (the bake records what Skinlab shows)"
                           % obj.name)
    # What the stack before Skinlab may hold is what Skinlab may skin (skinlab.deform raises for the rest, before a
    # byte is written); the Mesh Cache overwrites every position at Skinlab's place, so a deformer before it is
    # baked in once.
    scene = scene or bpy.context.scene
    frame_start, frame_end = _check_range(scene, frame_start, frame_end)
    path = os.path.abspath(bpy.path.abspath(filepath))
    folder = os.path.dirname(path)
    if not os.path.isdir(folder):
        raise SkinlabError("the folder %s does not exist" % folder)

    n_points = len(obj.data.vertices)
    n_samples = frame_end - frame_start + 1
    tmp = path + ".part"
    wm = bpy.context.window_manager
    frame0, subframe0 = scene.frame_current, scene.frame_subframe
    wm.progress_begin(0, n_samples)
    try:
        with open(tmp, "wb") as f:
            pc2.write_header(f, n_points, frame_start, n_samples)
            for i, frame in enumerate(range(frame_start, frame_end + 1)):
                scene.frame_set(frame)
                depsgraph = bpy.context.evaluated_depsgraph_get()
                positions = api.deform(obj, depsgraph=depsgraph, method=method)
                if len(positions) != 3 * n_points:
                    raise SkinlabError("frame %d: %d floats for %d vertices" % (frame, len(positions), n_points))
                pc2.write_sample(f, positions)
                wm.progress_update(i + 1)
        os.replace(tmp, path)
    except OSError as e:
        raise SkinlabError("cannot write %s: %s" % (path, e.strerror or e)) from None
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
        scene.frame_set(frame0, subframe=subframe0)
        wm.progress_end()

    use_cache(obj, filepath, frame_start)
    return path


def use_cache(obj, filepath, frame_start):
    """Play filepath back on obj with a Mesh Cache modifier in Skinlab's place; turn Skinlab and Armature off."""
    live = [m for m in (output.find_modifier(obj),) if m is not None] + _armature_modifiers(obj)
    mod = find_bake_modifier(obj)
    if mod is None:
        mod = obj.modifiers.new(MODIFIER, 'MESH_CACHE')
        # Off until it is in place: at the end of the stack (after a Subdivision) it would fail its vertex count.
        mod.show_viewport = mod.show_render = False
    mod.cache_format = 'PC2'
    mod.filepath = filepath
    mod.time_mode = 'FRAME'
    mod.play_mode = 'SCENE'
    mod.deform_mode = 'OVERWRITE'
    mod.interpolation = 'LINEAR'
    mod.frame_scale = 1.0
    mod.frame_start = frame_start
    mod.factor = 1.0
    # Right after the last skinning modifier, so what came after it (a Subdivision Surface) still comes after.
    mods = list(obj.modifiers)
    target = max([mods.index(m) for m in live], default=-1) + 1
    if mods.index(mod) < target:
        target -= 1
    output.move_modifier(obj, mod, target)
    for m in live:
        m.show_viewport = False
        m.show_render = False
    mod.show_viewport = True
    mod.show_render = True
    return mod


def unbake(obj):
    """Back to live skinning: remove the bake's Mesh Cache modifier and turn the Skinlab modifier on again.
    The Armature modifier stays off when Skinlab is there (Skinlab stands in for it). The file is kept."""
    mod = find_bake_modifier(obj)
    if mod is not None:
        obj.modifiers.remove(mod)
    live = output.find_modifier(obj)
    if live is not None:
        live.show_viewport = True
        live.show_render = True
    else:
        for m in _armature_modifiers(obj):
            m.show_viewport = True
            m.show_render = True


_METHOD_ITEMS = (
    ("OBJECT", "Object's Setting", "The method set in the object's Skinlab panel"),
    ("LBS", "Linear Blend", "Linear Blend Skinning"),
    ("DQS", "Dual Quaternion", "Dual Quaternion Skinning"),
    ("BLEND", "Blend LBS/DQS", "The object's Blend Group or Blend Factor mix of the two"),
    ("COR", "Optimized Centers of Rotation", "Optimized Centers of Rotation"),
)


class SKINLAB_OT_bake_pc2(bpy.types.Operator, ExportHelper):
    """Bake Skinlab's deformation of the active object to a PC2 file and play it back with a Mesh Cache
    modifier, so a render farm needs no add-on"""
    bl_idname = "skinlab.bake_pc2"
    bl_label = "Bake to PC2"
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".pc2"
    filter_glob: StringProperty(default="*.pc2", options={'HIDDEN'})
    use_scene_range: BoolProperty(name="Scene Range", default=True,
                                  description="Bake the scene's frame range; off: the range below")
    frame_start: IntProperty(name="Start", default=1, description="First frame to bake")
    frame_end: IntProperty(name="End", default=250, description="Last frame to bake")
    method: EnumProperty(name="Method", items=_METHOD_ITEMS, description="Skinning method for the bake")
    relative_path: BoolProperty(name="Relative Path", default=True,
                                description="Store the file's path relative to the .blend (needs a saved file)")

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        if obj is None or obj.type != 'MESH':
            cls.poll_message_set("The active object must be a mesh")
            return False
        return True

    def invoke(self, context, event):
        if not self.filepath:
            stem = bpy.path.clean_name(context.active_object.name)
            folder = os.path.dirname(bpy.data.filepath) if bpy.data.filepath else ""
            self.filepath = os.path.join(folder, stem + self.filename_ext)
        self.frame_start = context.scene.frame_start
        self.frame_end = context.scene.frame_end
        return ExportHelper.invoke(self, context, event)

    def execute(self, context):
        obj = context.active_object
        if self.use_scene_range:
            start, end = context.scene.frame_start, context.scene.frame_end
        else:
            start, end = self.frame_start, self.frame_end
        path = self.filepath
        if self.relative_path and bpy.data.filepath:
            try:
                path = bpy.path.relpath(path)
            except ValueError:  # another drive (Windows): keep it absolute
                pass
        try:
            written = bake_pc2(obj, path, start, end, None if self.method == 'OBJECT' else self.method,
                               scene=context.scene)
        except (SkinlabError, RuntimeError) as e:
            self.report({'ERROR'}, "Bake failed: %s" % e)
            return {'CANCELLED'}
        size = os.path.getsize(written)
        self.report({'INFO'}, "Baked %s, frames %d-%d, to %s (%.1f MB); Mesh Cache modifier \"%s\" plays it"
                    % (obj.name, start, end, written, size / 1e6, MODIFIER))
        return {'FINISHED'}


    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(self, "method")
        layout.prop(self, "use_scene_range")
        col = layout.column(align=True)
        col.active = not self.use_scene_range
        col.prop(self, "frame_start")
        col.prop(self, "frame_end")
        layout.prop(self, "relative_path")


class SKINLAB_OT_unbake(bpy.types.Operator):
    """Remove the baked Mesh Cache modifier and go back to live Skinlab deformation (the file is kept)"""
    bl_idname = "skinlab.unbake"
    bl_label = "Back to Live Skinning"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == 'MESH' and find_bake_modifier(obj) is not None

    def execute(self, context):
        unbake(context.active_object)
        self.report({'INFO'}, "%s deforms live again" % context.active_object.name)
        return {'FINISHED'}


class OBJECT_PT_skinlab_bake(bpy.types.Panel):
    """Under the Skinlab panel: bake for a farm, or go back to live skinning."""
    bl_label = "Bake for Render Farms"
    bl_space_type = 'PROPERTIES'
    bl_region_type = 'WINDOW'
    bl_context = "object"
    bl_parent_id = "OBJECT_PT_skinlab"
    bl_options = {'DEFAULT_CLOSED'}

    @classmethod
    def poll(cls, context):
        obj = context.object
        return obj is not None and obj.type == 'MESH' and (
            output.find_modifier(obj) is not None or find_bake_modifier(obj) is not None)

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        mod = find_bake_modifier(context.object)
        if mod is not None:
            col = layout.column()
            col.enabled = False
            col.prop(mod, "filepath", text="Cache")
            col.prop(mod, "frame_start", text="First Frame")
            layout.operator(SKINLAB_OT_unbake.bl_idname, icon='LOOP_BACK')
        layout.operator(SKINLAB_OT_bake_pc2.bl_idname, text="Re-Bake to PC2" if mod else "Bake to PC2",
                        icon='FILE_CACHE')


def _menu_export(self, context):
    self.layout.operator(SKINLAB_OT_bake_pc2.bl_idname, text="Skinlab Bake (.pc2)")


_classes = (SKINLAB_OT_bake_pc2, SKINLAB_OT_unbake, OBJECT_PT_skinlab_bake)


def register():
    for c in _classes:
        bpy.utils.register_class(c)
    bpy.types.TOPBAR_MT_file_export.append(_menu_export)


def unregister():
    bpy.types.TOPBAR_MT_file_export.remove(_menu_export)
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
