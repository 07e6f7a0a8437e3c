# SPDX-License-Identifier: GPL-3.0-or-later
"""Settings on the object (obj.skinlab).

Only what the user or the API sets is stored. Status figures are read-only properties computed from the object's
Skin (skin/skins.py): writing a stored property from a handler would tag the object and evaluate it again.
"""
import bpy

from ..core import native
from ..skin import skins

METHOD_ITEMS = (
    ("LBS", "Linear Blend", "Linear Blend Skinning: blend the bone matrices"),
    ("DQS", "Dual Quaternion", "Dual Quaternion Skinning: blend rigid motions; keeps volume at bent joints"),
    ("BLEND", "Blend LBS/DQS", "A per-vertex mix of Linear Blend (0) and Dual Quaternion (1), painted in a vertex "
     "group or one factor for all"),
    ("COR", "Optimized Centers of Rotation", "Le and Hodgins 2016: each vertex rotates about a precomputed centre; "
     "no candy-wrapper and no bulge at joints"),
)


# Settings kept by a library override (a linked character's override stores them, and gets them back on reload and
# resync).
_OVERRIDE = {'LIBRARY_OVERRIDABLE'}


def _retag(self, context):
    # The blend settings change the bind: tag the object so that the depsgraph handler re-deforms it.
    self.id_data.update_tag()


def _poll_armature(self, obj):
    return obj.type == 'ARMATURE'


def _status_value(attr, default, part="status"):
    def get(self):
        skin = skins.peek(self.id_data)
        return default if skin is None else getattr(getattr(skin, part), attr)
    return get


class SkinlabObjectSettings(bpy.types.PropertyGroup):
    method: bpy.props.EnumProperty(name="Method", items=METHOD_ITEMS, default='DQS',
                                   description="How the bones' motions are blended at a vertex", override=_OVERRIDE)
    dq_sign: bpy.props.EnumProperty(
        name="Sign Rule", default='BLENDER', update=_retag, override=_OVERRIDE,
        items=(("BLENDER", "Blender's", "As Preserve Volume: each bone's sign against the sum so far, in the order "
                "of the vertex's groups (the result then matches Blender's on every rig)"),
               ("STRONGEST", "Strongest Influence", "Each bone's sign against the vertex's strongest bone: the "
                "result does not depend on the order of the vertex groups (differs from Blender's where a vertex's "
                "bones turn more than 180 degrees apart)")),
        description="How Dual Quaternion, Blend and COR choose each bone's quaternion sign at a vertex")
    armature: bpy.props.PointerProperty(name="Armature", type=bpy.types.Object, poll=_poll_armature,
                                        description="The armature whose pose deforms this mesh", override=_OVERRIDE)
    blend_group: bpy.props.StringProperty(
        name="Blend Group", update=_retag,
        description="Blend method: vertex group of the per-vertex mix, 0 = Linear Blend, 1 = Dual Quaternion (a "
        "vertex outside the group reads 0); empty or missing: Blend Factor for all", override=_OVERRIDE)
    blend_factor: bpy.props.FloatProperty(
        name="Blend Factor", min=0.0, max=1.0, default=0.5, subtype='FACTOR', update=_retag,
        description="Blend method without a Blend Group: the mix for every vertex, 0 = Linear Blend, "
        "1 = Dual Quaternion", override=_OVERRIDE)
    # The Armature modifier Skinlab stands in for, and its visibility before Skinlab turned it off.
    armature_modifier: bpy.props.StringProperty(name="Armature Modifier", options={'HIDDEN'}, override=_OVERRIDE)
    # What finds that modifier again when it is renamed: its persistent id (4.2+), else its place in the stack.
    armature_modifier_uid: bpy.props.IntProperty(options={'HIDDEN'}, override=_OVERRIDE)
    armature_modifier_index: bpy.props.IntProperty(default=-1, options={'HIDDEN'}, override=_OVERRIDE)
    # A file written with Skinlab hands the pose over to Blender's Armature modifier (so that it opens animated
    # where the add-on is not installed): handed_over marks it, live_show_* keep Skinlab's own visibility, detached
    # whether the Armature modifier's armature was cleared (the add-on takes it all back when it opens the file).
    handed_over: bpy.props.BoolProperty(options={'HIDDEN'}, override=_OVERRIDE)
    live_show_viewport: bpy.props.BoolProperty(default=True, options={'HIDDEN'}, override=_OVERRIDE)
    live_show_render: bpy.props.BoolProperty(default=True, options={'HIDDEN'}, override=_OVERRIDE)
    detached: bpy.props.BoolProperty(options={'HIDDEN'}, override=_OVERRIDE)
    saved_show_viewport: bpy.props.BoolProperty(default=True, options={'HIDDEN'}, override=_OVERRIDE)
    saved_show_render: bpy.props.BoolProperty(default=True, options={'HIDDEN'}, override=_OVERRIDE)
    saved_object: bpy.props.PointerProperty(type=bpy.types.Object, options={'HIDDEN'}, override=_OVERRIDE)
    # Remove turned off the Skinlab modifier this object's library gave it (an override cannot delete it): that
    # modifier is not Skinlab's any more until Add turns it on again (output.dormant_modifier).
    dormant: bpy.props.BoolProperty(options={'HIDDEN'}, override=_OVERRIDE)
    # The local object whose mesh holds the result when this object's mesh is linked (library overrides).
    helper: bpy.props.PointerProperty(type=bpy.types.Object, options={'HIDDEN'}, override=_OVERRIDE)

    # Read-only status, from the object's Skin in this session.
    status: bpy.props.StringProperty(name="Status", get=_status_value("text", "Not bound yet"))
    status_error: bpy.props.BoolProperty(name="Error", get=_status_value("error", False))
    vertices: bpy.props.IntProperty(name="Vertices", get=_status_value("vertices", 0))
    bones: bpy.props.IntProperty(name="Bones", get=_status_value("bones", 0))
    influences: bpy.props.IntProperty(name="Influences", get=_status_value("influences", 0))
    last_deform_ms: bpy.props.FloatProperty(name="Last Deform", unit='NONE', precision=3,
                                            get=_status_value("last_ms", 0.0),
                                            description="Pose read + skinning + attribute write, in milliseconds")
    deform_count: bpy.props.IntProperty(name="Deforms", get=_status_value("deform_count", 0),
                                        description="Deformations written in this session")
    cor_ms: bpy.props.FloatProperty(name="COR Precompute", precision=1, get=_status_value("ms", 0.0, "cor"),
                                    description="Last computation of the centres of rotation, in milliseconds "
                                    "(once a bind: again after a weight or topology change)")


