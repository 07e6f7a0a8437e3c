"""Soak reproducer: divergence at save_reload (pair 3).

0.232 of the diagonal off the twin (vertex 96, LBS); status 'Not bound yet'

Found on Blender 3.4.1, seed 2, step 11 of the session; shrunk to 3 steps (27 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/pending/save_reload_stale.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'save_reload']
SCENE = {'rigs': [{'arm': False,
                   'bones': 4,
                   'helper': False,
                   'id': 1,
                   'keys': 1,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 3,
                               'kind': 'tube',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 772431397,
                               'shape_keys': 0}],
                   'seed': 858700314}]}
STEPS = [
    ['skin_add', {'pair': 3, 'via': 'api'}],
    ['pose_edit', {'bone': 'Bone3', 'rig': 1, 'rot': [0.94399, 0.32383, -0.0316, 0.05485]}],
    ['save_reload', {}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
