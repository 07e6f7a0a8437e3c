"""Soak reproducer: divergence at bone_rename (pair 1).

0.0318 of the diagonal off the twin (vertex 91, LBS); status 'Skinning 128 vertices with 5 bones (LBS)' (says skinning: a status that lies)

Found on Blender 3.4.1, seed 4, step 12 of the session; shrunk to 2 steps (23 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/pending/bone_rename_detached.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'bone_rename']
SCENE = {'rigs': [{'arm': False,
                   'bones': 5,
                   'helper': False,
                   'id': 0,
                   'keys': 2,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 1,
                               'kind': 'tube',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 562038512,
                               'shape_keys': 0}],
                   'seed': 186226021}]}
STEPS = [
    ['skin_add', {'pair': 1, 'via': 'api'}],
    ['bone_rename', {'bone': 'Bone3', 'rig': 0, 'to': 'Bone3.R'}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
