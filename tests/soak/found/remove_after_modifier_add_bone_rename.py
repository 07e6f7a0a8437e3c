"""Soak reproducer (fixed): Add, a modifier added, a bone renamed, Remove: Blender's own skinning is not what it should
be (off 0.023).

Cause: a skin in an error state (the weight-editing modifier before it) never reached the step that follows bone
renames, so the group kept the old name and Blender's modifier, given back at Remove, missed it. Fixed: every
update, Remove, save and add-on disable follow the renames first (Skin.catch_up_renames).

Divergence at skin_remove (pair 3).

0.0232 of the diagonal off the twin (vertex 35, LBS) with Skinlab off (the skin side should be Blender's own skinning again)

Found on Blender 3.4.1, seed 5, step 124 of the session; shrunk to 4 steps (64 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/remove_after_modifier_add_bone_rename.py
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
                   'helper': True,
                   'id': 1,
                   'keys': 0,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 3,
                               'kind': 'tube',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 439760661,
                               'shape_keys': 0}],
                   'seed': 725627996}]}
STEPS = [
    ['skin_add', {'pair': 3, 'via': 'api'}],
    ['modifier_add', {'name': 'Mod331', 'pair': 3, 'type': 'VERTEX_WEIGHT_EDIT', 'u': 0.4656, 'where': 'first'}],
    ['bone_rename', {'bone': 'Bone1', 'rig': 1, 'to': 'Renamed47'}],
    ['skin_remove', {'pair': 3, 'via': 'operator'}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
