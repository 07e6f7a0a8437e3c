# SPDX-License-Identifier: GPL-3.0-or-later
"""The live difference view: in the viewport, while posing, scrubbing or playing, the distance between the
object's own Skinlab method and a second one, as the colour attribute "skinlab_heat" (Workbench's Attribute
colour shows it).

Properties > Object > Skinlab > Difference turns it on per object (obj.skinlab_difference). While it is on, the
skin's frame step (skin.skins.Skin.update) calls after_write() once it has written its own positions: one more
deform with the same bone matrices, for the second method, written as the difference modifier's input
(difference.py). When it is off the step does nothing more and the object has no difference modifier. The colours
run to one fixed scale, a share of the object's height or a length, stated in the panel. Final renders leave it
out unless "Show in Renders" is on.
"""
import bpy
from mathutils import Vector

from . import difference

METHODS = (
    ('LBS', "Linear Blend", "Skinlab's Linear Blend Skinning"),
    ('DQS', "Dual Quaternion", "Skinlab's Dual Quaternion Skinning"),
    ('BLEND', "Blend LBS/DQS", "Skinlab's per-vertex blend, with the object's blend settings"),
    ('COR', "Optimized Centers of Rotation", "Skinlab's CoR"),
)
_bounds = {}  # object name -> (vertex count, the 8 corners of the mesh's own box): the height without a pass a frame


def settings(obj):
    return getattr(obj, "skinlab_difference", None)


