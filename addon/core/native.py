# SPDX-License-Identifier: GPL-3.0-or-later
"""ctypes binding to libskinlab, the C library built from csrc/ (its ABI: csrc/include/skinlab.h). No bpy: a plain
python3 can load and test this module. Nothing imports csrc/: the calls below are the one link between the add-on
and the C code.

Buffers are array('f') / array('I') and go to C without copies (their buffer_info() address). Every size is checked
here before the call, so C never gets a buffer shorter than its count says. Errors raise SkinlabError carrying the
library's own message.
"""
import ctypes
import os
import platform as _platform
import struct
import sys
import threading
from array import array
from collections import namedtuple

ABI_VERSION = 3  # SKL_ABI_VERSION this binding was written against
# LBS, DQS; BLEND: per-vertex mix of the two (bind option); COR: Optimized Centers of Rotation (Bind.compute_cor).
METHODS = {"LBS": 0, "DQS": 1, "BLEND": 2, "COR": 3}
ERR_INVALID_SIZE = 2
ERR_NO_CENTERS = 14
ERR_BATCH = 17
ERR_ORDER_NEEDED = 18  # a lazy bind (Bind(lazy_order=True)) needs some vertices' own order: Bind.order_needed
DQ_SIGN_BLENDER_LAZY = 2
NO_BONE = 0xFFFFFFFF
BIND_OPTIONS_LAYOUT_2 = 2
CONTEXT_FORCE_SCALAR = 1
SIMD_NAMES = {0: "scalar", 1: "AVX2", 2: "AVX-512"}
MAX_BONES = 65535
MAX_INFLUENCES = 64
# skl_stack.mix: the Armature modifier's mask (out = in + m (skin(in) - in)), Multi Modifier's mix in Blender 4.x and
# in 3.4; skl_envelope.flags.
MIX_MASK, MIX_MULTI, MIX_MULTI_OLD = 0, 1, 2
ENVELOPE_DEFORM, ENVELOPE_MULTIPLY = 1, 2
MAX_SHAPE_KEYS = 65535
# DQS's sign rule (bind option dq_sign): Blender's (each influence against the running sum, in the order the
# influences come: pass v.groups' order) or the order-independent one (against the strongest influence).
DQ_SIGNS = {"BLENDER": 0, "STRONGEST": 1}

# ---- Which build of the library this computer loads -----------------------------------------------------------
# A package carries one library per platform, in lib/PLATFORM/ next to this file: an extension zip for Blender 4.2+
# its own platform's, the all-platform zip (the one for Blender 3.4 to 4.1) all six. PLATFORM is Blender's own name
# for a platform, the one its extension manifests use ("linux-x64", "macos-arm64", ...), formed from sys.platform
# and platform.machine() as Blender's extension tool forms it.
LIB_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "lib")

# Blender's platform name -> (library file, what the user reads). The order is the order of every message.
PLATFORMS = {
    "windows-x64": ("skinlab.dll", "Windows (x64)"),
    "windows-arm64": ("skinlab.dll", "Windows on Arm (arm64)"),
    "macos-arm64": ("libskinlab.dylib", "macOS on Apple Silicon (arm64)"),
    "macos-x64": ("libskinlab.dylib", "macOS on Intel (x64)"),
    "linux-x64": ("libskinlab.so", "Linux (x64)"),
    "linux-arm64": ("libskinlab.so", "Linux (arm64)"),
}
# platform.machine() spellings: Linux and macOS say x86_64, Windows AMD64 (or ARM64), Linux on Arm aarch64.
_MACHINES = {"x86_64": "x64", "amd64": "x64", "x64": "x64", "aarch64": "arm64", "arm64": "arm64"}


def _system(sys_platform):
    if sys_platform.startswith("linux"):
        return "linux"
    return {"win32": "windows", "darwin": "macos"}.get(sys_platform)


def platform_tag(sys_platform=None, machine=None, pointer_bits=None):
    """Blender's name for the platform this Python runs as ("windows-x64", ...), or None where Skinlab has no
    build: another OS, another CPU, or a 32-bit process (Windows reports the 64-bit CPU to a 32-bit Python)."""
    sys_platform = sys.platform if sys_platform is None else sys_platform
    machine = _platform.machine() if machine is None else machine
    bits = 8 * struct.calcsize("P") if pointer_bits is None else pointer_bits
    system, cpu = _system(sys_platform), _MACHINES.get((machine or "").lower())
    if system is None or cpu is None or bits != 64:
        return None
    return system + "-" + cpu


def describe(sys_platform=None, machine=None, pointer_bits=None):
    """This computer in words, for messages: "Linux (x64)", or what Python says of one Skinlab has no build for."""
    tag = platform_tag(sys_platform, machine, pointer_bits)
    if tag is not None:
        return PLATFORMS[tag][1]
    sys_platform = sys.platform if sys_platform is None else sys_platform
    machine = _platform.machine() if machine is None else machine
    bits = 8 * struct.calcsize("P") if pointer_bits is None else pointer_bits
    system = {"win32": "Windows", "darwin": "macOS"}.get(sys_platform, sys_platform.capitalize())
    return "%s (%s, %d-bit)" % (system, machine or "unknown CPU", bits)


def library_path(tag, lib_dir=None):
    """Where a package keeps the library of platform tag (in lib_dir, by default LIB_DIR)."""
    return os.path.join(LIB_DIR if lib_dir is None else lib_dir, tag, PLATFORMS[tag][0])


def carried(lib_dir=None):
    """The platforms whose library this package holds, in PLATFORMS order."""
    return [t for t in PLATFORMS if os.path.isfile(library_path(t, lib_dir))]


