"""Soak reproducer: Add, a linked duplicate, a bone added, link_override, then a pose edit: off 0.18, status Skinning.

Cause: objects sharing a mesh keep their result on helper objects; written to the library with the character, the
override's settings pointed at the library's own helper, linked, whose mesh this file cannot write, so every pose
after the override showed the last one written before it. Fixed: a linked helper is not the object's own
(output.helper_of); the override makes a local one.

Divergence at pose_edit (pair 0).

0.177 of the diagonal off the twin (vertex 150, LBS); status 'Skinning 56 vertices with 8 bones (LBS)' (says skinning: a status that lies)

Found on Blender 5.2.2, seed 1, step 104 of the session (the CI soak on main 8c3b885); shrunk to 5 steps (72 shrink
trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/linked_duplicate_override_pose.py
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
    ['duplicate', {'linked': True, 'new': 6, 'pair': 0}],
    ['bone_add',
     {'bone': 'New947',
      'length': 0.388,
      'offset': [0.3173, 0.3681, 0.057],
      'parent': 'Stray',
      'rig': 0,
      'weights': {'0': [[4, 0.3766], [7, 0.3217], [11, 0.1732], [13, 0.3527], [16, 0.985], [20, 0.5031],
                        [22, 0.6868], [25, 0.6791], [28, 0.9467], [29, 0.4514], [30, 0.3761], [34, 0.3945],
                        [38, 0.3851], [39, 0.8624], [40, 0.9042], [41, 0.3725], [42, 0.4009], [46, 0.5898],
                        [48, 0.6211], [50, 0.6364], [51, 0.3206], [53, 0.1183], [54, 0.3194]],
                  '1': [[5, 0.3617], [11, 0.813], [36, 0.5439], [38, 0.8764], [137, 0.2388], [282, 0.5513],
                        [325, 0.8155], [373, 0.1694], [444, 0.9543]],
                  '5': [[2, 0.8018], [6, 0.8389], [8, 0.6612], [9, 0.705], [11, 0.5977], [13, 0.9491],
                        [18, 0.9882], [19, 0.2849], [20, 0.369], [32, 0.5837], [34, 0.1437], [38, 0.8759],
                        [45, 0.3226], [49, 0.8], [52, 0.7139], [53, 0.502]],
                  '6': [[0, 0.1067], [1, 0.5758], [2, 0.5508], [3, 0.684], [5, 0.4945], [7, 0.7179], [8, 0.7583],
                        [10, 0.3145], [12, 0.5456], [15, 0.5309], [16, 0.3026], [17, 0.471], [18, 0.6044],
                        [19, 0.9162], [21, 0.9259], [22, 0.3477], [25, 0.6818], [26, 0.1434], [28, 0.1644],
                        [29, 0.5605], [31, 0.8897], [34, 0.2435], [35, 0.7894], [36, 0.8947], [40, 0.3806],
                        [41, 0.7233], [43, 0.8641], [45, 0.4345], [48, 0.7312], [53, 0.7628], [54, 0.6351],
                        [55, 0.8706]]}}],
    ['link_override', {'file': 'char0_6552.blend', 'rig': 0}],
    ['pose_edit', {'bone': 'New947', 'rig': 0, 'rot': [0.97936, -0.19492, 0.05331, 0.00462]}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
