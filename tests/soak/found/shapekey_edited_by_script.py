"""Soak reproducer (open): a shape key's points edited by script (kb.data[i].co) after Add are not picked up, status
Skinning. Owner: dropin3.

Divergence at shapekey_edit (pair 1).

0.0262 of the diagonal off the twin (vertex 110, LBS); status 'Skinning 128 vertices with 5 bones (LBS)' (says skinning: a status that lies)

Found on Blender 3.4.1, seed 4, step 127 of the session; shrunk to 3 steps (55 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/pending/shapekey_edited_by_script.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'shapekey_edit']
SCENE = {'rigs': [{'arm': False,
                   'bones': 5,
                   'helper': False,
                   'id': 0,
                   'keys': 2,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 1,
                               'kind': 'tube',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 562038512,
                               'shape_keys': 0}],
                   'seed': 186226021}]}
STEPS = [
    ['shapekey_add',
     {'moves': [[0, 0.0395, -0.0574, -0.0502], [2, 0.0477, -0.031, 0.0965], [4, 0.0716, 0.0264, -0.0195],
                [8, -0.0654, -0.0013, -0.0872], [18, 0.0021, 0.0018, 0.012], [29, -0.0434, -0.0585, 0.0407],
                [35, -0.0356, -0.0571, -0.0043], [57, -0.0126, 0.0943, -0.0337], [70, 0.0817, 0.09, 0.0855],
                [78, -0.0181, 0.0501, -0.058], [122, -0.0441, -0.0827, -0.0194]],
      'name': 'Key35',
      'pair': 1,
      'value': 0.7408}],
    ['skin_add', {'pair': 1, 'via': 'api'}],
    ['shapekey_edit',
     {'key': 1,
      'moves': [[1, 0.0762, -0.0427, 0.0853], [8, 0.0623, -0.0685, 0.0557], [27, 0.0871, 0.0924, 0.0384],
                [36, -0.0219, 0.0088, 0.0302], [43, 0.0226, -0.0622, 0.0769], [63, 0.0081, -0.0857, -0.0388],
                [64, -0.0839, -0.0078, -0.0812], [68, 0.0059, -0.0443, 0.0654], [69, 0.0538, -0.0625, 0.0623],
                [85, 0.0164, -0.046, 0.0822], [93, -0.0987, -0.0202, 0.0197], [96, -0.0675, -0.0017, 0.0769],
                [101, -0.0313, 0.0417, -0.0619], [110, 0.0951, 0.0928, -0.067], [112, 0.0529, -0.0332, -0.0936],
                [116, -0.0578, 0.0458, -0.007], [120, 0.0059, -0.0744, -0.0657]],
      'pair': 1}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
