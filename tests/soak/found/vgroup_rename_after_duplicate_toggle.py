"""Soak reproducer (fixed): Add, a duplicate, the add-on off and on, a vertex group renamed by script: off, status
Skinning.

Divergence at vgroup_rename (pair 7).

0.0189 of the diagonal off the twin (vertex 150, LBS); status 'Skinning 128 vertices with 5 bones (LBS)' (says skinning: a status that lies)

Fixed by 83c7782 (a new bind keeps the shape keys): checked by dup4, it fails at 8d4fbea (its parent; 3.4.1) and
at 209ca12 (3.4.1, 4.3.2), and passes at 83c7782 and on main from
0d08eb7 on 3.4.1, 4.3.2, 5.2.2.

Found on Blender 4.3.2, seed 7, step 10 of the session; shrunk to 4 steps (52 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/pending/vgroup_rename_after_duplicate_toggle.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'vgroup_rename']
SCENE = {'rigs': [{'arm': False,
                   'bones': 3,
                   'helper': True,
                   'id': 0,
                   'keys': 1,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 0,
                               'kind': 'blob',
                               'method': 'LBS',
                               'parent': True,
                               'seed': 124551738,
                               'shape_keys': 0}],
                   'seed': 132847736},
                  {'arm': False,
                   'bones': 5,
                   'helper': True,
                   'id': 1,
                   'keys': 1,
                   'meshes': [{'after': 'SUBSURF',
                               'deformer': None,
                               'id': 4,
                               'kind': 'tube',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 999872392,
                               'shape_keys': 2}],
                   'seed': 386046157}]}
STEPS = [
    ['skin_add', {'pair': 4, 'via': 'api'}],
    ['duplicate', {'linked': True, 'new': 7, 'pair': 4}],
    ['addon_toggle', {}],
    ['vgroup_rename', {'group': 0, 'pair': 0, 'to': 'Group26'}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
