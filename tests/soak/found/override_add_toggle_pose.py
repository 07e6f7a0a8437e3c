"""Soak reproducer: link_override, Add, the add-on off and on, then a pose edit: off, status Skinning.

Cause: a skin's first bind dropped the shape keys it had just read (the bind's cleanup closed them too), so the one
update that binds and writes (the add-on enabled again, a file opened, Rebind) skinned the rest's shape without the
keys; the second update would have read them again. Fixed by 83c7782 (shapes4, the same cause): a new bind keeps the
shape keys.

Divergence at pose_edit (pair 3).

0.0579 of the diagonal off the twin (vertex 34, DQS); status 'Skinning 56 vertices with 6 bones (DQS)' (says skinning: a status that lies)

Found on Blender 5.2.2, seed 325721268, step 139 of the session; shrunk to 4 steps (41 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/override_add_toggle_pose.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'pose_edit']
SCENE = {'rigs': [{'arm': True,
                   'bones': 4,
                   'helper': False,
                   'id': 1,
                   'keys': 1,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 3,
                               'kind': 'arm',
                               'method': 'DQS',
                               'parent': False,
                               'seed': 930074706,
                               'shape_keys': 2}],
                   'seed': 768413008}]}
STEPS = [
    ['link_override', {'file': 'char1_4253.blend', 'rig': 1}],
    ['skin_add', {'pair': 3, 'via': 'operator'}],
    ['addon_toggle', {}],
    ['pose_edit',
     {'bone': 'Bone1', 'loc': [0.1697, 0.0158, -0.0801], 'rig': 1, 'rot': [0.95689, 0.03186, -0.28115, 0.06561]}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
