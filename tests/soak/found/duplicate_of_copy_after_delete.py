"""Soak reproducer (fixed): Add, a linked duplicate, two plain duplicates of the copy, the copy deleted, a frame change:
the second plain duplicate off, status Skinning.

Divergence at frame_change (pair 9): 0.0107 of the diagonal off the twin (vertex 72, LBS); status 'Skinning 80
vertices with 5 bones (LBS)' (says skinning: a status that lies). Found by dup4 on Blender 5.2.2 (a soak run
weighted to duplicates and undo, seed 32, step 46), on main at 0d08eb7 (at 8c3b885 the same session crashed
Blender, the crash of linked_duplicate_undo_crash.py); shrunk to 6 steps (88 shrink trials).

Cause: a plain duplicate of a helper's owner copies its helper pointer. Once the owner was deleted, helper_of let
the duplicate adopt that helper ("renamed: still its own"), so it wrote the helper while its modifier read its own
mesh. Fixed (b6630d0): helper_of adopts a helper only when the object's Skinlab modifier reads it.
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/duplicate_of_copy_after_delete.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'frame_change']
SCENE = {'rigs': [{'arm': True,
                   'bones': 3,
                   'helper': True,
                   'id': 1,
                   'keys': 2,
                   'meshes': [{'after': None,
                               'deformer': 'CAST',
                               'id': 3,
                               'kind': 'tube',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 1057405523,
                               'shape_keys': 0}],
                   'seed': 916442785}]}
STEPS = [
    ['skin_add', {'pair': 3, 'via': 'api'}],
    ['duplicate', {'linked': True, 'new': 7, 'pair': 3}],
    ['duplicate', {'linked': False, 'new': 8, 'pair': 7}],
    ['duplicate', {'linked': False, 'new': 9, 'pair': 7}],
    ['delete', {'pair': 7}],
    ['frame_change', {'frame': 3}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
