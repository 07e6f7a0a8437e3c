"""Soak reproducer: divergence at method_switch (pair 5).

7.45e-05 of the diagonal off the twin (vertex 42, LBS); status 'Skinning 43 vertices with 5 bones (LBS)' (says skinning: a status that lies)

Found on Blender 5.2.2, seed 869588139, step 238 of the session; shrunk to 6 steps (91 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python build/soak/long3/child005/found/5_2_2-divergence-method_switch-seed869588139-step238.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'method_switch']
SCENE = {'rigs': [{'arm': True,
                   'bones': 3,
                   'helper': False,
                   'id': 2,
                   'keys': 2,
                   'meshes': [{'after': None,
                               'deformer': 'SMOOTH',
                               'id': 5,
                               'kind': 'blob',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 903123792,
                               'shape_keys': 0}],
                   'seed': 392787608}]}
STEPS = [
    ['object_transform', {'loc': [-0.8315, 0.055, -0.3705], 'pair': 5, 'rot': [0.2499, -0.3508, -0.0402]}],
    ['skin_add', {'pair': 5, 'via': 'api'}],
    ['method_switch', {'method': 'DQS', 'pair': 5}],
    ['modifier_add', {'name': 'Mod733', 'pair': 5, 'type': 'CAST', 'u': 0.5395, 'where': 'last'}],
    ['edit_mesh', {'action': 'add', 'co': [-0.0665, 0.2208, -0.6934], 'pair': 5}],
    ['method_switch', {'method': 'LBS', 'pair': 5}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
