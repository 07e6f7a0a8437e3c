# SPDX-License-Identifier: GPL-3.0-or-later
"""The comparison renderer: skinning methods side by side on one character, and their difference as colour.

One module a concern:
    render      the jobs: turntable, sweep or clip (sequence), close-up; Subject and Options
    columns     one copy of the character a method (Skinlab or Blender's Armature modifier), the heat column
    difference  |A - B| as a colour attribute, computed by a Geometry Nodes modifier (also the live view's)
    colormap    the heat colours and the fixed heat scale (no bpy)
    stage       the comparison's own scene: render settings, lights, materials, camera
    joint       the joint a close-up looks at: the elbow, bending and twisting it, its frame
    section     the cross-section figure through the joint
    labels      text bands and the colour-bar legend, rendered by Blender
    layout      sheets: title strip, header bands, tiles, legend; contact-sheet grids
    images      pixel buffers (Blender images): load, save, stack, scale; the H.264 video
    compat      what differs between Blender 3.4, 4.x and 5.x
The Render menu's operator (turntable.py in the package) and tools/turntable.py are thin front ends to render.
"""
from . import colormap, compat, difference, images, joint, labels, layout, section, stage, columns, render  # noqa
