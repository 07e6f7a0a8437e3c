"""Soak reproducer: Add, link_override, Remove, save and reload, Remove again: the skin side evaluates 800
vertices against the twin's 208 (a Subdivision after; something left behind).

Cause: Skinlab was added before the character went into the library, so its modifier comes from the library, and a
library override cannot delete such a modifier: Remove deleted it for the session, and the file saved so opened with
the stack mangled (Skinlab's modifier back, a copy of the Subdivision added). Fixed: Remove turns that modifier off
(Skinlab is off for the object) and Add turns it on again. Edited by hand after the fix: with the first Remove kept
over the reload, the second no longer applies, so an Add comes before it (the bug: that Add does not apply, the
Remove after it mangles the stack) and a second save and reload follows.

Divergence at skin_remove (pair 2).

800 vs 208 evaluated vertices with Skinlab off (the skin side should be Blender's own skinning again)

Found on Blender 3.4.1, seed 3, step 348 of the session; shrunk to 5 steps (91 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/override_reload_remove_twice.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'skin_remove']
SCENE = {'rigs': [{'arm': True,
                   'bones': 3,
                   'helper': False,
                   'id': 1,
                   'keys': 2,
                   'meshes': [{'after': 'SUBSURF',
                               'deformer': None,
                               'id': 2,
                               'kind': 'arm',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 916835693,
                               'shape_keys': 0}],
                   'seed': 904409541}]}
STEPS = [
    ['skin_add', {'pair': 2, 'via': 'api'}],
    ['link_override', {'file': 'char1_2559.blend', 'rig': 1}],
    ['skin_remove', {'pair': 2, 'via': 'operator'}],
    ['save_reload', {}],
    ['skin_add', {'pair': 2, 'via': 'api'}],
    ['skin_remove', {'pair': 2, 'via': 'api'}],
    ['save_reload', {}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
