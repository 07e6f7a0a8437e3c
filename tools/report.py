"""Measure LBS against DQS and write the whole report: docs/comparison.md and its images in docs/img/.

    blender -b --factory-startup --python-exit-code 1 --python tools/report.py -- [--out docs] [--no-images]
        [--backend skinlab|armature] [--frames N]

Measures, with Skinlab's methods (skinlab.deform: LBS, DQS, and where Skinlab loads BLEND at factor 0.5 and COR)
and Blender's Armature modifier as the reference:
  - the procedural arm (tools/comparison/arm.py): volume change against the rest pose, the smallest radius ratio
    in the twisted joint (forearm twist 0..180 degrees), the largest distance between LBS and DQS;
  - every character in data/gltf over its first animation clip: the same where the mesh is closed, the largest
    distance between methods, and how long one deform of each method takes.
Every number in the markdown comes from this run; the file says which machine and Blender made it.
"""
import argparse
import datetime
import importlib
import os
import platform
import shutil
import statistics
import sys
import time
from array import array

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from comparison import arm as arm_mod  # noqa: E402
from comparison import load, measure, methods  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COMMAND = 'blender -b --factory-startup --python-exit-code 1 --python tools/report.py'
TWISTS = (0, 30, 60, 90, 120, 150, 180)
EXTRA = ('BLEND', 'COR')  # Skinlab-only methods, measured when Skinlab loads (BLEND at its default factor, 0.5)
BENDS = (0, 30, 60, 90, 120)


def cpu_name():
    try:
        for ln in open('/proc/cpuinfo', encoding='utf-8'):
            if ln.startswith('model name'):
                return ln.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or 'unknown CPU'


def os_name():
    try:
        for ln in open('/etc/os-release', encoding='utf-8'):
            if ln.startswith('PRETTY_NAME='):
                return ln.split('=', 1)[1].strip().strip('"')
    except OSError:
        pass
    return platform.system()


def polys(mesh):
    return [tuple(p.vertices) for p in mesh.polygons]


class Deformer:
    """Deformed mesh-local positions of one mesh object by Skinlab (LBS/DQS) and by Blender's Armature modifier."""

    def __init__(self, ob, rig, backend):
        self.ob, self.rig = ob, rig
        self.mod = methods.armature_modifier(ob)
        self.sk = methods.load_skinlab(required=(backend == 'skinlab')) if backend != 'armature' else None
        self.added = False

    def blender(self, method, repeats=3):
        """(positions, median seconds of one Armature-modifier evaluation) with Preserve Volume off/on."""
        mod = self.mod
        if self.added:
            raise RuntimeError('measure Blender before Skinlab stands in for the Armature modifier')
        mod.use_deform_preserve_volume = (method == 'DQS')
        times = []
        for _ in range(repeats):
            self.ob.update_tag(refresh={'DATA'})
            t0 = time.perf_counter()
            bpy.context.view_layer.update()
            times.append(time.perf_counter() - t0)
        dg = bpy.context.evaluated_depsgraph_get()
        ev = self.ob.evaluated_get(dg)
        me = ev.to_mesh()
        buf = array('f', bytes(12 * len(me.vertices)))
        me.vertices.foreach_get('co', buf)
        ev.to_mesh_clear()
        return buf, statistics.median(times)

    def skinlab(self, method, repeats=5):
        """(positions, median seconds of one skinlab.deform call) for the current pose."""
        if self.sk is None:
            return None, None
        if not self.added:
            self.sk.add(self.ob, method='DQS', armature=self.rig)
            self.added = True
        dg = bpy.context.evaluated_depsgraph_get()
        self.sk.deform(self.ob, depsgraph=dg, method=method)  # the first call may bind
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            buf = self.sk.deform(self.ob, depsgraph=dg, method=method)
            times.append(time.perf_counter() - t0)
        return buf, statistics.median(times)


def pct(v):
    return '%+.2f%%' % (100.0 * v)


def opt(v, f=None):
    """A measure of a Skinlab-only method: 'n/a' when Skinlab did not load."""
    if v is None:
        return 'n/a'
    return pct(v) if f is None else f % v


