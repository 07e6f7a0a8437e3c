# SPDX-License-Identifier: GPL-3.0-or-later
"""Text as images: label bands and the colour-bar legend, drawn by Blender itself.

A hidden scene holds an orthographic camera (one Blender unit = one pixel) and text objects; Workbench renders a
band with anti-aliasing, flat light and the band's colour as background. So labels are crisp at any size, need no
font file or GPU drawing API, and work the same headless and in the UI. Renders are cached by their content.
"""
import os
import tempfile
from array import array

import bpy

from . import colormap, compat, images

# Sizes in pixels. A font size of 18 px draws capitals about 13 px high: no label is smaller than 12 px.
MIN_SIZE = 18
TITLE_SIZE = 22
HEADER_SIZE = 20
BAND_BG = (0.11, 0.115, 0.125, 1.0)       # display values of the bands and the sheet background
TITLE_BG = (0.05, 0.055, 0.06, 1.0)
PANEL_BG = (0.17, 0.175, 0.185, 1.0)      # a figure's own background (the cross-section)
TEXT = (0.93, 0.93, 0.93)
DIM = (0.66, 0.68, 0.70)


def _linear(c):
    # Display value to the linear value that the Standard view transform shows as it.
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def joined(runs, sep="\u00b7"):
    """Runs with a dim separator between them."""
    out = []
    for k, r in enumerate(runs):
        if k:
            out.append((sep, DIM))
        out.append(r)
    return out


