"""Render an LBS-vs-DQS comparison: one copy of a character per method, side by side, the camera orbiting 360.

    blender -b --factory-startup --python-exit-code 1 --python tools/turntable.py -- \
        --input FILE|arm --methods lbs,dqs[,blend][,cor][,armature][,heat] --out DIR [--action NAME] [--frame N] [--pose P]
        [--frames START:END] [--orbit-frames N] [--engine workbench|eevee|cycles] [--resolution WxH]
        [--closeup BONE|auto] [--bend DEG] [--twist DEG] [--sweep bend|twist] [--azimuth DEG]
        [--backend auto|skinlab|armature] [--fps N] [--no-video]

Each column is rendered alone from the same orbiting camera with its label, and the tiles are joined into
DIR/frames/frame_NNNN.png (orbit frame N, 1-based). --frames renders only part of the orbit (a farm job);
the call that finds every orbit frame present writes DIR/contact_sheet.png and DIR/turntable.mp4.
--closeup frames a joint (the elbow with 'auto') instead of the whole character, one frame unless
--orbit-frames says otherwise. 'heat' is a column: the DQS result coloured by its distance to LBS.
--bend/--twist pose the --closeup joint (default the elbow) from rest; --sweep animates that joint from 0 to
the angle over the frames with the camera still (DIR/sweep.mp4) instead of orbiting.
--pose is 'bone=rx,ry,rz;...' in degrees (bone-local XYZ Euler) or, for the arm, rest|bend120|twist180|bend90twist90.
"""
import argparse
import math
import os
import sys
import time

import bpy
from mathutils import Vector

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from comparison import images, load, measure, methods, stage  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def parse_args(argv):
    p = argparse.ArgumentParser(prog='turntable.py', description=__doc__.split('\n\n')[0])
    p.add_argument('--input', required=True, help='a .blend/.glb/.gltf/.fbx, a Pinocchio .obj, or "arm"')
    p.add_argument('--methods', default='lbs,dqs',
                   help='comma list of lbs, dqs, blend, cor (Skinlab only), armature, armature-lbs, heat')
    p.add_argument('--out', required=True, help='output folder')
    p.add_argument('--action', help='action to play on the armature')
    p.add_argument('--frame', type=int, help='scene frame to pose the character at')
    p.add_argument('--pose', help="'bone=rx,ry,rz;...' degrees, or an arm pose name")
    p.add_argument('--frames', help='START:END, the part of the orbit to render (1-based, inclusive)')
    p.add_argument('--orbit-frames', type=int, help='frames in the full orbit (default 36, close-ups 1)')
    p.add_argument('--engine', default='workbench', choices=stage.ENGINES)
    p.add_argument('--resolution', default='320x240', help='WxH of one column')
    p.add_argument('--samples', type=int, default=16, help='EEVEE/Cycles samples')
    p.add_argument('--closeup', help='frame this bone\'s joint (its head) instead of the whole character; auto = elbow')
    p.add_argument('--bend', type=float, help='bend the --closeup joint (or the elbow) by this many degrees')
    p.add_argument('--twist', type=float, help='twist the --closeup joint (or the elbow) by this many degrees')
    p.add_argument('--sweep', choices=('bend', 'twist'),
                   help='instead of orbiting, animate the joint from 0 to the --bend / --twist angle (fixed camera)')
    p.add_argument('--azimuth', type=float,
                   help='start azimuth in degrees (default -90: camera at -Y; a bent close-up: side on)')
    p.add_argument('--elevation', type=float, default=12.0)
    p.add_argument('--backend', default='auto', choices=('auto', 'skinlab', 'armature'))
    p.add_argument('--fps', type=int, default=12)
    p.add_argument('--no-video', action='store_true', help='skip the contact sheet and the video')
    a = p.parse_args(argv)
    try:
        w, h = (int(v) for v in a.resolution.lower().split('x'))
    except ValueError:
        p.error('--resolution wants WxH, e.g. 320x240')
    if not (8 <= w <= 4096 and 8 <= h <= 4096):
        p.error('--resolution out of range 8..4096')
    a.width, a.height = w + (w % 2), h + (h % 2)  # H.264 wants even sizes
    a.keys = [k.strip() for k in a.methods.split(',') if k.strip()]
    if not a.keys:
        p.error('--methods is empty')
    bad = [k for k in a.keys if k not in methods.KEYS + ('heat',)]
    if bad:
        p.error('unknown method(s) %s; choose from %s, heat' % (', '.join(bad), ', '.join(methods.KEYS)))
    if a.sweep and getattr(a, a.sweep) is None:
        p.error('--sweep %s needs --%s DEGREES (the end angle)' % (a.sweep, a.sweep))
    if a.orbit_frames is None:
        a.orbit_frames = 24 if a.sweep else (1 if a.closeup else 36)
    if a.orbit_frames < 1:
        p.error('--orbit-frames must be >= 1')
    a.first, a.last = 1, a.orbit_frames
    if a.frames:
        try:
            s, e = a.frames.split(':')
            a.first, a.last = int(s or 1), int(e or a.orbit_frames)
        except ValueError:
            p.error('--frames wants START:END')
        if not 1 <= a.first <= a.last <= a.orbit_frames:
            p.error('--frames %s outside the orbit 1:%d' % (a.frames, a.orbit_frames))
    return a


