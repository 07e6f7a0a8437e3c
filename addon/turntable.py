# SPDX-License-Identifier: GPL-3.0-or-later
"""Render > Skinlab LBS/DQS Turntable: the active skinned mesh once per method, side by side, the camera orbiting.

The operator works in the current scene and leaves it as it was: the copies, camera and label live in a temporary
collection, the render settings it changes are put back, and only the output folder is written:
    frames/frame_NNNN.png   the columns of one orbit frame side by side (each column rendered alone, labelled)
    contact_sheet.png       up to 12 frames in a grid
    turntable.mp4           the orbit as H.264 (Blender's FFmpeg output), when there is more than one frame
The command-line tool tools/turntable.py does the same for files, with close-ups, sweeps and farm splitting.
"""
import math
import os
from array import array

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty
from mathutils import Vector

from . import api
from .core.native import SkinlabError
from .skin import output

HEAT_ATTR = "skinlab_heat"
NOT_SHOWN = {'LIGHT', 'CAMERA', 'EMPTY', 'ARMATURE', 'LIGHT_PROBE', 'SPEAKER', 'LATTICE'}
GREY = (0.62, 0.62, 0.6, 1.0)
HEAT_STOPS = ((0.0, (0.02, 0.03, 0.25)), (0.25, (0.0, 0.35, 1.0)), (0.5, (0.0, 0.9, 0.2)),
              (0.75, (1.0, 0.85, 0.0)), (1.0, (1.0, 0.05, 0.0)))


class _Saved:
    """Remembers attributes before changing them, and puts them back in reverse order."""

    def __init__(self):
        self.items = []

    def set(self, owner, attr, value):
        old = getattr(owner, attr)
        if old != value:
            self.items.append((owner, attr, old))
            setattr(owner, attr, value)

    def keep(self, owner, attr):
        """Only remember (the caller changes it later, maybe many times)."""
        self.items.append((owner, attr, getattr(owner, attr)))

    def restore(self):
        for owner, attr, old in reversed(self.items):
            try:
                setattr(owner, attr, old)
            except (ReferenceError, AttributeError, TypeError, ValueError):
                pass  # the owner is gone or refuses: nothing left to restore
        self.items.clear()


def _heat(t):
    t = min(1.0, max(0.0, t))
    for (t0, c0), (t1, c1) in zip(HEAT_STOPS, HEAT_STOPS[1:]):
        if t <= t1:
            u = (t - t0) / (t1 - t0)
            return tuple(a + u * (b - a) for a, b in zip(c0, c1)) + (1.0,)
    return HEAT_STOPS[-1][1] + (1.0,)


def _load(path):
    img = bpy.data.images.load(path, check_existing=False)
    try:
        w, h = img.size
        buf = array('f', bytes(16 * w * h))
        img.pixels.foreach_get(buf)
    finally:
        bpy.data.images.remove(img)
    return w, h, buf


def _save(path, w, h, buf):
    img = bpy.data.images.new("skinlab_out", w, h, alpha=True)
    try:
        img.pixels.foreach_set(buf)
        img.filepath_raw = path
        img.file_format = 'PNG'
        img.save()
    finally:
        bpy.data.images.remove(img)


def _grid(images, cols, gap):
    """Equal-sized (w, h, pixels) images in rows of cols, first at the top left (Blender's rows go bottom up)."""
    w, h = images[0][0], images[0][1]
    rows = (len(images) + cols - 1) // cols
    gw, gh = cols * w + (cols - 1) * gap, rows * h + (rows - 1) * gap
    out = array('f', [0.0, 0.0, 0.0, 1.0]) * (gw * gh)
    for k, (_w, _h, b) in enumerate(images):
        cx, cy = k % cols, rows - 1 - k // cols
        for y in range(h):
            d = 4 * ((cy * (h + gap) + y) * gw + cx * (w + gap))
            out[d:d + 4 * w] = b[4 * y * w:4 * (y + 1) * w]
    return gw, gh, out


def _set_png(scene, saved):
    ims = scene.render.image_settings
    if hasattr(ims, "media_type"):  # 4.5+
        saved.set(ims, "media_type", 'IMAGE')
    saved.set(ims, "file_format", 'PNG')
    saved.set(ims, "color_mode", 'RGBA')
    saved.set(ims, "color_depth", '8')