def choose(sys_platform=None, machine=None, pointer_bits=None, lib_dir=None):
    """(path, None) of the library this computer loads, or (None, message) saying plainly why there is none:
    which platforms the package carries, and what to install instead."""
    tag = platform_tag(sys_platform, machine, pointer_bits)
    have = carried(lib_dir)
    if tag in have:
        return library_path(tag, lib_dir), None
    here = describe(sys_platform, machine, pointer_bits)
    if not have:
        expected = library_path(tag, lib_dir) if tag else (LIB_DIR if lib_dir is None else lib_dir)
        return None, ("Skinlab's C library is missing (%s). The packages Skinlab publishes carry it; in a source "
                      "checkout, ./build.sh builds it." % expected)
    names = ", ".join(PLATFORMS[t][1] for t in have)
    if tag is None:
        return None, ("Skinlab cannot run on this computer, %s. This package carries its C library for %s; Skinlab "
                      "runs on 64-bit Windows, macOS and Linux with x64 or arm64 CPUs." % (here, names))
    return None, ("Skinlab cannot run on this computer, %s: this package carries its C library for %s only. "
                  "Install the Skinlab package for %s (its file name ends in -%s.zip), or the one for all "
                  "platforms." % (here, names, here, tag.replace("-", "_")))


class SkinlabError(Exception):
    """A Skinlab failure: bad input, a library error (code set), or a missing or stale library."""

    def __init__(self, message, code=None):
        super().__init__(message)
        self.code = code


class LibraryError(SkinlabError):
    """The library is missing, cannot be loaded, or has the wrong ABI version. The message names the file."""


class _BindOptions(ctypes.Structure):
    # skl_bind_options with layout = SKL_BIND_OPTIONS_LAYOUT_2 (the blend fields after bone_rest are read).
    _fields_ = [
        ("max_influences", ctypes.c_uint32),
        ("layout", ctypes.c_uint32),
        ("bone_rest", ctypes.POINTER(ctypes.c_float)),
        ("blend_weights", ctypes.POINTER(ctypes.c_float)),
        ("blend_factor", ctypes.c_float),
        ("dq_sign", ctypes.c_uint32),  # SKL_DQ_SIGN_BLENDER (0), _STRONGEST (1), _BLENDER_LAZY (2); ABI 2: reserved1
    ]


_c_float_p = ctypes.POINTER(ctypes.c_float)
_c_uint32_p = ctypes.POINTER(ctypes.c_uint32)

class PoseSource(ctypes.Structure):
    """skl_pose_source: an armature's pose (shared by its meshes) and one mesh's bone map, rest and placement."""
    _fields_ = [
        ("pose", _c_float_p),
        ("n_pose", ctypes.c_size_t),
        ("bone_map", _c_uint32_p),
        ("rest_inv", _c_float_p),
        ("to_mesh", _c_float_p),
        ("to_armature", _c_float_p),
    ]


class BatchItem(ctypes.Structure):
    """skl_batch_item: one bind of a skl_deform_batch call."""
    _fields_ = [
        ("bind", ctypes.c_void_p),
        ("bone_matrices", _c_float_p),
        ("pose", ctypes.POINTER(PoseSource)),
        ("out_matrices", _c_float_p),
        ("out_positions", _c_float_p),
        ("out_normals", _c_float_p),
        ("n_bones", ctypes.c_size_t),
        ("n_vertices", ctypes.c_size_t),
        ("method", ctypes.c_int32),
        ("result", ctypes.c_int32),
    ]


class _Stack(ctypes.Structure):
    # skl_stack
    _fields_ = [("input", _c_float_p), ("mask", _c_float_p), ("first", _c_float_p), ("to_mesh", _c_float_p),
                ("mix", ctypes.c_uint32), ("reserved", ctypes.c_uint32)]


class _Envelope(ctypes.Structure):
    # skl_envelope
    _fields_ = [("head", ctypes.c_float * 3), ("tail", ctypes.c_float * 3), ("head_radius", ctypes.c_float),
                ("tail_radius", ctypes.c_float), ("distance", ctypes.c_float), ("weight", ctypes.c_float),
                ("bone", ctypes.c_uint32), ("flags", ctypes.c_uint32)]


# One bone's envelope for envelope_weights(): head and tail (3 floats each, armature space), radii, distance,
# weight, the bind's bone index, ENVELOPE_* flags.
Envelope = namedtuple("Envelope", "head tail head_radius tail_radius distance weight bone flags")

