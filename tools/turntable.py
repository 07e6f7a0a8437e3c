"""Render a side-by-side comparison of skinning methods on one character: a thin front end to the add-on's
comparison renderer (addon/compare/render.py, shipped as skinlab.compare).

    blender -b --factory-startup --python-exit-code 1 --python tools/turntable.py -- \\
        --input FILE|arm --out DIR [--methods lbs,dqs,heat] [--heat dqs:lbs] [--heat-scale 5%|LENGTH]
        [--heat-per-frame] [--action NAME] [--frame N] [--pose P] [--clip] [--closeup BONE|auto]
        [--view auto|bend|twist] [--bend DEG] [--twist DEG] [--sweep bend|twist] [--orbit-frames N]
        [--frames START:END] [--engine workbench|eevee|cycles] [--resolution WxH] [--preview]
        [--azimuth DEG] [--elevation DEG] [--fps N] [--no-video]

Jobs (one a run):
  default       a full orbit, --orbit-frames frames (120: 5 s at 24 fps) -> DIR/turntable.mp4
  --sweep K     the joint (--closeup BONE, default the elbow) bends or twists from 0 to --bend/--twist, the camera
                still -> DIR/sweep.mp4
  --clip        the armature's action (--action NAME, default its own or the file's first), every frame of it
                -> DIR/clip.mp4
  --closeup B   one sheet of the joint at bone B's head ('auto': the elbow): the methods close up, where the joint
                is on the character, and the cross-section through it (rest, LBS, DQS, CoR)
Every job writes DIR/frames/frame_NNNN.png, DIR/contact_sheet.png (fits 1920x1080) and DIR/info.json.
Methods: lbs, dqs, blend, cor (Skinlab), armature (Blender's Armature modifier, Preserve Volume on), armature-lbs
(Preserve Volume off), heat (--heat A:B, the first coloured by its distance to the second: one scale for the
whole job, --heat-scale, unless --heat-per-frame). --frames renders part of the frames (a farm job); the run that
finds every frame present writes the contact sheet and the video. --preview: small tiles and 24 orbit frames.
--pose is 'bone=rx,ry,rz;...' in degrees (bone-local XYZ Euler) or, for the arm, rest|bend120|twist180|bend90twist90.
"""
import argparse
import importlib
import os
import sys
import time

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from comparison import load, methods  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
KEYS = ('lbs', 'dqs', 'blend', 'cor', 'armature', 'armature-lbs')


def parse_args(argv):
    p = argparse.ArgumentParser(prog='turntable.py', description=__doc__.split('\n\n')[0])
    p.add_argument('--input', required=True, help='a .blend/.glb/.gltf/.fbx, a Pinocchio .obj, or "arm"')
    p.add_argument('--out', required=True, help='output folder')
    p.add_argument('--methods', default='lbs,dqs,heat', help='comma list of %s, heat' % ', '.join(KEYS))
    p.add_argument('--heat', default='dqs:lbs', help='A:B: the heat column shows A coloured by its distance to B')
    p.add_argument('--heat-scale', default='5%',
                   help="the distance shown red: N%% of the character's height, or a length in scene units")
    p.add_argument('--heat-per-frame', action='store_true',
                   help='each frame colours up to its own largest distance (the legend says so)')
    p.add_argument('--action', help='action to play on the armature')
    p.add_argument('--frame', type=int, help='scene frame to pose the character at')
    p.add_argument('--pose', help="'bone=rx,ry,rz;...' degrees, or an arm pose name")
    p.add_argument('--clip', action='store_true', help='play the animation clip side by side (fixed camera)')
    p.add_argument('--closeup', help="close up on this bone's joint (its head); auto = the elbow")
    p.add_argument('--view', default='auto', choices=('auto', 'bend', 'twist'), help='the close-up camera')
    p.add_argument('--bend', type=float, help='bend the joint (--closeup, or the elbow) by this many degrees')
    p.add_argument('--twist', type=float, help='twist the joint (--closeup, or the elbow) by this many degrees')
    p.add_argument('--sweep', choices=('bend', 'twist'), help='animate the joint from 0 to --bend / --twist')
    p.add_argument('--orbit-frames', type=int, help='frames of the orbit or sweep (default 120 and 48)')
    p.add_argument('--frames', help='START:END, the part of the frames to render (1-based, inclusive)')
    p.add_argument('--engine', default='workbench', choices=('workbench', 'eevee', 'cycles'))
    p.add_argument('--resolution', help='WxH of one column (default: sized for review, or --preview)')
    p.add_argument('--preview', action='store_true', help='small and fast: 240-pixel columns, 24 orbit frames')
    p.add_argument('--samples', type=int, default=16, help='EEVEE/Cycles samples')
    p.add_argument('--azimuth', type=float, default=-90.0, help='first view, degrees (-90: from -Y, the front)')
    p.add_argument('--elevation', type=float, default=12.0)
    p.add_argument('--fps', type=int, default=24)
    p.add_argument('--no-video', action='store_true', help='skip the video (frames and contact sheet only)')
    a = p.parse_args(argv)
    a.tile = None
    if a.resolution:
        try:
            w, h = (int(v) for v in a.resolution.lower().split('x'))
        except ValueError:
            p.error('--resolution wants WxH, e.g. 320x240')
        if not (16 <= w <= 4096 and 16 <= h <= 4096):
            p.error('--resolution out of range 16..4096')
        a.tile = (w, h)
    a.keys = [k.strip() for k in a.methods.split(',') if k.strip()]
    bad = [k for k in a.keys if k not in KEYS + ('heat',)]
    if not a.keys or bad:
        p.error('unknown or no method(s) %s; choose from %s, heat' % (', '.join(bad), ', '.join(KEYS)))
    try:
        a.heat_pair = tuple(k.strip() for k in a.heat.split(':'))
        assert len(a.heat_pair) == 2 and all(k in KEYS for k in a.heat_pair)
    except AssertionError:
        p.error('--heat wants A:B of %s' % ', '.join(KEYS))
    t = a.heat_scale.strip()
    try:
        v = float(t[:-1]) if t.endswith('%') else float(t)
        assert v > 0
    except (ValueError, AssertionError):
        p.error("--heat-scale wants N%% or a positive length, got %r" % a.heat_scale)
    if a.sweep and getattr(a, a.sweep) is None:
        p.error('--sweep %s needs --%s DEGREES (the end angle)' % (a.sweep, a.sweep))
    if sum(map(bool, (a.sweep, a.clip, a.closeup and not a.sweep))) > 1:
        p.error('one job a run: --sweep, --clip or --closeup')
    if a.orbit_frames is None:
        a.orbit_frames = (12 if a.preview else 48) if a.sweep else (24 if a.preview else 120)
    if a.orbit_frames < 1:
        p.error('--orbit-frames must be >= 1')
    a.first, a.last = 1, None
    if a.frames:
        try:
            s, e = a.frames.split(':')
            a.first, a.last = int(s or 1), (int(e) if e else None)
        except ValueError:
            p.error('--frames wants START:END')
        if a.first < 1 or (a.last is not None and a.last < a.first):
            p.error('--frames %s is not a range of frames from 1' % a.frames)
        if not a.clip and (a.last or a.first) > a.orbit_frames:
            p.error('--frames %s outside 1:%d' % (a.frames, a.orbit_frames))
    return a


