"""Soak reproducer: Add on a skin with a Cast before (AFFINE maps), two vertices deleted in Edit Mode, the Detach
preference set, a frame change: error "168 floats for 54 vertices" (names no cause) and the result off.
Fixed by 30616d3: the AFFINE output's buffers follow a vertex count changed in Edit Mode (stack).

Refusal at frame_change (pair 2).

1 of the diagonal off the twin (vertex 49, LBS) while Skinlab reports "168 floats for 54 vertices of 'Skin2Mesh'": it names no cause present in this setup (setup: deformers_before)

Found on Blender 5.2.2, seed 905078808, step 46 of the session; partly shrunk (time ran out) to 4 steps (21 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/vertex_delete_then_frame.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['refusal', 'frame_change']
SCENE = {'rigs': [{'arm': True,
                   'bones': 3,
                   'helper': True,
                   'id': 0,
                   'keys': 3,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 0,
                               'kind': 'tube',
                               'method': 'DQS',
                               'parent': False,
                               'seed': 660647768,
                               'shape_keys': 0},
                              {'after': None,
                               'deformer': None,
                               'id': 1,
                               'kind': 'tube',
                               'method': 'DQS',
                               'parent': False,
                               'seed': 249200011,
                               'shape_keys': 0},
                              {'after': None,
                               'deformer': 'CAST',
                               'id': 2,
                               'kind': 'arm',
                               'method': 'LBS',
                               'parent': True,
                               'seed': 7429195,
                               'shape_keys': 0}],
                   'seed': 109808041},
                  {'arm': True,
                   'bones': 4,
                   'helper': False,
                   'id': 1,
                   'keys': 3,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 3,
                               'kind': 'arm',
                               'method': 'LBS',
                               'parent': True,
                               'seed': 666662622,
                               'shape_keys': 0},
                              {'after': None,
                               'deformer': None,
                               'id': 4,
                               'kind': 'tube',
                               'method': 'DQS',
                               'parent': False,
                               'seed': 72651325,
                               'shape_keys': 1}],
                   'seed': 202926320}]}
STEPS = [
    ['skin_add', {'pair': 2, 'via': 'api'}],
    ['edit_mesh', {'action': 'delete', 'pair': 2, 'verts': [2, 41]}],
    ['preference_detach', {'detach': False}],
    ['frame_change', {'frame': 20}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
