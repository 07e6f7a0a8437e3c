"""Soak reproducer (fixed): Add, a modifier added before the Armature modifier (it moves down the stack), the Armature
modifier renamed, Remove: Blender's own skinning did not come back (3.4.1, which has no modifier ids: Skinlab found
the renamed modifier by the place it had at Add). Found by the CI soak on main 8c3b885.

Cause: output.stood_in_modifier kept the place from Add; now each look by name keeps it current, and a modifier
moved and renamed with no look between is the hidden Armature modifier right before Skinlab's.

Divergence at skin_remove (pair 1).

0.4 of the diagonal off the twin (vertex 122, LBS) with Skinlab off (the skin side should be Blender's own skinning again)

Found on Blender 3.4.1, seed 2, step 80 of the session; shrunk to 4 steps (56 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/remove_after_modifier_add_armature_rename.py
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
                   'bones': 5,
                   'helper': True,
                   'id': 0,
                   'keys': 0,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 1,
                               'kind': 'tube',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 955317097,
                               'shape_keys': 1}],
                   'seed': 781715036}]}
STEPS = [
    ['skin_add', {'pair': 1, 'via': 'api'}],
    ['modifier_add', {'name': 'Mod409', 'pair': 1, 'type': 'VERTEX_WEIGHT_EDIT', 'u': 0.8085, 'where': 'first'}],
    ['modifier_rename', {'name': 'Armature', 'pair': 1, 'to': 'Armature.33'}],
    ['skin_remove', {'pair': 1, 'via': 'operator'}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
