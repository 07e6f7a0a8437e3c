# SPDX-License-Identifier: GPL-3.0-or-later
"""The comparison's own scene: render settings, lights, materials and the camera that orbits or closes up.

The renderer works in a scene of its own, so the user's scene, its render settings and its objects stay as they
were; the armature is linked into it too (its pose drives the copies) and unlinked at the end.
"""
import math
import os

import bpy
from mathutils import Vector

from . import compat, difference

ENGINES = ('workbench', 'eevee', 'cycles')
MESH_GREY = (0.62, 0.62, 0.6, 1.0)
WORLD_GREY = (0.05, 0.055, 0.06)


class Stage:
    """A scene with a camera; every datablock it makes is removed by remove()."""

    def __init__(self, name="Skinlab comparison", engine='workbench', width=640, height=480, samples=16):
        if engine not in ENGINES:
            raise ValueError("unknown engine %r (choose from %s)" % (engine, ", ".join(ENGINES)))
        self.made = []
        self.linked = []  # (collection, object) links into this scene of objects that are not ours
        self.scene = sc = self._keep(bpy.data.scenes.new(name))
        self.engine = engine
        r = sc.render
        r.resolution_x, r.resolution_y, r.resolution_percentage = width, height, 100
        r.film_transparent = False
        if hasattr(r, 'use_lock_interface'):
            r.use_lock_interface = True  # render-time frame handlers (Skinlab's) must not race the UI
        compat.set_still_png(sc)
        compat.standard_view(sc)
        sc.world = self._keep(bpy.data.worlds.new(name))
        sc.world.color = WORLD_GREY
        if engine == 'workbench':
            r.engine = 'BLENDER_WORKBENCH'
            sh = sc.display.shading
            sh.light = 'STUDIO'
            sh.color_type = 'OBJECT'
            if hasattr(sh, 'background_type'):
                sh.background_type = 'WORLD'
            sh.show_cavity = False
            sh.show_shadows = False
            sh.show_object_outline = False
            sc.display.render_aa = '8'
        elif engine == 'eevee':
            r.engine = compat.eevee_engine_id()
            if hasattr(sc.eevee, 'taa_render_samples'):
                sc.eevee.taa_render_samples = samples
        else:
            r.engine = 'CYCLES'
            cy = sc.cycles
            cy.device = 'CPU'
            cy.samples = samples
            cy.seed = 0
            cy.use_denoising = False  # Debian's 3.4/4.3 Cycles lacks OpenImageDenoise and fails otherwise
            if hasattr(cy, 'use_adaptive_sampling'):
                cy.use_adaptive_sampling = False
        if engine != 'workbench':
            w = sc.world
            w.use_nodes = True
            bg = next((n for n in w.node_tree.nodes if n.type == 'BACKGROUND'), None)
            if bg is not None:
                bg.inputs['Color'].default_value = WORLD_GREY + (1.0,)
        cam_data = self._keep(bpy.data.cameras.new("Skinlab camera"))
        self.camera = self._keep(bpy.data.objects.new("Skinlab camera", cam_data))
        sc.collection.objects.link(self.camera)
        sc.camera = self.camera
        self._grey = self._heat = None

    def _keep(self, idb):
        self.made.append(idb)
        return idb

    def link(self, obj):
        """Show an object that is not ours in this scene (the armature), until remove()."""
        if obj.name not in self.scene.collection.objects:
            self.scene.collection.objects.link(obj)
            self.linked.append(obj)

    def new_collection(self, name):
        coll = self._keep(bpy.data.collections.new(name))
        self.scene.collection.children.link(coll)
        return coll

    def new_object(self, name, data, collection=None):
        if data is not None:
            self._keep(data)
        ob = self._keep(bpy.data.objects.new(name, data))
        (collection or self.scene.collection).objects.link(ob)
        return ob

    def resolution(self, w, h):
        r = self.scene.render
        r.resolution_x, r.resolution_y = w + w % 2, h + h % 2

    def update(self):
        """Evaluate the scene as a frame change does: Skinlab's frame handler re-deforms its copies."""
        self.scene.frame_set(self.scene.frame_current)
        return self.scene.view_layers[0].depsgraph

    def render(self, path, heat=False):
        """Render the camera's view to a PNG at path. heat: Workbench shows the colour attribute."""
        if self.engine == 'workbench':
            self.scene.display.shading.color_type = 'VERTEX' if heat else 'OBJECT'
        self.scene.render.filepath = path
        os.makedirs(os.path.dirname(path), exist_ok=True)
        compat.render_still(self.scene)
        return path

    # Materials: Workbench shows the object colour or the colour attribute; EEVEE and Cycles read these.
    def grey(self, objects):
        if self._grey is None:
            self._grey = self._keep(_material("Skinlab grey", MESH_GREY))
        for ob in objects:
            ob.color = MESH_GREY
            ob.data.materials.clear()
            ob.data.materials.append(self._grey)

    def heat(self, objects):
        if self._heat is None:
            self._heat = self._keep(_material("Skinlab heat", (1.0, 1.0, 1.0, 1.0), difference.HEAT_ATTR))
        for ob in objects:
            ob.data.materials.clear()
            ob.data.materials.append(self._heat)

    def flat(self, name, rgba):
        """An emission material of one colour (markers, outlines) and the object colour to match."""
        return self._keep(_material(name, rgba, emission=True))

    def add_lights(self, center, size):
        """A key sun, a fill and a rim area light, scaled to the subject (Workbench ignores lights)."""
        for name, kind, energy, rot, offset in (
                ("Skinlab key", 'SUN', 1.6, (50.0, 0.0, 30.0), None),
                ("Skinlab fill", 'AREA', 12.0, None, (-1.2, -1.6, 0.6)),
                ("Skinlab rim", 'AREA', 20.0, None, (1.0, 1.8, 1.2))):
            data = bpy.data.lights.new(name, kind)
            data.energy = energy * (size * size if kind == 'AREA' else 1.0)
            if kind == 'AREA':
                data.size = size
            ob = self.new_object(name, data)
            if rot:
                ob.rotation_euler = [math.radians(a) for a in rot]
            else:
                ob.location = Vector(center) + Vector(offset) * size
                look_at(ob, center)

    def remove(self):
        for obj in self.linked:
            try:
                self.scene.collection.objects.unlink(obj)
            except (ReferenceError, RuntimeError):
                pass
        self.linked = []
        # Objects first (they use the data), the scene last; each removal tolerates what is already gone.
        order = (bpy.types.Object, bpy.types.Collection, bpy.types.Mesh, bpy.types.Curve, bpy.types.Camera,
                 bpy.types.Light, bpy.types.Material, bpy.types.World, bpy.types.Scene)
        stores = {bpy.types.Object: bpy.data.objects, bpy.types.Collection: bpy.data.collections,
                  bpy.types.Mesh: bpy.data.meshes, bpy.types.Curve: bpy.data.curves,
                  bpy.types.Camera: bpy.data.cameras, bpy.types.Light: bpy.data.lights,
                  bpy.types.Material: bpy.data.materials, bpy.types.World: bpy.data.worlds,
                  bpy.types.Scene: bpy.data.scenes}
        for kind in order:
            for idb in self.made:
                try:
                    if isinstance(idb, kind):
                        stores[kind].remove(idb)
                except ReferenceError:
                    pass
        self.made = []


