# SPDX-License-Identifier: GPL-3.0-or-later
"""What differs between the Blenders the comparison runs on (3.4 to 5.x)."""
import bpy


def eevee_engine_id():
    # 'BLENDER_EEVEE_NEXT' only in 4.2-4.4; 3.x and 5.x call it 'BLENDER_EEVEE'.
    ids = {i.identifier for i in bpy.types.RenderSettings.bl_rna.properties['engine'].enum_items}
    return 'BLENDER_EEVEE_NEXT' if 'BLENDER_EEVEE_NEXT' in ids else 'BLENDER_EEVEE'


def set_still_png(scene):
    ims = scene.render.image_settings
    if hasattr(ims, 'media_type'):  # 4.5+: the media type gates the format list
        ims.media_type = 'IMAGE'
    ims.file_format = 'PNG'
    ims.color_mode = 'RGB'
    ims.color_depth = '8'
    ims.compression = 15


def set_video(scene, container='MPEG4', codec='H264'):
    ims = scene.render.image_settings
    if hasattr(ims, 'media_type'):
        ims.media_type = 'VIDEO'
    ims.file_format = 'FFMPEG'
    ff = scene.render.ffmpeg
    ff.format = container
    ff.codec = codec
    ff.constant_rate_factor = 'HIGH'
    ff.gopsize = 12
    ims.color_mode = 'RGB'


def strips(sequence_editor):
    # 5.0 renamed Sequence to Strip: sequence_editor.sequences became .strips.
    return sequence_editor.strips if hasattr(sequence_editor, 'strips') else sequence_editor.sequences


def assign_action(obj, action):
    ad = obj.animation_data or obj.animation_data_create()
    ad.action = action
    # 4.4+ slotted actions: the action animates nothing until a slot is chosen.
    if hasattr(ad, 'action_slot') and ad.action_slot is None and len(getattr(action, 'slots', ())):
        ad.action_slot = action.slots[0]


def standard_view(scene):
    # Filmic (3.x) and AgX (4.x+) change colours: the heat map and its legend want the plain sRGB transform.
    vs = scene.view_settings
    vs.view_transform = 'Standard'
    vs.look = 'None'
    vs.exposure = 0.0
    vs.gamma = 1.0
    scene.render.dither_intensity = 0.0  # the legend's colours must match the rendered ones


def new_socket(ng, name, in_out, socket_type):
    """A node group input or output; returns the identifier a modifier keys its value by."""
    if hasattr(ng, 'interface'):  # 4.0+
        return ng.interface.new_socket(name=name, in_out=in_out, socket_type=socket_type).identifier
    sockets = ng.inputs if in_out == 'INPUT' else ng.outputs
    return sockets.new(socket_type, name).identifier


def enabled_socket(sockets, kind, name=None):
    """3.4's typed nodes (Named Attribute, Store Named Attribute) have one socket a data type, all but one
    disabled: the enabled one of `kind` ('VECTOR', 'RGBA', 'VALUE', ...)."""
    for s in sockets:
        if s.type == kind and s.enabled and (name is None or s.name == name):
            return s
    raise RuntimeError('no enabled %s socket%s' % (kind, ' named ' + name if name else ''))


def active_color(mesh, name):
    """Make the colour attribute `name` the one Workbench's Attribute colour and renders show."""
    ca = mesh.color_attributes
    attr = ca.get(name)
    ca.active_color = attr
    if hasattr(ca, 'render_color_index'):
        ca.render_color_index = ca.active_color_index


def modifier_input(mod, identifier):
    """A Geometry Nodes modifier's input value (5.2 moved them from ID properties to mod.properties.inputs)."""
    props = getattr(mod, 'properties', None)
    if props is not None and hasattr(props, 'inputs'):
        return getattr(props.inputs, identifier).value
    return mod[identifier]


def set_modifier_input(mod, identifier, value):
    """Set it only when it differs (a write re-evaluates the object), keeping the property's own type: 3.4
    refuses a vector input set from a tuple of Python floats, which makes an array of doubles."""
    props = getattr(mod, 'properties', None)
    if props is not None and hasattr(props, 'inputs'):
        item = getattr(props.inputs, identifier)
        old = item.value
        same = tuple(old) == tuple(value) if hasattr(old, '__len__') else old == value
        if not same:
            item.value = value
            mod.id_data.update_tag()  # 5.2's RNA inputs do not tag the object themselves
        return
    old = mod[identifier]
    if hasattr(old, '__len__'):
        if tuple(old) != tuple(value):
            for i, v in enumerate(value):
                old[i] = v
            mod.id_data.update_tag()
    elif old != value:
        mod[identifier] = value
        mod.id_data.update_tag()


def render_still(scene):
    """Render scene's camera at scene's own frame and write scene.render.filepath. The render operator takes the
    frame from the context's scene (and then sets the rendered scene to it), so the context is overridden:
    without it a comparison would render the user's frame, and evaluate the user's scene after each render."""
    with bpy.context.temp_override(scene=scene):
        bpy.ops.render.render(write_still=True, scene=scene.name)
