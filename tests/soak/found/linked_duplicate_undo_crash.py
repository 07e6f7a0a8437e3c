"""Soak reproducer: crash at undo (pair None).

Blender died (exit -11) in step 39 (undo) of a shrink trial. Output's end:
         | WARNING New bone name collides with an existing vertex group name, vertex group names are unchanged. (Skin0.001::Renamed54.R)
00:14.898  reports          | WARNING New bone name collides with an existing vertex group name, vertex group names are unchanged. (Twin0.001::Renamed54.R)
00:15.051  blend            | Read blend: "/var/tmp/ci-final2/build/soak/tmp/24674/blank.blend"
00:15.411  blend            | Read blend: "/var/tmp/ci-final2/build/soak/tmp/24674/blank.blend"
00:15.751  blend            | Read blend: "/var/tmp/ci-final2/build/soak/tmp/24674/session.blend"
00:16.136  reports          | WARNING New bone name collides with an existing vertex group name, vertex group names are unchanged. (Twin0.001::Bone1.R)
00:16.279  blend            | Read blend: "/var/tmp/ci-final2/build/soak/tmp/24674/blank.blend"
00:16.779  blend            | Read blend: "/var/tmp/ci-final2/build/soak/tmp/24674/blank.blend"
00:17.104  blend            | Read blend: "/var/tmp/ci-final2/build/soak/tmp/24674/session.blend"
find_node_operation: Failed for (NTREE_OUTPUT, '')
add_node_handle_relation(Nodes Modifier) - Could not find op_from (OperationKey(type: NTREE_OUTPUT, component name: '', operation code: NTREE_OUTPUT))
find_node_operation: Failed for (NTREE_GEOMETRY_PREPROCESS, '')
add_node_handle_relation(Nodes Modifier) - Could not find op_from (OperationKey(type: NTREE_GEOMETRY_PREPROCESS, component name: '', operation code: NTREE_GEOMETRY_PREPROCESS))
Writing: /tmp/session.crash.txt


Blender itself crashes (no Skinlab frame in its backtrace) on 5.2.2 (segfault) and 4.3.2 (a glibc mutex
assertion), not on 3.4.1; without the skin_add step it does not crash. Skinlab gives a linked duplicate a
helper object and node group (output.ensure_helper): the first suspect, not yet confirmed.

Cause (dup4, checked on 4.3.2 and 5.2.2): the original (Skin0) had no helper after the duplicate and got one only
at its next write, which here came in the depsgraph handler right after the undo: a new node group (Object Info
of a new helper) set on an object that also exists in the step redo loads. Blender 4.3.2 and 5.2.2 crash at
that next undo step load (a plain bpy script does it too: after ed.undo(), a new node group with an Object Info
node set on a Nodes modifier, then ed.redo()). Fixed in output.needs_helper: of the objects sharing a mesh, the
original keeps its result on the mesh and only the copies get helpers, so the state right after the duplicate is
complete and an undo to it makes nothing.
Found on Blender 5.2.2, seed None, step 39 of the session; partly shrunk (time ran out) to 4 steps (35 shrink trials).
Run:  blender -b --factory-startup --python-exit-code 1 --python tests/soak/pending/linked_duplicate_undo_crash.py
      (it exits 1 while the failure is still there; tools/blender.sh run sid ... for the chroots)
"""
import os
import sys

_d = os.path.dirname(os.path.abspath(__file__))  # up to the checkout that holds tests/soak
while not os.path.exists(os.path.join(_d, "tests", "soak", "soak.py")) and _d != os.path.dirname(_d):
    _d = os.path.dirname(_d)
sys.path.insert(0, os.path.join(_d, "tests", "soak"))
import soak  # noqa: E402

EXPECT = ['crash', 'undo']
SCENE = {'rigs': [{'arm': False,
                   'bones': 4,
                   'helper': False,
                   'id': 0,
                   'keys': 0,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 0,
                               'kind': 'blob',
                               'method': 'LBS',
                               'parent': True,
                               'seed': 449677988,
                               'shape_keys': 0},
                              {'after': 'SUBSURF',
                               'deformer': None,
                               'id': 1,
                               'kind': 'blob',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 412812576,
                               'shape_keys': 2},
                              {'after': None,
                               'deformer': 'DISPLACE',
                               'id': 2,
                               'kind': 'blob',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 1018600930,
                               'shape_keys': 2}],
                   'seed': 135481912},
                  {'arm': True,
                   'bones': 5,
                   'helper': False,
                   'id': 1,
                   'keys': 3,
                   'meshes': [{'after': None,
                               'deformer': None,
                               'id': 3,
                               'kind': 'blob',
                               'method': 'LBS',
                               'parent': False,
                               'seed': 446496899,
                               'shape_keys': 0},
                              {'after': None,
                               'deformer': None,
                               'id': 4,
                               'kind': 'tube',
                               'method': 'LBS',
                               'parent': True,
                               'seed': 979817698,
                               'shape_keys': 0},
                              {'after': 'SUBSURF',
                               'deformer': None,
                               'id': 5,
                               'kind': 'blob',
                               'method': 'DQS',
                               'parent': True,
                               'seed': 209629819,
                               'shape_keys': 0}],
                   'seed': 424446189}]}
STEPS = [
    ['skin_add', {'pair': 0, 'via': 'api'}],
    ['duplicate', {'linked': True, 'new': 7, 'pair': 0}],
    ['frame_change', {'frame': 5}],
    ['undo', {'redo': True}],
]

if __name__ == "__main__":
    soak.reproduce(SCENE, STEPS)
