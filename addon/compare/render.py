# SPDX-License-Identifier: GPL-3.0-or-later
"""The comparison renderer: one character, one column a method, as a turntable, a sweep, a clip or a close-up.

    subject = Subject(meshes, rig, source="CesiumMan.glb", clip="Walk")
    opts = Options(methods=('lbs', 'dqs', 'heat'))
    turntable(subject, opts, "/tmp/out")          # frames/, contact_sheet.png, turntable.mp4, info.json

Every job renders each column alone from the same camera (a scene of its own: the user's scene is left as it
was), puts the tiles under header bands with a title strip and the heat legend (layout.py), and writes
    frames/frame_NNNN.png   one frame of the job (a close-up: the one sheet)
    contact_sheet.png       frames picked evenly, every cell filled, fitting 1920x1080
    NAME.mp4                the frames as H.264 at Options.fps (orbit, sweep, clip), by Blender's FFmpeg
    info.json               what was rendered: subject, columns, heat scale, per-frame largest distance
The heat colours use one scale for a whole job (Options.heat_scale: '5%' of the character's height or a length
in scene units), unless Options.heat_per_frame.
"""
import json
import math
import os
import time
from array import array

import bpy
from mathutils import Vector

from .. import api
from ..skin import output
from . import colormap, columns, images, joint, labels as labels_mod, layout, section
from .stage import Camera, Stage, bounds, cylinder_bounds


def skinlab_version():
    from .. import bl_info
    return '.'.join(str(v) for v in bl_info['version'])


class Options:
    """What a job renders and how; every field has a review-sized default."""

    def __init__(self, **kw):
        self.methods = ('lbs', 'dqs', 'heat')
        self.heat = ('dqs', 'lbs')       # the heat column shows heat[0] coloured by its distance to heat[1]
        self.heat_scale = '5%'           # red: a share of the character's height, or a length in scene units
        self.heat_per_frame = False      # each frame's own largest distance instead (said on the legend)
        self.engine = 'workbench'
        self.samples = 16
        self.preview = False             # small tiles, fast
        self.tile = None                 # (w, h) of one column; None: sized for review (or preview)
        self.elevation = 12.0
        self.azimuth = -90.0             # an orbit's first view: from -Y, a glTF character's front
        self.fps = 24
        self.video = True
        self.sheet = True
        self.progress = None             # callable(done, total) for a progress bar
        for k, v in kw.items():
            if not hasattr(self, k):
                raise TypeError("unknown option %r" % k)
            setattr(self, k, v)
        bad = [m for m in self.methods if m not in columns.KEYS + ('heat',)]
        if bad:
            raise ValueError("unknown method(s) %s; choose from %s, heat" % (", ".join(bad), ", ".join(columns.KEYS)))
        if not self.methods:
            raise ValueError("no methods to compare")
        for m in self.heat:
            if m not in columns.KEYS:
                raise ValueError("unknown heat method %r" % m)
        if self.heat[0] == self.heat[1]:
            raise ValueError("the heat column compares two different methods, not %s with itself" % self.heat[0])
        colormap.parse_spec(self.heat_scale)


class Subject:
    """The character: its skinned meshes, its armature, and what the title strip says about it."""

    def __init__(self, meshes, rig, source=None, clip=None, pose=None, scene=None):
        if not meshes:
            raise ValueError("no meshes to compare")
        self.meshes, self.rig = list(meshes), rig
        self.source = source or bpy.path.basename(bpy.data.filepath) or "unsaved file"
        self.clip = clip
        self.pose = pose
        self.scene = scene or bpy.context.scene  # whose units and frame the job uses
        self.height = rest_height(self.meshes)

    def title_left(self):
        names = ", ".join(m.name for m in self.meshes[:3]) + (" +%d" % (len(self.meshes) - 3)
                                                              if len(self.meshes) > 3 else "")
        what = self.pose or ("clip \u201c%s\u201d" % self.clip if self.clip else "pose as in the file")
        return labels_mod.joined([(self.source, labels_mod.TEXT), ("object " + names, labels_mod.DIM),
                                  (what, labels_mod.TEXT)])


