"""Scene code shared by tools/turntable.py, tools/report.py and the Blender tests.

Modules, one concern each:
    compat    differences between Blender 3.4, 4.x and 5.x (engines, video output, sequencer, actions)
    arm       the procedural arm: a closed capsule with two bones and smooth weights across the elbow
    load      inputs: the arm, .blend, .glb/.gltf, .fbx, a Pinocchio rig (OBJ); finds the armature and skinned meshes
    methods   one copy of the character per method (Skinlab LBS/DQS or Blender's Armature modifier), their positions
    stage     lights, camera orbit and close-ups, labels, render settings
    images    PNG tiles to side-by-side frames, contact sheets, the video (Blender's own FFmpeg output)
    measure   volume, radius ratio at a twisted joint, displacement between methods, closedness
Everything here needs bpy except measure's pure functions.
"""
