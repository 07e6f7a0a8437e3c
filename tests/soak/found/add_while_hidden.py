"""Soak reproducer: divergence at skin_add (pair 2).

0.449 of the diagonal off the twin (vertex 76, LBS); status 'Skinning 80 vertices with 5 bones (LBS)' (says skinning: a status that lies)

Found on Blender 3.4.1, seed 3, step 44 of the session; shrunk to 2 steps (31 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/pending/add_while_hidden.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'skin_add']
SCENE = {'rigs': [{'arm': True,
                   'bones': 3,
                   'helper': True,
                   'id': 1,
                   'keys': 3,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 2,
                               'kind': 'tube',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 832383095,
                               'shape_keys': 0}],
                   'seed': 646448839}]}
STEPS = [
    ['skinning_toggle', {'pair': 2, 'show': False}],
    ['skin_add', {'pair': 2, 'via': 'api'}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
