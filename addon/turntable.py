# SPDX-License-Identifier: GPL-3.0-or-later
"""Render > Skinlab Comparison: the active skinned mesh once a method, side by side, as a turntable or a joint
close-up. A thin front end to the comparison renderer (compare/render.py), which tools/turntable.py also drives.

The renderer works in a scene of its own and removes it afterwards: the user's scene, its settings and objects
stay as they were; only the output folder is written (frames/, contact_sheet.png, turntable.mp4, info.json).
"""
import os

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

from . import api
from .compare import joint, render
from .core.native import SkinlabError

METHOD_ITEMS = (
    ('lbs', "Skinlab LBS", ""), ('dqs', "Skinlab DQS", ""), ('blend', "Skinlab Blend", ""),
    ('cor', "Skinlab CoR", ""), ('armature-lbs', "Blender Armature", "Blender's Armature modifier"),
    ('armature', "Blender Preserve Volume", "Blender's Armature modifier with Preserve Volume"))


def _poll_message(cls, text):
    if hasattr(cls, "poll_message_set"):
        cls.poll_message_set(text)


class SKINLAB_OT_render_turntable(bpy.types.Operator):
    """Render the active skinned mesh with several skinning methods side by side, and their difference as colour"""
    bl_idname = "skinlab.render_turntable"
    bl_label = "Skinlab Comparison"
    bl_options = {'REGISTER'}

    directory: StringProperty(name="Folder", subtype='DIR_PATH', default="//skinlab_comparison/",
                              description="Where the frames, contact sheet and video go")
    shot: EnumProperty(name="Shot", default='TURNTABLE', items=(
        ('TURNTABLE', "Turntable", "The camera orbits the character"),
        ('CLOSEUP', "Joint Close-Up", "One sheet of a joint: the methods close up, where it is, its cross-section")))
    joint: StringProperty(name="Joint", default="",
                          description="Bone whose head is the joint to close up on (empty: the elbow)")
    orbit_frames: IntProperty(name="Frames", default=120, min=1, max=1440,
                              description="Frames in the 360 degree orbit (120 at 24 fps: 5 seconds)")
    use_lbs: BoolProperty(name="Skinlab LBS", default=True)
    use_dqs: BoolProperty(name="Skinlab DQS", default=True)
    use_cor: BoolProperty(name="Skinlab CoR", default=False)
    reference: BoolProperty(name="Blender Preserve Volume", default=False,
                            description="A column of Blender's own Armature modifier with Preserve Volume")
    heat_map: BoolProperty(name="Difference", default=True,
                           description="A column: the first method coloured by its distance to the second")
    heat_a: EnumProperty(name="Show", items=METHOD_ITEMS, default='dqs')
    heat_b: EnumProperty(name="Against", items=METHOD_ITEMS, default='lbs')
    heat_percent: FloatProperty(name="Red At", default=5.0, min=0.01, max=100.0, subtype='PERCENTAGE',
                                description="The distance shown red, as a share of the character's height: one "
                                "scale for every frame")
    heat_per_frame: BoolProperty(name="Scale Each Frame", default=False,
                                 description="Each frame colours up to its own largest distance instead")
    whole_character: BoolProperty(name="Whole Character", default=True,
                                  description="Every mesh the armature deforms, not only the active one")
    preview: BoolProperty(name="Preview", default=False, description="Small and fast: 240-pixel columns")
    engine: EnumProperty(name="Engine", default='workbench', items=(
        ('workbench', "Workbench", "Fast, flat studio lighting"), ('eevee', "EEVEE", ""), ('cycles', "Cycles", "")))
    video: BoolProperty(name="Video", default=True, description="Also write turntable.mp4 (H.264)")

    @classmethod
    def poll(cls, context):
        obj = context.object
        if obj is None or obj.type != 'MESH':
            _poll_message(cls, "Select a skinned mesh")
            return False
        if context.mode != 'OBJECT':
            _poll_message(cls, "Switch to Object Mode")
            return False
        return True

    def invoke(self, context, event):
        return context.window_manager.invoke_props_dialog(self)

    def _methods(self):
        keys = [k for k, on in (('lbs', self.use_lbs), ('dqs', self.use_dqs), ('cor', self.use_cor),
                                ('armature', self.reference)) if on]
        if self.heat_map:
            keys.append('heat')
        return tuple(keys)

    def execute(self, context):
        obj = context.object
        try:
            arm = api.armature_of(obj)
        except SkinlabError as ex:
            self.report({'ERROR'}, "Skinlab: %s" % ex)
            return {'CANCELLED'}
        if self.directory.startswith("//") and not bpy.data.filepath:
            self.report({'ERROR'}, "Skinlab: save the file first, or choose an absolute output folder")
            return {'CANCELLED'}
        out = bpy.path.abspath(self.directory)
        try:
            os.makedirs(out, exist_ok=True)
        except OSError as ex:
            self.report({'ERROR'}, "Skinlab: cannot write to %s: %s" % (out, ex))
            return {'CANCELLED'}
        methods = self._methods()
        if not methods:
            self.report({'ERROR'}, "Skinlab: choose at least one method")
            return {'CANCELLED'}
        meshes = [obj]
        if self.whole_character:
            meshes += [o for o in context.scene.objects if o is not obj and o.type == 'MESH' and o.visible_get()
                       and _armature_or_none(o) == arm]
        video = self.video and bpy.app.build_options.codec_ffmpeg
        if self.video and not video:
            self.report({'WARNING'}, "Skinlab: this Blender has no FFmpeg: no video, frames and sheet only")
        wm = context.window_manager
        total = 1 if self.shot == 'CLOSEUP' else self.orbit_frames
        wm.progress_begin(0, total)
        act = arm.animation_data.action if arm.animation_data else None
        try:
            opt = render.Options(methods=methods, heat=(self.heat_a, self.heat_b),
                                 heat_scale="%g%%" % self.heat_percent, heat_per_frame=self.heat_per_frame,
                                 engine=self.engine, preview=self.preview, video=video,
                                 progress=lambda done, _n: wm.progress_update(done))
            pose = ("clip \u201c%s\u201d frame %d" % (act.name, context.scene.frame_current) if act
                    else "frame %d" % context.scene.frame_current)
            subject = render.Subject(meshes, arm, pose=pose, scene=context.scene)
            if self.shot == 'CLOSEUP':
                bone = self.joint or joint.find_elbow(arm)
                if not bone or bone not in arm.data.bones:
                    raise ValueError("no joint %r: name a bone of %s" % (self.joint or "elbow", arm.name))
                render.closeup(subject, opt, out, bone)
            else:
                render.turntable(subject, opt, out, self.orbit_frames)
        except (SkinlabError, RuntimeError, OSError, ValueError) as ex:
            self.report({'ERROR'}, "Skinlab: comparison failed: %s" % ex)
            return {'CANCELLED'}
        finally:
            wm.progress_end()
        self.report({'INFO'}, "Skinlab: comparison written to %s" % out)
        return {'FINISHED'}

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(self, "directory")
        layout.prop(self, "shot")
        if self.shot == 'CLOSEUP':
            obj = context.object
            arm = _armature_or_none(obj) if obj is not None else None
            if arm is not None:
                layout.prop_search(self, "joint", arm.data, "bones")
            else:
                layout.prop(self, "joint")
        else:
            layout.prop(self, "orbit_frames")
        col = layout.column(heading="Columns", align=True)
        col.prop(self, "use_lbs")
        col.prop(self, "use_dqs")
        col.prop(self, "use_cor")
        col.prop(self, "reference")
        col.prop(self, "heat_map")
        sub = layout.column(align=True)
        sub.active = self.heat_map
        sub.prop(self, "heat_a")
        sub.prop(self, "heat_b")
        sub.prop(self, "heat_percent")
        sub.prop(self, "heat_per_frame")
        layout.prop(self, "whole_character")
        layout.prop(self, "engine")
        layout.prop(self, "preview")
        if self.shot == 'TURNTABLE':
            layout.prop(self, "video")


def _armature_or_none(obj):
    try:
        return api.armature_of(obj)
    except SkinlabError:
        return None


def _menu(self, context):
    self.layout.separator()
    self.layout.operator(SKINLAB_OT_render_turntable.bl_idname, icon='RENDER_ANIMATION')


def register():
    bpy.utils.register_class(SKINLAB_OT_render_turntable)
    bpy.types.TOPBAR_MT_render.append(_menu)


def unregister():
    bpy.types.TOPBAR_MT_render.remove(_menu)
    bpy.utils.unregister_class(SKINLAB_OT_render_turntable)