def local_corners(obj, cached=True):
    """The 8 corners of the box around the mesh's own coordinates, or None. cached: the view reads them every
    frame, so it keeps them by object and vertex count until it is turned off."""
    mesh = obj.data
    hit = _bounds.get(obj.name) if cached else None
    if hit is not None and hit[0] == len(mesh.vertices):
        return hit[1]
    from array import array
    co = array('f', bytes(12 * len(mesh.vertices)))
    mesh.vertices.foreach_get('co', co)
    if not co:
        return None
    lo = [min(co[k::3]) for k in range(3)]
    hi = [max(co[k::3]) for k in range(3)]
    corners = [Vector((x, y, z)) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    if cached:
        _bounds[obj.name] = (len(mesh.vertices), corners)
    return corners


def height(obj):
    """The largest side of the world-space box around the object's rest mesh (its own coordinates)."""
    from .render import rest_height
    return rest_height([obj], cached=True)


def scale_of(obj):
    """The distance (world units) shown red."""
    s = settings(obj)
    return s.length if s.scale_kind == 'LENGTH' else s.percent / 100.0 * height(obj)


def linked_problem(obj):
    """Why the view cannot be on for obj, or None."""
    from ..skin import output
    if output.find_modifier(obj) is None:
        return "'%s' is not skinned by Skinlab (Add it first)" % obj.name
    if obj.data.library is not None:
        return ("the mesh '%s' is linked from %s: the difference view writes attributes on the mesh, which a "
                "linked mesh does not take" % (obj.data.name, obj.data.library.filepath))
    return None


def after_write(skin, obj, matrices, method, depsgraph):
    """The skin's frame step wrote method's positions with these matrices: add the second method's."""
    s = settings(obj)
    if s is None or not s.show:
        return
    from ..skin.skins import is_render
    mod = difference.find_modifier(obj)
    if mod is None or (is_render(depsgraph) and not s.in_render):
        return
    if s.against == method:
        positions = skin.out  # the same method: no second deform, the difference is zero
    else:
        positions = skin.deform_frame(obj, s.against, matrices, depsgraph, _buffer(skin))  # the frame's input too
    difference.write_compare(obj, positions)
    difference.set_scale(obj, scale_of(obj))


def _buffer(skin):
    buf = getattr(skin, "difference_out", None)
    n = 3 * skin.bind.vertex_count
    if buf is None or len(buf) != n:
        from array import array
        buf = skin.difference_out = array('f', bytes(4 * n))
    return buf


def _refresh(obj):
    """Deform obj again now (the view was turned on, or its method or scale changed)."""
    from ..skin import driver
    driver.update(obj, bpy.context.evaluated_depsgraph_get(), force=True)


_undoing = False


def _toggled(self, context):
    global _undoing
    if _undoing:
        return
    obj = self.id_data
    if self.show:
        if linked_problem(obj):  # the panel says why
            _undoing = True
            try:
                self.show = False
            finally:
                _undoing = False
            return
        difference.add_modifier(obj, scale_of(obj))
        _render_flag(obj, self.in_render)
        _refresh(obj)
    else:
        difference.remove(obj)
        _bounds.pop(obj.name, None)


def forget(obj):
    """Turn the view off for obj (Skinlab's Remove: nothing left to compare)."""
    s = settings(obj)
    if s is not None and s.show:
        s.show = False
    elif difference.find_modifier(obj) is not None:
        difference.remove(obj)


def _changed(self, context):
    obj = self.id_data
    if self.show and difference.find_modifier(obj) is not None:
        _render_flag(obj, self.in_render)
        _refresh(obj)


def _render_flag(obj, on):
    mod = difference.find_modifier(obj)
    if mod is not None and mod.show_render != on:
        mod.show_render = on


class SkinlabDifferenceSettings(bpy.types.PropertyGroup):
    show: bpy.props.BoolProperty(
        name="Show Difference", default=False, update=_toggled,
        description="Colour the mesh by its distance to a second method, live while posing and playing (one more "
        "skinning a frame while on)")
    against: bpy.props.EnumProperty(name="Against", items=METHODS, default='LBS', update=_changed,
                                    description="The second method, computed with the same pose")
    scale_kind: bpy.props.EnumProperty(name="Scale", default='PERCENT', update=_changed, items=(
        ('PERCENT', "Share of Height", "Red at a share of the object's height"),
        ('LENGTH', "Length", "Red at a length in scene units")))
    percent: bpy.props.FloatProperty(name="Red At", default=5.0, min=0.001, max=100.0, subtype='PERCENTAGE',
                                     update=_changed, description="The distance shown red, as a share of the "
                                     "object's height (the largest side of its rest bounds)")
    length: bpy.props.FloatProperty(name="Red At", default=0.05, min=1e-6, subtype='DISTANCE', unit='LENGTH',
                                    update=_changed, description="The distance shown red")
    in_render: bpy.props.BoolProperty(name="Show in Renders", default=False, update=_changed,
                                      description="Also colour final renders (Workbench with Attribute colour, or "
                                      "a material reading the skinlab_heat attribute)")


class SKINLAB_OT_difference_shading(bpy.types.Operator):
    """Show colour attributes in this screen's 3D Viewports (Solid shading, Attribute colour)"""
    bl_idname = "skinlab.difference_shading"
    bl_label = "Viewport: Attribute Colour"
    bl_options = {'REGISTER'}

    def execute(self, context):
        n = 0
        for area in (context.screen.areas if context.screen else ()):
            if area.type == 'VIEW_3D':
                sh = area.spaces.active.shading
                if sh.type not in ('SOLID', 'WIREFRAME'):
                    sh.type = 'SOLID'
                sh.color_type = 'VERTEX'
                n += 1
        if not n:
            self.report({'WARNING'}, "Skinlab: no 3D Viewport in this screen")
            return {'CANCELLED'}
        return {'FINISHED'}


class OBJECT_PT_skinlab_difference(bpy.types.Panel):
    bl_label = "Difference"
    bl_parent_id = "OBJECT_PT_skinlab"
    bl_space_type = 'PROPERTIES'
    bl_region_type = 'WINDOW'
    bl_context = "object"
    bl_options = {'DEFAULT_CLOSED'}

    @classmethod
    def poll(cls, context):
        from ..skin import output
        obj = context.object
        return obj is not None and obj.type == 'MESH' and output.find_modifier(obj) is not None

    def draw_header(self, context):
        self.layout.prop(context.object.skinlab_difference, "show", text="")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        obj = context.object
        s = obj.skinlab_difference
        col = layout.column()
        col.active = s.show
        col.label(text="%s against" % obj.skinlab.method)
        col.prop(s, "against")
        col.prop(s, "scale_kind")
        col.prop(s, "percent" if s.scale_kind == 'PERCENT' else "length")
        scene = context.scene
        from .render import length_text
        red = scale_of(obj)
        col.label(text="Red at %s and more, every frame" % length_text(red, scene), icon='INFO')
        col.label(text="(%.3g%% of the height, %s)" % (100.0 * red / height(obj), length_text(height(obj), scene)))
        if s.show:
            d = difference.distances(obj, context.evaluated_depsgraph_get())
            if d is not None and len(d):
                col.label(text="Largest now: %s" % length_text(max(d), scene))
        col.prop(s, "in_render")
        problem = linked_problem(obj)
        if problem:
            col.label(text=problem, icon='ERROR')
        layout.operator(SKINLAB_OT_difference_shading.bl_idname, icon='SHADING_SOLID')


_CLASSES = (SkinlabDifferenceSettings, SKINLAB_OT_difference_shading, OBJECT_PT_skinlab_difference)


def register():
    for cls in _CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Object.skinlab_difference = bpy.props.PointerProperty(type=SkinlabDifferenceSettings)
    from ..skin import skins
    if after_write not in skins.AFTER_WRITE:
        skins.AFTER_WRITE.append(after_write)


def unregister():
    from ..skin import skins
    if after_write in skins.AFTER_WRITE:
        skins.AFTER_WRITE.remove(after_write)
    del bpy.types.Object.skinlab_difference
    for cls in reversed(_CLASSES):
        bpy.utils.unregister_class(cls)
    _bounds.clear()
