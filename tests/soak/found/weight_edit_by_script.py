"""Soak reproducer: divergence at weight_edit (pair 0).

0.0383 of the diagonal off the twin (vertex 14, DQS); status 'Skinning 56 vertices with 7 bones (DQS)' (says skinning: a status that lies)

Found on Blender 3.4.1, seed 3, step 15 of the session; shrunk to 2 steps (25 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/pending/weight_edit_by_script.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'weight_edit']
SCENE = {'rigs': [{'arm': True,
                   'bones': 5,
                   'helper': True,
                   'id': 0,
                   'keys': 0,
                   'meshes': [{'after': 'SUBSURF',
                               'deformer': None,
                               'id': 0,
                               'kind': 'arm',
                               'method': 'DQS',
                               'parent': True,
                               'seed': 503221913,
                               'shape_keys': 0}],
                   'seed': 342308754}]}
STEPS = [
    ['skin_add', {'pair': 0, 'via': 'api'}],
    ['weight_edit',
     {'group': 4,
      'mode': 'OBJECT',
      'pair': 0,
      'weights': [[11, 0.097], [14, 0.9491], [15, 0.2245], [17, -1], [20, -1], [27, 0.7421], [32, 0.5684],
                  [41, 0.787], [43, 0.9576], [51, 0.8362]]}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
