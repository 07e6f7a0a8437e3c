"""Soak reproducer: Add, the add-on disabled and enabled (a pose edit meanwhile), then Remove: Blender's own
skinning does not come back.

Cause: in a background session nothing had updated since the add-on was enabled, so the object was still handed
over to Blender's modifier (Skinlab's modifier off), and Remove gave the Armature modifier the eye of Skinlab's,
off. Fixed: Remove takes a handed-over object back first.

Divergence at skin_remove (pair 1).

0.683 of the diagonal off the twin (vertex 96, DQS) with Skinlab off (the skin side should be Blender's own skinning again)

Found on Blender 5.2.2, seed 71039350, step 17 of the session; shrunk to 3 steps (22 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/remove_after_addon_toggle.py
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
                   'bones': 4,
                   'helper': False,
                   'id': 0,
                   'keys': 3,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 1,
                               'kind': 'tube',
                               'method': 'DQS',
                               'parent': False,
                               'seed': 342679019,
                               'shape_keys': 1}],
                   'seed': 1006898816}]}
STEPS = [
    ['skin_add', {'pair': 1, 'via': 'api'}],
    ['addon_toggle', {'bone': 'Helper', 'rig': 1, 'rot': [0.89062, -0.27046, -0.23232, 0.28226]}],
    ['skin_remove', {'pair': 1, 'via': 'api'}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
