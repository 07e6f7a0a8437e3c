"""Soak reproducer (fixed): on the COPY of a linked duplicate, the Armature modifier moved above 'Before'
(Smooth): the ORIGINAL off, status Skinning.

Cause: the copy's plan went from AFFINE to ABSOLUTE, and stack.use_output removed the affine maps from the
copy's own mesh as well as its helper's: that mesh is shared, and the original (no helper) read its maps
there. use_output now leaves obj.data alone when another object keeps its result there
(output.shares_attribute). Fails on 3.4.1, 4.3.2, 5.2.2 before the fix; passes since.

Divergence at modifier_move (pair 4).

0.661 of the diagonal off the twin (vertex 100, LBS); status 'Skinning 104 vertices with 6 bones (LBS)' (says skinning: a status that lies)

Found on Blender 5.2.2, seed 879049722, step 76 of the session; shrunk to 3 steps (50 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/linked_duplicate_modifier_move.py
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
SCENE = {'rigs': [{'arm': True,
                   'bones': 4,
                   'helper': False,
                   'id': 1,
                   'keys': 2,
                   'meshes': [{'after': None,
                               'deformer': 'SMOOTH',
                               'id': 4,
                               'kind': 'tube',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 717807007,
                               'shape_keys': 0}],
                   'seed': 1045240283}]}
STEPS = [
    ['skin_add', {'pair': 4, 'via': 'api'}],
    ['duplicate', {'linked': True, 'new': 6, 'pair': 4}],
    ['modifier_move', {'by': -1, 'name': 'Armature', 'pair': 6}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
