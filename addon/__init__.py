# SPDX-License-Identifier: GPL-3.0-or-later
"""Skinlab: Linear Blend and Dual Quaternion Skinning for Blender, computed by a C library.

One package serves both worlds: bl_info below for legacy installs (Blender 3.4 to 4.1), blender_manifest.toml for
4.2+ extensions. The scripting API (add, remove, rebind, deform, status, SkinlabError) is re-exported here.

Layout (docs/architecture.md): core/ needs no Blender (the C library's binding, matrix arithmetic, the Pinocchio
parser, the PC2 writer); skin/ is one object's skin and the frame driver over all of them; ui/ is what the user
sees; api.py is the scripting facade; io_pinocchio.py, bake.py and turntable.py are one feature each.
"""

bl_info = {
    "name": "Skinlab",
    "author": "Skinlab authors",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "Properties > Object > Skinlab",
    "description": "Linear Blend and Dual Quaternion Skinning computed by a C library",
    "category": "Animation",
}

import importlib

# Registered in this order, unregistered in reverse. A module joins by adding its name here and defining
# register() / unregister().
_MODULE_NAMES = (
    "ui.props",
    "ui.operators",
    "ui.panel",
    "skin.driver",
    "io_pinocchio", "bake",
    "turntable", "compare.live",
)

_modules = []


def _load_modules():
    mods = []
    for name in _MODULE_NAMES:
        mods.append(importlib.import_module("." + name, __package__))
    return mods


_unsupported = None  # the ui.unsupported module, when this package has no library for this computer


def register():
    global _modules, _unsupported
    # No library for this computer: register only the message (which platforms this package carries), so the
    # artist reads it when enabling the add-on instead of a failure at the first skinning.
    from .core import native
    try:
        native.check_platform()
    except native.LibraryError as ex:
        _unsupported = importlib.import_module(".ui.unsupported", __package__)
        _unsupported.register(str(ex))
        return
    _modules = _load_modules()
    done = []
    try:
        for mod in _modules:
            mod.register()
            done.append(mod)
    except Exception:
        # Leave Blender as it was: a half-registered add-on cannot be disabled cleanly.
        for mod in reversed(done):
            try:
                mod.unregister()
            except Exception:
                pass
        raise
    from .skin import driver
    try:
        driver.enabled()  # skinned objects already there are taken on at once
    except Exception as ex:  # never fail the enabling for it: the next update takes them on
        print("Skinlab: after enabling:", ex)


def unregister():
    global _unsupported
    if _unsupported is not None:
        _unsupported.unregister()
        _unsupported = None
        return
    for mod in reversed(_modules):
        mod.unregister()
    _modules.clear()


# The setups Skinlab claims to skin as Blender does (words the soak tester, tests/soak/, holds it to); a setup not
# named here is refused with a message.
SUPPORTS = frozenset(("shape_keys", "library_override", "linked_duplicates", "dqs_blender_sign", "deformers_before",
                      "armature_options"))

# The scripting API. Imported last so that a plain `import skinlab` outside Blender fails only here.
from .api import SkinlabError, add, add_many, remove, rebind, deform, status, frame_stats  # noqa: E402,F401
from . import bake, io_pinocchio  # noqa: E402,F401  (skinlab.bake.bake_pc2, skinlab.io_pinocchio.load)