def rest_height(meshes, cached=False):
    """The largest side of the world-space box around the meshes at rest (their own coordinates)."""
    from .live import local_corners
    pts = [ob.matrix_world @ c for ob in meshes for c in (local_corners(ob, cached) or ())]
    if not pts:
        return 1.0
    return max(max(p[k] for p in pts) - min(p[k] for p in pts) for k in range(3)) or 1.0


def length_text(v, scene):
    """A length in the scene's units ('14.5 cm'), or in Blender units when the scene has none."""
    us = scene.unit_settings
    if us.system == 'NONE':
        return "%.3g" % v
    try:
        return bpy.utils.units.to_string(us.system, 'LENGTH', v * us.scale_length, precision=3)
    except (TypeError, ValueError, AttributeError):
        return "%.3g" % v


class Comparison:
    """The columns of one job in a stage, and what renders them."""

    def __init__(self, subject, opt, tile_w, tile_h):
        self.subject, self.opt = subject, opt
        self.tile_w, self.tile_h = tile_w, tile_h
        self.scale = colormap.HeatScale(opt.heat_scale, subject.height, opt.heat_per_frame)
        self.groups_before = set(bpy.data.node_groups)
        self.images_before = set(bpy.data.images)  # a first render makes Blender's "Render Result"
        self.stage = st = Stage("Skinlab comparison", opt.engine, tile_w, tile_h, opt.samples)
        self.labels = None
        try:
            st.scene.frame_current = subject.scene.frame_current
            st.link(subject.rig)
            self.columns = []
            for key in opt.methods:
                if key != 'heat':
                    col = columns.make(st, key, subject.meshes, subject.rig)
                    st.grey(col.objects)
                    self.columns.append(col)
            self.heat = None
            if 'heat' in opt.methods:
                self.heat = columns.HeatColumn(st, opt.heat[0], opt.heat[1], subject.meshes, subject.rig,
                                               self.scale.value, self.columns)
                self.columns.insert(list(opt.methods).index('heat'), self.heat)
            self.labels = labels_mod.Labels()
            self.camera = Camera(st)
        except Exception:
            self.remove()
            raise

    def set_tile(self, w, h):
        self.tile_w, self.tile_h = w, h
        self.stage.resolution(w, h)

    # -- per frame
    def update(self):
        """Evaluate the current pose; write the heat column's second method. Returns (largest, scale)."""
        self.stage.update()
        if self.heat is None:
            return None, None
        largest = self.heat.update(self.stage, self.scale.value)
        scale = self.scale.for_frame(largest)
        if scale != self.scale.value:
            self.heat.set_scale(self.stage, scale)
        return largest, scale

    def world_points(self, every=1):
        """World positions of every column's copies (every n-th vertex) for the current pose: what to frame."""
        dg = self.stage.scene.view_layers[0].depsgraph
        pts = []
        for c in self.columns:
            for i, ob in enumerate(c.objects):
                co = c.positions(i, dg)
                m = ob.matrix_world
                for k in range(0, len(co), 3 * every):
                    pts.append(tuple(m @ Vector((co[k], co[k + 1], co[k + 2]))))
        return pts

    def render_tiles(self, folder, tag):
        """One render a column from the current camera: [(column, Image)]; files folder/KEY_TAG.png."""
        out = []
        for c in self.columns:
            for other in self.stage_columns():
                other.collection.hide_render = other is not c
            path = os.path.join(folder, "%s_%s.png" % (c.key, tag))
            self.stage.render(path, heat=c.heat)
            out.append((c, images.load(path)))
        return out

    def stage_columns(self):
        cols = list(self.columns)
        if self.heat is not None and self.heat.b_column is not None and self.heat.b_column not in cols:
            cols.append(self.heat.b_column)
        return cols

    def header(self, c, largest, two_lines=False):
        """A tile's header: the method; for the heat column also this frame's largest distance (on a line of
        its own in narrow tiles, so that the band's height does not change from frame to frame)."""
        if not c.heat:
            return c.label
        if largest is None:
            return c.label + " distance"
        return "%s:%slargest %s" % (c.label, "\n" if two_lines else " ", length_text(largest, self.subject.scene))

    def two_line_heat(self):
        lab = self.labels
        return lab.width(self.header(self.heat, 88.8), labels_mod.HEADER_SIZE) + 40 > self.tile_w \
            if self.heat is not None else False

    def legend(self):
        if self.heat is None:
            return None
        sc = self.subject.scene
        title = "%s distance" % self.heat.label
        if self.scale.per_frame:
            return layout.Legend(title, "each frame's largest",
                                 "per-frame scale (--heat-per-frame): red is the largest distance of that frame, "
                                 "given in its heat header")
        return layout.Legend(title, "%s and more" % length_text(self.scale.value, sc),
                             "one scale for every frame: red = %s = %.3g%% of the character's height (%s)" % (
                                 length_text(self.scale.value, sc), self.scale.percent,
                                 length_text(self.subject.height, sc)))

    def title_right(self, caption):
        return labels_mod.joined([(caption, labels_mod.TEXT), ("Blender %s, Skinlab %s" % (
            bpy.app.version_string, skinlab_version()), labels_mod.DIM)])

    def remove(self):
        if self.labels is not None:
            self.labels.remove()
            self.labels = None
        if self.stage is not None:
            for c in getattr(self, 'columns', ()):
                for ob in c.objects:
                    try:
                        if output.find_modifier(ob) is not None:
                            api.remove(ob)  # drops its bind from Skinlab's cache
                    except ReferenceError:
                        pass
            self.stage.remove()
            self.stage = None
            for ng in [g for g in bpy.data.node_groups if g not in self.groups_before and g.users == 0]:
                bpy.data.node_groups.remove(ng)  # ours (Skinlab's and the difference's), now unused
            for im in [i for i in bpy.data.images if i not in self.images_before and i.type == 'RENDER_RESULT']:
                bpy.data.images.remove(im)


