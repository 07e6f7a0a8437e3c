"""Soak reproducer (fixed): Add, plain and linked duplicates, then a plain duplicate of the linked copy: another
plain duplicate (pair 10) off, status Skinning.

Divergence at duplicate (pair 10): 0.336 of the diagonal off the twin (vertex 97, LBS). Found by dup4 on Blender
5.2.2 (a soak run weighted to duplicates and undo, seed 390, step 43), on main at b352c71 (at 8c3b885 the same
session crashed Blender); shrunk to 8 steps (89 shrink trials).

Cause: a plain Duplicate of an object whose mesh is shared leaves the NEW object on the old shared mesh and gives
the original the copy (Blender's twin side does the same). Here the new object (pair 11) came to share a mesh
with pair 10, which kept its result in that mesh's attribute; output.shares_attribute then made the one whose
name sorts first (the newcomer) the holder of the attribute, and pair 10 read the newcomer's result. Fixed: the
object that last wrote a shared mesh is remembered on it (output.claim_mesh), and a newcomer yields to it.
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/duplicate_moves_shared_mesh.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'duplicate']
SCENE = {'rigs': [{'arm': False,
                   'bones': 4,
                   'helper': False,
                   'id': 1,
                   'keys': 0,
                   'meshes': [{'after': None,
                               'deformer': 'CAST',
                               'id': 3,
                               'kind': 'arm',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 152136622,
                               'shape_keys': 0}],
                   'seed': 795223265}]}
STEPS = [
    ['skin_add', {'pair': 3, 'via': 'api'}],
    ['duplicate', {'linked': False, 'new': 5, 'pair': 3}],
    ['duplicate', {'linked': True, 'new': 8, 'pair': 3}],
    ['duplicate', {'linked': False, 'new': 9, 'pair': 5}],
    ['duplicate', {'linked': False, 'new': 10, 'pair': 3}],
    ['object_transform',
     {'loc': [1.2239, -0.6603, 0.1819],
      'pair': 8,
      'rot': [0.0796, -0.3186, 0.0324],
      'scale': [1.5243, 1.5243, 1.5243]}],
    ['delete', {'pair': 9}],
    ['duplicate', {'linked': False, 'new': 11, 'pair': 8}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
