# SPDX-License-Identifier: GPL-3.0-or-later
"""What the add-on registers on a computer its package has no library for: nothing that could fail later, only
the message. It shows in the add-on's preferences, in a popup when the add-on is enabled from the UI, and in the
console. (A failing register() would also stop the add-on, but Blender shows that as a Python traceback.)"""
import textwrap

import bpy

ADDON_PACKAGE = __package__.rpartition(".")[0]
TITLE = "Skinlab"

_message = ""


def _lines(width=80):
    return textwrap.wrap(_message, width)


def _draw_lines(layout):
    for i, line in enumerate(_lines()):
        layout.label(text=line, icon='ERROR' if i == 0 else 'BLANK1')


class SkinlabUnsupportedPreferences(bpy.types.AddonPreferences):
    bl_idname = ADDON_PACKAGE

    def draw(self, context):
        _draw_lines(self.layout.box())


def _popup():
    wm = bpy.context.window_manager
    if wm is not None and wm.windows:
        wm.popup_menu(lambda menu, context: _draw_lines(menu.layout), title=TITLE, icon='ERROR')
    return None  # run once


def register(message):
    global _message
    _message = message
    print("%s: %s" % (TITLE, message))  # the console and logs of background runs
    bpy.utils.register_class(SkinlabUnsupportedPreferences)
    if not bpy.app.background:
        bpy.app.timers.register(_popup, first_interval=0.1)


def unregister():
    bpy.utils.unregister_class(SkinlabUnsupportedPreferences)
    if bpy.app.timers.is_registered(_popup):
        bpy.app.timers.unregister(_popup)
