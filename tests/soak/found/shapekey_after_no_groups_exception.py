"""Soak reproducer: exception at object_transform (pair 0).

a traceback on stderr (a handler?):
Error in bpy.app.handlers.depsgraph_update_post[0]:
Traceback (most recent call last):
  File "/var/tmp/ci-final2/build/skinlab/skin/driver.py", line 190, in on_depsgraph_update
    batch.frame(scene, depsgraph, only=touched_keys)
    ~~~~~~~~~~~^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^
  File "/var/tmp/ci-final2/build/skinlab/skin/batch.py", line 239, in frame
    driver.update(obj, depsgraph, force=force, written=written)
    ~~~~~~~~~~~~~^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^
  File "/var/tmp/ci-final2/build/skinlab/skin/driver.py", line 44, in update
    return skins.get(obj).update(obj, depsgraph, force, written)
           ~~~~~~~~~~~~~~~~~~~~~^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^
  File "/var/tmp/ci-final2/build/skinlab/skin/skins.py", line 474, in update
    self.write(obj, self.result(obj, method, matrices, depsgraph, state))
                    ~~~~~~~~~~~^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^
  File "/var/tmp/ci-final2/build/skinlab/skin/skins.py", line 342, in result
    return self.deform_frame(obj, method, matrices, depsgraph, self.out, state)
           ~~~~~~~~~~~~~~~~~^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^
  File "/var/tmp/ci-final2/build/skinlab/skin/skins.py", line 260, in deform_frame
    return self.deform(obj, method, matrices, out, values=state[1], depsgraph=depsgraph)
           ~~~~~~~~~~~^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^
  File "/var/tmp/ci-final2/build/skinlab/skin/skins.py", line 273, in deform
    return self._deform(obj, method, matrices, out, positions, values, depsgraph)
           ~~~~~~~~~~~~^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^^
  File "/var/tmp/ci-final2/build/skinlab/skin/skins.py", line 402, in _deform
    return self.bind.deform_shapes(native.context(), method, matrices, self.keys.shapes, values, out)
                                                                       ^^^^^^^^^^^^^^^^
AttributeError: 'NoneType' object has no attribute 'shapes'


An add-on exception in the depsgraph handler (skins.py _deform: self.keys is None, AttributeError 'shapes') after
the Armature modifier's vertex groups are turned off and a shape key is added by a script (found by the CI soak
on final main, 5.2.2).
Found on Blender 5.2.2, seed 2, step 94 of the session; shrunk to 5 steps (75 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/pending/shapekey_after_no_groups_exception.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['exception', 'object_transform']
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
    ['armature_option', {'option': 'no_groups', 'pair': 0}],
    ['shapekey_add',
     {'moves': [[11, -0.0687, 0.0193, 0.0097], [18, 0.0391, 0.0398, -0.0831], [29, 0.0456, 0.0152, -0.0858],
                [34, -0.0648, 0.0091, 0.0613], [37, 0.0796, 0.0597, 0.0823], [45, 0.0363, 0.062, -0.0925],
                [47, 0.0948, -0.0219, 0.0417], [50, 0.077, -0.0341, -0.0655], [53, -0.0426, -0.0688, 0.0973],
                [58, 0.0938, -0.0153, -0.0342], [61, -0.0503, 0.0028, -0.0661], [62, -0.0685, 0.0895, -0.0531],
                [63, 0.0749, -0.0283, 0.0529], [67, 0.0458, -0.0067, 0.0438], [87, 0.0619, -0.0233, 0.0474],
                [90, -0.0214, -0.0893, -0.0452], [92, -0.0493, 0.0462, -0.0176], [93, 0.0296, -0.028, 0.0095],
                [102, 0.0427, 0.0824, -0.0837], [107, 0.0639, 0.0452, 0.0066], [110, -0.0624, 0.0633, -0.0235],
                [116, 0.0762, 0.083, -0.0374], [119, 0.0047, 0.0813, -0.0067], [123, -0.0645, -0.0811, -0.0194],
                [126, -0.0567, 0.0139, -0.0228]],
      'name': 'Key89',
      'pair': 0,
      'value': 0.7273}],
    ['pose_edit',
     {'bone': 'Bone4', 'rig': 0, 'rot': [0.50197, -0.649, -0.06206, -0.5683], 'scale': [0.8264, 1.04, 1.1566]}],
    ['skin_add', {'pair': 0, 'via': 'operator'}],
    ['object_transform',
     {'loc': [1.4182, 0.1436, 0.2068],
      'pair': 0,
      'rot': [0.2237, -0.3034, 0.2546],
      'scale': [1.4471, 1.4471, 1.4471]}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