def _material(name, color, attribute=None, emission=False):
    mat = bpy.data.materials.new(name)
    mat.diffuse_color = color  # what Workbench shows in Material mode
    mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new('ShaderNodeOutputMaterial')
    if emission:
        sh = nt.nodes.new('ShaderNodeEmission')
        sh.inputs['Color'].default_value = color
    else:
        sh = nt.nodes.new('ShaderNodeBsdfPrincipled')
        sh.inputs['Base Color'].default_value = color
        sh.inputs['Roughness'].default_value = 0.55
        if attribute:
            at = nt.nodes.new('ShaderNodeAttribute')
            at.attribute_name = attribute
            nt.links.new(at.outputs['Color'], sh.inputs['Base Color'])
    nt.links.new(sh.outputs[0], out.inputs['Surface'])
    return mat


def look_at(ob, target, up='Y'):
    d = Vector(target) - ob.location
    ob.rotation_mode = 'QUATERNION'
    ob.rotation_quaternion = d.to_track_quat('-Z', up)


def bounds(points):
    """Centre and radius of a sphere around (x, y, z) points (box centre, farthest point)."""
    lo = [min(p[k] for p in points) for k in range(3)]
    hi = [max(p[k] for p in points) for k in range(3)]
    c = Vector([(a + b) * 0.5 for a, b in zip(lo, hi)])
    return c, max(max((Vector(p) - c).length for p in points), 1e-6)


