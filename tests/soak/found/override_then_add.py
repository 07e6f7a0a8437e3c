"""Soak reproducer: divergence at skin_add (pair 5).

1.45 of the diagonal off the twin (vertex 130, DQS); status 'Skinning 42 vertices with 7 bones (DQS)' (says skinning: a status that lies)

Found on Blender 3.4.1, seed 8, step 20 of the session; shrunk to 2 steps (17 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/pending/override_then_add.py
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
                   'bones': 5,
                   'helper': False,
                   'id': 1,
                   'keys': 3,
                   'meshes': [{'after': 'SUBSURF',
                               'deformer': None,
                               'id': 5,
                               'kind': 'blob',
                               'method': 'DQS',
                               'parent': True,
                               'seed': 209629819,
                               'shape_keys': 0}],
                   'seed': 424446189}]}
STEPS = [
    ['link_override', {'file': 'char1_1308.blend', 'rig': 1}],
    ['skin_add', {'pair': 5, 'via': 'operator'}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