# name: (restype, argtypes), one entry a function of skinlab.h.
_SIGNATURES = {
    "skl_abi_version": (ctypes.c_uint32, []),
    "skl_result_string": (ctypes.c_char_p, [ctypes.c_int32]),
    "skl_context_create": (ctypes.c_int32, [ctypes.c_uint32, ctypes.c_uint32, ctypes.POINTER(ctypes.c_void_p)]),
    "skl_context_destroy": (None, [ctypes.c_void_p]),
    "skl_context_threads": (ctypes.c_uint32, [ctypes.c_void_p]),
    "skl_context_simd": (ctypes.c_uint32, [ctypes.c_void_p]),
    "skl_bind_create": (ctypes.c_int32, [
        ctypes.c_size_t, _c_float_p, _c_float_p, _c_uint32_p, _c_uint32_p, _c_float_p, ctypes.c_size_t,
        ctypes.POINTER(_BindOptions), ctypes.POINTER(ctypes.c_void_p)]),
    "skl_bind_destroy": (None, [ctypes.c_void_p]),
    "skl_bind_vertex_count": (ctypes.c_size_t, [ctypes.c_void_p]),
    "skl_bind_bone_count": (ctypes.c_size_t, [ctypes.c_void_p]),
    "skl_bind_influence_count": (ctypes.c_size_t, [ctypes.c_void_p]),
    "skl_bind_has_normals": (ctypes.c_uint32, [ctypes.c_void_p]),
    "skl_bind_memory_bytes": (ctypes.c_size_t, [ctypes.c_void_p]),
    "skl_deform": (ctypes.c_int32, [
        ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int32, _c_float_p, ctypes.c_size_t, _c_float_p, _c_float_p,
        ctypes.c_size_t]),
    "skl_bind_compute_cor": (ctypes.c_int32, [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, _c_uint32_p,
                                              ctypes.c_float, ctypes.c_float]),
    "skl_bind_has_centers": (ctypes.c_uint32, [ctypes.c_void_p]),
    "skl_deform_stack": (ctypes.c_int32, [
        ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int32, _c_float_p, ctypes.c_size_t, ctypes.POINTER(_Stack),
        _c_float_p, ctypes.c_size_t]),
    "skl_deform_affine": (ctypes.c_int32, [
        ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int32, _c_float_p, ctypes.c_size_t, ctypes.POINTER(_Stack),
        _c_float_p, _c_float_p, _c_float_p, _c_float_p, ctypes.c_size_t]),
    "skl_envelope_weights": (ctypes.c_int32, [
        ctypes.c_size_t, _c_float_p, _c_float_p, _c_uint32_p, _c_uint32_p, _c_float_p, ctypes.c_size_t,
        ctypes.c_size_t, ctypes.POINTER(_Envelope), ctypes.c_uint32, _c_uint32_p, _c_uint32_p, _c_float_p,
        ctypes.c_size_t, ctypes.POINTER(ctypes.c_size_t)]),
    "skl_bind_get_centers": (ctypes.c_int32, [ctypes.c_void_p, _c_float_p, ctypes.c_size_t]),
    "skl_deform_batch": (ctypes.c_int32, [ctypes.c_void_p, ctypes.POINTER(BatchItem), ctypes.c_size_t]),
    "skl_bind_order_needed": (ctypes.c_int32, [
        ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int32, _c_float_p, ctypes.c_size_t, _c_uint32_p, ctypes.c_size_t,
        ctypes.POINTER(ctypes.c_size_t)]),
    "skl_bind_set_order": (ctypes.c_int32, [ctypes.c_void_p, ctypes.c_size_t, _c_uint32_p, _c_uint32_p,
                                            _c_uint32_p]),
    "skl_sparsify_weights": (ctypes.c_int32, [
        ctypes.c_size_t, ctypes.c_size_t, ctypes.POINTER(_c_float_p), _c_uint32_p, ctypes.c_size_t, _c_uint32_p,
        _c_uint32_p, _c_float_p, ctypes.c_size_t, ctypes.POINTER(ctypes.c_size_t)]),
    "skl_influences_differ": (ctypes.c_int32, [
        ctypes.c_size_t, _c_uint32_p, _c_uint32_p, _c_float_p, _c_uint32_p, _c_uint32_p, _c_float_p, ctypes.c_size_t,
        ctypes.c_uint32, ctypes.POINTER(ctypes.c_size_t)]),
    "skl_deform_positions": (ctypes.c_int32, [
        ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int32, _c_float_p, ctypes.c_size_t, _c_float_p, _c_float_p,
        ctypes.c_size_t]),
    "skl_deform_shapes": (ctypes.c_int32, [
        ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int32, _c_float_p, ctypes.c_size_t, ctypes.c_void_p, _c_float_p,
        ctypes.c_size_t, _c_float_p, ctypes.c_size_t]),
    "skl_shapes_create": (ctypes.c_int32, [ctypes.c_size_t, _c_float_p, ctypes.c_size_t,
                                           ctypes.POINTER(ctypes.c_void_p)]),
    "skl_shapes_destroy": (None, [ctypes.c_void_p]),
    "skl_shapes_vertex_count": (ctypes.c_size_t, [ctypes.c_void_p]),
    "skl_shapes_key_count": (ctypes.c_size_t, [ctypes.c_void_p]),
    "skl_shapes_key_vertices": (ctypes.c_size_t, [ctypes.c_void_p, ctypes.c_size_t]),
    "skl_shapes_set_key": (ctypes.c_int32, [ctypes.c_void_p, ctypes.c_size_t, _c_float_p, _c_float_p, _c_float_p,
                                            ctypes.c_size_t]),
    "skl_shapes_mix": (ctypes.c_int32, [ctypes.c_void_p, ctypes.c_void_p, _c_float_p, ctypes.c_size_t, _c_float_p,
                                        ctypes.c_size_t]),
}

_lib = None


def check_platform():
    """Raise LibraryError, saying which platforms this package carries, when it has no library for this computer.
    The add-on calls it when it is enabled, so the message comes at once instead of at the first deform."""
    path, problem = choose()
    if problem:
        raise LibraryError(problem)
    return path


def load(path=None):
    """Load the library (this computer's build in lib/, or path), check its ABI and return the ctypes handle.

    The default library is loaded once and kept. Raises LibraryError naming the file on any failure."""
    global _lib
    if path is None and _lib is not None:
        return _lib
    where = os.path.abspath(path or check_platform())
    if not os.path.isfile(where):
        raise LibraryError("Skinlab library not found: %s" % where)
    try:
        lib = ctypes.CDLL(where)
    except OSError as ex:
        raise LibraryError("Skinlab library %s cannot be loaded: %s" % (where, ex)) from None
    version = getattr(lib, "skl_abi_version", None)
    if version is None:
        raise LibraryError("Skinlab library %s is stale (no skl_abi_version): rebuild it" % where)
    version.restype, version.argtypes = ctypes.c_uint32, []
    found = version()
    if found != ABI_VERSION:
        raise LibraryError("Skinlab library %s has ABI version %d, this add-on needs %d: rebuild it"
                           % (where, found, ABI_VERSION))
    try:
        for name, (restype, argtypes) in _SIGNATURES.items():
            fn = getattr(lib, name)
            fn.restype = restype
            fn.argtypes = argtypes
    except AttributeError as ex:
        raise LibraryError("Skinlab library %s is stale (missing %s): rebuild it" % (where, ex)) from None
    if path is None:
        _lib = lib
    return lib


