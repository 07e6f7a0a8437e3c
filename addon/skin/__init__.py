# SPDX-License-Identifier: GPL-3.0-or-later
"""One object's skin and the frame driver over all of them, in data-path order:

    inputs.py   Blender data to flat arrays: rest positions, vertex groups (CSR influences), bone matrices
    bbone.py    B-Bones: each B-Bone's weight split over its segment joints, and the joints' matrices
    methods.py  what BLEND (factors) and COR (centres) need beyond a plain bind
    skins.py    Skin: one mesh object's inputs, bind, pose, deform and write; the skins of this session
    output.py   arrays back to Blender: the attribute, the "Skinlab" modifier, the Armature modifier it stands in for
    driver.py   the handlers that update every skin when the frame, the pose or the objects change
"""
