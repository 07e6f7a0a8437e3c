"""Soak reproducer (fixed): Add, a linked duplicate, then an Edit Mode edit of the shared mesh: error "366 position
floats for 128 vertices of 'Skin0.001 (Skinlab)'" (the helper; names no cause), result off.

Refusal at edit_mesh (pair 1).

0.126 of the diagonal off the twin (vertex 45, DQS) while Skinlab reports "366 position floats for 128 vertices of 'Skin0.001 (Skinlab)'": it names no cause present in this setup (setup: linked_duplicates, shared_mesh)

Cause (dup4): the copy's helper kept the old vertex count after 6 vertices of the shared mesh were deleted in Edit
Mode (only Add remade a helper at a new count), so the write refused. Fixed: Skin.write gives the helper the mesh's
vertex count first (output.fit_helper, in place: the same helper object and node group).

Found on Blender 3.4.1, seed 2, step 135 of the session; shrunk to 3 steps (85 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/pending/linked_duplicate_edit_mesh.py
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
SCENE = {'rigs': [{'arm': True,
                   'bones': 5,
                   'helper': True,
                   'id': 0,
                   'keys': 0,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 0,
                               'kind': 'tube',
                               'method': 'DQS',
                               'parent': True,
                               'seed': 455736430,
                               'shape_keys': 0}],
                   'seed': 781715036}]}
STEPS = [
    ['skin_add', {'pair': 0, 'via': 'api'}],
    ['duplicate', {'linked': True, 'new': 1, 'pair': 0}],
    ['edit_mesh', {'action': 'delete', 'pair': 1, 'verts': [22, 23, 33, 47, 58, 85]}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