# -- sizes

def _even(x):
    x = int(round(x))
    return x + x % 2


def review_tile(n_cols, aspect, opt, min_frame_w=1280, max_tile_h=640):
    """(w, h) of one column: frames at least min_frame_w wide for review, small for a preview."""
    if opt.tile:
        return _even(opt.tile[0]), _even(opt.tile[1])
    if opt.preview:
        w = 240
    else:
        w = max(320, math.ceil((min_frame_w - (n_cols - 1) * layout.GAP) / n_cols))
    h = min(max_tile_h if not opt.preview else 320, max(0.56 * w, min(1.45 * w, w / max(aspect, 1e-3))))
    return _even(w), _even(h)


# -- jobs

def _save_meta(path, meta):
    with open(path, 'w', encoding='utf-8') as f:
        json.dump(meta, f, indent=1)


def _frames_loop(comp, out, n, first, last, step, caption_kind, include_last, video_name):
    """Render frames first..last (1-based) of n: step(i) poses the frame and returns its caption."""
    frames_dir = os.path.join(out, 'frames')
    tiles_dir = os.path.join(out, 'tiles')
    os.makedirs(frames_dir, exist_ok=True)
    opt = comp.opt
    k, rows, cols, s = layout.pick_grid(n, len(comp.columns), comp.tile_w, comp.tile_h)
    if n > 12:
        comp.stage.scene.display.render_aa = '5'  # many frames: 5 samples a pixel instead of 8
    picked = set(layout.picks(n, k, include_last))
    fixed = {}
    t0 = time.perf_counter()
    for i in range(first, last + 1):
        ts = time.perf_counter()
        caption = step(i)
        largest, scale = comp.update()
        tiles = comp.render_tiles(tiles_dir, "%04d" % i)
        if (i - 1) not in picked:
            for c, _im in tiles:
                os.remove(os.path.join(tiles_dir, "%s_%04d.png" % (c.key, i)))
        lab = comp.labels
        if not fixed:
            fixed['two'] = comp.two_line_heat()
        cells = [(comp.header(c, largest, fixed['two']), im) for c, im in tiles]
        right = comp.title_right(caption)
        if 'header_h' not in fixed:  # one layout for every frame of the job: a video's frames keep one size
            probe = [(comp.header(c, v, fixed['two']), im) for c, im in tiles if c.heat
                     for v in (8.88, 0.888, 0.0888, 0.00888)]  # the widest a length reads, in m, cm or mm
            fixed['header_h'] = layout.header_height(lab, cells + probe)
            fixed['right_w'] = int(lab.width_of(right, labels_mod.MIN_SIZE)) + 60
        body = layout.block(lab, cells, header_h=fixed['header_h'])
        frame = layout.sheet(lab, [[body]], comp.subject.title_left(), right, comp.legend(), fixed['right_w'])
        regions = frame.regions
        if 'size' not in fixed:
            fixed['size'] = (frame.w + frame.w % 2, frame.h + frame.h % 2)  # H.264 wants even sizes
        if (frame.w, frame.h) != fixed['size']:
            frame = images.pad(frame, fixed['size'][0], fixed['size'][1], layout.BG, 0.0, 0.0)
        path = os.path.join(frames_dir, "frame_%04d.png" % i)
        images.save(frame, path)
        _save_meta(os.path.join(frames_dir, "frame_%04d.json" % i),
                   {'frame': i, 'caption': caption, 'largest': largest, 'scale': scale, 'regions': regions})
        if opt.progress:
            opt.progress(i - first + 1, last - first + 1)
        print("comparison: frame %d/%d (%s) %.2fs -> %s" % (i, n, caption, time.perf_counter() - ts, path))
    written = [os.path.join(frames_dir, "frame_%04d.png" % i) for i in range(1, n + 1)]
    done = all(os.path.isfile(p) for p in written)
    outputs = {'frames': len(written) if done else last - first + 1}
    if done and opt.sheet:
        outputs['contact_sheet'] = contact_sheet(comp, out, n, sorted(picked), rows, cols, s)
    if done and opt.video and n > 1:
        outputs['video'] = images.video(written, os.path.join(out, video_name), opt.fps)
    elif not done:
        print("comparison: the contact sheet and video wait for all %d frames" % n)
    _write_info(comp, out, n, caption_kind, outputs, time.perf_counter() - t0)
    return outputs