def arm_section(backend):
    """Procedural arm: twist and bend sweeps. Returns (markdown lines, facts for the summary)."""
    meshes, rig = load.load('arm')
    ob = meshes[0]
    rest = methods.rest_positions(ob)
    tris = measure.triangles(polys(ob.data))
    closed = measure.is_closed(rest, polys(ob.data))
    v0 = measure.signed_volume(rest, tris)
    ring = [i for i in range(len(rest) // 3)
            if abs(rest[3 * i]) <= arm_mod.BLEND and -arm_mod.UPPER < rest[3 * i] < arm_mod.FORE]
    joint_verts = [i for i in range(len(rest) // 3) if abs(rest[3 * i]) <= 2.0 * arm_mod.BLEND]
    rest_bones = (((-arm_mod.UPPER, 0.0, 0.0), (0.0, 0.0, 0.0)), ((0.0, 0.0, 0.0), (arm_mod.FORE, 0.0, 0.0)))

    def posed_bones():
        to_mesh = ob.matrix_world.inverted() @ rig.matrix_world
        pb = rig.pose.bones[arm_mod.BONE_FORE]
        return (rest_bones[0], (tuple(to_mesh @ pb.head), tuple(to_mesh @ pb.tail)))
    d = Deformer(ob, rig, backend)
    sweeps = []
    # Blender's reference first (Skinlab turns the Armature modifier off once it stands in).
    for kind, angles in (('twist', TWISTS), ('bend', BENDS)):
        for ang in angles:
            (arm_mod.twist if kind == 'twist' else arm_mod.bend)(rig, ang)
            bl = {m: d.blender(m)[0] for m in ('LBS', 'DQS')}
            sweeps.append([kind, ang, bl])
    rows = []
    for kind, ang, bl in sweeps:
        (arm_mod.twist if kind == 'twist' else arm_mod.bend)(rig, ang)
        sk = {m: d.skinlab(m)[0] for m in ('LBS', 'DQS')}
        use = sk if sk['LBS'] is not None else bl
        r = {'kind': kind, 'angle': ang}
        for m in ('LBS', 'DQS'):
            r['vol_' + m] = measure.signed_volume(use[m], tris) / v0 - 1.0
            r['ratio_' + m] = measure.radius_ratio(rest, use[m], ring, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0))
            r['vsbl_' + m] = max(measure.distances(use[m], bl[m])) if sk['LBS'] is not None else None
        r['lbs_dqs'] = max(measure.distances(use['LBS'], use['DQS']))
        bones = posed_bones()
        for m in ('LBS', 'DQS'):
            r['bulge_' + m] = measure.bulge(rest, use[m], joint_verts, rest_bones, bones)
        for m in EXTRA:
            pos = d.skinlab(m)[0] if d.sk is not None else None
            r['vol_' + m] = measure.signed_volume(pos, tris) / v0 - 1.0 if pos is not None else None
            r['ratio_' + m] = (measure.radius_ratio(rest, pos, ring, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0))
                               if pos is not None else None)
            r['bulge_' + m] = measure.bulge(rest, pos, joint_verts, rest_bones, bones) if pos is not None else None
        rows.append(r)
    src = 'Skinlab' if d.sk is not None else 'Blender\'s Armature modifier (Skinlab not loaded)'
    out = ['## The procedural arm', '',
           'A capsule along +X built in code (`tools/comparison/arm.py`): %d vertices, %d faces, radius %.2f, '
           'upper arm and forearm %.1f long, two bones; the forearm weight rises by smoothstep from 0 to 1 over '
           'x in [-%.1f, %.1f] around the elbow. Closed mesh: %s. Rest volume %.4f.' % (
               len(rest) // 3, len(ob.data.polygons), arm_mod.RADIUS, arm_mod.UPPER, arm_mod.BLEND, arm_mod.BLEND,
               'yes' if closed else 'NO', v0),
           '',
           'Positions from %s. Radius ratio: over the %d vertices of the blend region, the smallest distance to '
           'the bone axis, posed over rest (1 = the arm keeps its thickness, 0 = it collapses onto the axis). '
           'Volume: signed tetrahedron sum, against the rest pose.' % (src, len(ring)), '']
    out += ['Bulge: over the %d vertices within %.1f of the elbow, the largest growth of a vertex\'s distance to the '
            'skeleton (the two bones as segments, posed against rest): how far the skin swells beyond its rest '
            'surface; negative where every vertex moved inward. Measured at every pose, shown for the bend, '
            'where DQS bulges and CoR is meant not to.' % (len(joint_verts), 2.0 * arm_mod.BLEND), '']
    for kind, title in (('twist', 'Forearm twist (about the bone axis)'), ('bend', 'Elbow bend')):
        twist = kind == 'twist'
        out += ['### %s' % title, '']
        if not twist:
            out += ['(No radius ratio here: a bend has no single axis to measure the radius against.)', '']
        out += ['| angle |' + (' LBS radius ratio | DQS radius ratio | BLEND radius ratio | COR radius ratio |'
                               if twist else '') +
                ' LBS volume | DQS volume | BLEND volume | COR volume |' +
                ('' if twist else ' LBS bulge | DQS bulge | BLEND bulge | COR bulge |') +
                ' largest LBS-DQS distance | Skinlab vs Blender, LBS / DQS |',
                '|---:|' + '---:|' * (4 + 4 + 2) ]
        for r in rows:
            if r['kind'] != kind:
                continue
            agree = ('%.1e / %.1e' % (r['vsbl_LBS'], r['vsbl_DQS'])) if r['vsbl_LBS'] is not None else 'n/a'
            ratios = ('%.3f | %.3f | %s | %s | ' % (r['ratio_LBS'], r['ratio_DQS'], opt(r['ratio_BLEND'], '%.3f'),
                                                     opt(r['ratio_COR'], '%.3f')) if twist else '')
            bulges = '' if twist else ' %+.4f | %+.4f | %s | %s |' % (
                r['bulge_LBS'], r['bulge_DQS'], opt(r['bulge_BLEND'], '%+.4f'), opt(r['bulge_COR'], '%+.4f'))
            out.append('| %d | %s%s | %s | %s | %s |%s %.4f | %s |' % (
                r['angle'], ratios, pct(r['vol_LBS']), pct(r['vol_DQS']), opt(r['vol_BLEND']), opt(r['vol_COR']),
                bulges, r['lbs_dqs'], agree))
        out.append('')
    t180 = next(r for r in rows if r['kind'] == 'twist' and r['angle'] == 180)
    b120 = next(r for r in rows if r['kind'] == 'bend' and r['angle'] == 120)
    facts = {'t180': t180, 'b120': b120, 'v': len(rest) // 3}
    return out, facts


def character_section(path, backend, n_frames, compare):
    meshes, rig = load.load(path)
    name = os.path.basename(path)
    scene = bpy.context.scene
    act = rig.animation_data.action if rig.animation_data else None
    if act is None and bpy.data.actions:
        act = bpy.data.actions[0]
        compare.compat.assign_action(rig, act)
    f0, f1 = (int(act.frame_range[0]), int(act.frame_range[1])) if act else (scene.frame_current, scene.frame_current)
    frames = sorted({round(f0 + (f1 - f0) * k / max(1, n_frames - 1)) for k in range(n_frames)})
    res = []
    for ob in meshes:
        rest = methods.rest_positions(ob)
        if not rest:
            continue
        ps = polys(ob.data)
        lo = [min(rest[k::3]) for k in range(3)]
        hi = [max(rest[k::3]) for k in range(3)]
        diag = sum((b - a) ** 2 for a, b in zip(lo, hi)) ** 0.5
        closed = measure.is_closed(rest, ps, tol=1e-5 * diag)
        tris = measure.triangles(ps)
        v0 = measure.signed_volume(rest, tris)
        d = Deformer(ob, rig, backend)
        bl = {}
        bl_t = {'LBS': [], 'DQS': []}
        for f in frames:
            scene.frame_set(f)
            for m in ('LBS', 'DQS'):
                pos, t = d.blender(m)
                bl[(f, m)] = pos
                bl_t[m].append(t)
        sk_t = {'LBS': [], 'DQS': [], 'BLEND': [], 'COR': []}
        vol = {'LBS': [], 'DQS': [], 'BLEND': [], 'COR': []}
        dist, agree = 0.0, {'LBS': 0.0, 'DQS': 0.0}
        for f in frames:
            scene.frame_set(f)
            use = {}
            for m in ('LBS', 'DQS'):
                pos, t = d.skinlab(m)
                if pos is None:
                    pos = bl[(f, m)]
                else:
                    sk_t[m].append(t)
                    agree[m] = max(agree[m], max(measure.distances(pos, bl[(f, m)])))
                use[m] = pos
                if closed and abs(v0) > 0:
                    vol[m].append(measure.signed_volume(pos, tris) / v0 - 1.0)
            dist = max(dist, max(measure.distances(use['LBS'], use['DQS'])))
            for m in EXTRA:
                if d.sk is None:
                    break
                pos, t = d.skinlab(m)
                sk_t[m].append(t)
                if closed and abs(v0) > 0:
                    vol[m].append(measure.signed_volume(pos, tris) / v0 - 1.0)
        res.append({'file': name, 'mesh': ob.name, 'verts': len(rest) // 3, 'bones': len(rig.data.bones),
                    'closed': closed, 'frames': frames, 'action': act.name if act else None,
                    'vol': vol, 'dist': dist, 'diag': diag, 'agree': agree if d.sk else None,
                    'sk_ms': {m: 1e3 * statistics.median(v) for m, v in sk_t.items() if v},
                    'bl_ms': {m: 1e3 * statistics.median(v) for m, v in bl_t.items()}})
    return res


def joint_vertices(ob, rig, bone, rest, to_mesh, reach):
    """Vertices within reach of the joint that the bone and its parent deform (at least 90% of their weight)."""
    from mathutils import Vector
    names = {bone} | ({rig.data.bones[bone].parent.name} if rig.data.bones[bone].parent else set())
    idx = {g.index for g in ob.vertex_groups if g.name in names}
    head = to_mesh @ rig.data.bones[bone].head_local
    out = []
    for v in ob.data.vertices:
        total = sum(g.weight for g in v.groups)
        ours = sum(g.weight for g in v.groups if g.group in idx)
        if total > 0 and ours >= 0.9 * total and (Vector(rest[3 * v.index:3 * v.index + 3]) - head).length < reach:
            out.append(v.index)
    return out


def bone_segments(rig, names, to_mesh, rest):
    if rest:
        return [(tuple(to_mesh @ rig.data.bones[n].head_local), tuple(to_mesh @ rig.data.bones[n].tail_local))
                for n in names]
    return [(tuple(to_mesh @ rig.pose.bones[n].head), tuple(to_mesh @ rig.pose.bones[n].tail)) for n in names]


def joint_section(path, backend, compare):
    """A real elbow from rest: twisted 90 and 180 degrees, bent 120. Radius ratio over the vertices around the
    joint, volume, and the bulge of the vertices the two bones deform."""
    from mathutils import Vector
    J = compare.joint
    meshes, rig = load.load(path)
    bone = J.find_elbow(rig)
    if bone is None:
        return None
    J.rest_pose(rig)
    bpy.context.view_layer.update()
    ob = max(meshes, key=lambda m: len(m.data.vertices))
    rest = methods.rest_positions(ob)
    ps = polys(ob.data)
    lo = [min(rest[k::3]) for k in range(3)]
    hi = [max(rest[k::3]) for k in range(3)]
    diag = sum((b - a) ** 2 for a, b in zip(lo, hi)) ** 0.5
    closed = measure.is_closed(rest, ps, tol=1e-5 * diag)
    tris = measure.triangles(ps)
    v0 = measure.signed_volume(rest, tris)
    # The forearm's axis in mesh space: the twist turns about it.
    to_mesh = ob.matrix_world.inverted() @ rig.matrix_world
    b = rig.data.bones[bone]
    head, tail = to_mesh @ b.head_local, to_mesh @ b.tail_local
    axis = (tail - head).normalized()
    length = (tail - head).length
    # Around the joint: a slab across the elbow, near the axis (not the torso), not on the axis itself.
    near = []
    for i in range(len(rest) // 3):
        rel = Vector(rest[3 * i:3 * i + 3]) - head
        s = rel.dot(axis)
        rad = (rel - s * axis).length
        if abs(s) < 0.15 * length and rad < 0.6 * length:
            near.append((i, rad))
    if not near:
        return None
    med = statistics.median(r for _, r in near)
    ring = [i for i, r in near if r > 0.3 * med]
    bones = [n for n in (b.parent.name if b.parent else None, bone) if n]
    around = joint_vertices(ob, rig, bone, rest, to_mesh, 0.6 * length)
    rest_segs = bone_segments(rig, bones, to_mesh, True)
    d = Deformer(ob, rig, backend)
    rows = []
    for label, bend, twist in (('twist 90', 0.0, 90.0), ('twist 180', 0.0, 180.0), ('bend 120', 120.0, 0.0)):
        J.bend_twist(rig, bone, bend, twist)
        bpy.context.view_layer.update()
        posed_segs = bone_segments(rig, bones, to_mesh, False)
        pos = {m: d.skinlab(m)[0] for m in ('LBS', 'DQS', 'COR')}
        if pos['LBS'] is None:
            pos = {m: d.blender(m)[0] for m in ('LBS', 'DQS')}
            pos['COR'] = None
        r = {'pose': label}
        for m in ('LBS', 'DQS', 'COR'):
            p = pos[m]
            r['ratio_' + m] = (measure.radius_ratio(rest, p, ring, tuple(head), tuple(axis))
                               if twist and p is not None else None)
            r['vol_' + m] = measure.signed_volume(p, tris) / v0 - 1.0 if closed and v0 and p is not None else None
            r['bulge_' + m] = measure.bulge(rest, p, around, rest_segs, posed_segs) if p is not None else None
        r['dist'] = max(measure.distances(pos['LBS'], pos['DQS']))
        rows.append(r)
    return {'file': os.path.relpath(path, os.path.join(REPO, 'data')), 'bone': bone, 'ring': len(ring),
            'around': len(around), 'closed': closed, 'rows': rows, 'diag': diag}


def joints_md(joints):
    out = ['## Real elbows, twisted and bent', '',
           'Each character from its rest pose (animation off), one bone moved: the forearm found by '
           '`find_elbow` in the add-on\'s `compare/joint.py` (by name, by the Pinocchio joint naming, or the '
           'highest middle bone of a three-bone limb), twisted about its own axis or bent about the hinge of the '
           'rest limb. Radius ratio: the smallest distance to the forearm axis, posed over rest, among the '
           'vertices in a slab across the elbow (the ring count below). Volume only for closed meshes. Bulge: over '
           'the vertices within 0.6 forearm lengths of the elbow that the forearm and its parent deform (at least '
           '90% of their weight; the joint count below), the largest growth of the distance to those two bones, '
           'posed against rest, as a share of the bounding-box diagonal.', '',
           '| character | forearm bone | ring / joint vertices | pose | radius ratio LBS / DQS / CoR '
           '| volume LBS / DQS / CoR | bulge LBS / DQS / CoR | largest LBS-DQS distance |',
           '|---|---|---:|---|---:|---:|---:|---:|']

    def three(r, key, f):
        return ' / '.join(f(r[key + m]) if r[key + m] is not None else '-' for m in ('LBS', 'DQS', 'COR'))
    for j in joints:
        for r in j['rows']:
            out.append('| %s | %s | %d / %d | %s | %s | %s | %s | %.4g (%.2f%%) |' % (
                j['file'], j['bone'], j['ring'], j['around'], r['pose'],
                three(r, 'ratio_', lambda v: '%.3f' % v),
                three(r, 'vol_', pct) if j['closed'] else 'open mesh',
                three(r, 'bulge_', lambda v: '%+.2f%%' % (100.0 * v / j['diag'])),
                r['dist'], 100.0 * r['dist'] / j['diag']))
    out.append('')
    return out


def vol_range(v):
    if not v:
        return 'open mesh'
    return '%s .. %s' % (pct(min(v)), pct(max(v)))


def characters_md(results):
    out = ['## The characters in data/gltf', '',
           'Each mesh over its first animation clip, at the frames listed; positions from Skinlab (mesh-local). '
           '"closed": after welding vertices that coincide (importers split them at UV seams) every edge has '
           'two faces; volume change is measured only there. Distances are in mesh units and as a share of the '
           'rest bounding-box diagonal. Times: median of 5 `skinlab.deform` calls (bone matrices read from '
           'the depsgraph plus the C kernel; not the attribute write or the Geometry Nodes evaluation that '
           'showing the result adds), and for Blender\'s Armature modifier the median of 3 depsgraph updates '
           'of that one object (the whole modifier evaluation, the mesh copy included).', '',
           '| file | mesh | vertices | bones | closed | frames | LBS volume | DQS volume | BLEND volume | COR volume '
           '| largest LBS-DQS distance | Skinlab vs Blender, LBS / DQS | Skinlab LBS / DQS / BLEND / COR ms '
           '| Blender LBS / DQS ms |',
           '|---|---|---:|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|']
    for r in results:
        fr = r['frames']
        ext = [m for m in EXTRA if m in r['sk_ms']]
        out.append(('| %s | %s | %d | %d | %s | %s (%d) | %s | %s | %s | %s | %.4g (%.2f%%) | %s | %s '
                    '| %.2f / %.2f |') % (
            r['file'], r['mesh'], r['verts'], r['bones'], 'yes' if r['closed'] else 'no',
            '%d..%d' % (fr[0], fr[-1]), len(fr), vol_range(r['vol']['LBS']), vol_range(r['vol']['DQS']),
            vol_range(r['vol']['BLEND']) if 'BLEND' in ext else 'n/a',
            vol_range(r['vol']['COR']) if 'COR' in ext else 'n/a',
            r['dist'], 100.0 * r['dist'] / r['diag'] if r['diag'] else 0.0,
            ('%.1e / %.1e' % (r['agree']['LBS'], r['agree']['DQS'])) if r['agree'] else 'n/a',
            (' / '.join('%.3f' % r['sk_ms'][m] for m in ('LBS', 'DQS') + tuple(ext))) if r['sk_ms'] else 'n/a',
            r['bl_ms']['LBS'], r['bl_ms']['DQS']))
    out.append('')
    return out


CESIUM = os.path.join(REPO, 'data', 'gltf', 'CesiumMan.glb')
CESIUM_CREDIT = 'CesiumMan (c) 2017 Cesium, CC-BY 4.0'
IMAGES = (
    # (file in docs/img, tools/turntable.py arguments, caption); each is the job's contact sheet
    ('arm_twist180.png', ['--input', 'arm', '--twist', '180', '--closeup', 'auto', '--methods', 'lbs,dqs,cor,heat'],
     'The arm, forearm twisted 180 degrees: LBS pinches to a candy wrapper, DQS and CoR keep the radius; the '
     'cross-section shows the LBS outline collapsed at the joint.'),
    ('arm_bend120.png', ['--input', 'arm', '--bend', '120', '--closeup', 'auto', '--methods', 'lbs,dqs,cor,heat'],
     'The arm, elbow bent 120 degrees, seen into the bend: LBS creases and thins at the joint (the narrow '
     'outline), DQS and CoR keep the outer side at the rest radius.'),
    ('arm_twist_sweep.png', ['--input', 'arm', '--sweep', 'twist', '--twist', '180', '--orbit-frames', '8',
                             '--methods', 'lbs,dqs,heat', '--no-video'],
     'The arm twisting from 0 to 180 degrees, one heat scale for every frame (the legend).'),
    ('cesiumman_elbow_bend120.png', ['--input', CESIUM, '--bend', '120', '--closeup', 'auto',
                                     '--methods', 'lbs,dqs,cor,heat'],
     CESIUM_CREDIT + ': the elbow bent 120 degrees from the rest pose.'),
    ('cesiumman_elbow_twist180.png', ['--input', CESIUM, '--twist', '180', '--closeup', 'auto',
                                      '--methods', 'lbs,dqs,cor,heat'],
     CESIUM_CREDIT + ': the elbow twisted 180 degrees from the rest pose.'),
)


def render_images(out_dir):
    """Each image is the contact sheet of one tools/turntable.py job, copied into out_dir/img."""
    import turntable
    made = []
    img_dir = os.path.join(out_dir, 'img')
    os.makedirs(img_dir, exist_ok=True)
    for fname, args, caption in IMAGES:
        tmp = os.path.join(REPO, 'build', 'report', os.path.splitext(fname)[0])
        if os.path.isdir(tmp):
            shutil.rmtree(tmp)
        turntable.main(args + ['--out', tmp])
        shutil.copyfile(os.path.join(tmp, 'contact_sheet.png'), os.path.join(img_dir, fname))
        made.append((fname, caption))
    return made


def live_view_section(compare, repeats=3):
    """What the live difference view costs: CesiumMan's clip played frame by frame (scene.frame_set, the whole
    update: pose, deform, attribute writes, the Geometry Nodes evaluation), with the view off and on."""
    meshes, rig = load.load(CESIUM)
    sk = methods.load_skinlab(required=True)
    ob = max(meshes, key=lambda m: len(m.data.vertices))
    sk.add(ob, method='DQS', armature=rig)
    scene = bpy.context.scene
    act = rig.animation_data.action if rig.animation_data else bpy.data.actions[0]
    compare.compat.assign_action(rig, act)
    f0, f1 = (int(v) for v in act.frame_range)
    frames = list(range(f0, f1 + 1))
    ms = {}
    for on in (False, True, False):
        ob.skinlab_difference.show = on
        scene.frame_set(f0)
        times = []
        for _ in range(repeats):
            for f in frames:
                t0 = time.perf_counter()
                scene.frame_set(f)
                times.append(time.perf_counter() - t0)
        ms.setdefault(on, []).append(1e3 * statistics.median(times))
    off = min(ms[False])
    return ['## The live difference view', '',
            'Properties > Object > Skinlab > Difference colours the mesh, while posing and playing, by its distance '
            'to a second method (here DQS shown, against LBS), at one scale stated in the panel; it costs one more '
            'skinning a frame while on and nothing while off. Measured on CesiumMan (%d vertices), its clip\'s %d '
            'frames played %d times each way with `scene.frame_set` (the whole update: pose, deform, attribute '
            'writes and the Geometry Nodes evaluation), median ms a frame: view off %.2f, on %.2f (off again: '
            '%.2f). The machine is shared: compare the two within this run.' % (
                len(ob.data.vertices), len(frames), repeats, off, ms[True][0], max(ms[False])), '']


def main(argv):
    p = argparse.ArgumentParser(prog='report.py')
    p.add_argument('--out', default=os.path.join(REPO, 'docs'), help='folder for comparison.md and img/')
    p.add_argument('--no-images', action='store_true')
    p.add_argument('--backend', default='skinlab', choices=('skinlab', 'armature'),
                   help='armature: measure Blender\'s Armature modifier only (the add-on is still needed for '
                   'the images)')
    p.add_argument('--frames', type=int, default=8, help='frames sampled from each clip')
    a = p.parse_args(argv)
    t0 = time.perf_counter()
    sk = methods.load_skinlab(required=True)  # the comparison's helpers and images live in the add-on
    compare = importlib.import_module(sk.__name__ + '.compare')
    arm_md, facts = arm_section(a.backend)
    print('report: arm done (%.1fs)' % (time.perf_counter() - t0))
    gltf_dir = os.path.join(REPO, 'data', 'gltf')
    chars = []
    for f in sorted(os.listdir(gltf_dir)):
        if f.endswith(('.glb', '.gltf')):
            chars += character_section(os.path.join(gltf_dir, f), a.backend, a.frames, compare)
            print('report: %s done (%.1fs)' % (f, time.perf_counter() - t0))
    joints = []
    for f in ('gltf/CesiumMan.glb', 'gltf/RiggedFigure.glb', 'gltf/Fox.glb',
              'pinocchio/cesiumman/cesiumman_pinocchio_frame.obj'):
        if f.endswith('.obj') and a.backend != 'skinlab':
            continue  # the Pinocchio importer is part of the add-on
        j = joint_section(os.path.join(REPO, 'data', f), a.backend, compare)
        if j:
            joints.append(j)
        print('report: %s elbow done (%.1fs)' % (f, time.perf_counter() - t0))
    imgs = [] if a.no_images else render_images(a.out)
    sk = methods.load_skinlab() if a.backend == 'skinlab' else None
    t180, b120 = facts['t180'], facts['b120']
    when = datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')
    md = ['# LBS against DQS: the comparison', '',
          '<!-- Written by tools/report.py: edit that, not this file. -->', '',
          'Made by `%s` on %s: %s (kernel %s), %s, %d CPU threads; Blender %s%s.' % (
              COMMAND, when, os_name(), platform.release(), cpu_name(), os.cpu_count() or 0,
              bpy.app.version_string,
              ', Skinlab add-on %s' % '.'.join(map(str, sk.bl_info['version'])) if sk else
              ', Skinlab not loaded: Blender\'s Armature modifier only'),
          'Run it again to regenerate every number and image here (this run took %.0f s).' % (
              time.perf_counter() - t0), '',
          '## In short', '',
          '- Forearm twisted 180 degrees: the smallest radius in the joint is %.3f of the rest radius with LBS '
          'and %.3f with DQS; the arm\'s volume changes by %s (LBS) and %s (DQS).' % (
              t180['ratio_LBS'], t180['ratio_DQS'], pct(t180['vol_LBS']), pct(t180['vol_DQS'])),
          '- Elbow bent 120 degrees: volume %s with LBS, %s with DQS; the methods differ by up to %.3f '
          '(the arm\'s radius is %.2f). The largest bulge beyond the rest surface at the bend: LBS %+.4f, '
          'DQS %+.4f, CoR %s.' % (pct(b120['vol_LBS']), pct(b120['vol_DQS']), b120['lbs_dqs'], arm_mod.RADIUS,
                                   b120['bulge_LBS'], b120['bulge_DQS'], opt(b120['bulge_COR'], '%+.4f')),
          '']
    if imgs:
        md += ['Each image is one sheet of `tools/turntable.py` (Workbench), the command in `tools/report.py`. '
               'Columns left to right: the methods named in their header bands, then the DQS result coloured by '
               'its distance to LBS. The colours run from dark blue (0) to red at one fixed distance for the whole '
               'sheet, 5% of the character\'s height, given in the legend below the tiles; the header of the heat '
               'column gives the largest distance in that frame. A close-up\'s second row shows where the joint is '
               '(ringed) and the cross-section through it: the rest outline and the LBS, DQS and CoR outlines over '
               'each other.', '']
        for fname, caption in imgs:
            md += ['![%s](img/%s)' % (caption, fname), '', '*%s*' % caption, '']
    live_md = live_view_section(compare)
    print('report: live view done (%.1fs)' % (time.perf_counter() - t0))
    md += arm_md + characters_md(chars) + joints_md(joints) + live_md
    md += ['## Rendering the comparison yourself', '',
           '- `./build.sh demo` (that is, `tools/demo.sh`): CesiumMan orbiting for 5 s at 24 fps (Skinlab LBS, DQS, '
           'Blender\'s Preserve Volume and the heat column) and its walk clip side by side, the arm twisting 0..180 '
           'and bending 0..120 (with CoR), joint close-ups of the arm, CesiumMan and its Pinocchio rig; PNG frames, '
           'contact sheets, H.264 videos and info.json in `out/`, the character\'s license in `out/ATTRIBUTION.md`. '
           'Review size by default (frames at least 1280 pixels wide, sheets within 1920x1080); '
           '`SKINLAB_DEMO_PREVIEW=1` renders them small and fast.',
           '- `blender -b --python tools/turntable.py -- --input FILE|arm --out DIR` for any .blend, .glb/.gltf, .fbx '
           'or Pinocchio rig (.obj): `--closeup auto --bend 120` or `--twist 180` for a joint, `--sweep bend|twist` '
           'to animate it, `--clip` for the animation, `--heat-scale 2%` or a length, `--frames START:END` to split '
           'the frames over farm jobs, `--engine eevee|cycles`, `--preview` (the docstring lists everything).',
           '- In Blender: Render > Skinlab Comparison on the active skinned mesh (a turntable or a joint close-up). '
           'The same renderer (`skinlab.compare`, shipped in the add-on) makes all three.', '']
    md += ['## Notes', '',
           '- A mesh counts as closed only if the weld leaves no boundary or non-manifold edge; open meshes get '
           'no volume figure, since a signed tetrahedron sum is not a volume there.',
           '- "Skinlab vs Blender" is the largest per-vertex distance between Skinlab and Blender\'s Armature '
           'modifier (Preserve Volume off for LBS, on for DQS) at the same pose.',
           '- Times are medians of a few calls on a machine shared with other work: compare methods within one '
           'row, not across runs or machines.',
           '']
    os.makedirs(a.out, exist_ok=True)
    path = os.path.join(a.out, 'comparison.md')
    with open(path, 'w', encoding='utf-8') as f:
        f.write('\n'.join(md))
    print('report: wrote %s (%.1fs)' % (path, time.perf_counter() - t0))


if __name__ == '__main__':
    main(sys.argv[sys.argv.index('--') + 1:] if '--' in sys.argv else [])
