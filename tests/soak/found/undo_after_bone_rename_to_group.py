"""Soak reproducer: a linked duplicate, Add, a bone renamed to a name a vertex group has, undo: off 0.19 (on the
skinned object and on its duplicate, which keeps Blender's modifier on the shared mesh), status Skinning.

Cause: undo gives the bones and the vertex groups back together, but the skin still held the bone names of its last
look, so it took the restored name for a rename and renamed the groups after it (both groups named as the bone):
the mesh lost its groups' names. Fixed: undo (skins.invalidate_all) forgets the bone names looked at.

Divergence at undo (pair 5).

Found on Blender 3.4.1, seed 5, step 256 of the session (the CI soak on main 60a40f6); shrunk to 4 steps.
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/undo_after_bone_rename_to_group.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'undo']
SCENE = {'rigs': [{'arm': True,
                   'bones': 4,
                   'helper': False,
                   'id': 2,
                   'keys': 2,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 5,
                               'kind': 'arm',
                               'method': 'DQS',
                               'parent': True,
                               'seed': 1014768378,
                               'shape_keys': 0}],
                   'seed': 808238574}]}
STEPS = [
    ['duplicate', {'linked': True, 'new': 8, 'pair': 5}],
    ['skin_add', {'pair': 5, 'via': 'api'}],
    ['bone_rename', {'bone': 'Bone1', 'rig': 2, 'to': 'Stray'}],
    ['undo', {'redo': False}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