def contact_sheet(comp, out, n, picked, rows, cols, s):
    lab = comp.labels
    tw, th = max(1, int(comp.tile_w * s)), max(1, int(comp.tile_h * s))  # rounded down: the sheet fits
    two = comp.heat is not None and lab.width(comp.header(comp.heat, 88.8), labels_mod.HEADER_SIZE) + 40 > tw
    blocks = []
    for i in picked:
        meta = json.load(open(os.path.join(out, 'frames', 'frame_%04d.json' % (i + 1)), encoding='utf-8'))
        tiles = []
        for c in comp.columns:
            im = images.scale(images.load(os.path.join(out, 'tiles', '%s_%04d.png' % (c.key, i + 1))), tw, th)
            tiles.append((comp.header(c, meta['largest'] or 0.0, two), im))
        cap = meta['caption']
        if comp.scale.per_frame and meta.get('scale'):
            cap += "  (red = %s)" % length_text(meta['scale'], comp.subject.scene)
        blocks.append(layout.block(lab, tiles, cap))
    body = [blocks[r * cols:(r + 1) * cols] for r in range(rows)]
    right = comp.title_right("%d of %d frames" % (len(picked), n))
    sheet = layout.sheet(lab, body, comp.subject.title_left(), right, comp.legend())
    _save_meta(os.path.join(out, 'contact_sheet.json'), {'frames': [i + 1 for i in picked], 'grid': [rows, cols],
                                                          'regions': sheet.regions})
    return images.save(sheet, os.path.join(out, 'contact_sheet.png'))


