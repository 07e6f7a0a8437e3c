"""Soak reproducer (fixed): on the COPY of a linked duplicate, 'Before' (Displace) moved below the Armature
modifier: the ORIGINAL off, status Skinning.

Cause: the copy's plan went from AFFINE to ABSOLUTE, and stack.use_output removed the affine maps from the
copy's own mesh as well as its helper's: that mesh is shared, and the original (no helper) read its maps
there. use_output now leaves obj.data alone when another object keeps its result there
(output.shares_attribute). Fails on 3.4.1, 4.3.2, 5.2.2 before the fix; passes since.

Divergence at modifier_move (pair 5).

0.293 of the diagonal off the twin (vertex 6, DQS); status 'Skinning 42 vertices with 4 bones (DQS)' (says skinning: a status that lies)

Found on Blender 5.2.2, seed 593949782, step 10 of the session; shrunk to 3 steps (26 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/linked_duplicate_modifier_move_2.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'modifier_move']
SCENE = {'rigs': [{'arm': False,
                   'bones': 4,
                   'helper': False,
                   'id': 1,
                   'keys': 2,
                   'meshes': [{'after': None,
                               'deformer': 'DISPLACE',
                               'id': 5,
                               'kind': 'blob',
                               'method': 'DQS',
                               'parent': True,
                               'seed': 849818002,
                               'shape_keys': 2}],
                   'seed': 854828322}]}
STEPS = [
    ['skin_add', {'pair': 5, 'via': 'api'}],
    ['duplicate', {'linked': True, 'new': 6, 'pair': 5}],
    ['modifier_move', {'by': 1, 'name': 'Before', 'pair': 6}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
