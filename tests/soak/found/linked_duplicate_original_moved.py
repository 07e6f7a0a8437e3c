"""Soak reproducer (fixed): Add, a linked duplicate, then the original moved: the copy off, status 'Not bound yet'.

Divergence at object_transform (pair 4): 2.07 of the diagonal off the twin (vertex 26, LBS). Found by dup4 on
Blender 3.4.1 (a soak run weighted to duplicates and undo, seed 759, step 7), on main at 009c9c5; it passes at
8c3b885, where the original took a helper too and the copy kept reading the shared mesh's last pose.

Cause: in the handler's round the original wrote the shared mesh first (3.4.1 lists it first), and Skin.update
skipped the copy as "a linked duplicate that agrees was just written" before it could take its helper; the copy
went on reading the original's result. Fixed: that skip no longer applies to an object that needs a helper.
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/linked_duplicate_original_moved.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'object_transform']
SCENE = {'rigs': [{'arm': False,
           'bones': 5,
           'helper': True,
           'id': 0,
           'keys': 0,
           'meshes': [{'after': 'SUBSURF',
                       'deformer': None,
                       'id': 0,
                       'kind': 'arm',
                       'method': 'LBS',
                       'parent': False,
                       'seed': 54810122,
                       'shape_keys': 2},
                      {'after': 'SUBSURF',
                       'deformer': 'DISPLACE',
                       'id': 1,
                       'kind': 'tube',
                       'method': 'DQS',
                       'parent': False,
                       'seed': 316629276,
                       'shape_keys': 0}],
           'seed': 700642105},
          {'arm': True,
           'bones': 3,
           'helper': True,
           'id': 1,
           'keys': 0,
           'meshes': [{'after': None,
                       'deformer': 'SIMPLE_DEFORM',
                       'id': 2,
                       'kind': 'blob',
                       'method': 'LBS',
                       'parent': True,
                       'seed': 697776601,
                       'shape_keys': 2},
                      {'after': None,
                       'deformer': None,
                       'id': 3,
                       'kind': 'tube',
                       'method': 'LBS',
                       'parent': True,
                       'seed': 131428024,
                       'shape_keys': 0}],
           'seed': 377000830}]}
STEPS = [['skin_add', {'pair': 0, 'via': 'api'}],
 ['skin_add', {'pair': 2, 'via': 'api'}],
 ['skin_add', {'pair': 3, 'via': 'api'}],
 ['undo', {'redo': False}],
 ['object_transform',
  {'loc': [-0.8548, -0.1827, -0.7334],
   'pair': 0,
   'rot': [0.3462, 0.109, 0.3228],
   'scale': [1.3984, 1.3984, 1.3984]}],
 ['duplicate', {'linked': True, 'new': 4, 'pair': 2}],
 ['delete', {'pair': 1}],
 ['object_transform',
  {'loc': [-1.4678, 1.4196, -0.5117],
   'pair': 2,
   'rot': [0.3445, 0.5262, 0.5338]}]]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