def abi_version():
    return load().skl_abi_version()


def result_string(code):
    """The library's message for a result code."""
    return load().skl_result_string(code).decode("utf-8", "replace")


def _check(code, what):
    if code != 0:
        raise SkinlabError("%s: %s" % (what, result_string(code)), code)


def _ptr(buf, typecode, ctype_p):
    """Address of an array's storage as a ctypes pointer (no copy). The caller keeps buf alive for the call."""
    if not isinstance(buf, array) or buf.typecode != typecode:
        raise SkinlabError("expected array('%s'), got %s" % (typecode, type(buf).__name__ if not isinstance(buf, array)
                                                             else "array('%s')" % buf.typecode))
    if buf.itemsize != 4:
        raise SkinlabError("array('%s') items are %d bytes here, the library needs 4" % (typecode, buf.itemsize))
    address, count = buf.buffer_info()
    if count == 0:
        return None
    return ctypes.cast(address, ctype_p)


def _need(buf, count, name):
    if len(buf) < count:
        raise SkinlabError("%s holds %d values, %d needed" % (name, len(buf), count))


# Stands in for an empty values array (a set of 0 keys): an empty array has no address, and the library wants one.
_NO_VALUES = array("f", [0.0])


def _method_code(method):
    if isinstance(method, str):
        if method not in METHODS:
            raise SkinlabError("unknown method %r (expected one of %s)" % (method, ", ".join(METHODS)))
        return METHODS[method]
    return method


def uint_array(values=()):
    """array('I') of 32-bit items ('I' is 32 bits on every platform Blender runs on; checked)."""
    a = array("I", values)
    if a.itemsize != 4:
        a = array("L", values)
    return a


class Context:
    """A worker pool. The library runs one call at a time on it (a second would get SKL_ERR_BUSY); the lock makes
    a call from another thread (a render with the UI open) wait its turn instead."""

    def __init__(self, n_threads=0, flags=0):
        self._lib = load()
        self.lock = threading.Lock()
        handle = ctypes.c_void_p()
        _check(self._lib.skl_context_create(n_threads, flags, ctypes.byref(handle)), "skl_context_create")
        self._handle = handle

    @property
    def threads(self):
        return self._lib.skl_context_threads(self._handle)

    @property
    def simd(self):
        return SIMD_NAMES.get(self._lib.skl_context_simd(self._handle), "unknown")

    def close(self):
        if self._handle:
            self._lib.skl_context_destroy(self._handle)
            self._handle = ctypes.c_void_p()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass


