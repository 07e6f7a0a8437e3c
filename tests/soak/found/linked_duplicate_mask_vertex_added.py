"""Soak reproducer: refusal at edit_mesh (pair 7).

0.245 of the diagonal off the twin (vertex 128, DQS) while Skinlab reports 'mask holds 128 values, 129 needed': the add-on claims to support it (armature_options)

Found on Blender 5.2.2, seed 205510898, step 51 of the session; shrunk to 4 steps (43 shrink trials).
Fixed by 4efec87 (Skin.prepare reads the mask again at a geometry update, GROUPS): the copy of a linked duplicate
with a mask kept the mask of the vertex count before the original added a vertex in Edit Mode. Long soak run
(code at d39db99); fails at 73b63e1 on 4.3.2 and 5.2.2 (passes there on 3.4.1), passes at 4efec87 on all three.
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/linked_duplicate_mask_vertex_added.py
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
                   'helper': True,
                   'id': 2,
                   'keys': 0,
                   'meshes': [{'after': 'SUBSURF',
                               'deformer': None,
                               'id': 5,
                               'kind': 'arm',
                               'method': 'DQS',
                               'parent': True,
                               'seed': 479305892,
                               'shape_keys': 2}],
                   'seed': 931268374}]}
STEPS = [
    ['armature_option', {'group': 'Stray', 'invert': False, 'option': 'mask', 'pair': 5}],
    ['skin_add', {'pair': 5, 'via': 'api'}],
    ['duplicate', {'linked': True, 'new': 7, 'pair': 5}],
    ['edit_mesh', {'action': 'add', 'co': [0.2104, -0.9974, -0.2443], 'pair': 5}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