def cylinder_bounds(points):
    """Centre, radius about the vertical axis through it, and half height of (x, y, z) points."""
    lo = [min(p[k] for p in points) for k in range(3)]
    hi = [max(p[k] for p in points) for k in range(3)]
    c = Vector([(a + b) * 0.5 for a, b in zip(lo, hi)])
    r = max(math.hypot(p[0] - c.x, p[1] - c.y) for p in points)
    return c, max(r, 1e-6), max(0.5 * (hi[2] - lo[2]), 1e-6)


class Camera:
    """The stage's perspective camera: orbiting a cylinder about world Z, or looking at a sphere from a
    direction."""

    def __init__(self, stage, lens=50.0):
        self.stage = stage
        self.ob = stage.camera
        self.ob.data.lens = lens
        self.ob.data.sensor_fit = 'AUTO'

    def _half_angles(self):
        r = self.stage.scene.render
        aspect = r.resolution_x / r.resolution_y
        data = self.ob.data
        # AUTO fit puts the sensor width on the longer side.
        half_long = math.atan(0.5 * data.sensor_width / data.lens)
        half_short = math.atan(math.tan(half_long) / max(aspect, 1.0 / aspect))
        return (half_long, half_short) if aspect >= 1.0 else (half_short, half_long)  # (horizontal, vertical)

    def frame_cylinder(self, center, radius, half_height, elevation=12.0, margin=1.06):
        """Distance that keeps a cylinder (about Z) in view from any azimuth at this elevation."""
        half_w, half_v = self._half_angles()
        e = math.radians(elevation)
        fit_h = radius + half_height / math.tan(half_v) + radius * math.tan(e)
        self.center, self.elevation = Vector(center), e
        self.distance = margin * max(radius / math.sin(half_w), fit_h)
        self._clip(radius + half_height)

    def frame_sphere(self, center, radius, margin=1.05):
        half_w, half_v = self._half_angles()
        self.center = Vector(center)
        self.distance = margin * radius / math.sin(min(half_w, half_v))
        self._clip(radius)

    def _clip(self, size):
        self.ob.data.clip_start = max(1e-4, 0.02 * size)
        self.ob.data.clip_end = self.distance * 4.0 + 4.0 * size

    def orbit(self, index, count, start_azimuth=-90.0):
        """Place the camera for orbit frame index of count; azimuth -90 looks from -Y (a glTF character's
        front). Returns the azimuth in degrees from the start."""
        a = math.radians(start_azimuth) + 2.0 * math.pi * index / count
        e = self.elevation
        self.look_from(Vector((math.cos(a) * math.cos(e), math.sin(a) * math.cos(e), math.sin(e))))
        return (360.0 * index / count) % 360.0

    def look_from(self, direction, up=None):
        """Put the camera on the side `direction` (unit, from the centre towards the camera), looking at it."""
        d = Vector(direction).normalized()
        self.ob.location = self.center + d * self.distance
        self.ob.rotation_mode = 'QUATERNION'
        if up is None:
            self.ob.rotation_quaternion = (-d).to_track_quat('-Z', 'Y')
        else:
            # Camera's -Z along -d, its Y as close to `up` as possible.
            z = d
            x = Vector(up).cross(z)
            if x.length < 1e-6:
                x = Vector((1.0, 0.0, 0.0)).cross(z)
            x.normalize()
            y = z.cross(x)
            from mathutils import Matrix
            m = Matrix((x, y, z)).transposed()
            self.ob.rotation_quaternion = m.to_quaternion()
