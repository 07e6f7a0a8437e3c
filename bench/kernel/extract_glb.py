#!/usr/bin/env python3
"""Extract one skinned mesh from a .glb into the kernel benchmark's flat binary file (stdlib only).

    python3 bench/kernel/extract_glb.py data/gltf/CesiumMan.glb build/bench/cesiumman.skin

Every primitive that has POSITION, NORMAL, JOINTS_0 and WEIGHTS_0 is appended, in file order (a glTF skin's
joints are shared by all primitives of a mesh, so the joint indices stay valid). Output, little-endian:
    char magic[8] = "SKLBENCH"; uint32 version = 1, n_vertices, n_bones, influences_per_vertex (4);
    float32 positions[3n]; float32 normals[3n]; uint32 joints[4n]; float32 weights[4n]
"""
import json
import struct
import sys
from array import array

GLB_MAGIC = 0x46546C67  # "glTF"
CHUNK_JSON = 0x4E4F534A
CHUNK_BIN = 0x004E4942

# componentType -> (struct code, bytes, max value when normalized)
COMPONENTS = {
    5120: ("b", 1, 127.0),
    5121: ("B", 1, 255.0),
    5122: ("h", 2, 32767.0),
    5123: ("H", 2, 65535.0),
    5125: ("I", 4, None),
    5126: ("f", 4, None),
}
WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def read_glb(path):
    with open(path, "rb") as f:
        data = f.read()
    magic, version, length = struct.unpack_from("<III", data, 0)
    if magic != GLB_MAGIC or version != 2 or length > len(data):
        raise ValueError("%s: not a glTF 2.0 binary" % path)
    doc, binary, pos = None, b"", 12
    while pos + 8 <= length:
        chunk_len, chunk_type = struct.unpack_from("<II", data, pos)
        body = data[pos + 8:pos + 8 + chunk_len]
        if chunk_type == CHUNK_JSON:
            doc = json.loads(body.decode("utf-8"))
        elif chunk_type == CHUNK_BIN and not binary:
            binary = body
        pos += 8 + chunk_len  # chunks are 4-byte aligned by padding included in chunk_len
    if doc is None:
        raise ValueError("%s: no JSON chunk" % path)
    return doc, binary


def read_accessor(doc, binary, index):
    """The accessor's values as a flat list of floats/ints (count * width), honouring byteStride and normalized."""
    acc = doc["accessors"][index]
    if "sparse" in acc:
        raise ValueError("accessor %d: sparse accessors are not supported" % index)
    code, size, norm_max = COMPONENTS[acc["componentType"]]
    width = WIDTHS[acc["type"]]
    count = acc["count"]
    view = doc["bufferViews"][acc["bufferView"]]
    if view.get("buffer", 0) != 0:
        raise ValueError("accessor %d: only the GLB's own buffer 0 is supported" % index)
    base = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    elem = size * width
    stride = view.get("byteStride") or elem  # tightly packed when byteStride is absent
    if base + stride * (count - 1) + elem > len(binary):
        raise ValueError("accessor %d runs past the binary chunk" % index)
    fmt = "<%d%s" % (width, code)
    out = []
    if stride == elem:
        out = list(struct.unpack_from("<%d%s" % (width * count, code), binary, base))
    else:
        for i in range(count):
            out.extend(struct.unpack_from(fmt, binary, base + i * stride))
    if acc.get("normalized") and norm_max is not None:
        out = [max(v / norm_max, -1.0) for v in out]
    return out, width, count


def main(argv):
    if len(argv) != 3:
        print("usage: extract_glb.py IN.glb OUT.skin", file=sys.stderr)
        return 2
    doc, binary = read_glb(argv[1])
    skins = doc.get("skins", [])
    if not skins:
        raise ValueError("%s has no skin" % argv[1])
    n_bones = len(skins[0]["joints"])
    pos, nrm, jnt, wgt = array("f"), array("f"), array("I"), array("f")
    for mesh in doc.get("meshes", []):
        for prim in mesh["primitives"]:
            attrs = prim["attributes"]
            if not all(k in attrs for k in ("POSITION", "NORMAL", "JOINTS_0", "WEIGHTS_0")):
                continue
            p, pw, pc = read_accessor(doc, binary, attrs["POSITION"])
            n, nw, nc = read_accessor(doc, binary, attrs["NORMAL"])
            j, jw, jc = read_accessor(doc, binary, attrs["JOINTS_0"])
            w, ww, wc = read_accessor(doc, binary, attrs["WEIGHTS_0"])
            if (pw, nw, jw, ww) != (3, 3, 4, 4) or not pc == nc == jc == wc:
                raise ValueError("unexpected attribute shapes in mesh %r" % mesh.get("name"))
            if any(b >= n_bones for b in j):
                raise ValueError("a joint index is >= the skin's %d joints" % n_bones)
            pos.extend(p)
            nrm.extend(n)
            jnt.extend(int(b) for b in j)
            wgt.extend(w)
    n_vertices = len(pos) // 3
    if n_vertices == 0:
        raise ValueError("%s: no skinned primitive with normals" % argv[1])
    with open(argv[2], "wb") as f:
        f.write(b"SKLBENCH" + struct.pack("<IIII", 1, n_vertices, n_bones, 4))
        for a in (pos, nrm, jnt, wgt):
            if sys.byteorder != "little":
                a.byteswap()
            a.tofile(f)
    print("%s: %d vertices, %d bones -> %s" % (argv[1], n_vertices, n_bones, argv[2]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
