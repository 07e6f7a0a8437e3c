"""Soak reproducer (open): Add, a keyframe, then the rest moved by script (foreach_set): not picked up, status
Skinning. Owner: dropin3.

Divergence at rest_edit (pair 2).

0.021 of the diagonal off the twin (vertex 99, LBS); status 'Skinning 104 vertices with 4 bones (LBS)' (says skinning: a status that lies)

Found on Blender 5.2.2, seed 451673049, step 53 of the session; partly shrunk (time ran out) to 3 steps (26 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/pending/rest_edit_after_keyframe.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'rest_edit']
SCENE = {'rigs': [{'arm': True,
                   'bones': 5,
                   'helper': True,
                   'id': 0,
                   'keys': 2,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 0,
                               'kind': 'arm',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 486900679,
                               'shape_keys': 0},
                              {'after': None,
                               'deformer': 'DISPLACE',
                               'id': 1,
                               'kind': 'tube',
                               'method': 'DQS',
                               'parent': True,
                               'seed': 27429977,
                               'shape_keys': 0}],
                   'seed': 739849564},
                  {'arm': False,
                   'bones': 4,
                   'helper': True,
                   'id': 1,
                   'keys': 0,
                   'meshes': [{'after': 'SUBSURF',
                               'deformer': None,
                               'id': 2,
                               'kind': 'tube',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 965770562,
                               'shape_keys': 0},
                              {'after': 'SUBSURF',
                               'deformer': None,
                               'id': 3,
                               'kind': 'tube',
                               'method': 'DQS',
                               'parent': False,
                               'seed': 845544285,
                               'shape_keys': 0},
                              {'after': None,
                               'deformer': None,
                               'id': 4,
                               'kind': 'arm',
                               'method': 'LBS',
                               'parent': True,
                               'seed': 332155802,
                               'shape_keys': 0}],
                   'seed': 204704444}]}
STEPS = [
    ['skin_add', {'pair': 2, 'via': 'api'}],
    ['keyframe', {'bone': 'Bone1', 'frame': 16, 'rig': 1, 'rot': [0.85455, -0.24482, -0.43025, -0.15713]}],
    ['rest_edit',
     {'mode': 'OBJECT',
      'moves': [[9, -0.0741, -0.0013, -0.0893], [11, 0.0759, -0.0666, -0.039], [18, 0.0429, 0.02, 0.0764],
                [19, -0.0023, 0.0533, 0.0372], [20, 0.0066, 0.069, 0.0594], [33, -0.0409, -0.0581, 0.027],
                [37, -0.0751, -0.0697, 0.0427], [91, 0.0726, 0.0713, 0.0756], [94, -0.0455, -0.0772, 0.0696],
                [99, 0.0259, 0.0417, -0.0823]],
      'pair': 2,
      'via': 'co'}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
