"""Soak reproducer (fixed): a new bone (with its group) before Add, a pose edit of it, then the object moved: off 0.43
(DQS), status Skinning.

Cause: Skin._make_bind closed the shape keys with the old bind, so the first deform after a new bind (bones
renamed, deleted or added; a scaled DQS pose) skinned the rest instead of the key mix, or raised.

Divergence at object_transform (pair 4).

0.426 of the diagonal off the twin (vertex 37, DQS); status 'Skinning 104 vertices with 5 bones (DQS)' (says skinning: a status that lies)

Found on Blender 4.3.2, seed 2, step 252 of the session; shrunk to 4 steps (60 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/object_transform_after_bone_add.py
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
                   'helper': False,
                   'id': 1,
                   'keys': 1,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 4,
                               'kind': 'tube',
                               'method': 'DQS',
                               'parent': False,
                               'seed': 759751757,
                               'shape_keys': 1}],
                   'seed': 858700314}]}
STEPS = [
    ['bone_add',
     {'bone': 'New558',
      'length': 0.333,
      'offset': [0.3373, 0.2707, -0.1539],
      'parent': 'Stray.R',
      'rig': 1,
      'weights': {'3': [[2, 0.5942], [12, 0.9891], [19, 0.316], [20, 0.7191], [21, 0.4941], [52, 0.5804],
                        [57, 0.4642], [59, 0.7317], [66, 0.5685], [67, 0.1292], [72, 0.8379], [76, 0.3149],
                        [88, 0.4158], [95, 0.5314], [100, 0.6346], [107, 0.7816], [109, 0.2068], [122, 0.4447],
                        [124, 0.6589], [145, 0.5236], [153, 0.3189], [160, 0.8163], [170, 0.9671], [172, 0.6807],
                        [175, 0.5813], [193, 0.2392], [206, 0.5309], [211, 0.8064], [258, 0.3843], [268, 0.4938],
                        [272, 0.503], [287, 0.3783], [308, 0.6547], [343, 0.3667]]}}],
    ['skin_add', {'pair': 4, 'via': 'operator'}],
    ['pose_edit',
     {'bone': 'New558',
      'loc': [-0.1956, -0.0198, -0.0041],
      'rig': 1,
      'rot': [0.34628, -0.71315, -0.28365, -0.53949],
      'scale': [1.0463, 1.1292, 1.2347]}],
    ['object_transform',
     {'loc': [0.3201, 0.3706, -1.1695],
      'pair': 4,
      'rot': [-0.13, 0.0403, -0.1238],
      'scale': [1.1918, 1.1918, 1.1918]}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
