"""Soak reproducer: the skinning hidden, Add, a copy, link_override, save and reload, the copy's skinning shown,
undo and redo: off 0.33, status Skinning.

Cause: an override without its helper yet (hidden until then) stayed handed over to Blender's modifier after the
save and the reload; the user's eye (Skinlab's modifier shown) then worked on a handed-over object, and the undo's
take-back (f427b29) gave Skinlab's modifier the eye it had at the save, hidden, with the Armature modifier off:
nothing skinned the mesh. Fixed: every handed-over object is taken back (a helper is made at its next update), and
the take-back gives Skinlab's modifier the eye the skinning has while handed over, the Armature modifier's.

Divergence at undo (pair 5).

0.334 of the diagonal off the twin (vertex 103, DQS); status 'Skinning 104 vertices with 4 bones (DQS)' (says skinning: a status that lies)

Found on Blender 5.2.2, seed 2, step 270 of the session (the CI soak on main cc92adb); shrunk to 7 steps.
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/override_hidden_reload_undo.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'undo']
SCENE = {'rigs': [{'arm': False,
                   'bones': 4,
                   'helper': False,
                   'id': 1,
                   'keys': 1,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 2,
                               'kind': 'arm',
                               'method': 'DQS',
                               'parent': False,
                               'seed': 507071164,
                               'shape_keys': 1}],
                   'seed': 858700314}]}
STEPS = [
    ['skinning_toggle', {'pair': 2, 'show': False}],
    ['skin_add', {'pair': 2, 'via': 'api'}],
    ['duplicate', {'linked': False, 'new': 5, 'pair': 2}],
    ['link_override', {'file': 'char1_359.blend', 'rig': 1}],
    ['save_reload', {}],
    ['skinning_toggle', {'pair': 5, 'show': True}],
    ['undo', {'redo': True}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
