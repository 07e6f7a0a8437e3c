"""Soak reproducer: divergence at weight_edit (pair 0).

0.0268 of the diagonal off the twin (vertex 7, LBS); status 'Skinning 80 vertices with 3 bones (LBS)' (says skinning: a status that lies)

Found on Blender 5.2.2, seed 477831014, step 149 of the session; shrunk to 3 steps (49 shrink trials).
Fixed in addon/skin/skins.py (Skin.prepare): the mask weights (an Armature modifier's Vertex Group) were read again
only after Weight Paint / Edit Mode / undo, not when a script set weights (a geometry update, GROUPS): the mask
kept the old weights. Long soak run (code at d39db99); fails at 60a40f6, passes with the fix on 3.4.1, 4.3.2, 5.2.2.
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/mask_weight_edit_by_script.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'weight_edit']
SCENE = {'rigs': [{'arm': False,
                   'bones': 3,
                   'helper': True,
                   'id': 0,
                   'keys': 1,
                   'meshes': [{'after': 'SUBSURF',
                               'deformer': None,
                               'id': 0,
                               'kind': 'arm',
                               'method': 'LBS',
                               'parent': True,
                               'seed': 4122570,
                               'shape_keys': 0}],
                   'seed': 527568982}]}
STEPS = [
    ['skin_add', {'pair': 0, 'via': 'api'}],
    ['armature_option', {'group': 'Bone2', 'invert': False, 'option': 'mask', 'pair': 0}],
    ['weight_edit',
     {'group': 2,
      'mode': 'OBJECT',
      'pair': 0,
      'weights': [[5, -1], [7, 0.9004], [9, 0.2295], [30, 0.9407], [32, -1], [38, 0.7749], [48, 0.963],
                  [76, 0.4652], [78, 0.2732]]}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
