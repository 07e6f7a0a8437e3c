"""Soak reproducer (open): a shape key added by script (shape_key_add, its points set, a value) on a skinned mesh is
not picked up, status Skinning (on 4.3 and 5.2 too). Owner: dropin3.

Divergence at shapekey_add (pair 3).

0.0094 of the diagonal off the twin (vertex 41, LBS); status 'Skinning 104 vertices with 4 bones (LBS)' (says skinning: a status that lies)

Found on Blender 3.4.1, seed 2, step 78 of the session; shrunk to 2 steps (25 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/pending/shapekey_added_by_script.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'shapekey_add']
SCENE = {'rigs': [{'arm': False,
                   'bones': 4,
                   'helper': False,
                   'id': 1,
                   'keys': 1,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 3,
                               'kind': 'tube',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 772431397,
                               'shape_keys': 0}],
                   'seed': 858700314}]}
STEPS = [
    ['skin_add', {'pair': 3, 'via': 'api'}],
    ['shapekey_add',
     {'moves': [[4, -0.0175, -0.0169, 0.0441], [8, -0.0089, 0.0319, -0.0756], [11, 0.0405, -0.0456, 0.0821],
                [13, -0.0571, -0.0334, 0.0076], [17, -0.0215, 0.0051, 0.0848], [18, -0.0598, 0.0544, 0.0387],
                [20, 0.0572, -0.0105, -0.0091], [23, -0.0308, -0.0054, -0.0491], [25, -0.0618, -0.0048, -0.0616],
                [26, -0.0061, 0.0147, -0.0381], [28, -0.0659, 0.021, 0.072], [35, -0.0555, 0.0231, 0.0317],
                [37, 0.077, 0.0364, -0.0384], [40, -0.0585, 0.0674, -0.0402], [41, -0.0975, 0.0741, -0.0604],
                [59, -0.0374, -0.0362, -0.0488], [66, 0.0448, -0.0314, -0.0119], [69, -0.0161, 0.0667, -0.0963],
                [72, 0.016, -0.0736, -0.0699], [76, 0.0214, -0.0249, -0.087], [80, 0.0176, 0.0829, 0.029],
                [81, -0.0009, 0.0602, 0.0832], [87, -0.0697, -0.0401, 0.093], [88, 0.0852, -0.0594, 0.0407],
                [98, 0.0749, 0.0183, 0.0404]],
      'name': 'Key79',
      'pair': 3,
      'value': 0.2382}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
