# SPDX-License-Identifier: GPL-3.0-or-later
"""Sheets: rendered tiles under header bands, a title strip on top, the colour-bar legend at the bottom.

Every label sits in a band of its own outside the renders, drawn at its final size after any scaling, so no
label covers the mesh and none is smaller than labels.MIN_SIZE. A sheet is filled edge to edge: grids are chosen
so that every cell holds a tile.
"""
import math

from . import images, labels

GAP = 4               # pixels between tiles and between blocks
HEADER_H = 34         # a tile's header band (the method)
CAPTION_H = 30        # a block's caption band (the angle or frame)
TITLE_H = 40
LEGEND_H = 60
REVIEW_W, REVIEW_H = 1920, 1080   # a sheet fits a full-HD review screen
BG = labels.BAND_BG


class Legend:
    """What the colour bar says: the distance between which methods, the scale (red) in scene units, and what
    that is as a share of the character's height."""

    def __init__(self, title, scale_text, detail):
        self.title, self.scale_text, self.detail = title, scale_text, detail


def cell(lab, header, image, size=labels.HEADER_SIZE, band_h=HEADER_H):
    """A tile under its header band (header: a string or runs)."""
    return images.vstack([lab.band(header, image.w, band_h, size, align='CENTER'), image], 0, BG)


def header_height(lab, tiles, size=labels.HEADER_SIZE):
    """One height for every header band of a row: enough for the header that needs the most room (band() makes
    a band of several lines this high)."""
    h = HEADER_H
    for hdr, im in tiles:
        sz, lines = lab.lines(hdr, im.w, size)
        if len(lines) > 1:
            h = max(h, len(lines) * lab.line_height(sz) + 8)
    return h


def block(lab, tiles, caption=None, header_h=None):
    """Tiles [(header, Image)] side by side, with an optional caption band above them all."""
    hh = max(header_h or 0, header_height(lab, tiles))  # every band of the row one height
    row = images.hstack([cell(lab, hdr, im, band_h=hh) for hdr, im in tiles], GAP, BG)
    if caption is None:
        return row
    return images.vstack([lab.band(caption, row.w, CAPTION_H, labels.MIN_SIZE), row], 0, BG)


def title_strip(lab, w, left, right, right_w=None):
    """The title: left runs (file, object, clip or pose) left-aligned and right runs (angle, versions)
    right-aligned on one line, or each on lines of its own when they do not fit side by side. right_w: the width
    kept for the right runs (the frames of one video keep one layout while the angle changes)."""
    lw = lab.width_of(left, labels.TITLE_SIZE) / 0.97 + 24
    rw = right_w or lab.width_of(right, labels.MIN_SIZE) / 0.97 + 24  # band()'s room: pads and slack
    if lw + rw <= w:
        a = lab.band(left, w - int(rw), TITLE_H, labels.TITLE_SIZE, labels.TITLE_BG)
        b = lab.band(right, int(rw), TITLE_H, labels.MIN_SIZE, labels.TITLE_BG, align='RIGHT')
        return images.hstack([a, b], 0, labels.TITLE_BG)
    a = lab.band(left, w, TITLE_H, labels.TITLE_SIZE, labels.TITLE_BG)
    b = lab.band(right, w, TITLE_H - 8, labels.MIN_SIZE, labels.TITLE_BG, align='RIGHT')
    return images.vstack([a, b], 0, labels.TITLE_BG)


def sheet(lab, body_rows, title_left, title_right, legend=None, right_w=None):
    """Rows of blocks (Images) stacked, with the title strip above and the legend below, all one width."""
    rows = [images.hstack(r, GAP, BG) if len(r) > 1 else r[0] for r in body_rows]
    w = max(r.w for r in rows)
    title = title_strip(lab, w, title_left, title_right, right_w)
    parts = [title] + rows
    if legend is not None:
        parts.append(lab.legend(w, legend.title, legend.scale_text, legend.detail, LEGEND_H))
    out = images.vstack(parts, GAP, BG)
    body_top = title.h + GAP
    body_bottom = body_top + sum(r.h for r in rows) + GAP * (len(rows) - 1)
    tops = []
    y = body_top
    for r in rows:
        tops.append((y, y + r.h))
        y += r.h + GAP
    out.regions = {'title': (0, title.h), 'body': (body_top, body_bottom), 'rows': tops}
    if legend is not None:
        out.regions['legend'] = (body_bottom + GAP, out.h)
    return out


def sheet_height(n_rows, tile_h, captions=True, legend=True):
    """The height sheet() makes for n_rows rows of tiles tile_h high."""
    row = HEADER_H + tile_h + (CAPTION_H if captions else 0)
    return TITLE_H + n_rows * row + n_rows * GAP + ((LEGEND_H + GAP) if legend else 0)


def pick_grid(n_frames, n_tiles, tile_w, tile_h, max_w=REVIEW_W, max_h=REVIEW_H, counts=(12, 8, 6, 4, 3, 2, 1),
              min_tile_h=150, legend=True):
    """How a contact sheet shows frames: (frames, block rows, block columns, tile scale).

    Every cell of the grid holds a frame (no empty region). Takes the most frames whose tiles stay at least
    min_tile_h high on a sheet that fits max_w x max_h; when none does, the layout with the largest tiles."""
    fallback = None
    for k in counts:
        if k > n_frames:
            continue
        best = None
        for rows in (r for r in range(1, k + 1) if k % r == 0):
            cols = k // rows
            s_h = (max_h - sheet_height(rows, 0, True, legend)) / (rows * tile_h)
            s_w = (max_w - (cols - 1) * GAP - cols * (n_tiles - 1) * GAP) / (cols * n_tiles * tile_w)
            s = min(1.0, s_h, s_w)
            if s > 0 and (best is None or s > best[3]):
                best = (k, rows, cols, s)
        if best is None:
            continue
        if best[3] * tile_h >= min_tile_h:
            return best
        if fallback is None or best[3] > fallback[3]:
            fallback = best
    return fallback


def picks(n, k, include_last):
    """k frame indices (0-based) spread over n: an orbit starts at 0 and never repeats it; a sweep or a clip
    ends on its last frame."""
    if k >= n:
        return list(range(n))
    if include_last and k > 1:
        return sorted({round(i * (n - 1) / (k - 1)) for i in range(k)})
    return sorted({int(math.floor(i * n / k)) for i in range(k)})
