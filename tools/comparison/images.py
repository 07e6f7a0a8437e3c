"""PNG tiles to side-by-side frames, contact sheets and the video, with Blender's own image and FFmpeg code.

Pixel buffers are array('f') in Blender's order: RGBA, bottom row first.
"""
import os
from array import array

import bpy

from . import compat


def load(path):
    """(width, height, RGBA floats) of a PNG file."""
    img = bpy.data.images.load(path, check_existing=False)
    try:
        w, h = img.size
        buf = array('f', bytes(4 * 4 * w * h))
        img.pixels.foreach_get(buf)
    finally:
        bpy.data.images.remove(img)
    return w, h, buf


def save(path, w, h, buf):
    """Write RGBA floats as an 8-bit PNG (the bytes of an sRGB render survive the round trip)."""
    img = bpy.data.images.new('skinlab_out', w, h, alpha=True)
    try:
        img.pixels.foreach_set(buf)
        img.filepath_raw = path
        img.file_format = 'PNG'
        img.save()
    finally:
        bpy.data.images.remove(img)
    return path


def hstack(tiles, gap=2, gap_value=0.0):
    """Tiles (w, h, buf) of equal height side by side, `gap` dark columns between them."""
    h = tiles[0][1]
    if any(t[1] != h for t in tiles):
        raise ValueError('tiles differ in height')
    w = sum(t[0] for t in tiles) + gap * (len(tiles) - 1)
    out = array('f', [gap_value, gap_value, gap_value, 1.0]) * (w * h)
    for y in range(h):
        x0 = 0
        for tw, _th, tb in tiles:
            d = 4 * (y * w + x0)
            out[d:d + 4 * tw] = tb[4 * y * tw:4 * (y + 1) * tw]
            x0 += tw + gap
    return w, h, out


def downscale(w, h, buf, factor):
    """Keep every `factor`-th pixel in each direction (cheap, enough for a contact sheet thumbnail)."""
    if factor <= 1:
        return w, h, buf
    nw, nh = w // factor, h // factor
    out = array('f')
    for y in range(nh):
        row = buf[4 * (y * factor) * w:4 * (y * factor + 1) * w]
        for x in range(nw):
            out.extend(row[4 * x * factor:4 * x * factor + 4])
    return nw, nh, out


def grid(images, cols, gap=4):
    """Equal-sized images (w, h, buf) in a grid, first image top left; missing cells are dark."""
    w, h = images[0][0], images[0][1]
    rows = (len(images) + cols - 1) // cols
    gw, gh = cols * w + (cols - 1) * gap, rows * h + (rows - 1) * gap
    out = array('f', [0.0, 0.0, 0.0, 1.0]) * (gw * gh)
    for k, (_iw, _ih, b) in enumerate(images):
        cx, cy = k % cols, rows - 1 - k // cols  # bottom row first in the buffer
        for y in range(h):
            d = 4 * ((cy * (h + gap) + y) * gw + cx * (w + gap))
            out[d:d + 4 * w] = b[4 * y * w:4 * (y + 1) * w]
    return gw, gh, out


def contact_sheet(paths, out_path, cols=4, max_width=1280):
    """One PNG of the frames in `paths`, shrunk by a whole factor so that the sheet is at most max_width wide."""
    first = load(paths[0])
    factor = 1
    while cols * first[0] // factor > max_width:
        factor += 1
    thumbs = [downscale(*(first if i == 0 else load(p)), factor) for i, p in enumerate(paths)]
    return save(out_path, *grid(thumbs, cols))


def video(frame_paths, out_path, fps=12):
    """Encode PNG frames (same size, in order) into out_path (.mp4: H.264; .mkv also H.264) via the sequencer."""
    w, h, _ = load(frame_paths[0])
    scene = bpy.data.scenes.new('Skinlab video')
    try:
        r = scene.render
        r.resolution_x, r.resolution_y, r.resolution_percentage = w + (w % 2), h + (h % 2), 100
        r.fps, r.fps_base = fps, 1.0
        compat.standard_view(scene)
        se = scene.sequence_editor_create()
        d = os.path.dirname(frame_paths[0])
        strip = compat.strips(se).new_image('frames', frame_paths[0], 1, 1)
        for p in frame_paths[1:]:
            if os.path.dirname(p) != d:
                raise ValueError('video frames must share one folder')
            strip.elements.append(os.path.basename(p))
        strip.frame_final_duration = len(frame_paths)
        scene.frame_start, scene.frame_end = 1, len(frame_paths)
        container = 'MKV' if out_path.endswith('.mkv') else 'MPEG4'
        compat.set_video(scene, container, 'H264')
        r.use_file_extension = False
        r.filepath = out_path
        r.use_sequencer = True
        bpy.ops.render.render(animation=True, scene=scene.name)
    finally:
        bpy.data.scenes.remove(scene)
    return out_path