class Bind:
    """An immutable bind: rest positions and CSR influences, validated and normalised by the library.

    rest: array('f') of 3*n_vertices; offsets: array('I') of n_vertices+1; bones: array('I') and weights:
    array('f') of offsets[n_vertices]; bone_rest: optional array('f') of 12*n_bones (bone space to mesh space).
    blend_weights (array('f') of n_vertices, each in [0, 1]) or blend_factor: method BLEND's mix, 0 = LBS, 1 = DQS."""

    def __init__(self, rest, offsets, bones, weights, n_bones, bone_rest=None, max_influences=0, blend_weights=None,
                 blend_factor=0.0, dq_sign='BLENDER', lazy_order=False):
        self._lib = load()
        self._handle = ctypes.c_void_p()
        p_rest = _ptr(rest, "f", _c_float_p)
        p_offsets = _ptr(offsets, "I", _c_uint32_p)
        p_bones = _ptr(bones, "I", _c_uint32_p)
        p_weights = _ptr(weights, "f", _c_float_p)
        if len(rest) % 3:
            raise SkinlabError("rest positions hold %d floats, not a multiple of 3" % len(rest))
        n_vertices = len(rest) // 3
        if n_vertices < 1:
            raise SkinlabError("a bind needs at least one vertex")
        if not 1 <= n_bones <= MAX_BONES:
            raise SkinlabError("a bind needs 1 to %d bones, got %d" % (MAX_BONES, n_bones))
        _need(offsets, n_vertices + 1, "offsets")
        n_influences = offsets[n_vertices]
        if offsets[0] != 0:
            raise SkinlabError("offsets[0] is %d, must be 0" % offsets[0])
        # The library checks that the offsets never decrease before it reads a bone or a weight, so it reads at most
        # offsets[n_vertices] of each: the two checks below keep that inside the arrays.
        _need(bones, n_influences, "bone indices")
        _need(weights, n_influences, "weights")
        # The library reads offsets[n_vertices] entries; an empty influence list still needs a valid pointer.
        dummy_u, dummy_f = uint_array([0]), array("f", [0.0])
        if p_bones is None:
            p_bones = _ptr(dummy_u, "I", _c_uint32_p)
        if p_weights is None:
            p_weights = _ptr(dummy_f, "f", _c_float_p)
        if dq_sign not in DQ_SIGNS:
            raise SkinlabError("unknown DQS sign rule %r: use %s" % (dq_sign,
                                                                       ", ".join("'%s'" % k for k in DQ_SIGNS)))
        # lazy_order (Blender's rule only): each vertex's influences are not in its own order (a bulk read gives
        # them in group order); the bind then asks for the vertices whose order a pose needs (order_needed,
        # set_order).
        self.lazy_order = bool(lazy_order) and dq_sign == 'BLENDER'
        options = _BindOptions(max_influences, BIND_OPTIONS_LAYOUT_2, None, None, blend_factor,
                               DQ_SIGN_BLENDER_LAZY if self.lazy_order else DQ_SIGNS[dq_sign])
        if bone_rest is not None:
            _need(bone_rest, 12 * n_bones, "bone rest matrices")
            options.bone_rest = _ptr(bone_rest, "f", _c_float_p)
        if blend_weights is not None:
            _need(blend_weights, n_vertices, "blend weights")
            options.blend_weights = _ptr(blend_weights, "f", _c_float_p)
        handle = ctypes.c_void_p()
        _check(self._lib.skl_bind_create(n_vertices, p_rest, None, p_offsets, p_bones, p_weights, n_bones,
                                         ctypes.byref(options), ctypes.byref(handle)), "skl_bind_create")
        self._handle = handle
        self.vertex_count = self._lib.skl_bind_vertex_count(handle)
        self.bone_count = self._lib.skl_bind_bone_count(handle)
        self.influence_count = self._lib.skl_bind_influence_count(handle)
        self.memory_bytes = self._lib.skl_bind_memory_bytes(handle)

    def deform(self, ctx, method, matrices, out=None, positions=None):
        """Deform by one pose: matrices is array('f') of 12*bone_count (3x4 row-major, rest mesh space to posed
        mesh space). Writes and returns out, array('f') of 3*vertex_count (made if None). positions: array('f') of
        3*vertex_count to deform instead of the bind's rest (a shape-key mix, say); it may be out itself."""
        method, p_mat = self._method_and_matrices(method, matrices)
        if out is None:
            out = array("f", bytes(12 * self.vertex_count))
        p_out = _ptr(out, "f", _c_float_p)
        _need(out, 3 * self.vertex_count, "output positions")
        if positions is not None:
            p_in = _ptr(positions, "f", _c_float_p)
            _need(positions, 3 * self.vertex_count, "input positions")
            with ctx.lock:
                _check(self._lib.skl_deform_positions(ctx._handle, self._handle, method, p_mat, self.bone_count,
                                                      p_in, p_out, self.vertex_count), "skl_deform_positions")
            return out
        with ctx.lock:
            _check(self._lib.skl_deform(ctx._handle, self._handle, method, p_mat, self.bone_count, p_out, None,
                                        self.vertex_count), "skl_deform")
        return out

    def order_needed(self, ctx, method, matrices):
        """The vertices (array('I'), ascending) whose own order of influences a deform by this pose and method
        needs and a lazy bind does not know yet; empty for LBS, a pose that needs none, or another bind."""
        method, p_mat = self._method_and_matrices(method, matrices)
        count = ctypes.c_size_t(0)
        with ctx.lock:
            _check(self._lib.skl_bind_order_needed(ctx._handle, self._handle, method, p_mat, self.bone_count, None, 0,
                                                   ctypes.byref(count)), "skl_bind_order_needed")
            out = uint_array(bytes(4 * max(1, count.value)))
            if count.value:
                _check(self._lib.skl_bind_order_needed(ctx._handle, self._handle, method, p_mat, self.bone_count,
                                                       _ptr(out, "I", _c_uint32_p), count.value, ctypes.byref(count)),
                       "skl_bind_order_needed")
        del out[count.value:]
        return out

    def set_order(self, vertices, offsets, bones):
        """Give vertices' own order of influences: for vertices[j], bones[offsets[j]:offsets[j+1]] (array('I')
        each) in the vertex's own order (every bone the bind kept for it; others are skipped). The bind changes:
        no deform may run on it meanwhile (the add-on calls it from the main thread only)."""
        if not self._handle:
            raise SkinlabError("the bind was freed")
        n = len(vertices)
        if n == 0:
            return
        _need(offsets, n + 1, "order offsets")
        _need(bones, offsets[n], "order bones")
        p_bones = _ptr(bones, "I", _c_uint32_p) if len(bones) else None
        _check(self._lib.skl_bind_set_order(self._handle, n, _ptr(vertices, "I", _c_uint32_p),
                                            _ptr(offsets, "I", _c_uint32_p), p_bones), "skl_bind_set_order")

    def _method_and_matrices(self, method, matrices):
        if not self._handle:
            raise SkinlabError("the bind was freed")
        method = _method_code(method)
        p_mat = _ptr(matrices, "f", _c_float_p)
        if len(matrices) != 12 * self.bone_count:
            raise SkinlabError("%d matrix floats for %d bones (12 a bone needed)" % (len(matrices), self.bone_count))
        return method, p_mat

    def _stack(self, input=None, mask=None, first=None, to_mesh=None, mix=MIX_MASK):
        n = self.vertex_count
        st = _Stack(None, None, None, None, mix, 0)
        for name, buf, count in (("input", input, 3 * n), ("mask", mask, n), ("first", first, 3 * n),
                                 ("to_mesh", to_mesh, 12)):
            if buf is not None:
                if len(buf) != count:
                    raise SkinlabError("%s holds %d values, %d needed" % (name, len(buf), count))
                setattr(st, name, _ptr(buf, "f", _c_float_p))
        return st

    def deform_stack(self, ctx, method, matrices, input=None, mask=None, to_mesh=None, out=None, mix=MIX_MASK,
                     first=None):
        """The Armature modifier's result for what comes into it (input, array('f') 3N). MIX_MASK: skin input
        (None = the bind's rest) and mix by mask (array('f') N in [0, 1], None = 1): out = in + m (skin(in) - in).
        MIX_MULTI / MIX_MULTI_OLD: skin first (None = the bind's rest) and mix with input, the previous result.
        to_mesh: 3x4 array('f'), the bind's space to mesh space (None: the same). Writes and returns out."""
        method, p_mat = self._method_and_matrices(method, matrices)
        st = self._stack(input=input, mask=mask, first=first, to_mesh=to_mesh, mix=mix)
        if out is None:
            out = array("f", bytes(12 * self.vertex_count))
        _need(out, 3 * self.vertex_count, "output positions")
        p_out = _ptr(out, "f", _c_float_p)
        with ctx.lock:
            _check(self._lib.skl_deform_stack(ctx._handle, self._handle, method, p_mat, self.bone_count,
                                              ctypes.byref(st), p_out, self.vertex_count), "skl_deform_stack")
        return out

    def deform_affine(self, ctx, method, matrices, mask=None, mix=MIX_MASK, first=None, to_mesh=None, outs=None):
        """Each vertex's affine map from the position that comes in to the result: out(p) = x p.x + y p.y + z p.z
        + t. Returns (x, y, z, t), four array('f') of 3N (outs, or made). mix: MIX_MASK (mask as deform_stack) or
        MIX_MULTI / MIX_MULTI_OLD (Multi Modifier, first: the chain's first input, None = the bind's rest)."""
        method, p_mat = self._method_and_matrices(method, matrices)
        st = self._stack(mask=mask, first=first, to_mesh=to_mesh, mix=mix)
        n3 = 3 * self.vertex_count
        if outs is None or len(outs) != 4:
            outs = tuple(array("f", bytes(4 * n3)) for _ in range(4))
        for o in outs:
            _need(o, n3, "affine map column")
        ptrs = [_ptr(o, "f", _c_float_p) for o in outs]
        with ctx.lock:
            _check(self._lib.skl_deform_affine(ctx._handle, self._handle, method, p_mat, self.bone_count,
                                               ctypes.byref(st), ptrs[0], ptrs[1], ptrs[2], ptrs[3],
                                               self.vertex_count), "skl_deform_affine")
        return outs

    def deform_shapes(self, ctx, method, matrices, shapes, values, out=None):
        """Deform the shape-key mix of shapes (a Shapes over this bind's vertices) at values (array('f') of
        shapes.key_count) by one pose, in one library call. Writes and returns out (made if None)."""
        if not shapes._handle:
            raise SkinlabError("the shape keys were freed")
        method, p_mat = self._method_and_matrices(method, matrices)
        if shapes.vertex_count != self.vertex_count or len(values) != shapes.key_count:
            raise SkinlabError("shape keys of %d vertices and %d values for a bind of %d vertices and %d keys"
                               % (shapes.vertex_count, len(values), self.vertex_count, shapes.key_count))
        p_val = _ptr(values if len(values) else _NO_VALUES, "f", _c_float_p)
        if out is None:
            out = array("f", bytes(12 * self.vertex_count))
        p_out = _ptr(out, "f", _c_float_p)
        _need(out, 3 * self.vertex_count, "output positions")
        with ctx.lock:
            _check(self._lib.skl_deform_shapes(ctx._handle, self._handle, method, p_mat, self.bone_count,
                                               shapes._handle, p_val, shapes.key_count, p_out, self.vertex_count),
                   "skl_deform_shapes")
        return out

    def compute_cor(self, ctx, triangles, sigma=0.0, subdivide=0.0):
        """Compute and keep each vertex's centre of rotation (method COR) from the mesh's triangles:
        array('I') of 3 vertex indices a triangle. sigma, subdivide: 0 for the library's defaults."""
        if not self._handle:
            raise SkinlabError("the bind was freed")
        p_tri = _ptr(triangles, "I", _c_uint32_p)
        if len(triangles) % 3:
            raise SkinlabError("triangles hold %d indices, not a multiple of 3" % len(triangles))
        if triangles and max(triangles) >= self.vertex_count:
            raise SkinlabError("a triangle names vertex %d of %d" % (max(triangles), self.vertex_count))
        with ctx.lock:
            _check(self._lib.skl_bind_compute_cor(ctx._handle, self._handle, len(triangles) // 3, p_tri, sigma,
                                                  subdivide),
                   "skl_bind_compute_cor")

    @property
    def has_centers(self):
        return bool(self._lib.skl_bind_has_centers(self._handle))

    def centers(self):
        """The centres of rotation, array('f') of 3*vertex_count (SkinlabError if none were computed)."""
        out = array("f", bytes(12 * self.vertex_count))
        _check(self._lib.skl_bind_get_centers(self._handle, _ptr(out, "f", _c_float_p), self.vertex_count),
               "skl_bind_get_centers")
        return out

    def close(self):
        if self._handle:
            self._lib.skl_bind_destroy(self._handle)
            self._handle = ctypes.c_void_p()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass


