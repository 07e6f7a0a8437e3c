# SPDX-License-Identifier: GPL-3.0-or-later
"""The heat colours and the heat scale. No bpy: plain python3 can test it.

Colours are linear RGB (what a FLOAT_COLOR attribute holds); `srgb` turns them into the display values a PNG
written through the Standard view transform holds, for the legend drawn beside the renders.
"""

# Dark blue at 0, through blue, green and yellow, red at the scale and above.
STOPS = ((0.0, (0.02, 0.03, 0.25)), (0.25, (0.0, 0.35, 1.0)), (0.5, (0.0, 0.9, 0.2)),
         (0.75, (1.0, 0.85, 0.0)), (1.0, (1.0, 0.05, 0.0)))


def color(t):
    """Linear RGB at t in [0, 1] (clamped), piecewise linear between the stops as Blender's Color Ramp is."""
    t = min(1.0, max(0.0, t))
    for (t0, c0), (t1, c1) in zip(STOPS, STOPS[1:]):
        if t <= t1:
            u = (t - t0) / (t1 - t0)
            return tuple(a + u * (b - a) for a, b in zip(c0, c1))
    return STOPS[-1][1]


def srgb(c):
    """Linear to sRGB-encoded, one channel (the Standard view transform)."""
    c = min(1.0, max(0.0, c))
    return 12.92 * c if c <= 0.0031308 else 1.055 * c ** (1.0 / 2.4) - 0.055


def legend_row(n):
    """n RGBA display values (4n floats), 0 at the left, the scale at the right: one row of the colour bar."""
    out = []
    for i in range(n):
        r, g, b = color(i / max(1, n - 1))
        out += (srgb(r), srgb(g), srgb(b), 1.0)
    return out


class HeatScale:
    """The distance shown red, one for a whole sheet, turntable or sweep.

    spec: '5%' (of the character's height) or a length in scene units ('0.02'); height: the character's height
    in the same units. per_frame: each frame uses its own largest distance instead (a flag, said on the legend).
    """

    def __init__(self, spec, height, per_frame=False):
        spec = str(spec).strip()
        self.height = float(height)
        self.per_frame = bool(per_frame)
        if spec.endswith('%'):
            self.percent = float(spec[:-1])
            self.value = self.percent / 100.0 * self.height
        else:
            self.value = float(spec)
            self.percent = 100.0 * self.value / self.height if self.height > 0 else 0.0
        if not self.value > 0.0:
            raise ValueError('the heat scale must be more than 0 (got %r)' % spec)

    def for_frame(self, largest):
        """The scale one frame's colours use."""
        return max(largest, 1e-12) if self.per_frame else self.value


def parse_spec(text):
    """Check a --heat-scale value: 'N%' or a positive length. Returns it or raises ValueError."""
    t = str(text).strip()
    v = float(t[:-1]) if t.endswith('%') else float(t)
    if not v > 0.0:
        raise ValueError('want a positive length or percentage, got %r' % text)
    return t
