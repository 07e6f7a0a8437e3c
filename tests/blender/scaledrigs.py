"""The rigs with scaled bones shared by test_reference_scaled.py and test_reference_scaled_dqs.py."""
import bpy

import reference as ref

RIGS = ("Tube", "CesiumMan", "Fox")
FRAMES = list(range(1, 13))


def load(rig, scale):
    """Build or import RIG, keyframe a pseudo-random pose on each of FRAMES; return (mesh, armature, frames)."""
    if rig == "Tube":
        bpy.ops.wm.read_homefile(use_empty=True)
        obj, arm = ref.build_tube_rig()
        # Object transforms on both, so they have to be folded in.
        arm.location, arm.rotation_euler, arm.scale = (0.5, -1.0, 0.2), (0.3, -0.2, 0.7), (1.3, 1.3, 1.3)
        obj.location, obj.rotation_euler = (-0.4, 0.1, 0.0), (0.0, 0.5, -0.3)
        ref.keyframe_random_poses(arm, FRAMES, seed=7, scale=scale)
    else:
        meshes, arm = ref.import_gltf(rig + ".glb")
        obj = meshes[0]
        # Milder on the real characters: their bones are short and many, and scale compounds down the chain.
        ref.keyframe_random_poses(arm, FRAMES, seed=3, scale=scale, max_angle=0.5, scale_range=(0.8, 1.25))
    return obj, arm, FRAMES