def pose_character(a, rig):
    scene = bpy.context.scene
    if a.action:
        act = bpy.data.actions.get(a.action)
        if act is None:  # importers add suffixes (glTF in 3.4: 'Walk_root'): accept one unambiguous prefix
            hits = [x for x in bpy.data.actions if x.name.startswith(a.action)]
            act = hits[0] if len(hits) == 1 else None
        if act is None:
            names = ', '.join(x.name for x in bpy.data.actions) or 'none'
            raise load.InputError('no action %r (the file has: %s)' % (a.action, names))
        from comparison import compat
        compat.assign_action(rig, act)
        if a.frame is None:
            a.frame = int(act.frame_range[0])
    if a.frame is not None:
        scene.frame_set(a.frame)
    joint_move = a.bend is not None or a.twist is not None
    pose = load.parse_pose(a.pose if a.pose else ('twist180' if a.input == 'arm' and not joint_move else ''))
    if (pose or joint_move) and not a.action and a.frame is None:
        load.rest_pose(rig)  # a pose alone: everything else at rest
    if joint_move:
        bone = a.closeup if a.closeup and a.closeup != 'auto' else load.find_elbow(rig)
        if bone is None:
            raise load.InputError('no elbow found for --bend/--twist: name the bone with --closeup BONE')
        if rig.animation_data:
            rig.animation_data.action = None
        a.joint = bone
        hinge = load.bend_twist(rig, bone, a.bend or 0.0, a.twist or 0.0)
        if a.azimuth is None and a.bend:
            a.azimuth = math.degrees(math.atan2(hinge.y, hinge.x)) if abs(hinge.z) < 0.95 else -90.0
        pose = dict(pose, **{bone: 'bend %g twist %g' % (a.bend or 0.0, a.twist or 0.0)})
    if pose:
        # Freeze the evaluated frame into the bones, then pose on top: the action must not overwrite it at render.
        if rig.animation_data:
            rig.animation_data.action = None
        load.apply_pose(rig, {k: v for k, v in pose.items() if isinstance(v, tuple)})
    return pose


def set_sweep(a, rig, i):
    """Pose sweep frame i (1-based): the --bend or --twist angle times (i - 1) / (frames - 1). Returns the angle."""
    u = (i - 1) / max(1, a.orbit_frames - 1)
    bend = (a.bend or 0.0) * (u if a.sweep == 'bend' else 1.0)
    twist = (a.twist or 0.0) * (u if a.sweep == 'twist' else 1.0)
    load.bend_twist(rig, a.joint, bend, twist)
    return bend if a.sweep == 'bend' else twist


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


def heat_column(meshes, rig, scene, backend):
    """A DQS copy to be coloured by |LBS - DQS| per vertex (paint_heat colours it)."""
    col = methods.columns_for(['dqs'], backend)[0]
    col.key = 'heat'
    methods.make_column(col, meshes, rig, scene)
    return col


