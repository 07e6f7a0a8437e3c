"""Soak reproducer (fixed): a bone renamed (by script) to a name a vertex group already has ("Stray"): Blender 3.4
renames the twin's group to a second "Stray" (the modifier takes the first, the renamed one); Skinlab differs,
status Skinning (5.2 leaves the group alone).

Cause: Skinlab follows bone renames for its detached Armature modifier, but skipped a rename to a name a vertex
group already has; Blender 3.4/4.3 give the bone's group that name too (two groups of one name), 5.2 leaves the
groups. Fixed: Blender itself does that rename for the detached modifier (output.rename_as_blender).

Divergence at bone_rename (pair 0).

0.814 of the diagonal off the twin (vertex 135, LBS); status 'Skinning 56 vertices with 7 bones (LBS)' (says skinning: a status that lies)

Found on Blender 3.4.1, seed 1, step 6 of the session; shrunk to 2 steps (15 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/bone_rename_to_group_name.py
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
SCENE = {'rigs': [{'arm': True,
                   'bones': 5,
                   'helper': False,
                   'id': 0,
                   'keys': 1,
                   'meshes': [{'after': 'SUBSURF',
                               'deformer': None,
                               'id': 0,
                               'kind': 'arm',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 450874518,
                               'shape_keys': 2}],
                   'seed': 219531151}]}
STEPS = [
    ['skin_add', {'pair': 0, 'via': 'api'}],
    ['bone_rename', {'bone': 'Arm1', 'rig': 0, 'to': 'Stray'}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
