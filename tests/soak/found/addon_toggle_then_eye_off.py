"""Soak reproducer: divergence at skinning_toggle (pair 3).

0.19 of the diagonal off the twin (vertex 100, DQS); status 'Skinning 104 vertices with 6 bones (DQS)' (says skinning: a status that lies)

Found on Blender 5.2.2, seed 371790001, step 34 of the session; shrunk to 3 steps (29 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python build/soak/long2/child002/found/5_2_2-divergence-skinning_toggle-seed371790001-step34.py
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
                   'keys': 0,
                   'meshes': [{'after': 'SUBSURF',
                               'deformer': None,
                               'id': 3,
                               'kind': 'tube',
                               'method': 'DQS',
                               'parent': True,
                               'seed': 204027877,
                               'shape_keys': 0}],
                   'seed': 951974426}]}
STEPS = [
    ['skin_add', {'pair': 3, 'via': 'api'}],
    ['addon_toggle', {}],
    ['skinning_toggle', {'pair': 3, 'show': False}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
