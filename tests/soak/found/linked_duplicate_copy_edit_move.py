"""Soak reproducer (fixed): Add, a linked duplicate, then the copy's vertices moved in Edit Mode: an exception in the
depsgraph handler ("foreach_set(..) sequence length mismatch given 168, needed 0", from output.write_positions).

Exception at edit_mesh (pair 7). Found by dup4 on Blender 5.2.2 (a soak run weighted to duplicates and undo, seed
10, step 43), on main at 0d08eb7; shrunk to 3 steps (46 shrink trials).

Cause: since 84f5c13 the original of a linked duplicate keeps its result in the shared mesh's own attribute; while
the copy has that mesh in Edit Mode, the original (in Object Mode) was updated and wrote the mesh, whose attributes
are the edit mesh's then (0 elements through the API). Fixed (b6630d0): Skin.update pauses such an object until the
mesh leaves Edit Mode (obj.data.is_editmode with no helper), its rest and weights read again then.
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/linked_duplicate_copy_edit_move.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['exception', 'edit_mesh']
SCENE = {'rigs': [{'arm': True,
                   'bones': 5,
                   'helper': True,
                   'id': 0,
                   'keys': 1,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 2,
                               'kind': 'arm',
                               'method': 'DQS',
                               'parent': False,
                               'seed': 650913279,
                               'shape_keys': 1}],
                   'seed': 944136411}]}
STEPS = [
    ['skin_add', {'pair': 2, 'via': 'operator'}],
    ['duplicate', {'linked': True, 'new': 7, 'pair': 2}],
    ['edit_mesh',
     {'action': 'move', 'd': [0.0209, 0.1452, 0.1245], 'pair': 7, 'verts': [3, 4, 12, 14, 26, 36, 47, 50, 52]}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
