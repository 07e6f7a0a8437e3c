"""The skinlab add-on from build/skinlab, for the tools and tests that run inside Blender."""
import os
import sys
from array import array

import bpy

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

_skinlab = None


def load_skinlab(required=False):
    """The enabled skinlab module from build/skinlab, or None (with the reason printed) when it cannot load."""
    global _skinlab
    if _skinlab is not None and 'skinlab' in bpy.context.preferences.addons:
        return _skinlab
    _skinlab = None  # never loaded, or a factory reset disabled it: enable again
    import addon_utils
    build = os.path.join(REPO, 'build')
    reason = None
    if not os.path.isfile(os.path.join(build, 'skinlab', '__init__.py')):
        reason = 'build/skinlab is missing (run ./build.sh)'
    else:
        if build not in sys.path:
            sys.path.insert(0, build)
        try:
            mod = addon_utils.enable('skinlab', default_set=True, handle_error=None)
        except Exception as e:  # an add-on that fails to register must not end the run
            mod, reason = None, 'enabling it failed: %s' % e
        if mod is None and reason is None:
            reason = 'addon_utils.enable returned nothing'
        _skinlab = mod
    if _skinlab is None:
        msg = 'skinlab add-on not loaded: %s' % reason
        if required:
            raise RuntimeError(msg)
        print('note: %s' % msg)
    return _skinlab


def armature_modifier(obj):
    for m in obj.modifiers:
        if m.type == 'ARMATURE':
            return m
    return None


def rest_positions(ob):
    buf = array('f', bytes(4 * 3 * len(ob.data.vertices)))
    ob.data.vertices.foreach_get('co', buf)
    return buf
