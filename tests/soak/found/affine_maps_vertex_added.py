"""Soak reproducer: refusal at edit_mesh (pair 5).

0.0639 of the diagonal off the twin (vertex 42, DQS) while Skinlab reports 'affine map column holds 126 values, 129 needed': it names no cause present in this setup (setup: deformers_before)

Found on Blender 3.4.1, seed 4, step 11 of the session; shrunk to 2 steps (16 shrink trials).
Fixed: the AFFINE output's buffers now follow a vertex count changed in Edit Mode (stack's skins.py).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/affine_maps_vertex_added.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['refusal', 'edit_mesh']
SCENE = {'rigs': [{'arm': False,
                   'bones': 5,
                   'helper': False,
                   'id': 1,
                   'keys': 3,
                   'meshes': [{'after': None,
                               'deformer': 'SMOOTH',
                               'id': 5,
                               'kind': 'blob',
                               'method': 'DQS',
                               'parent': True,
                               'seed': 993575710,
                               'shape_keys': 0}],
                   'seed': 736250312}]}
STEPS = [
    ['skin_add', {'pair': 5, 'via': 'api'}],
    ['edit_mesh', {'action': 'add', 'co': [0.7227, 0.739, 0.3601], 'pair': 5}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