def address(buf, typecode="f"):
    """A ctypes pointer to an array's storage (array('f') or array('I')), no copy; the caller keeps buf alive."""
    return _ptr(buf, typecode, _c_float_p if typecode == "f" else _c_uint32_p)


def deform_batch(ctx, items, n):
    """skl_deform_batch over the first n entries of items (a ctypes array of BatchItem, kept alive by the caller).
    Returns the call's result code; each item's own is in items[k].result."""
    if n < 0 or n > len(items):
        raise SkinlabError("batch of %d items, the array holds %d" % (n, len(items)))
    with ctx.lock:
        return load().skl_deform_batch(ctx._handle, items, n)


def sparsify(groups, n_vertices, group_bone, n_bones, addresses=None):
    """Dense weights, one array('f') of n_vertices a group (None for a skipped group), to CSR influences:
    (offsets, bones, weights) as array('I'), array('I'), array('f'); groups whose group_bone entry is NO_BONE are
    skipped. addresses: instead of groups, the address of each group's n_vertices floats (0 for a skipped group),
    memory the caller has checked and keeps alive for the call (the bulk read's attributes, read in place)."""
    n_groups = len(group_bone)
    ptrs = (_c_float_p * max(1, n_groups))()
    if addresses is not None:
        if n_vertices < 1 or n_groups < 1 or len(addresses) != n_groups:
            raise SkinlabError("%d addresses for %d groups of %d vertices" % (len(addresses), n_groups, n_vertices))
        for g, (a, b) in enumerate(zip(addresses, group_bone)):
            if b != NO_BONE:
                if not a:
                    raise SkinlabError("no address for group %d" % g)
                ptrs[g] = ctypes.cast(a, _c_float_p)
    else:
        if n_vertices < 1 or n_groups < 1 or len(groups) != n_groups:
            raise SkinlabError("%d weight arrays for %d groups of %d vertices" % (len(groups), n_groups, n_vertices))
        for g, (w, b) in enumerate(zip(groups, group_bone)):
            if b != NO_BONE:
                _need(w, n_vertices, "weights of group %d" % g)
                ptrs[g] = _ptr(w, "f", _c_float_p)
    lib = load()
    offsets = uint_array(bytes(4 * (n_vertices + 1)))
    count = ctypes.c_size_t(0)
    p_map, p_off = _ptr(group_bone, "I", _c_uint32_p), _ptr(offsets, "I", _c_uint32_p)
    # One call with a guess of 4 influences a vertex (what most skins keep); a second only when it was too few.
    used = sum(1 for b in group_bone if b != NO_BONE)
    cap = max(1, n_vertices * min(4, used))
    for _ in range(2):
        bones, weights = uint_array(bytes(4 * cap)), array("f", bytes(4 * cap))
        rc = lib.skl_sparsify_weights(n_vertices, n_groups, ptrs, p_map, n_bones, p_off,
                                      _ptr(bones, "I", _c_uint32_p), _ptr(weights, "f", _c_float_p), cap,
                                      ctypes.byref(count))
        if rc == ERR_INVALID_SIZE and count.value > cap:
            cap = count.value
            continue
        _check(rc, "skl_sparsify_weights")
        break
    n = count.value
    if n < len(bones):
        del bones[n:]
        del weights[n:]
    return offsets, bones, weights


