"""What differs between the Blenders the project runs on (3.4.1, 4.3.2, 5.2.2)."""
import bpy

VERSION = bpy.app.version


def eevee_engine_id():
    # 'BLENDER_EEVEE_NEXT' only in 4.2-4.4; 3.x and 5.x call it 'BLENDER_EEVEE'.
    ids = {i.identifier for i in bpy.types.RenderSettings.bl_rna.properties['engine'].enum_items}
    return 'BLENDER_EEVEE_NEXT' if 'BLENDER_EEVEE_NEXT' in ids else 'BLENDER_EEVEE'


def set_still_png(scene):
    ims = scene.render.image_settings
    if hasattr(ims, 'media_type'):  # 4.5+: the media type gates the format list
        ims.media_type = 'IMAGE'
    ims.file_format = 'PNG'
    ims.color_mode = 'RGBA'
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
    # Filmic (3.x) and AgX (4.x+) change colours; the heat map and pixel tests want the plain sRGB transform.
    scene.view_settings.view_transform = 'Standard'
    scene.view_settings.look = 'None'
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0


def new_color_attribute(mesh, name):
    if name in mesh.attributes:
        mesh.attributes.remove(mesh.attributes[name])
    attr = mesh.color_attributes.new(name=name, type='FLOAT_COLOR', domain='POINT')
    mesh.color_attributes.active_color = attr
    if hasattr(mesh.color_attributes, 'render_color_index'):
        mesh.color_attributes.render_color_index = mesh.color_attributes.active_color_index
    return attr