def heat_distances(col):
    """Per copy, the per-vertex |LBS - DQS| in world units at the current pose."""
    dg = bpy.context.evaluated_depsgraph_get()
    out = []
    for ob in col.objects:
        d = measure.distances(methods.local_positions(ob, col, dg, 'LBS'), methods.local_positions(ob, col, dg, 'DQS'))
        s = ob.matrix_world.to_scale()
        k = max(abs(s.x), abs(s.y), abs(s.z))
        out.append([x * k for x in d])
    return out


def paint_heat(col, scale=None):
    """Colour the heat copies (scale: the distance shown red; default the largest now). Returns the largest."""
    from comparison import compat
    dists = heat_distances(col)
    dmax = max((max(d) for d in dists if d), default=0.0)
    for ob, d in zip(col.objects, dists):
        attr = compat.new_color_attribute(ob.data, stage.HEAT_ATTR)
        attr.data.foreach_set('color', measure.heat_colors(d, scale if scale else dmax))
    col.label = 'heat: max %.3g' % dmax
    return dmax


def main(argv):
    a = parse_args(argv)
    t0 = time.perf_counter()
    os.makedirs(a.out, exist_ok=True)
    meshes, rig = load.load(a.input if a.input == 'arm' else os.path.abspath(a.input))
    scene = bpy.context.scene
    pose = pose_character(a, rig)
    if a.azimuth is None:
        a.azimuth = -90.0
    keys = [k for k in a.keys if k != 'heat']
    cols = methods.columns_for(keys, a.backend)
    for c in cols:
        methods.make_column(c, meshes, rig, scene)
    heat_max = heat_col = None
    if 'heat' in a.keys:
        heat_col = heat_column(meshes, rig, scene, a.backend)
        heat_max = paint_heat(heat_col)  # at the (end) pose: a sweep keeps this scale
        cols.insert(a.keys.index('heat'), heat_col)
    for ob in meshes:
        ob.hide_render = True
        ob.hide_viewport = True
    stage.setup_render(scene, a.engine, a.width, a.height, a.samples)
    for c in cols:
        if c.key == 'heat':
            stage.shade_heat(c.objects)
        else:
            stage.shade_grey(c.objects)
    # Frame what every column shows, in world space, at this pose.
    dg = bpy.context.evaluated_depsgraph_get()
    joint = None
    if a.closeup:
        joint = load.find_elbow(rig) if a.closeup == 'auto' else a.closeup
        if joint is None or joint not in rig.pose.bones:
            raise load.InputError('no joint %r to close up on (bones: %s)'
                                  % (a.closeup, ', '.join(b.name for b in rig.data.bones)))
        pb = rig.pose.bones[joint]
        center = rig.matrix_world @ pb.head
        parent_len = pb.parent.length if pb.parent else pb.length
        radius = 0.6 * max(pb.length, parent_len) * max(rig.matrix_world.to_scale())
        # Centre on what lies near the joint (the bent limb), not on the joint itself.
        near = []
        for c in cols:
            for ob in c.objects:
                near.extend(p for p in methods.to_world(ob, methods.local_positions(ob, c, dg))
                            if (Vector(p) - center).length < radius)
        if near:
            center = stage.bounds(near)[0]
    else:
        pts = []
        for c in cols:
            for ob in c.objects:
                pts.extend(methods.to_world(ob, methods.local_positions(ob, c, dg))[::7])
        if a.sweep:
            set_sweep(a, rig, 1)  # frame what the sweep's first pose covers too
            dg = bpy.context.evaluated_depsgraph_get()
            for c in cols:
                for ob in c.objects:
                    pts.extend(methods.to_world(ob, methods.local_positions(ob, c, dg))[::7])
        center, radius, half_height = stage.cylinder_bounds(pts)
    if a.engine != 'workbench':
        stage.add_lights(scene, center, radius)
    cam = stage.Camera(scene, center, radius, elevation=a.elevation, height=None if a.closeup else half_height)
    label = cam.add_label()

    print('turntable: %s, %d vertices, columns %s, backend %s, engine %s, pose %s, frames %d:%d of %d'
          % (a.input, sum(len(m.data.vertices) for m in meshes), ', '.join(c.label for c in cols),
             ','.join(sorted({c.backend for c in cols})), a.engine, pose or 'as animated',
             a.first, a.last, a.orbit_frames))
    frames_dir = os.path.join(a.out, 'frames')
    tiles_dir = os.path.join(a.out, 'tiles')
    os.makedirs(frames_dir, exist_ok=True)
    os.makedirs(tiles_dir, exist_ok=True)
    todo = range(a.first, a.last + 1)
    for n, i in enumerate(todo, 1):
        ts = time.perf_counter()
        if a.sweep:
            az = cam.orbit(0, 1, a.azimuth)
            angle = set_sweep(a, rig, i)
            if heat_col is not None:
                paint_heat(heat_col, heat_max)
        else:
            az = cam.orbit(i - 1, a.orbit_frames, a.azimuth)
        tiles = []
        for c in cols:
            for other in cols:
                other.collection.hide_render = other is not c
            cam.set_label(c.label + ('  %s %.0f' % (a.sweep, angle) if a.sweep else ''))
            if a.engine == 'workbench':
                scene.display.shading.color_type = 'VERTEX' if c.key == 'heat' else 'OBJECT'
            path = os.path.join(tiles_dir, '%s_%04d.png' % (c.key, i))
            scene.render.filepath = path
            bpy.ops.render.render(write_still=True)
            tiles.append(images.load(path))
        out = os.path.join(frames_dir, 'frame_%04d.png' % i)
        images.save(out, *images.hstack(tiles))
        where = ('%s %.0f deg' % (a.sweep, angle)) if a.sweep else ('azimuth %.0f deg' % az)
        print('frame %d/%d (%s %d of %d, %s) %.2fs -> %s'
              % (n, len(todo), 'sweep' if a.sweep else 'orbit', i, a.orbit_frames, where,
                 time.perf_counter() - ts, out))
        sys.stdout.flush()

    all_frames = [os.path.join(frames_dir, 'frame_%04d.png' % i) for i in range(1, a.orbit_frames + 1)]
    written = [out_path for out_path in all_frames if os.path.isfile(out_path)]
    if not a.no_video and len(written) == len(all_frames):
        step = max(1, len(all_frames) // 12)
        frame_aspect = (a.width * len(cols)) / a.height
        sheet_cols = max(1, min(6, round((18.0 / frame_aspect) ** 0.5)))  # 12 frames in a sheet about 3:2
        sheet = images.contact_sheet(all_frames[::step][:12], os.path.join(a.out, 'contact_sheet.png'), cols=sheet_cols)
        print('contact sheet -> %s' % sheet)
        if len(all_frames) > 1:
            vid = images.video(all_frames, os.path.join(a.out, 'sweep.mp4' if a.sweep else 'turntable.mp4'), a.fps)
            print('video -> %s' % vid)
    elif not a.no_video:
        print('contact sheet and video wait for all %d orbit frames (%d present)' % (len(all_frames), len(written)))
    text = attribution(a.input) if a.input != 'arm' else None
    if text:
        with open(os.path.join(a.out, 'ATTRIBUTION.md'), 'w', encoding='utf-8') as f:
            f.write(text)
    with open(os.path.join(a.out, 'info.txt'), 'w', encoding='utf-8') as f:
        f.write('input %s\ncolumns %s\nbackend %s\nengine %s\npose %s\naction %s frame %s\nheat max %s\n'
                'blender %s\n' % (
            a.input, ', '.join(c.label for c in cols), ','.join(sorted({c.backend for c in cols})), a.engine,
            pose, a.action, a.frame, heat_max, bpy.app.version_string))
    print('turntable done in %.1fs: %s' % (time.perf_counter() - t0, os.path.abspath(a.out)))


if __name__ == '__main__':
    argv = sys.argv[sys.argv.index('--') + 1:] if '--' in sys.argv else []
    try:
        main(argv)
    except Exception as e:  # bad input says what to fix; anything else is a bug and keeps its traceback
        expected = isinstance(e, (load.InputError, RuntimeError)) or type(e).__name__ in ('SkinlabError',
                                                                                          'PinocchioError')
        if not expected:
            raise
        print('turntable.py: error: %s' % e, file=sys.stderr)
        sys.exit(2)