COMPARE_ORDER = 1  # skl_influences_differ: a vertex's influences in the same order too


def influences_differ(a, b, n_bones, ordered=False):
    """The first vertex whose influences differ between a and b, two CSR sets over the same vertices (each
    (offsets, bones, weights): array('I'), array('I'), array('f'), bones < n_bones), or None when none does.
    Compared as sets a vertex, or with ordered also in sequence (Blender's DQS sign rule follows the order); an
    entry of weight 0 counts as none, so a read vertex by vertex and a bulk read of the same groups are equal."""
    (ao, ab, aw), (bo, bb, bw) = a, b
    n = len(ao) - 1
    if n < 1 or len(bo) != n + 1:
        raise SkinlabError("influences of %d and %d vertices compared" % (len(ao) - 1, len(bo) - 1))
    ptrs = []
    for off, bones, weights in ((ao, ab, aw), (bo, bb, bw)):
        p_off = _ptr(off, "I", _c_uint32_p)
        _need(bones, off[n], "influence bones")
        _need(weights, off[n], "influence weights")
        ptrs += [p_off, _ptr(bones, "I", _c_uint32_p), _ptr(weights, "f", _c_float_p)]
    at = ctypes.c_size_t()
    _check(load().skl_influences_differ(n, *ptrs, n_bones, COMPARE_ORDER if ordered else 0, ctypes.byref(at)),
           "skl_influences_differ")
    return None if at.value >= n else at.value


