# SPDX-License-Identifier: GPL-3.0-or-later
"""The parts of Skinlab that need no Blender: the ctypes binding to the C library (native), matrix arithmetic
(mathutil), the Pinocchio parser (pinocchio) and the PC2 writer (pc2). A plain python3 imports and tests them."""