class Labels:
    """Renders text bands. One instance a job; remove() deletes its scene and temporary files."""

    def __init__(self):
        self.scene = sc = bpy.data.scenes.new("Skinlab labels")
        r = sc.render
        r.engine = 'BLENDER_WORKBENCH'
        r.resolution_percentage = 100
        r.film_transparent = False
        compat.set_still_png(sc)
        compat.standard_view(sc)
        sh = sc.display.shading
        sh.light = 'FLAT'
        sh.color_type = 'OBJECT'
        if hasattr(sh, 'background_type'):
            sh.background_type = 'WORLD'
        sc.display.render_aa = '16'
        sc.world = bpy.data.worlds.new("Skinlab labels")
        cam_data = bpy.data.cameras.new("Skinlab labels")
        cam_data.type = 'ORTHO'
        cam_data.sensor_fit = 'HORIZONTAL'  # ortho_scale spans the width
        self.camera = bpy.data.objects.new("Skinlab labels camera", cam_data)
        sc.collection.objects.link(self.camera)
        sc.camera = self.camera
        self.texts = []
        self.cache = {}
        self.widths = {}
        self.tmp = tempfile.mkdtemp(prefix="skinlab_labels_")
        self.count = 0

    def _text(self, k):
        while len(self.texts) <= k:
            cu = bpy.data.curves.new("Skinlab label", 'FONT')
            cu.align_x, cu.align_y = 'LEFT', 'CENTER'
            ob = bpy.data.objects.new("Skinlab label", cu)
            self.scene.collection.objects.link(ob)
            self.texts.append(ob)
        return self.texts[k]

    def width(self, text, size):
        """The width in pixels of text drawn at size."""
        key = (text, size)
        if key not in self.widths:
            self.widths[key] = self._measure(text, size)
        return self.widths[key]

    def width_of(self, runs, size):
        """The width of runs [(text, rgb)] drawn in one line at size, with band()'s gaps."""
        return sum(self.width(t, size) for t, _c in runs) + 0.45 * size * (len(runs) - 1)

    def _measure(self, text, size):
        ob = self._text(0)
        ob.data.body, ob.data.size = text, size
        ob.hide_render = False
        self.scene.view_layers[0].update()
        ev = ob.evaluated_get(self.scene.view_layers[0].depsgraph)
        xs = [v[0] for v in ev.bound_box]
        return (max(xs) - min(xs)) if text.strip() else 0.0

    def lines(self, runs, w, size=HEADER_SIZE, pad=10):
        """(size, lines) to draw runs in width w: one line, shrunk towards MIN_SIZE if need be; else wrapped at
        spaces at MIN_SIZE. Each line is a list of (text, rgb, width)."""
        runs = [(runs, TEXT)] if isinstance(runs, str) else list(runs)
        if any('\n' in t for t, _c in runs):  # forced line breaks: each part wrapped on its own, one size
            parts, cur = [], []
            for t, c in runs:
                for k, piece in enumerate(t.split('\n')):
                    if k:
                        parts.append(cur)
                        cur = []
                    if piece:
                        cur.append((piece, c))
            parts.append(cur)
            parts = [p for p in parts if p]
            size = min(self.lines(p, w, size, pad)[0] for p in parts)
            return size, [ln for p in parts for ln in self.lines(p, w, size, pad)[1]]
        room = 0.97 * (w - 2 * pad)  # measured ink is a little narrower than the drawn text
        total = self.width_of(runs, size)
        if total <= room:
            return size, [[(t, c, self.width(t, size)) for t, c in runs]]
        if total * MIN_SIZE / size <= room:
            f = room / total
            return size * f, [[(t, c, self.width(t, size) * f) for t, c in runs]]
        size = MIN_SIZE
        gap = 0.45 * size
        space = self.width("a a", size) - self.width("aa", size)
        words = [(word, rgb, j == 0) for text, rgb in runs for j, word in enumerate(text.split(' '))]
        out, line, used = [], [], 0.0
        for word, rgb, first in words:
            ww = self.width(word, size)
            lead = 0.0 if not line else (gap if first else space)
            if line and used + lead + ww > room:
                out.append(line)
                line, used, lead = [], 0.0, 0.0
            if line and not first:
                t, c, x = line[-1]  # the run goes on: one text object
                line[-1] = (t + ' ' + word, c, x + lead + ww)
            else:
                line.append((word, rgb, ww))
            used += lead + ww
        if line:
            out.append(line)
        return size, out

    def line_height(self, size):
        return round(1.3 * size)

    def band(self, runs, w, h, size=HEADER_SIZE, bg=BAND_BG, align='LEFT', pad=10):
        """A w x h image (h grows when the text needs more lines) of runs [(text, display rgb), ...], vertically
        centred: one line, shrunk (never below MIN_SIZE) to fit the width, else wrapped at spaces.
        align 'LEFT', 'CENTER' or 'RIGHT'."""
        if isinstance(runs, str):
            runs = [(runs, TEXT)]
        key = (tuple(runs), w, h, size, tuple(bg), align, pad)
        if key in self.cache:
            return self.cache[key]
        size, lines = self.lines(runs, w, size, pad)
        lh = self.line_height(size)
        if len(lines) > 1:  # one line is centred in the band's own height
            h = max(h, len(lines) * lh + 8)
        gap = 0.45 * size
        k = 0
        for n, line in enumerate(lines):
            total = sum(x for _t, _c, x in line) + gap * (len(line) - 1)
            x = {'LEFT': pad, 'CENTER': 0.5 * (w - total), 'RIGHT': w - pad - total}[align]
            y = 0.5 * h + (0.5 * (len(lines) - 1) - n) * lh
            for text, rgb, tw in line:
                ob = self._text(k)
                ob.data.body, ob.data.size = text, size
                ob.location = (x, y, 0.0)
                ob.color = tuple(_linear(c) for c in rgb) + (1.0,)
                ob.hide_render = False
                x += tw + gap
                k += 1
        for ob in self.texts[k:]:
            ob.hide_render = True
        im = self._render(w, h, bg)
        self.cache[key] = im
        return im

    def _render(self, w, h, bg):
        sc = self.scene
        sc.render.resolution_x, sc.render.resolution_y = w, h
        sc.world.color = tuple(_linear(c) for c in bg[:3])
        self.camera.data.ortho_scale = w
        self.camera.location = (0.5 * w, 0.5 * h, 10.0)
        self.camera.rotation_euler = (0.0, 0.0, 0.0)
        self.count += 1
        path = os.path.join(self.tmp, "label_%d.png" % self.count)
        sc.render.filepath = path
        compat.render_still(sc)
        im = images.load(path)
        os.remove(path)
        return im

    def legend(self, w, title, scale_text, detail, h=60):
        """The colour-bar strip, w wide: 'title 0 [bar] scale_text  detail'; the detail goes on a line of its own
        below when it does not fit beside the bar."""
        key = ('legend', w, title, scale_text, detail, h)
        if key not in self.cache:
            self.cache[key] = self._legend(w, title, scale_text, detail, h)
        return self.cache[key]

    def _legend(self, w, title, scale_text, detail, h):
        bar_h = max(12, h // 4)
        left = self.band(title, int(self.width(title, HEADER_SIZE)) + 24, h, HEADER_SIZE)
        zero = self.band("0", int(self.width("0", MIN_SIZE)) + 16, h, MIN_SIZE, align='CENTER', pad=2)
        end = self.band(scale_text, int(self.width(scale_text, MIN_SIZE)) + 24, h, MIN_SIZE, pad=8)
        fixed = zero.w + end.w
        bar_w = max(160, min(520, w // 3))
        if left.w + fixed + bar_w > w:  # narrow: the title above the bar
            bar_w = max(60, min(520, w - fixed))
            left = self.band(title, w, 34, HEADER_SIZE)
        bar = images.pad(images.Image(bar_w, bar_h, array('f', colormap.legend_row(bar_w)) * bar_h), bar_w, h,
                         BAND_BG)
        parts = [zero, bar, end]
        used = sum(p.w for p in parts)
        lines = []
        if left.w < w:
            parts.insert(0, left)
            used += left.w
        else:
            lines.append(left)
        need = self.width(detail, MIN_SIZE) + 24
        if used + need <= w:
            parts.append(self.band([(detail, DIM)], w - used, h, MIN_SIZE))
            lines.append(images.hstack(parts, 0, BAND_BG))
        else:
            lines.append(images.pad(images.hstack(parts, 0, BAND_BG), max(w, used), h, BAND_BG, 0.0))
            lines.append(self.band([(detail, DIM)], lines[-1].w, 30, MIN_SIZE))
        return images.vstack(lines, 0, BAND_BG)

    def remove(self):
        for ob in self.texts:
            cu = ob.data
            bpy.data.objects.remove(ob)
            bpy.data.curves.remove(cu)
        self.texts = []
        cam = self.camera.data
        bpy.data.objects.remove(self.camera)
        bpy.data.cameras.remove(cam)
        world = self.scene.world
        bpy.data.scenes.remove(self.scene)
        if world is not None and world.users == 0:
            bpy.data.worlds.remove(world)
        try:
            os.rmdir(self.tmp)
        except OSError:
            pass