def find_action(name):
    act = bpy.data.actions.get(name)
    if act is None:  # importers add suffixes (glTF in 3.4: 'Walk_root'): accept one unambiguous prefix
        hits = [x for x in bpy.data.actions if x.name.startswith(name)]
        act = hits[0] if len(hits) == 1 else None
    if act is None:
        names = ', '.join(x.name for x in bpy.data.actions) or 'none'
        raise load.InputError('no action %r (the file has: %s)' % (name, names))
    return act


def pose_character(a, rig, compare):
    """Pose the character as the arguments say; returns (title text of the pose, clip name or None)."""
    J, compat = compare.joint, compare.compat
    scene = bpy.context.scene
    act = None
    if a.action:
        act = find_action(a.action)
        compat.assign_action(rig, act)
    elif a.clip:
        act = rig.animation_data.action if rig.animation_data else None
        if act is None and bpy.data.actions:
            act = bpy.data.actions[0]
            compat.assign_action(rig, act)
        if act is None:
            raise load.InputError('--clip: %s has no animation clip' % a.input)
    if act is not None and a.frame is None:
        a.frame = int(act.frame_range[0])
    if a.frame is not None:
        scene.frame_set(a.frame)
    a.action_obj = act
    joint_move = a.bend is not None or a.twist is not None
    pose = load.parse_pose(a.pose if a.pose else ('twist180' if a.input == 'arm' and not joint_move
                                                  and not a.clip else ''))
    what = []
    if (pose or joint_move) and not a.action and a.frame is None:
        J.rest_pose(rig)  # a pose alone: everything else at rest
        what.append('rest pose')
    elif a.frame is not None and not a.clip:
        own = act or (rig.animation_data.action if rig.animation_data else None)
        what.append(('clip \u201c%s\u201d frame %d' % (own.name, a.frame)) if own else 'frame %d' % a.frame)
    a.joint = None
    if joint_move or a.closeup:
        bone = a.closeup if a.closeup and a.closeup != 'auto' else J.find_elbow(rig)
        if bone is None or bone not in rig.data.bones:
            raise load.InputError('no joint %r to close up on (bones: %s); name one with --closeup BONE'
                                  % (a.closeup or 'elbow', ', '.join(b.name for b in rig.data.bones)))
        a.joint = bone
    if pose:
        if rig.animation_data:
            rig.animation_data.action = None  # freeze the evaluated frame: the action must not overwrite it
        load.apply_pose(rig, pose)
        what.append(', '.join('%s %s' % (k, '(%g, %g, %g)\u00b0' % v) for k, v in pose.items()))
    if joint_move:
        if rig.animation_data and not a.sweep:
            rig.animation_data.action = None
        if not a.sweep:
            J.bend_twist(rig, a.joint, a.bend or 0.0, a.twist or 0.0)
        moves = [(k, v) for k, v in (('bend', a.bend), ('twist', a.twist)) if v is not None]
        what.append('%s %s' % (a.joint, ', '.join(
            ('%s 0\u00b0 to %g\u00b0' % (k + 'ing', v)) if a.sweep == k else
            ('%s %g\u00b0' % ({'bend': 'bent', 'twist': 'twisted'}[k], v)) for k, v in moves)))
    return '; '.join(what) or None, (act.name if a.clip and act else None)