def _write_info(comp, out, n, kind, outputs, seconds):
    frames = []
    for i in range(1, n + 1):
        p = os.path.join(out, 'frames', 'frame_%04d.json' % i)
        if os.path.isfile(p):
            frames.append(json.load(open(p, encoding='utf-8')))
    sub = comp.subject
    info = {
        'source': sub.source, 'objects': [m.name for m in sub.meshes], 'armature': sub.rig.name,
        'clip': sub.clip, 'pose': sub.pose, 'kind': kind,
        'columns': [{'key': c.key, 'label': c.label} for c in comp.columns],
        'heat': None if comp.heat is None else {
            'a': comp.heat.a, 'b': comp.heat.b, 'scale': comp.scale.value, 'percent': comp.scale.percent,
            'height': sub.height, 'per_frame': comp.scale.per_frame},
        'engine': comp.opt.engine, 'tile': [comp.tile_w, comp.tile_h], 'fps': comp.opt.fps,
        'blender': bpy.app.version_string, 'skinlab': skinlab_version(), 'frames': frames,
        'outputs': outputs, 'seconds': round(seconds, 2),
    }
    _save_meta(os.path.join(out, 'info.json'), info)
    with open(os.path.join(out, 'info.txt'), 'w', encoding='utf-8') as f:  # one line for people
        f.write("%s of %s (%s); %s; columns %s; %d frame(s)%s\n" % (
            kind, sub.source, ", ".join(info['objects']), sub.pose or (sub.clip and "clip " + sub.clip) or
            "pose as in the file", ", ".join(c['label'] for c in info['columns']), len(frames),
            "" if comp.heat is None else "; heat red at %s (%.3g%% of the height)" % (
                length_text(comp.scale.value, sub.scene), comp.scale.percent)))


def turntable(subject, opt, out, frames=120, first=1, last=None):
    """A full orbit about the character in `frames` frames (a video of frames/fps seconds)."""
    last = frames if last is None else last
    if not 1 <= first <= last <= frames:
        raise ValueError("frames %d..%d outside the orbit 1..%d" % (first, last, frames))
    comp = Comparison(subject, opt, 64, 64)
    try:
        comp.stage.update()
        center, radius, half_h = cylinder_bounds(comp.world_points(7))
        comp.set_tile(*review_tile(len(opt.methods), radius / half_h, opt))
        comp.camera.frame_cylinder(center, radius, half_h, opt.elevation)
        if opt.engine != 'workbench':
            comp.stage.add_lights(center, max(radius, half_h))

        def step(i):
            az = comp.camera.orbit(i - 1, frames, opt.azimuth)
            return "azimuth %03.0f\u00b0" % az
        return _frames_loop(comp, out, frames, first, last, step, 'orbit', False, 'turntable.mp4')
    finally:
        comp.remove()


