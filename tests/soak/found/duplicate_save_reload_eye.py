"""Soak reproducer (fixed): Add, a duplicate, save and reload, then the skinning's eye icon: status 'Not bound yet' and
the shown mesh off.

Divergence at skinning_toggle (pair 4).

0.381 of the diagonal off the twin (vertex 98, DQS); status 'Not bound yet'

Fixed by 078da98 (a handler's own write never comes back as a change): checked by dup4, it fails at 83c7782
(its parent; 3.4.1) and at 209ca12 (3.4.1, 5.2.2), and passes at 078da98 and on main
from 0d08eb7 on 3.4.1, 4.3.2, 5.2.2.

Found on Blender 5.2.2, seed 905078808, step 11 of the session; shrunk to 4 steps (23 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/pending/duplicate_save_reload_eye.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'skinning_toggle']
SCENE = {'rigs': [{'arm': True,
                   'bones': 4,
                   'helper': False,
                   'id': 1,
                   'keys': 3,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 4,
                               'kind': 'tube',
                               'method': 'DQS',
                               'parent': False,
                               'seed': 72651325,
                               'shape_keys': 1}],
                   'seed': 202926320}]}
STEPS = [
    ['skin_add', {'pair': 4, 'via': 'api'}],
    ['duplicate', {'linked': True, 'new': 5, 'pair': 4}],
    ['save_reload', {}],
    ['skinning_toggle', {'pair': 4, 'show': False}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
