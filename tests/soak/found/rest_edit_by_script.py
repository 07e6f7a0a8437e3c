"""Soak reproducer: divergence at rest_edit (pair 1).

0.00708 of the diagonal off the twin (vertex 87, DQS); status 'Skinning 128 vertices with 7 bones (DQS)' (says skinning: a status that lies)

Found on Blender 3.4.1, seed 1, step 57 of the session; shrunk to 2 steps (30 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/pending/rest_edit_by_script.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'rest_edit']
SCENE = {'rigs': [{'arm': True,
                   'bones': 5,
                   'helper': False,
                   'id': 0,
                   'keys': 1,
                   'meshes': [{'after': 'SUBSURF',
                               'deformer': None,
                               'id': 1,
                               'kind': 'tube',
                               'method': 'DQS',
                               'parent': False,
                               'seed': 4522707,
                               'shape_keys': 0}],
                   'seed': 219531151}]}
STEPS = [
    ['skin_add', {'pair': 1, 'via': 'api'}],
    ['rest_edit',
     {'mode': 'SCULPT',
      'moves': [[87, -0.0605, 0.0052, 0.0357], [156, 0.0159, 0.0941, -0.0328], [209, 0.0243, 0.0949, 0.0399],
                [230, 0.0935, -0.0865, 0.0975], [236, -0.0505, 0.0934, -0.0418], [264, -0.0958, 0.0443, -0.0688],
                [271, 0.0558, -0.0205, -0.0459], [307, -0.0644, -0.0853, 0.0552], [317, -0.098, 0.0825, 0.0597],
                [342, -0.0178, 0.037, -0.0393], [359, -0.0076, -0.0481, -0.0661], [364, 0.0021, -0.0458, -0.0803],
                [381, 0.0181, -0.086, -0.0866], [427, -0.0115, -0.0672, 0.042], [479, -0.0677, -0.0814, 0.0272]],
      'pair': 1,
      'via': 'foreach'}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
