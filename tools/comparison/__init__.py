"""What tools/turntable.py, tools/report.py and the Blender tests share besides the add-on's renderer.

Modules, one concern each:
    arm       the procedural arm: a closed capsule with two bones and smooth weights across the elbow
    load      inputs: the arm, .blend, .glb/.gltf, .fbx, a Pinocchio rig (OBJ); finds the armature and skinned meshes
    methods   the skinlab add-on from build/skinlab; rest positions
    measure   volume, radius ratio at a twisted joint, bulge at a bent one, distances, closedness (no bpy)
The comparison renderer itself ships in the add-on: addon/compare/ (skinlab.compare).
"""
