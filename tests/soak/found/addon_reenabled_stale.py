"""Soak reproducer: divergence at addon_toggle (pair 2).

0.151 of the diagonal off the twin (vertex 49, LBS); status 'Not bound yet'

Found on Blender 3.4.1, seed 3, step 22 of the session; shrunk to 4 steps (41 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/pending/addon_reenabled_stale.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'addon_toggle']
SCENE = {'rigs': [{'arm': True,
                   'bones': 3,
                   'helper': False,
                   'id': 1,
                   'keys': 2,
                   'meshes': [{'after': 'SUBSURF',
                               'deformer': None,
                               'id': 2,
                               'kind': 'arm',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 916835693,
                               'shape_keys': 0}],
                   'seed': 904409541}]}
STEPS = [
    ['skin_add', {'pair': 2, 'via': 'api'}],
    ['link_override', {'file': 'char1_2559.blend', 'rig': 1}],
    ['scrub', {'frames': [11, 12, 13, 14]}],
    ['addon_toggle', {}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
