"""Soak reproducer (fixed): a deform bone renamed by script to a new name right after Add (found on 5.2 by the long run;
tests/soak/found/bone_rename_detached.py passes): Skinlab's result is off, status Skinning.

Cause: Skin._make_bind closed the shape keys with the old bind, so the first deform after a new bind (bones
renamed, deleted or added; a scaled DQS pose) skinned the rest instead of the key mix, or raised.

Divergence at bone_rename (pair 2).

0.0198 of the diagonal off the twin (vertex 0, DQS); status 'Skinning 80 vertices with 3 bones (DQS)' (says skinning: a status that lies)

Found on Blender 5.2.2, seed 370022903, step 5 of the session; shrunk to 2 steps (9 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/bone_rename_new_name.py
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
                   'bones': 3,
                   'helper': False,
                   'id': 0,
                   'keys': 3,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 2,
                               'kind': 'tube',
                               'method': 'DQS',
                               'parent': False,
                               'seed': 70465759,
                               'shape_keys': 1}],
                   'seed': 815498174}]}
STEPS = [
    ['skin_add', {'pair': 2, 'via': 'api'}],
    ['bone_rename', {'bone': 'Bone0', 'rig': 0, 'to': 'Renamed21'}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
