"""Soak reproducer (fixed): a deform bone deleted in Edit Mode right after Add (found on 5.2; not the batch's old-pose
bug fixed in found/bone_delete_batched*.py): off, status Skinning.

Cause: Skin._make_bind closed the shape keys with the old bind, so the first deform after a new bind (bones
renamed, deleted or added; a scaled DQS pose) skinned the rest instead of the key mix, or raised.

Divergence at bone_delete (pair 4).

0.025 of the diagonal off the twin (vertex 2, LBS); status 'Skinning 80 vertices with 4 bones (LBS)' (says skinning: a status that lies)

Found on Blender 5.2.2, seed 370022903, step 10 of the session; shrunk to 2 steps (9 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/bone_delete_after_add.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'bone_delete']
SCENE = {'rigs': [{'arm': True,
                   'bones': 3,
                   'helper': True,
                   'id': 1,
                   'keys': 2,
                   'meshes': [{'after': 'SUBSURF',
                               'deformer': None,
                               'id': 4,
                               'kind': 'tube',
                               'method': 'LBS',
                               'parent': True,
                               'seed': 979136606,
                               'shape_keys': 1}],
                   'seed': 253057652}]}
STEPS = [
    ['skin_add', {'pair': 4, 'via': 'operator'}],
    ['bone_delete', {'bone': 'Bone0', 'rig': 1}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
