"""Soak reproducer (fixed): a bone renamed and the method switched BEFORE Add, then Add: off, status Skinning.

Cause: shapes4's 83c7782 (Skin._make_bind closed the shape keys with the old bind); fails at 209ca12 on 4.3.2
only, passes on 3.4.1, 4.3.2, 5.2.2 since.

Divergence at skin_add (pair 5).

0.0393 of the diagonal off the twin (vertex 95, LBS); status 'Skinning 80 vertices with 3 bones (LBS)' (says skinning: a status that lies)

Found on Blender 4.3.2, seed 7, step 94 of the session; shrunk to 3 steps (45 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/add_after_bone_rename.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'skin_add']
SCENE = {'rigs': [{'arm': False,
                   'bones': 3,
                   'helper': True,
                   'id': 2,
                   'keys': 2,
                   'meshes': [{'after': 'SUBSURF',
                               'deformer': None,
                               'id': 5,
                               'kind': 'tube',
                               'method': 'DQS',
                               'parent': True,
                               'seed': 157197671,
                               'shape_keys': 2}],
                   'seed': 730407201}]}
STEPS = [
    ['bone_rename', {'bone': 'Bone0', 'rig': 2, 'to': 'Stray'}],
    ['method_switch', {'method': 'LBS', 'pair': 5}],
    ['skin_add', {'pair': 5, 'via': 'operator'}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
