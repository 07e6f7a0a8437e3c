# SPDX-License-Identifier: GPL-3.0-or-later
"""Pixel buffers: load, save, stack, pad, paste and scale images with Blender's own image code.

An Image is (w, h, px): px an array('f') of RGBA display values (sRGB-encoded, as a PNG holds them), bottom row
first as Blender stores them. Every operation copies whole rows by slices or whole buffers (no loop over pixels
in Python); scaling is Blender's Image.scale, a box filter when it shrinks (averages every source pixel).
"""
import os
from array import array

import bpy

from . import compat


class Image:
    """w x h RGBA; regions: what a sheet says it put where, {name: (top row, bottom row)} (layout.sheet)."""
    __slots__ = ("w", "h", "px", "regions")

    def __init__(self, w, h, px):
        if len(px) != 4 * w * h:
            raise ValueError("%d floats for a %dx%d image" % (len(px), w, h))
        self.w, self.h, self.px = w, h, px
        self.regions = None

    def row(self, y_top):
        """The floats of row y_top (0 = the top row)."""
        k = 4 * self.w * (self.h - 1 - y_top)
        return self.px[k:k + 4 * self.w]


def solid(w, h, rgba):
    return Image(w, h, array('f', rgba) * (w * h))


def _bpy_image(w, h, px, name="skinlab_tmp"):
    img = bpy.data.images.new(name, w, h, alpha=True)
    img.pixels.foreach_set(px)
    return img


def load(path):
    img = bpy.data.images.load(path, check_existing=False)
    try:
        w, h = img.size
        px = array('f', bytes(16 * w * h))
        img.pixels.foreach_get(px)  # always RGBA, whatever the file's channels
    finally:
        bpy.data.images.remove(img)
    return Image(w, h, px)


def save(im, path):
    """Write an 8-bit PNG (the values of an sRGB render survive the round trip)."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    img = _bpy_image(im.w, im.h, im.px, "skinlab_out")
    try:
        img.filepath_raw = path
        img.file_format = 'PNG'
        img.save()
    finally:
        bpy.data.images.remove(img)
    return path


def scale(im, w, h):
    """im resized to w x h by Blender (a box filter when shrinking: no pixel is skipped)."""
    if (w, h) == (im.w, im.h):
        return im
    img = _bpy_image(im.w, im.h, im.px)
    try:
        img.scale(w, h)
        px = array('f', bytes(16 * w * h))
        img.pixels.foreach_get(px)
    finally:
        bpy.data.images.remove(img)
    return Image(w, h, px)


def fit(im, max_w, max_h):
    """im shrunk (never grown) to fit max_w x max_h, keeping its aspect."""
    f = min(1.0, max_w / im.w, max_h / im.h)
    return scale(im, max(1, round(im.w * f)), max(1, round(im.h * f)))


def paste(dst, src, x, y_top):
    """Copy src into dst with src's top-left corner at (x, y_top) of dst (clipped to dst)."""
    x0, x1 = max(0, x), min(dst.w, x + src.w)
    if x1 <= x0:
        return dst
    for sy in range(src.h):
        dy = y_top + sy
        if not 0 <= dy < dst.h:
            continue
        d = 4 * (dst.w * (dst.h - 1 - dy) + x0)
        s = 4 * (src.w * (src.h - 1 - sy) + (x0 - x))
        dst.px[d:d + 4 * (x1 - x0)] = src.px[s:s + 4 * (x1 - x0)]
    return dst


def pad(im, w, h, bg, align_x=0.5, align_y=0.5):
    """im centred (or aligned by the fractions) on a w x h canvas of colour bg."""
    if (w, h) == (im.w, im.h):
        return im
    out = solid(w, h, bg)
    return paste(out, im, round((w - im.w) * align_x), round((h - im.h) * align_y))


def hstack(images, gap=0, bg=(0.0, 0.0, 0.0, 1.0)):
    """Side by side, top-aligned; shorter ones are padded with bg at the bottom."""
    h = max(i.h for i in images)
    w = sum(i.w for i in images) + gap * (len(images) - 1)
    out = solid(w, h, bg)
    x = 0
    for im in images:
        paste(out, im, x, 0)
        x += im.w + gap
    return out


def vstack(images, gap=0, bg=(0.0, 0.0, 0.0, 1.0)):
    """The first on top; narrower ones are centred on bg."""
    w = max(i.w for i in images)
    parts = []
    gap_rows = array('f', bg) * (w * gap) if gap else None
    for k, im in enumerate(images):
        if k and gap_rows is not None:
            parts.append(gap_rows)
        parts.append(pad(im, w, im.h, bg).px)
    px = array('f')
    for p in reversed(parts):  # the buffer starts with the bottom row
        px.extend(p)
    return Image(w, len(px) // (4 * w), px)


def video(frame_paths, out_path, fps=24):
    """Encode PNG frames (same size, one folder, in order) as H.264 with Blender's own FFmpeg output."""
    first = load(frame_paths[0])
    scene = bpy.data.scenes.new("Skinlab video")
    try:
        r = scene.render
        r.resolution_x, r.resolution_y, r.resolution_percentage = first.w + first.w % 2, first.h + first.h % 2, 100
        r.fps, r.fps_base = fps, 1.0
        compat.standard_view(scene)
        se = scene.sequence_editor_create()
        folder = os.path.dirname(frame_paths[0])
        strip = compat.strips(se).new_image("frames", frame_paths[0], 1, 1)
        for p in frame_paths[1:]:
            if os.path.dirname(p) != folder:
                raise ValueError("video frames must share one folder")
            strip.elements.append(os.path.basename(p))
        strip.frame_final_duration = len(frame_paths)
        scene.frame_start, scene.frame_end = 1, len(frame_paths)
        compat.set_video(scene, 'MKV' if out_path.endswith('.mkv') else 'MPEG4', 'H264')
        r.use_file_extension = False
        r.filepath = out_path
        r.use_sequencer = True
        with bpy.context.temp_override(scene=scene):  # its own frame range, not the user's scene's
            bpy.ops.render.render(animation=True, scene=scene.name)
    finally:
        bpy.data.scenes.remove(scene)
    return out_path