def _video(frames, path, fps):
    w, h, _ = _load(frames[0])
    scene = bpy.data.scenes.new("Skinlab video")
    try:
        r = scene.render
        r.resolution_x, r.resolution_y, r.resolution_percentage = w + w % 2, h + h % 2, 100
        r.fps, r.fps_base = fps, 1.0
        scene.view_settings.view_transform = 'Standard'
        se = scene.sequence_editor_create()
        strips = se.strips if hasattr(se, "strips") else se.sequences  # renamed in 5.0
        strip = strips.new_image("frames", frames[0], 1, 1)
        for p in frames[1:]:
            strip.elements.append(os.path.basename(p))
        strip.frame_final_duration = len(frames)
        scene.frame_start, scene.frame_end = 1, len(frames)
        ims = r.image_settings
        if hasattr(ims, "media_type"):
            ims.media_type = 'VIDEO'
        ims.file_format = 'FFMPEG'
        r.ffmpeg.format, r.ffmpeg.codec = 'MPEG4', 'H264'
        r.use_file_extension = False
        r.filepath = path
        bpy.ops.render.render(animation=True, scene=scene.name)
    finally:
        bpy.data.scenes.remove(scene)


def _poll_message(cls, text):
    if hasattr(cls, "poll_message_set"):
        cls.poll_message_set(text)


