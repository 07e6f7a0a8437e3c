"""Soak reproducer: add-on off and on, the Armature modifier renamed, undo, Remove: Blender's own skinning is not
back (off 0.17).

Found with a link_override step before the add-on toggle; that step was dropped by hand when the tester stopped
renaming an override's modifiers that come from its library (their name is read-only in the UI, and Blender opens a
file saved after such a rename with the modifier twice). Without it the bug is the same: it fails at the rename on
the code before its fix (f427b29), on 3.4.1 and 5.2.2.

Cause: while the add-on is off, Blender's Armature modifier shows (handed over); renamed then, the take-back did not
find it (by id or place, a modifier that shows was taken for another one), so Skinlab's modifier came back on over a
live Armature modifier (skinned twice), and an undo step written while the add-on was off stayed handed over. Fixed:
the take-back finds the renamed modifier (it must deform by Skinlab's rig), undo takes handed-over objects back,
Remove takes one back before it reads the eye.

Divergence at skin_remove (pair 2).

0.168 of the diagonal off the twin (vertex 152, LBS) with Skinlab off (the skin side should be Blender's own skinning again)

Found on Blender 3.4.1, seed 3, step 348 of the session; shrunk to 6 steps (62 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/found/addon_toggle_rename_undo_remove.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['divergence', 'skin_remove']
SCENE = {'rigs': [{'arm': True,
                   'bones': 3,
                   'helper': False,
                   'id': 1,
                   'keys': 2,
                   'meshes': [{'after': 'SUBSURF',
                               'deformer': None,
                               'id': 2,
                               'kind': 'arm',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 916835693,
                               'shape_keys': 0}],
                   'seed': 904409541}]}
STEPS = [
    ['skin_add', {'pair': 2, 'via': 'api'}],
    ['addon_toggle', {}],
    ['modifier_rename', {'name': 'Armature', 'pair': 2, 'to': 'Armature.32'}],
    ['undo', {'redo': False}],
    ['skin_remove', {'pair': 2, 'via': 'operator'}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
