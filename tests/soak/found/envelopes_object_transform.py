"""Soak reproducer (fixed): Bone Envelopes on the stood-in Armature modifier, then the mesh moved and scaled against
its rig: Skinlab kept the envelope weights of the old placement, status Skinning. Found by the CI soak on main
0d08eb7 (5.2.2; fails on 3.4.1 and 4.3.2 too).

Cause: Skin._place weighed the vertices anew for the new placement but did not bind again with those weights.

Divergence at object_transform (pair 0).

0.344 of the diagonal off the twin (vertex 101, LBS); status 'Skinning 104 vertices with 4 bones (LBS)' (says skinning: a status that lies)

Found on Blender 5.2.2, seed 6, step 221 of the session; partly shrunk (time ran out) to 4 steps (64 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/envelopes_object_transform.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'object_transform']
SCENE = {'rigs': [{'arm': False,
                   'bones': 4,
                   'helper': True,
                   'id': 0,
                   'keys': 0,
                   'meshes': [{'after': None,
                               'deformer': 'CAST',
                               'id': 0,
                               'kind': 'arm',
                               'method': 'LBS',
                               'parent': True,
                               'seed': 47007984,
                               'shape_keys': 0}],
                   'seed': 423402267}]}
STEPS = [
    ['skin_add', {'pair': 0, 'via': 'operator'}],
    ['vgroup_rename', {'group': 4, 'pair': 0, 'to': 'New579'}],
    ['armature_option', {'option': 'envelopes', 'pair': 0}],
    ['object_transform',
     {'loc': [0.4552, -0.0255, 0.081],
      'pair': 0,
      'rot': [-0.0865, -0.2622, 0.504],
      'scale': [1.4044, 1.4044, 1.4044]}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
