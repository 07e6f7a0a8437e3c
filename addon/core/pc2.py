# SPDX-License-Identifier: GPL-3.0-or-later
"""PC2 point caches, as Blender's Mesh Cache modifier reads them. No bpy.

A 32-byte little-endian header `<12siiffi` (b"POINTCACHE2\\0", version 1, points, start frame, sample rate,
samples), then samples x points x float32[3], object-local.
"""
import struct
import sys
from array import array

from .native import SkinlabError

MAGIC = b"POINTCACHE2\0"
VERSION = 1
HEADER = struct.Struct("<12siiffi")


def write_header(f, n_points, start_frame, n_samples, sample_rate=1.0):
    f.write(HEADER.pack(MAGIC, VERSION, n_points, float(start_frame), float(sample_rate), n_samples))


def write_sample(f, positions):
    """Append one sample: 3 * n_points floats (array('f') or any sequence), written little-endian."""
    if sys.byteorder != "little" or not isinstance(positions, array) or positions.typecode != 'f':
        positions = array('f', positions)
        if sys.byteorder != "little":
            positions.byteswap()
    positions.tofile(f)


def read_header(path):
    """The header of a PC2 file as a dict (version, points, start, rate, samples); SkinlabError if it is not one."""
    with open(path, "rb") as f:
        raw = f.read(HEADER.size)
    if len(raw) < HEADER.size:
        raise SkinlabError("%s: %d bytes, too short for a PC2 header" % (path, len(raw)))
    magic, version, points, start, rate, samples = HEADER.unpack(raw)
    if magic != MAGIC:
        raise SkinlabError("%s: not a PC2 file (magic %r)" % (path, magic))
    return {"version": version, "points": points, "start": start, "rate": rate, "samples": samples}