def attribution(path):
    """The data/README.md rows that name the input file (or its folder), so the output carries its license."""
    path = os.path.abspath(path)
    data = os.path.join(REPO, 'data')
    if not path.startswith(data + os.sep):
        return None
    rel = os.path.relpath(path, data).replace(os.sep, '/')
    keys = [rel] + ['/'.join(rel.split('/')[:k]) + '/' for k in range(1, rel.count('/') + 1)]
    with open(os.path.join(data, 'README.md'), encoding='utf-8') as f:
        lines = f.readlines()
    rows = [ln for ln in lines if ln.startswith('| ') and any('| %s |' % k in ln for k in keys)]
    head = [ln for ln in lines if ln.startswith('| file')][:1]
    if not rows:
        return None
    return ("Input: data/%s, made by other people (from Skinlab's data/README.md):\n\n" % rel
            + ''.join(head) + '|---|---|---|---|---|\n' + ''.join(rows))


def main(argv):
    a = parse_args(argv)
    t0 = time.perf_counter()
    os.makedirs(a.out, exist_ok=True)
    meshes, rig = load.load(a.input if a.input == 'arm' else os.path.abspath(a.input))
    sk = methods.load_skinlab(required=True)
    compare = importlib.import_module(sk.__name__ + '.compare')
    R = compare.render
    pose_text, clip_name = pose_character(a, rig, compare)
    source = 'procedural arm (tools/comparison/arm.py)' if a.input == 'arm' else os.path.basename(a.input)
    subject = R.Subject(meshes, rig, source=source, clip=clip_name, pose=pose_text)
    opt = R.Options(methods=tuple(a.keys), heat=a.heat_pair, heat_scale=a.heat_scale,
                    heat_per_frame=a.heat_per_frame, engine=a.engine, samples=a.samples, preview=a.preview,
                    tile=a.tile, elevation=a.elevation, azimuth=a.azimuth, fps=a.fps, video=not a.no_video)
    print('turntable: %s, %d vertices, columns %s, engine %s, pose %s'
          % (a.input, sum(len(m.data.vertices) for m in meshes), ', '.join(a.keys), a.engine, pose_text))
    if a.sweep:
        n = a.orbit_frames
        J = compare.joint

        def pose(i, _scene):
            u = (i - 1) / max(1, n - 1)
            bend = (a.bend or 0.0) * (u if a.sweep == 'bend' else 1.0)
            twist = (a.twist or 0.0) * (u if a.sweep == 'twist' else 1.0)
            J.bend_twist(rig, a.joint, bend, twist)
            return '%s %.0f\u00b0' % (a.sweep, bend if a.sweep == 'bend' else twist)
        R.sequence(subject, opt, a.out, n, pose, 'sweep', a.first, a.last, 'sweep.mp4')
    elif a.clip:
        f0, f1 = (int(v) for v in a.action_obj.frame_range)
        R.clip(subject, opt, a.out, range(f0, f1 + 1), a.first, a.last)
    elif a.closeup:
        view = a.view
        if view == 'auto' and (a.bend is not None) != (a.twist is not None):
            view = 'bend' if a.bend is not None else 'twist'  # the move asked for; else the pose decides
        R.closeup(subject, opt, a.out, a.joint, view)
    else:
        R.turntable(subject, opt, a.out, a.orbit_frames, a.first, a.last)
    text = attribution(a.input) if a.input != 'arm' else None
    if text:
        with open(os.path.join(a.out, 'ATTRIBUTION.md'), 'w', encoding='utf-8') as f:
            f.write(text)
    print('turntable done in %.1fs: %s' % (time.perf_counter() - t0, os.path.abspath(a.out)))


if __name__ == '__main__':
    argv = sys.argv[sys.argv.index('--') + 1:] if '--' in sys.argv else []
    try:
        main(argv)
    except Exception as e:  # bad input says what to fix; anything else is a bug and keeps its traceback
        expected = isinstance(e, (load.InputError, RuntimeError, ValueError)) or type(e).__name__ in (
            'SkinlabError', 'PinocchioError')
        if not expected:
            raise
        print('turntable.py: error: %s' % e, file=sys.stderr)
        sys.exit(2)