def _threads_changed(self, context):
    native.set_threads(self.threads)


# The add-on's package name (this module's package is its ui/): "skinlab" as a legacy add-on,
# "bl_ext.<repository>.skinlab" as an extension.
ADDON_PACKAGE = __package__.rpartition(".")[0]


class SkinlabPreferences(bpy.types.AddonPreferences):
    bl_idname = ADDON_PACKAGE

    threads: bpy.props.IntProperty(name="Threads", min=0, max=256, default=0, update=_threads_changed,
                                   description="Threads the skinning runs on (0: one a CPU core)")
    detach_armature: bpy.props.BoolProperty(
        name="Detach Armature Modifier", default=True,
        description="While Skinlab stands in for an Armature modifier, also clear the modifier's armature (given "
                    "back on Remove): a disabled modifier still makes every pose change evaluate the mesh once "
                    "for nothing")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(self, "threads")
        layout.prop(self, "detach_armature")


def preferences():
    """The add-on's preferences, or None (e.g. while it is being registered)."""
    addon = bpy.context.preferences.addons.get(ADDON_PACKAGE)
    return addon.preferences if addon is not None else None


_CLASSES = (SkinlabObjectSettings, SkinlabPreferences)


def register():
    for cls in _CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Object.skinlab = bpy.props.PointerProperty(type=SkinlabObjectSettings, override=_OVERRIDE)
    # Render > Lock Interface as it was before Skinlab's first Add in the scene (-1: Skinlab changed nothing); the
    # last Remove gives it back.
    bpy.types.Scene.skinlab_lock_interface_was = bpy.props.IntProperty(default=-1, options={'HIDDEN'})
    prefs = preferences()
    native.set_threads(prefs.threads if prefs is not None else 0)


def unregister():
    del bpy.types.Scene.skinlab_lock_interface_was
    del bpy.types.Object.skinlab
    for cls in reversed(_CLASSES):
        bpy.utils.unregister_class(cls)