class Shapes:
    """Relative shape keys over a basis, mixed as Blender mixes them (skl_shapes_*): each key is stored as the
    vertices where it differs from its reference key, so a key costs what it moves and a key at 0 costs nothing.

    basis: array('f') of 3*n_vertices; n_keys: the keys, each empty until set_key."""

    def __init__(self, basis, n_keys):
        self._lib = load()
        self._handle = ctypes.c_void_p()
        p_basis = _ptr(basis, "f", _c_float_p)
        if len(basis) % 3 or not basis:
            raise SkinlabError("a shape-key basis needs 3 floats a vertex, got %d floats" % len(basis))
        if not 0 <= n_keys <= MAX_SHAPE_KEYS:
            raise SkinlabError("0 to %d shape keys, got %d" % (MAX_SHAPE_KEYS, n_keys))
        handle = ctypes.c_void_p()
        _check(self._lib.skl_shapes_create(len(basis) // 3, p_basis, n_keys, ctypes.byref(handle)),
               "skl_shapes_create")
        self._handle = handle
        self.vertex_count = len(basis) // 3
        self.key_count = n_keys

    def set_key(self, key, positions, reference, weights=None):
        """Key number key as its difference from reference (both array('f') of 3*vertex_count); weights:
        array('f') of vertex_count (the key's vertex group, each in [0, 1]) or None. Returns the vertices it moves."""
        if not self._handle:
            raise SkinlabError("the shape keys were freed")
        if not 0 <= key < self.key_count:
            raise SkinlabError("shape key %d of %d" % (key, self.key_count))
        n = self.vertex_count
        p_pos, p_ref = _ptr(positions, "f", _c_float_p), _ptr(reference, "f", _c_float_p)
        if len(positions) != 3 * n or len(reference) != 3 * n:
            raise SkinlabError("a shape key needs %d floats (3 a vertex), got %d and %d" % (3 * n, len(positions),
                                                                                           len(reference)))
        p_w = None
        if weights is not None:
            p_w = _ptr(weights, "f", _c_float_p)
            _need(weights, n, "shape-key weights")
        _check(self._lib.skl_shapes_set_key(self._handle, key, p_pos, p_ref, p_w, n), "skl_shapes_set_key")
        return self._lib.skl_shapes_key_vertices(self._handle, key)

    def key_vertices(self, key):
        return self._lib.skl_shapes_key_vertices(self._handle, key) if self._handle else 0

    def mix(self, ctx, values, out=None):
        """The basis moved by every key: values is array('f') of key_count. Writes and returns out, array('f') of
        3*vertex_count (made if None)."""
        if not self._handle:
            raise SkinlabError("the shape keys were freed")
        if len(values) != self.key_count:
            raise SkinlabError("%d shape-key values for %d keys" % (len(values), self.key_count))
        if out is None:
            out = array("f", bytes(12 * self.vertex_count))
        p_out = _ptr(out, "f", _c_float_p)
        _need(out, 3 * self.vertex_count, "output positions")
        p_val = _ptr(values if len(values) else _NO_VALUES, "f", _c_float_p)
        with ctx.lock:
            _check(self._lib.skl_shapes_mix(ctx._handle, self._handle, p_val, self.key_count, p_out,
                                            self.vertex_count), "skl_shapes_mix")
        return out

    def close(self):
        if self._handle:
            self._lib.skl_shapes_destroy(self._handle)
            self._handle = ctypes.c_void_p()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass


_context = None
_context_threads = 0  # asked for (the preference): 0 = one a core
_thread_limit = 0     # the host's own limit (Blender's Render > Performance > Threads, or blender -t): 0 = none


def pool_threads():
    """The threads the process-wide pool runs: what was asked for, never more than the host's limit."""
    n, limit = _context_threads, _thread_limit
    if limit and (n == 0 or n > limit):
        return limit
    return n


def context():
    """The process-wide worker pool, made on first use."""
    global _context
    if _context is None:
        _context = Context(pool_threads())
    return _context


def _remake():
    global _context
    if _context is not None:
        _context.close()
        _context = None


def set_threads(n_threads):
    """Threads for the process-wide pool (0 = one a core); the pool is made again on next use."""
    global _context_threads
    if max(0, int(n_threads)) != _context_threads:
        _context_threads = max(0, int(n_threads))
        _remake()


def limit_threads(n_threads):
    """Never more than n_threads in the pool (0: no limit); cheap when the limit is unchanged."""
    global _thread_limit
    n = max(0, int(n_threads))
    if n != _thread_limit:
        before = pool_threads()
        _thread_limit = n
        if pool_threads() != before:
            _remake()


_one_bone = {}  # n -> (offsets, bones, weights) of a skin where every vertex follows bone 0 fully


def transform_points(points, m34, out=None):
    """M p for every point of points (array('f') of 3N), M the 3x4 row-major array('f') m34, computed by the
    library: a one-bone skin, LBS. Writes and returns out (made if None)."""
    n = len(points) // 3
    arrays = _one_bone.get(n)
    if arrays is None:
        _one_bone.clear()
        arrays = _one_bone[n] = (uint_array(range(n + 1)), uint_array(bytes(4 * n)), array('f', [1.0]) * n)
    bind = Bind(points, arrays[0], arrays[1], arrays[2], 1)
    try:
        return bind.deform(context(), 'LBS', m34, out)
    finally:
        bind.close()


def envelope_weights(positions, to_armature, groups, n_bones, envelopes, use_envelopes):
    """The influences Blender's Armature modifier uses at positions (array('f') 3N, mesh space): (offsets array('I')
    N+1, bones array('I'), weights array('f')). to_armature: 3x4 array('f'), mesh space to armature space (None:
    the same). groups: (offsets, bones, weights) of the vertex groups of deform bones, zero weights kept, or
    (None, None, None) for vertex groups off; envelopes: Envelope tuples in pose-channel order; use_envelopes: the
    modifier's Bone Envelopes option."""
    lib = load()
    if len(positions) % 3 or not positions:
        raise SkinlabError("positions hold %d floats, not a positive multiple of 3" % len(positions))
    n = len(positions) // 3
    p_pos = _ptr(positions, "f", _c_float_p)
    p_pre = None
    if to_armature is not None:
        _need(to_armature, 12, "to_armature")
        p_pre = _ptr(to_armature, "f", _c_float_p)
    offsets, bones, weights = groups
    p_off = p_bones = p_w = None
    if offsets is not None:
        _need(offsets, n + 1, "offsets")
        m = offsets[n]
        if max(offsets[:n + 1]) > m:
            raise SkinlabError("an offset is past offsets[n_vertices] (%d)" % m)
        _need(bones, m, "bone indices")
        _need(weights, m, "weights")
        p_off = _ptr(offsets, "I", _c_uint32_p)
        p_bones = _ptr(bones, "I", _c_uint32_p) if m else None
        p_w = _ptr(weights, "f", _c_float_p) if m else None
    table = (_Envelope * max(1, len(envelopes)))()
    for i, e in enumerate(envelopes):
        table[i] = _Envelope((ctypes.c_float * 3)(*e.head), (ctypes.c_float * 3)(*e.tail), e.head_radius,
                             e.tail_radius, e.distance, e.weight, e.bone, e.flags)
    count = ctypes.c_size_t(0)
    args = (n, p_pos, p_pre, p_off, p_bones, p_w, n_bones, len(envelopes), table, 1 if use_envelopes else 0)
    _check(lib.skl_envelope_weights(*args, None, None, None, 0, ctypes.byref(count)), "skl_envelope_weights")
    total = count.value
    out_off = uint_array(bytes(4 * (n + 1)))
    out_bones = uint_array(bytes(4 * max(1, total)))
    out_w = array("f", bytes(4 * max(1, total)))
    _check(lib.skl_envelope_weights(*args, _ptr(out_off, "I", _c_uint32_p), _ptr(out_bones, "I", _c_uint32_p),
                                    _ptr(out_w, "f", _c_float_p), total, ctypes.byref(count)),
           "skl_envelope_weights")
    if total == 0:
        out_bones, out_w = uint_array(), array("f")
    return out_off, out_bones, out_w