class SKINLAB_OT_render_turntable(bpy.types.Operator):
    """Render the active skinned mesh with LBS and DQS side by side while the camera orbits it"""
    bl_idname = "skinlab.render_turntable"
    bl_label = "Skinlab LBS/DQS Turntable"
    bl_options = {'REGISTER', 'UNDO'}

    directory: StringProperty(name="Folder", subtype='DIR_PATH', default="//skinlab_turntable/",
                              description="Where the frames, contact sheet and video go")
    orbit_frames: IntProperty(name="Frames", default=24, min=1, max=360,
                              description="Frames in the 360 degree orbit")
    resolution_x: IntProperty(name="Width", default=320, min=16, max=4096, description="Width of one column")
    resolution_y: IntProperty(name="Height", default=240, min=16, max=4096, description="Height of one column")
    heat_map: BoolProperty(name="Heat Map", default=True,
                           description="Add a column: the DQS result coloured by its distance to LBS")
    reference: BoolProperty(name="Blender Reference", default=False,
                            description="Add a column: Blender's Armature modifier with Preserve Volume")
    engine: EnumProperty(name="Engine", default='WORKBENCH', items=(
        ('WORKBENCH', "Workbench", "Fast, flat studio lighting"),
        ('SCENE', "Scene's Engine", "The scene's own engine, lights and materials")))
    video: BoolProperty(name="Video", default=True, description="Also write turntable.mp4")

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

    def execute(self, context):
        obj = context.object
        try:
            arm = api.armature_of(obj)
        except SkinlabError as ex:
            self.report({'ERROR'}, "Skinlab: %s" % ex)
            return {'CANCELLED'}
        out = bpy.path.abspath(self.directory)
        if self.directory.startswith("//") and not bpy.data.filepath:
            self.report({'ERROR'}, "Skinlab: save the file first, or choose an absolute output folder")
            return {'CANCELLED'}
        try:
            os.makedirs(os.path.join(out, "frames"), exist_ok=True)
        except OSError as ex:
            self.report({'ERROR'}, "Skinlab: cannot write to %s: %s" % (out, ex))
            return {'CANCELLED'}
        wm = context.window_manager
        saved = _Saved()
        made = []  # temporary datablocks, removed at the end
        wm.progress_begin(0, self.orbit_frames)
        try:
            frames = self._render(context, obj, arm, out, saved, made, wm)
        except (SkinlabError, RuntimeError, OSError) as ex:
            self.report({'ERROR'}, "Skinlab: turntable failed: %s" % ex)
            return {'CANCELLED'}
        finally:
            wm.progress_end()
            saved.restore()
            self._clean(made)
            context.view_layer.update()
        self.report({'INFO'}, "Skinlab: %d frames, contact sheet%s in %s" % (
            len(frames), " and video" if self.video and len(frames) > 1 else "", out))
        return {'FINISHED'}

    def _render(self, context, obj, arm, out, saved, made, wm):
        scene = context.scene
        coll = bpy.data.collections.new("Skinlab turntable")
        made.append(coll)
        scene.collection.children.link(coll)
        columns = [("Skinlab LBS", 'LBS', False), ("Skinlab DQS", 'DQS', False)]
        if self.heat_map:
            columns.append(("heat |LBS-DQS|", 'DQS', True))
        if self.reference:
            columns.append(("Blender Preserve Volume", None, False))
        copies = []
        for label, method, heat in columns:
            ob = obj.copy()
            ob.data = obj.data.copy()  # the Skinlab attribute lives on the mesh: each column needs its own
            made += [ob, ob.data]
            coll.objects.link(ob)
            if method is None:
                if output.find_modifier(ob) is not None:
                    api.remove(ob)
                mods = [m for m in ob.modifiers if m.type == 'ARMATURE']
                if not mods:
                    raise SkinlabError("'%s' has no Armature modifier for the reference column" % obj.name)
                for m in mods:
                    m.use_deform_preserve_volume = True
                    m.show_render = m.show_viewport = True
            else:
                api.add(ob, method=method, armature=arm)
            ob.color = GREY
            copies.append((label, ob, heat))
        context.view_layer.update()
        dmax = 0.0
        for label, ob, heat in copies:
            if heat:
                lbs, dqs = api.deform(ob, method='LBS'), api.deform(ob, method='DQS')
                d = [math.dist(lbs[i:i + 3], dqs[i:i + 3]) for i in range(0, len(lbs), 3)]
                dmax = max(d, default=0.0)
                attr = ob.data.color_attributes.new(name=HEAT_ATTR, type='FLOAT_COLOR', domain='POINT')
                ob.data.color_attributes.active_color = attr
                flat = []
                for x in d:
                    flat.extend(_heat(x / dmax if dmax > 0 else 0.0))
                attr.data.foreach_set("color", flat)
                if self.engine == 'SCENE':
                    ob.data.materials.clear()
                    ob.data.materials.append(self._heat_material(made))

        # Frame the union of the deformed copies, a cylinder about Z seen from any azimuth.
        dg = context.evaluated_depsgraph_get()
        pts = []
        for _label, ob, _heat_col in copies:
            ev = ob.evaluated_get(dg)
            pts += [ob.matrix_world @ Vector(c) for c in ev.bound_box]
        lo = Vector([min(p[k] for p in pts) for k in range(3)])
        hi = Vector([max(p[k] for p in pts) for k in range(3)])
        center = (lo + hi) * 0.5
        radius = max(max(math.hypot(p.x - center.x, p.y - center.y) for p in pts), 1e-4)
        half_h = max(0.5 * (hi.z - lo.z), 1e-4)

        for o in scene.objects:
            # Hide what would show up; lights stay for the scene's own engine.
            if o.type not in NOT_SHOWN and coll not in o.users_collection:
                saved.set(o, "hide_render", True)
        r = scene.render
        saved.set(r, "resolution_x", self.resolution_x + self.resolution_x % 2)
        saved.set(r, "resolution_y", self.resolution_y + self.resolution_y % 2)
        saved.set(r, "resolution_percentage", 100)
        saved.set(r, "film_transparent", False)
        saved.keep(r, "filepath")
        _set_png(scene, saved)
        saved.set(scene.view_settings, "view_transform", 'Standard')
        saved.set(scene.view_settings, "look", 'None')
        if self.engine == 'WORKBENCH':
            saved.set(r, "engine", 'BLENDER_WORKBENCH')
            saved.set(scene.display.shading, "light", 'STUDIO')
            saved.set(scene.display.shading, "color_type", 'OBJECT')

        cam_data = bpy.data.cameras.new("Skinlab turntable")
        cam = bpy.data.objects.new("Skinlab turntable camera", cam_data)
        made += [cam, cam_data]
        coll.objects.link(cam)
        saved.set(scene, "camera", cam)
        aspect = r.resolution_x / r.resolution_y
        half_long = math.atan(0.5 * cam_data.sensor_width / cam_data.lens)
        half_short = math.atan(math.tan(half_long) / max(aspect, 1.0 / aspect))
        half_w, half_v = (half_long, half_short) if aspect >= 1.0 else (half_short, half_long)
        elev = math.radians(12.0)
        dist = 1.08 * max(radius / math.sin(half_w), radius + half_h / math.tan(half_v) + radius * math.tan(elev))
        cam_data.clip_start, cam_data.clip_end = dist * 0.01, dist * 10.0

        font = bpy.data.curves.new("Skinlab label", 'FONT')
        label = bpy.data.objects.new("Skinlab label", font)
        made += [label, font]
        coll.objects.link(label)
        label.parent = cam
        d = cam_data.clip_start * 20.0
        lh = math.tan(half_v) * d
        label.location = (0.0, 0.93 * lh, -d)
        font.align_x, font.align_y = 'CENTER', 'TOP'
        label.color = (1.0, 1.0, 1.0, 1.0)
        font.materials.append(self._label_material(made))

        frames = []
        tiles_dir = os.path.join(out, "tiles")
        os.makedirs(tiles_dir, exist_ok=True)
        for i in range(self.orbit_frames):
            a = -0.5 * math.pi + 2.0 * math.pi * i / self.orbit_frames
            cam.location = center + Vector((math.cos(a) * math.cos(elev), math.sin(a) * math.cos(elev),
                                            math.sin(elev))) * dist
            cam.rotation_mode = 'QUATERNION'
            cam.rotation_quaternion = (center - cam.location).to_track_quat('-Z', 'Y')
            tiles = []
            for k, (text, ob, heat) in enumerate(copies):
                for _t, other, _h in copies:
                    other.hide_render = other is not ob
                font.body = text if not heat else "heat: max %.3g" % dmax
                font.size = min(0.2 * lh, 3.0 * lh * aspect / max(1, len(font.body)))
                if self.engine == 'WORKBENCH':
                    scene.display.shading.color_type = 'VERTEX' if heat else 'OBJECT'
                path = os.path.join(tiles_dir, "col%d_%04d.png" % (k, i + 1))
                r.filepath = path
                bpy.ops.render.render(write_still=True)
                tiles.append(_load(path))
            frame = os.path.join(out, "frames", "frame_%04d.png" % (i + 1))
            _save(frame, *_grid(tiles, len(tiles), 2))
            frames.append(frame)
            wm.progress_update(i + 1)
            print("Skinlab turntable: frame %d/%d -> %s" % (i + 1, self.orbit_frames, frame))
        step = max(1, len(frames) // 12)
        pick = [_load(p) for p in frames[::step][:12]]
        fw = pick[0][0]
        cols = max(1, min(6, round((18.0 * pick[0][1] / fw) ** 0.5)))
        factor = 1
        while cols * fw // factor > 1280:
            factor += 1
        if factor > 1:
            pick = [self._shrink(p, factor) for p in pick]
        _save(os.path.join(out, "contact_sheet.png"), *_grid(pick, cols, 4))
        if self.video and len(frames) > 1:
            _video(frames, os.path.join(out, "turntable.mp4"), 12)
        return frames

    @staticmethod
    def _shrink(img, f):
        w, h, buf = img
        nw, nh = w // f, h // f
        out = array('f')
        for y in range(nh):
            row = buf[4 * y * f * w:4 * (y * f + 1) * w]
            for x in range(nw):
                out.extend(row[4 * x * f:4 * x * f + 4])
        return nw, nh, out

    @staticmethod
    def _label_material(made):
        mat = bpy.data.materials.new("Skinlab label")
        made.append(mat)
        mat.use_nodes = True
        nt = mat.node_tree
        nt.nodes.clear()
        em = nt.nodes.new('ShaderNodeEmission')
        nt.links.new(em.outputs[0], nt.nodes.new('ShaderNodeOutputMaterial').inputs['Surface'])
        return mat

    @staticmethod
    def _heat_material(made):
        mat = bpy.data.materials.new("Skinlab heat")
        made.append(mat)
        mat.use_nodes = True
        nt = mat.node_tree
        bsdf = next(n for n in nt.nodes if n.type == 'BSDF_PRINCIPLED')
        at = nt.nodes.new('ShaderNodeAttribute')
        at.attribute_name = HEAT_ATTR
        nt.links.new(at.outputs['Color'], bsdf.inputs['Base Color'])
        return mat

    @staticmethod
    def _clean(made):
        # Objects first (they use the data), then the rest; each removal tolerates what is already gone.
        kinds = ((bpy.types.Object, bpy.data.objects), (bpy.types.Mesh, bpy.data.meshes),
                 (bpy.types.Camera, bpy.data.cameras), (bpy.types.Curve, bpy.data.curves),
                 (bpy.types.Material, bpy.data.materials), (bpy.types.Collection, bpy.data.collections))
        for idb in made:
            try:
                if isinstance(idb, bpy.types.Object) and idb.type == 'MESH' and output.find_modifier(idb):
                    api.remove(idb)  # drops its bind from Skinlab's cache
            except (ReferenceError, SkinlabError):
                pass
        for kind, store in kinds:
            for idb in made:
                try:
                    if isinstance(idb, kind):
                        store.remove(idb)
                except ReferenceError:
                    pass
        made.clear()

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(self, "directory")
        col = layout.column(align=True)
        col.prop(self, "orbit_frames")
        col.prop(self, "resolution_x")
        col.prop(self, "resolution_y")
        layout.prop(self, "engine")
        col = layout.column(heading="Columns")
        col.prop(self, "heat_map")
        col.prop(self, "reference")
        layout.prop(self, "video")


def _menu(self, context):
    self.layout.separator()
    self.layout.operator(SKINLAB_OT_render_turntable.bl_idname, icon='RENDER_ANIMATION')


def register():
    bpy.utils.register_class(SKINLAB_OT_render_turntable)
    bpy.types.TOPBAR_MT_render.append(_menu)


def unregister():
    bpy.types.TOPBAR_MT_render.remove(_menu)
    bpy.utils.unregister_class(SKINLAB_OT_render_turntable)
