"""Soak reproducer: divergence at modifier_apply (pair 4).

0.223 of the diagonal off the twin (vertex 98, LBS) with Skinlab off (the skin side should be Blender's own skinning again)

Found on Blender 3.4.1, seed 6, step 6 of the session; shrunk to 2 steps (15 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/pending/apply_skinlab_modifier.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'modifier_apply']
SCENE = {'rigs': [{'arm': True,
                   'bones': 4,
                   'helper': True,
                   'id': 1,
                   'keys': 1,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 4,
                               'kind': 'tube',
                               'method': 'DQS',
                               'parent': True,
                               'seed': 256806131,
                               'shape_keys': 0}],
                   'seed': 26892301}]}
STEPS = [
    ['skin_add', {'pair': 4, 'via': 'api'}],
    ['modifier_apply', {'name': 'Armature', 'pair': 4}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
