"""Soak reproducer (fixed): a new deform bone with a vertex group of its name (weights set by script) after Add: not
picked up, status Skinning.

Cause: Skin._make_bind closed the shape keys with the old bind, so the first deform after a new bind (bones
renamed, deleted or added; a scaled DQS pose) skinned the rest instead of the key mix, or raised.

Divergence at bone_add (pair 2).

0.0235 of the diagonal off the twin (vertex 19, LBS); status 'Skinning 80 vertices with 4 bones (LBS)' (says skinning: a status that lies)

Found on Blender 5.2.2, seed 71039350, step 10 of the session; shrunk to 2 steps (19 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/bone_add_with_group.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'bone_add']
SCENE = {'rigs': [{'arm': False,
                   'bones': 3,
                   'helper': True,
                   'id': 1,
                   'keys': 2,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 2,
                               'kind': 'tube',
                               'method': 'LBS',
                               'parent': True,
                               'seed': 648620292,
                               'shape_keys': 2}],
                   'seed': 294083989}]}
STEPS = [
    ['skin_add', {'pair': 2, 'via': 'api'}],
    ['bone_add',
     {'bone': 'New809',
      'length': 0.538,
      'offset': [-0.3532, 0.083, -0.174],
      'parent': 'Bone2',
      'rig': 1,
      'weights': {'2': [[0, 0.5918], [1, 0.5758], [2, 0.5935], [9, 0.1086], [11, 0.1103], [13, 0.4715],
                        [15, 0.5954], [24, 0.9724], [25, 0.4202], [26, 0.5234], [28, 0.559], [29, 0.8451],
                        [31, 0.9411], [32, 0.7728], [36, 0.5347], [38, 0.3275], [43, 0.5208], [49, 0.1179],
                        [59, 0.6684], [60, 0.1982], [62, 0.7309], [64, 0.88], [65, 0.7983], [66, 0.635],
                        [67, 0.8153], [68, 0.3369], [69, 0.3792], [74, 0.1388]],
                  '3': [[1, 0.5047], [4, 0.9227], [11, 0.4005], [13, 0.2835], [20, 0.9017], [22, 0.3056],
                        [29, 0.6423], [34, 0.3391], [45, 0.7968], [49, 0.2716], [51, 0.2939], [56, 0.8437],
                        [65, 0.541], [70, 0.9317]],
                  '4': [[1, 0.5848], [3, 0.2077], [7, 0.3147], [13, 0.499], [16, 0.9886], [19, 0.1216],
                        [30, 0.8951], [37, 0.9289]]}}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
