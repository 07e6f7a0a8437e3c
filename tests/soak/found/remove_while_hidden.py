"""Soak reproducer: divergence at skin_remove (pair 3).

0.156 of the diagonal off the twin (vertex 51, DQS) with Skinlab off (the skin side should be Blender's own skinning again)

Found on Blender 3.4.1, seed 9, step 74 of the session; shrunk to 3 steps (49 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/pending/remove_while_hidden.py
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
                   'helper': True,
                   'id': 1,
                   'keys': 0,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 3,
                               'kind': 'tube',
                               'method': 'DQS',
                               'parent': True,
                               'seed': 733708751,
                               'shape_keys': 0}],
                   'seed': 8320690}]}
STEPS = [
    ['skin_add', {'pair': 3, 'via': 'api'}],
    ['skinning_toggle', {'pair': 3, 'show': False}],
    ['skin_remove', {'pair': 3, 'via': 'api'}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
