"""Soak reproducer: divergence at modifier_move (pair 4).

0.661 of the diagonal off the twin (vertex 100, LBS); status 'Skinning 104 vertices with 6 bones (LBS)' (says skinning: a status that lies)

Found on Blender 5.2.2, seed 879049722, step 76 of the session; shrunk to 3 steps (50 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python build/soak/long2/child002/found/5_2_2-divergence-modifier_move-seed879049722-step76.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'modifier_move']
SCENE = {'rigs': [{'arm': True,
                   'bones': 4,
                   'helper': False,
                   'id': 1,
                   'keys': 2,
                   'meshes': [{'after': None,
                               'deformer': 'SMOOTH',
                               'id': 4,
                               'kind': 'tube',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 717807007,
                               'shape_keys': 0}],
                   'seed': 1045240283}]}
STEPS = [
    ['skin_add', {'pair': 4, 'via': 'api'}],
    ['duplicate', {'linked': True, 'new': 6, 'pair': 4}],
    ['modifier_move', {'by': -1, 'name': 'Armature', 'pair': 6}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
