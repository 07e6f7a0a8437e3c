"""Render settings, lights, materials, the orbiting camera, close-up framing and the column label."""
import math

import bpy
from mathutils import Vector

from . import compat

ENGINES = ('workbench', 'eevee', 'cycles')
MESH_GREY = (0.62, 0.62, 0.6, 1.0)
WORLD_GREY = (0.05, 0.055, 0.06)
HEAT_ATTR = 'skinlab_heat'


def setup_render(scene, engine='workbench', width=320, height=240, samples=16):
    if engine not in ENGINES:
        raise ValueError('unknown engine %r (choose from %s)' % (engine, ', '.join(ENGINES)))
    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = width, height, 100
    r.film_transparent = False
    if hasattr(r, 'use_lock_interface'):
        r.use_lock_interface = True  # render-time handlers (Skinlab's) must not race the UI
    compat.set_still_png(scene)
    compat.standard_view(scene)
    if scene.world is None:
        scene.world = bpy.data.worlds.new('Skinlab world')
    scene.world.color = WORLD_GREY
    if engine == 'workbench':
        r.engine = 'BLENDER_WORKBENCH'
        sh = scene.display.shading
        sh.light = 'STUDIO'
        sh.color_type = 'OBJECT'
        sh.background_type = 'WORLD'
        sh.show_cavity = False
        sh.show_shadows = False
        sh.show_object_outline = False
        scene.display.render_aa = '8'
    elif engine == 'eevee':
        r.engine = compat.eevee_engine_id()
        ee = scene.eevee
        if hasattr(ee, 'taa_render_samples'):
            ee.taa_render_samples = samples
    else:
        r.engine = 'CYCLES'
        cy = scene.cycles
        cy.device = 'CPU'
        cy.samples = samples
        cy.seed = 0
        cy.use_denoising = False  # Debian's 3.4/4.3 Cycles has no OpenImageDenoise and fails otherwise
        if hasattr(cy, 'use_adaptive_sampling'):
            cy.use_adaptive_sampling = False
    _world_nodes(scene.world)


def _world_nodes(world):
    # EEVEE and Cycles read the node tree, Workbench reads world.color: keep both the same grey.
    world.use_nodes = True
    bg = next((n for n in world.node_tree.nodes if n.type == 'BACKGROUND'), None)
    if bg is not None:
        bg.inputs['Color'].default_value = WORLD_GREY + (1.0,)
        bg.inputs['Strength'].default_value = 1.0


def add_lights(scene, center, size):
    """A key sun, a fill area and a rim area, scaled to the subject (Workbench ignores them)."""
    objs = []
    for name, kind, energy, rot, offset in (
            ('Skinlab key', 'SUN', 1.6, (50.0, 0.0, 30.0), None),
            ('Skinlab fill', 'AREA', 12.0, None, (-1.2, -1.6, 0.6)),
            ('Skinlab rim', 'AREA', 20.0, None, (1.0, 1.8, 1.2))):
        data = bpy.data.lights.new(name, kind)
        data.energy = energy * (size * size if kind == 'AREA' else 1.0)
        if kind == 'AREA':
            data.size = size
        ob = bpy.data.objects.new(name, data)
        scene.collection.objects.link(ob)
        if rot:
            ob.rotation_euler = [math.radians(a) for a in rot]
        else:
            ob.location = Vector(center) + Vector(offset) * size
            _look_at(ob, center)
        objs.append(ob)
    return objs


def _material(name, color, emission=False, attribute=None):
    mat = bpy.data.materials.get(name) or bpy.data.materials.new(name)
    mat.diffuse_color = color  # what Workbench shows in Material colour mode
    mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new('ShaderNodeOutputMaterial')
    if emission:
        sh = nt.nodes.new('ShaderNodeEmission')
        sh.inputs['Color'].default_value = color
        sh.inputs['Strength'].default_value = 1.0
        nt.links.new(sh.outputs[0], out.inputs['Surface'])
        return mat
    sh = nt.nodes.new('ShaderNodeBsdfPrincipled')
    sh.inputs['Base Color'].default_value = color
    sh.inputs['Roughness'].default_value = 0.55
    if attribute:
        at = nt.nodes.new('ShaderNodeAttribute')
        at.attribute_name = attribute
        nt.links.new(at.outputs['Color'], sh.inputs['Base Color'])
    nt.links.new(sh.outputs[0], out.inputs['Surface'])
    return mat


def shade_grey(objects):
    mat = _material('Skinlab grey', MESH_GREY)
    for ob in objects:
        ob.color = MESH_GREY
        ob.data.materials.clear()
        ob.data.materials.append(mat)