def sequence(subject, opt, out, frames, pose, kind, first=1, last=None, video_name=None):
    """A fixed camera while pose(i, scene) changes the character for frame i (1..frames) in the comparison's
    scene and returns the caption: a sweep of one joint, or an animation clip. The camera frames what the first,
    middle and last poses cover."""
    last = frames if last is None else last
    if not 1 <= first <= last <= frames:
        raise ValueError("frames %d..%d outside 1..%d" % (first, last, frames))
    comp = Comparison(subject, opt, 64, 64)
    try:
        pts = []
        for i in sorted({1, (frames + 1) // 2, frames}):
            pose(i, comp.stage.scene)
            comp.stage.update()
            pts += comp.world_points(7)
        center, radius, half_h = cylinder_bounds(pts)
        comp.set_tile(*review_tile(len(opt.methods), radius / half_h, opt))
        comp.camera.frame_cylinder(center, radius, half_h, opt.elevation)
        comp.camera.orbit(0, 1, opt.azimuth)
        if opt.engine != 'workbench':
            comp.stage.add_lights(center, max(radius, half_h))
        return _frames_loop(comp, out, frames, first, last, lambda i: pose(i, comp.stage.scene), kind, True,
                            video_name or kind + '.mp4')
    finally:
        comp.remove()


def clip(subject, opt, out, scene_frames, first=1, last=None):
    """The character's animation played side by side: video frame i shows scene frame scene_frames[i - 1]."""
    frames = list(scene_frames)

    def pose(i, scene):
        scene.frame_current = frames[i - 1]
        return "frame %d of %d..%d" % (frames[i - 1], frames[0], frames[-1])
    return sequence(subject, opt, out, len(frames), pose, 'clip', first, last, 'clip.mp4')


def closeup(subject, opt, out, bone, view='auto'):
    """One sheet of the joint at bone's head: the methods close up, where it is on the character, and the
    cross-section through it. view: 'bend' (into the inner crease), 'twist' (along the limb) or 'auto'."""
    rig = subject.rig
    if bone not in rig.data.bones:
        raise ValueError("no bone %r to close up on (bones: %s)" % (bone, ", ".join(b.name for b in rig.data.bones)))
    n = len(opt.methods)
    if opt.tile:
        tw, th = _even(opt.tile[0]), _even(opt.tile[1])
    elif opt.preview:
        tw = th = 240
    else:
        tw = min(640, (layout.REVIEW_W - (n - 1) * layout.GAP) // n)
        tw -= tw % 2
        th = min(tw, 470)
        th -= th % 2
    comp = Comparison(subject, opt, tw, th)
    t0 = time.perf_counter()
    try:
        largest, scale = comp.update()
        dg = comp.stage.scene.view_layers[0].depsgraph
        fr = joint.Frame(rig, bone, dg)
        if view == 'auto':
            view = 'bend' if math.degrees(fr.bend) > 20.0 else 'twist'
        reach = 0.7 * fr.length  # the joint with enough of both limbs to tell what it is
        pts = limb_points(comp, rig, bone, dg, fr.head, reach)
        center, radius = bounds(pts) if pts else (fr.head, reach)
        cam = comp.camera
        cam.frame_sphere(center, radius)
        direction = clear_view(comp, cam, center, radius, fr.bend_view() if view == 'bend' else fr.twist_view(),
                               fr)
        if opt.engine != 'workbench':
            comp.stage.add_lights(center, radius)
        tiles_dir = os.path.join(out, 'tiles')
        tiles = comp.render_tiles(tiles_dir, "0001")
        lab = comp.labels
        row1 = layout.block(lab, [(comp.header(c, largest, comp.two_line_heat()), im) for c, im in tiles])
        # Row 2: where on the character, and the cross-section, filling the width of row 1.
        caption = "%s view, joint %s" % (view, bone)
        if opt.preview or opt.tile:
            h2 = max(th, 240)
        else:  # the rest of a 1920x1080 sheet, below the title strip, row 1 and above the legend
            title = layout.title_strip(lab, row1.w, subject.title_left(), comp.title_right(caption))
            leg = comp.legend()
            used = title.h + row1.h + (lab.legend(row1.w, leg.title, leg.scale_text, leg.detail, layout.LEGEND_H).h
                                       if leg else 0)
            h2 = min(420, layout.REVIEW_H - used - layout.HEADER_H - 3 * layout.GAP)
            h2 -= h2 % 2
        w_where = _even(min(0.8 * h2, row1.w * 0.3))
        w_sec = row1.w - w_where - layout.GAP
        where = where_inset(comp, fr, center, radius, direction, w_where, h2, os.path.join(tiles_dir, "where.png"))
        sec = section_figure(comp, bone, dg, w_sec, h2, view == 'bend')
        row2 = layout.block(lab, [("where: the ringed joint (bone %s)" % bone, where),
                                  ("cross-section through the joint", sec)])
        sheet = layout.sheet(lab, [[row1], [row2]], subject.title_left(), comp.title_right(caption), comp.legend())
        frames_dir = os.path.join(out, 'frames')
        os.makedirs(frames_dir, exist_ok=True)
        path = images.save(sheet, os.path.join(frames_dir, 'frame_0001.png'))
        _save_meta(os.path.join(frames_dir, 'frame_0001.json'),
                   {'frame': 1, 'caption': caption, 'largest': largest, 'scale': scale, 'regions': sheet.regions})
        images.save(sheet, os.path.join(out, 'contact_sheet.png'))
        _save_meta(os.path.join(out, 'contact_sheet.json'), {'frames': [1], 'grid': [2, 1], 'regions': sheet.regions})
        _write_info(comp, out, 1, 'closeup', {'frames': 1, 'contact_sheet': os.path.join(out, 'contact_sheet.png')},
                    time.perf_counter() - t0)
        print("comparison: close-up -> %s" % path)
        return {'sheet': path}
    finally:
        comp.remove()


def limb_points(comp, rig, bone, dg, head, reach):
    """World positions, within reach of the joint, of the vertices that the bone and its parent deform (most of
    their weight): the limb, not the torso or the head that may lie as near."""
    b = rig.data.bones[bone]
    names = {bone} | ({b.parent.name} if b.parent else set()) | {c.name for c in b.children}
    col = comp.columns[0]
    out = []
    for i, ob in enumerate(col.objects):
        idx = {g.index for g in ob.vertex_groups if g.name in names}
        if not idx:
            continue
        co = col.positions(i, dg)
        m = ob.matrix_world
        for v in ob.data.vertices:
            total = ours = 0.0
            for g in v.groups:
                total += g.weight
                if g.group in idx:
                    ours += g.weight
            if total > 0.0 and ours >= 0.75 * total:
                p = m @ Vector(co[3 * v.index:3 * v.index + 3])
                if (p - head).length < reach:
                    out.append(tuple(p))
    return out


def clear_view(comp, cam, center, radius, preferred, fr):
    """The camera direction nearest the preferred one from which nothing else stands in front of the joint
    (rays from the camera to the close-up's middle and around it must first hit something near it)."""
    dg = comp.stage.scene.view_layers[0].depsgraph
    up = Vector((0.0, 0.0, 1.0))
    side = preferred.cross(up)
    side = side.normalized() if side.length > 1e-6 else Vector((1.0, 0.0, 0.0))
    tries = [preferred]
    for a in (25.0, -25.0, 50.0, -50.0, 80.0, -80.0):
        from mathutils import Quaternion
        tries.append(Quaternion(up, math.radians(a)) @ preferred)
        tries.append((Quaternion(side, math.radians(a)) @ preferred).normalized())
    best, best_clear = preferred, -1
    for d in tries:
        cam.look_from(d, up=up)
        origin = cam.ob.location.copy()
        clear = 0
        for off in ((0, 0), (0.5, 0), (-0.5, 0), (0, 0.5), (0, -0.5)):
            target = Vector(center) + side * (off[0] * radius) + up * (off[1] * radius)
            ray = target - origin
            hit, loc, _n, _i, _o, _m = comp.stage.scene.ray_cast(dg, origin, ray.normalized(), distance=ray.length)
            if not hit or (loc - Vector(center)).length < 1.2 * radius:
                clear += 1
        if clear == 5:
            return d
        if clear > best_clear:
            best, best_clear = d, clear
    cam.look_from(best, up=up)
    return best


def where_inset(comp, fr, center, radius, direction, w, h, path):
    """The whole character from the close-up's side, the close-up's region ringed."""
    st = comp.stage
    cam = comp.camera
    saved = (cam.ob.location.copy(), cam.ob.rotation_quaternion.copy(), st.scene.render.resolution_x,
             st.scene.render.resolution_y, cam.center, cam.distance)
    first = comp.columns[0]
    dg = st.scene.view_layers[0].depsgraph
    pts = []
    for i, ob in enumerate(first.objects):
        co = first.positions(i, dg)
        pts += [tuple(ob.matrix_world @ Vector(co[k:k + 3])) for k in range(0, len(co), 21)]
    ring = None
    try:
        st.resolution(w, h)
        c_all, r_all = bounds(pts + [tuple(center)])
        cam.frame_sphere(c_all, r_all, 1.08)
        cam.look_from(direction, up=Vector((0.0, 0.0, 1.0)))
        cu = bpy.data.curves.new("Skinlab where", 'CURVE')
        cu.dimensions = '3D'
        cu.bevel_depth = 0.015 * r_all
        radius = max(radius, 0.08 * r_all)  # visible even when the close-up is a small part of the character
        sp = cu.splines.new('POLY')
        sp.points.add(47)
        co = []
        for k in range(48):
            a = 2.0 * math.pi * k / 48
            co += (radius * math.cos(a), radius * math.sin(a), 0.0, 1.0)
        sp.points.foreach_set('co', co)
        sp.use_cyclic_u = True
        ring = st.new_object("Skinlab where", cu)
        # Just in front of the character towards the camera, so that the limb does not hide it.
        ring.location = Vector(center) + Vector(direction).normalized() * (radius + 0.1 * r_all)
        ring.rotation_mode = 'QUATERNION'
        ring.rotation_quaternion = cam.ob.rotation_quaternion
        ring.color = (1.0, 0.75, 0.0, 1.0)
        ring.data.materials.append(st.flat("Skinlab where", (1.0, 0.75, 0.0, 1.0)))
        for c in comp.stage_columns():
            c.collection.hide_render = c is not first
        st.render(path)
        return images.load(path)
    finally:
        if ring is not None:
            ring.hide_render = True
        cam.ob.location, cam.ob.rotation_quaternion = saved[0], saved[1]
        st.scene.render.resolution_x, st.scene.render.resolution_y = saved[2], saved[3]
        cam.center, cam.distance = saved[4], saved[5]


def section_figure(comp, bone, dg, w, h, bend):
    """Rest, LBS, DQS and CoR cut by the plane through the joint, drawn over each other."""
    rig = comp.subject.rig
    posed, rest, parent_motion = section.planes(rig, bone, dg)
    fr = joint.Frame(rig, bone, dg)
    reach = 0.5 * fr.length
    src = next((c for c in comp.columns if c.backend == 'skinlab'), None)
    outlines = []
    for name in ('rest', 'LBS', 'DQS', 'COR'):
        lines = []
        for i, ob in enumerate(comp.columns[0].objects if src is None else src.objects):
            mw = ob.matrix_world
            if name == 'rest':
                co = array('f', bytes(12 * len(ob.data.vertices)))
                ob.data.vertices.foreach_get('co', co)
                m = parent_motion @ mw
                plane = rest
            elif src is not None:
                co = api.deform(ob, depsgraph=dg, method=name)
                m = mw
                plane = posed
            else:
                continue
            world = array('f')
            for k in range(0, len(co), 3):
                world.extend(m @ Vector((co[k], co[k + 1], co[k + 2])))
            tris = section.triangles(ob.data)
            segs = section.cut(world, tris, plane.point, plane.normal, plane.eu, plane.ev, reach)
            lines += section.chains(segs, 1e-5 * max(fr.length, 1e-6))
        if lines:
            outlines.append((name, lines))
    scene = comp.subject.scene
    return section.figure(outlines, w, h, bend, unit=lambda v: length_text(v, scene))
