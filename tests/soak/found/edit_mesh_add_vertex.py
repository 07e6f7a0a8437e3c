"""Soak reproducer (open): a loose vertex added in Edit Mode; Skinlab rebinds (129 vertices) but an old vertex is off,
status Skinning. Owner: dropin3.

Divergence at edit_mesh (pair 1).

0.0316 of the diagonal off the twin (vertex 6, DQS); status 'Skinning 129 vertices with 7 bones (DQS)' (says skinning: a status that lies)

Found on Blender 3.4.1, seed 3, step 12 of the session; shrunk to 2 steps (19 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/pending/edit_mesh_add_vertex.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'edit_mesh']
SCENE = {'rigs': [{'arm': True,
                   'bones': 5,
                   'helper': True,
                   'id': 0,
                   'keys': 0,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 1,
                               'kind': 'tube',
                               'method': 'DQS',
                               'parent': True,
                               'seed': 325606562,
                               'shape_keys': 2}],
                   'seed': 342308754}]}
STEPS = [
    ['skin_add', {'pair': 1, 'via': 'api'}],
    ['edit_mesh', {'action': 'add', 'co': [-0.2942, 0.8347, 0.2177], 'pair': 1}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
