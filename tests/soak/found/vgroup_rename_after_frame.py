"""Soak reproducer: divergence at vgroup_rename (pair 6).

0.033 of the diagonal off the twin (vertex 44, DQS); status 'Skinning 80 vertices with 3 bones (DQS)' (says skinning: a status that lies)

Found on Blender 5.2.2, seed 7, step 60 of the session; shrunk to 3 steps (32 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/pending/vgroup_rename_after_frame.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'vgroup_rename']
SCENE = {'rigs': [{'arm': False,
                   'bones': 3,
                   'helper': True,
                   'id': 2,
                   'keys': 2,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 6,
                               'kind': 'tube',
                               'method': 'DQS',
                               'parent': False,
                               'seed': 905590324,
                               'shape_keys': 0}],
                   'seed': 730407201}]}
STEPS = [
    ['skin_add', {'pair': 6, 'via': 'api'}],
    ['frame_change', {'frame': 19}],
    ['vgroup_rename', {'group': 1, 'pair': 6, 'to': 'Group84'}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