def shade_heat(objects):
    mat = _material('Skinlab heat', (1.0, 1.0, 1.0, 1.0), attribute=HEAT_ATTR)
    for ob in objects:
        ob.data.materials.clear()
        ob.data.materials.append(mat)


def bounds(points):
    """Centre and radius of a bounding sphere around (x, y, z) points (box centre, farthest point)."""
    lo = [min(p[k] for p in points) for k in range(3)]
    hi = [max(p[k] for p in points) for k in range(3)]
    c = Vector([(a + b) * 0.5 for a, b in zip(lo, hi)])
    r = max((Vector(p) - c).length for p in points)
    return c, max(r, 1e-6)


def cylinder_bounds(points):
    """Centre, horizontal radius about the vertical axis through it, and half height of (x, y, z) points."""
    lo = [min(p[k] for p in points) for k in range(3)]
    hi = [max(p[k] for p in points) for k in range(3)]
    c = Vector([(a + b) * 0.5 for a, b in zip(lo, hi)])
    r = max(math.hypot(p[0] - c.x, p[1] - c.y) for p in points)
    return c, max(r, 1e-6), max(0.5 * (hi[2] - lo[2]), 1e-6)


def _look_at(ob, target):
    d = Vector(target) - ob.location
    ob.rotation_mode = 'QUATERNION'
    ob.rotation_quaternion = d.to_track_quat('-Z', 'Y')


class Camera:
    """A perspective camera that orbits `center` about the world Z axis, framing a sphere of `radius`."""

    def __init__(self, scene, center, radius, lens=50.0, elevation=12.0, margin=1.08, height=None):
        data = bpy.data.cameras.new('Skinlab camera')
        data.lens = lens
        data.sensor_fit = 'AUTO'
        data.clip_start = radius * 0.01
        data.clip_end = radius * 100.0
        self.ob = bpy.data.objects.new('Skinlab camera', data)
        scene.collection.objects.link(self.ob)
        scene.camera = self.ob
        self.scene = scene
        self.center = Vector(center)
        self.elevation = math.radians(elevation)
        r = scene.render
        aspect = r.resolution_x / r.resolution_y
        # AUTO fit puts the sensor width on the longer side; the shorter side limits the framing.
        half_long = math.atan(0.5 * data.sensor_width / lens)
        half_short = math.atan(math.tan(half_long) / max(aspect, 1.0 / aspect))
        self.half_h = half_short if aspect >= 1.0 else half_long  # the vertical half angle
        half_w = half_long if aspect >= 1.0 else half_short
        if height is None:
            self.distance = margin * radius / math.sin(half_short)
        else:
            # A cylinder (radius about Z, half height) seen from any azimuth: fit its width and its height.
            fit_h = radius + 1.1 * height / math.tan(self.half_h) + radius * math.tan(self.elevation)
            self.distance = margin * max(radius / math.sin(half_w), fit_h)
        self.label = None

    def orbit(self, index, count, start_azimuth=-90.0):
        """Place the camera for orbit frame `index` of `count`; azimuth -90 looks from -Y (the front)."""
        a = math.radians(start_azimuth) + 2.0 * math.pi * index / count
        e = self.elevation
        off = Vector((math.cos(a) * math.cos(e), math.sin(a) * math.cos(e), math.sin(e))) * self.distance
        # Aim a little above the centre: the subject sits lower, clear of the label at the top.
        target = self.center + Vector((0.0, 0.0, 0.08 * self.distance * math.tan(self.half_h)))
        self.ob.location = target + off
        _look_at(self.ob, target)
        return math.degrees(a - math.radians(start_azimuth)) % 360.0

    def add_label(self, text=''):
        """A text object fixed to the top of the frame: it follows the camera round the orbit."""
        cu = bpy.data.curves.new('Skinlab label', 'FONT')
        cu.body = text
        cu.align_x = 'CENTER'
        cu.align_y = 'TOP'
        ob = bpy.data.objects.new('Skinlab label', cu)
        self.scene.collection.objects.link(ob)
        ob.parent = self.ob
        d = self.ob.data.clip_start * 20.0
        r = self.scene.render
        h = math.tan(self.half_h) * d
        self._label_h, self._label_w = h, h * r.resolution_x / r.resolution_y
        ob.location = (0.0, 0.93 * h, -d)
        ob.color = (1.0, 1.0, 1.0, 1.0)
        ob.data.materials.append(_material('Skinlab label', (1.0, 1.0, 1.0, 1.0), emission=True))
        self.label = ob
        self.set_label(text)
        return ob

    def set_label(self, text):
        # Font size: a fifth of the half height, smaller when the text would not fit the width.
        self.label.data.body = text
        self.label.data.size = min(0.2 * self._label_h, 3.0 * self._label_w / max(1, len(text)))
