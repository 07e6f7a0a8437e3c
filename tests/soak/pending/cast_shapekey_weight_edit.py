"""Soak reproducer: divergence at weight_edit (pair 3).

0.011 of the diagonal off the twin (vertex 59, LBS); status 'Skinning 104 vertices with 4 bones (LBS)' (says skinning: a status that lies)

Found on Blender 5.2.2, seed 450739309, step 116 of the session; shrunk to 5 steps (62 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python build/soak/long2/child002/found/5_2_2-divergence-weight_edit-seed450739309-step116.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'weight_edit']
SCENE = {'rigs': [{'arm': False,
                   'bones': 4,
                   'helper': True,
                   'id': 1,
                   'keys': 1,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 3,
                               'kind': 'tube',
                               'method': 'LBS',
                               'parent': True,
                               'seed': 446302384,
                               'shape_keys': 0}],
                   'seed': 616798704}]}
STEPS = [
    ['skin_add', {'pair': 3, 'via': 'api'}],
    ['shapekey_add',
     {'moves': [[0, -0.0055, -0.0528, 0.016], [1, -0.0727, -0.0331, -0.054], [3, 0.0716, 0.0359, 0.0389],
                [4, 0.0018, 0.0098, 0.0232], [5, 0.018, -0.0442, 0.0031], [7, -0.023, 0.0197, -0.0844],
                [8, 0.0859, -0.0259, -0.0542], [11, -0.0728, 0.0468, -0.0912], [12, 0.0408, -0.0495, -0.0119],
                [14, -0.0149, -0.0041, -0.0539], [20, -0.0804, -0.0084, -0.0277], [21, 0.0979, 0.0175, -0.0813],
                [28, 0.098, -0.0165, -0.0945], [33, 0.0484, 0.0456, -0.0366], [34, -0.0971, -0.0622, 0.0346],
                [38, 0.0288, -0.0623, -0.0929], [50, -0.0547, -0.0229, 0.0537], [53, 0.0031, 0.0475, -0.0553],
                [55, 0.0661, -0.0298, 0.0455], [61, 0.0502, -0.0149, 0.0688], [70, -0.0056, 0.0817, -0.0909],
                [72, -0.0247, -0.0632, 0.0474], [77, 0.0976, -0.0386, -0.0293], [78, 0.0594, -0.0518, -0.0406],
                [88, 0.0298, 0.0689, 0.088], [90, 0.0386, 0.0088, -0.0893], [93, 0.0751, 0.0862, -0.0843],
                [101, 0.0863, 0.019, -0.0464], [102, -0.0724, -0.0515, -0.0655], [104, -0.0523, 0.0391, 0.0352]],
      'name': 'Key26',
      'pair': 3,
      'value': 0.5485}],
    ['modifier_add', {'name': 'Mod294', 'pair': 3, 'type': 'CAST', 'u': 0.8445, 'where': 'first'}],
    ['shapekey_value', {'key': 1, 'pair': 3, 'value': 0.6484}],
    ['weight_edit', {'group': 2, 'mode': 'OBJECT', 'pair': 3, 'weights': [[59, 0.5677]]}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
