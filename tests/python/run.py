#!/usr/bin/env python3
"""Plain-python3 tests of the add-on's core (build/skinlab/core/, made by ./build.sh), no bpy: the ctypes binding here,
the other core modules in test_core.py and test_pinocchio_parse.py.

Runs the cases below, then every tests/python/test_*.py. The last line is "N passed, N failed"; exit 1 on failure.
    python3 tests/python/run.py [BUILT_ADDON_DIR]
"""
import importlib.util
import math
import os
import shutil
import subprocess
import sys
import tempfile
import unittest
from array import array

sys.dont_write_bytecode = True  # nothing is written into the source folders

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
ADDON = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else os.path.join(REPO, "build", "skinlab")
CORE = os.path.join(ADDON, "core")
HEADER = os.path.join(REPO, "csrc", "include", "skinlab.h")


def load_native(folder, name):
    """Import folder/native.py as its own module (a fresh one each call: its library cache is per module)."""
    spec = importlib.util.spec_from_file_location(name, os.path.join(folder, "native.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


native = load_native(CORE, "skinlab_native")


def identity():
    return [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]


def translation(x, y, z):
    return [1.0, 0.0, 0.0, x, 0.0, 1.0, 0.0, y, 0.0, 0.0, 1.0, z]


def rotation_z(angle, pivot=(0.0, 0.0, 0.0)):
    """Rotation about the z axis through pivot, 3x4 row-major."""
    c, s = math.cos(angle), math.sin(angle)
    px, py, pz = pivot
    # p' = R (p - pivot) + pivot
    return [c, -s, 0.0, px - (c * px - s * py), s, c, 0.0, py - (s * px + c * py), 0.0, 0.0, 1.0, 0.0]


def small_bind(n_bones=2):
    """Five vertices: bone 0 only; bone 1 only; half and half; no weight (stays put); bone 1 at 0.25 (normalised)."""
    rest = array('f', [1.0, 0.0, 0.0,  2.0, 0.0, 0.0,  3.0, 0.0, 0.0,  4.0, 0.0, 0.0,  5.0, 1.0, 0.0])
    offsets = native.uint_array([0, 1, 2, 4, 4, 5])
    bones = native.uint_array([0, 1, 0, 1, 1])
    weights = array('f', [1.0, 1.0, 0.5, 0.5, 0.25])
    return native.Bind(rest, offsets, bones, weights, n_bones), rest


class BindingTest(unittest.TestCase):
    def assertClose(self, got, want, tol=1e-5):
        self.assertEqual(len(got), len(want))
        for i, (g, w) in enumerate(zip(got, want)):
            self.assertLessEqual(abs(g - w), tol, "value %d: got %r, want %r (all: %r)" % (i, g, w, list(got)))

    def test_abi_version_matches(self):
        self.assertEqual(native.abi_version(), native.ABI_VERSION)
        # the built add-on's own copy, this machine's build in core/lib/PLATFORM/
        self.assertTrue(os.path.samefile(native.check_platform(),
                                         os.path.join(CORE, "lib", native.platform_tag(), native.PLATFORMS[
                                             native.platform_tag()][0])))

    def test_every_function_declared(self):
        lib = native.load()
        for name, (restype, argtypes) in native._SIGNATURES.items():
            fn = getattr(lib, name)
            self.assertEqual(fn.restype, restype, name)
            self.assertEqual(list(fn.argtypes), list(argtypes), name)
        # ...and every function of the header is in the table.
        with open(HEADER) as f:
            text = f.read()
        import re
        declared = set(re.findall(r"SKL_API\s+[^;(]*?\b(skl_\w+)\s*\(", text))
        self.assertEqual(declared, set(native._SIGNATURES))

    def test_methods_match_the_header(self):
        with open(HEADER) as f:
            text = f.read()
        import re
        found = {m: int(v) for m, v in re.findall(r"SKL_METHOD_(\w+)\s*=\s*(\d+)", text)}
        self.assertEqual(found, native.METHODS)

    def test_blend_method_mixes_lbs_and_dqs(self):
        ctx = native.Context(1)
        mats = array('f', identity() + rotation_z(math.pi / 2))
        plain, _ = small_bind()
        lbs, dqs = plain.deform(ctx, 'LBS', mats), plain.deform(ctx, 'DQS', mats)
        rest = array('f', [1.0, 0.0, 0.0, 2.0, 0.0, 0.0, 3.0, 0.0, 0.0, 4.0, 0.0, 0.0, 5.0, 1.0, 0.0])
        args = (rest, native.uint_array([0, 1, 2, 4, 4, 5]), native.uint_array([0, 1, 0, 1, 1]),
                array('f', [1.0, 1.0, 0.5, 0.5, 0.25]), 2)
        half = native.Bind(*args, blend_factor=0.5).deform(ctx, 'BLEND', mats)
        self.assertClose(half, [0.5 * (a + b) for a, b in zip(lbs, dqs)])
        per_vertex = native.Bind(*args, blend_weights=array('f', [0, 0, 1, 0, 0])).deform(ctx, 'BLEND', mats)
        self.assertClose(per_vertex[6:9], dqs[6:9])  # vertex 2 all DQS
        self.assertClose(per_vertex[0:6] + per_vertex[9:], lbs[0:6] + lbs[9:])
        with self.assertRaises(native.SkinlabError):  # blend weights shorter than the vertex count
            native.Bind(*args, blend_weights=array('f', [0.5]))
        with self.assertRaises(native.SkinlabError) as cm:  # out of [0, 1]: the library says so
            native.Bind(*args, blend_weights=array('f', [2.0] * 5))
        self.assertIn(native.result_string(cm.exception.code), str(cm.exception))

    def test_cor_needs_centres(self):
        bind, _ = small_bind()
        ctx = native.Context(1)
        mats = array('f', identity() + rotation_z(math.pi / 2))
        self.assertFalse(bind.has_centers)
        with self.assertRaises(native.SkinlabError) as cm:
            bind.deform(ctx, 'COR', mats)
        self.assertEqual(cm.exception.code, native.ERR_NO_CENTERS)
        with self.assertRaises(native.SkinlabError):
            bind.compute_cor(ctx, native.uint_array([0, 1, 9]))  # names a vertex the bind lacks
        with self.assertRaises(native.SkinlabError):
            bind.compute_cor(ctx, native.uint_array([0, 1]))  # not whole triangles
        bind.compute_cor(ctx, native.uint_array([0, 1, 2, 2, 3, 4]))
        self.assertTrue(bind.has_centers)
        self.assertEqual(len(bind.centers()), 15)
        out = bind.deform(ctx, 'COR', mats)
        # One-bone vertices move rigidly with their bone under every method.
        self.assertClose(out[0:3], [1, 0, 0])
        self.assertClose(out[3:6], [0, 2, 0])
        self.assertClose(out[9:12], [4, 0, 0])

    def test_context(self):
        ctx = native.Context(2)
        self.assertEqual(ctx.threads, 2)
        self.assertIn(ctx.simd, ("scalar", "AVX2", "AVX-512"))
        ctx.close()
        ctx.close()  # twice is fine

    def test_threads_share_one_context(self):
        # Calls from several Python threads on one context wait for each other (never SKL_ERR_BUSY).
        import threading
        bind, _ = small_bind()
        ctx = native.Context(2)
        mats = array('f', identity() + translation(1.0, 0.0, 0.0))
        want = list(bind.deform(ctx, 'DQS', mats))
        errors, results = [], []

        def work():
            try:
                for _ in range(200):
                    results.append(list(bind.deform(ctx, 'DQS', mats)))
            except Exception as ex:  # collected, asserted below
                errors.append(ex)
        threads = [threading.Thread(target=work) for _ in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        self.assertEqual(errors, [])
        self.assertEqual(len(results), 800)
        self.assertTrue(all(r == want for r in results))

    def test_bind_facts(self):
        bind, _ = small_bind()
        self.assertEqual(bind.vertex_count, 5)
        self.assertEqual(bind.bone_count, 2)
        self.assertEqual(bind.influence_count, 5)  # vertex 3 keeps none
        self.assertGreater(bind.memory_bytes, 0)

    def test_lbs_known_answer(self):
        bind, _ = small_bind()
        ctx = native.Context(1)
        mats = array('f', identity() + translation(1.0, 0.0, 0.0))
        out = bind.deform(ctx, 'LBS', mats)
        self.assertIsInstance(out, array)
        self.assertEqual(out.typecode, 'f')
        self.assertClose(out, [1, 0, 0,  3, 0, 0,  3.5, 0, 0,  4, 0, 0,  6, 1, 0])

    def test_dqs_rotation_known_answer(self):
        bind, _ = small_bind()
        ctx = native.Context(1)
        # Bone 1 turns 90 degrees about z through the origin: (2,0,0) -> (0,2,0); (5,1,0) -> (-1,5,0).
        mats = array('f', identity() + rotation_z(math.pi / 2))
        out = bind.deform(ctx, native.METHODS['DQS'], mats)
        self.assertClose(out[0:3], [1, 0, 0])
        self.assertClose(out[3:6], [0, 2, 0])
        self.assertClose(out[9:12], [4, 0, 0])
        self.assertClose(out[12:15], [-1, 5, 0])
        # Half and half: DQS blends to a 45 degree turn, keeping the distance from the axis (3), LBS shrinks it.
        x, y = out[6], out[7]
        self.assertAlmostEqual(math.hypot(x, y), 3.0, places=4)
        self.assertAlmostEqual(math.atan2(y, x), math.pi / 4, places=4)
        lbs = bind.deform(ctx, 'LBS', mats)
        self.assertAlmostEqual(math.hypot(lbs[6], lbs[7]), 3.0 * math.sqrt(0.5), places=4)

    def test_deform_into_given_buffer_without_copy(self):
        bind, _ = small_bind()
        ctx = native.Context(1)
        out = array('f', [7.0] * 15)
        address = out.buffer_info()[0]
        got = bind.deform(ctx, 'LBS', array('f', identity() * 2), out)
        self.assertIs(got, out)
        self.assertEqual(out.buffer_info()[0], address)
        self.assertClose(out, [1, 0, 0, 2, 0, 0, 3, 0, 0, 4, 0, 0, 5, 1, 0])

    def test_bone_index_error_carries_library_message(self):
        rest = array('f', [0.0, 0.0, 0.0])
        with self.assertRaises(native.SkinlabError) as cm:
            native.Bind(rest, native.uint_array([0, 1]), native.uint_array([5]), array('f', [1.0]), 2)
        self.assertEqual(cm.exception.code, 3)
        self.assertIn(native.result_string(3), str(cm.exception))
        self.assertTrue(native.result_string(3))

    def test_negative_weight_error(self):
        rest = array('f', [0.0, 0.0, 0.0])
        with self.assertRaises(native.SkinlabError) as cm:
            native.Bind(rest, native.uint_array([0, 1]), native.uint_array([0]), array('f', [-1.0]), 1)
        self.assertEqual(cm.exception.code, 6)
        self.assertIn(native.result_string(6), str(cm.exception))

    def test_nan_pose_error_writes_nothing(self):
        bind, _ = small_bind()
        ctx = native.Context(1)
        mats = array('f', identity() + translation(float('nan'), 0.0, 0.0))
        out = array('f', [7.0] * 15)
        with self.assertRaises(native.SkinlabError) as cm:
            bind.deform(ctx, 'DQS', mats, out)
        self.assertEqual(cm.exception.code, 5)
        self.assertIn(native.result_string(5), str(cm.exception))
        self.assertEqual(list(out), [7.0] * 15)

    def test_unknown_method(self):
        bind, _ = small_bind()
        with self.assertRaises(native.SkinlabError):
            bind.deform(native.Context(1), 'XYZ', array('f', identity() * 2))
        with self.assertRaises(native.SkinlabError) as cm:
            bind.deform(native.Context(1), 7, array('f', identity() * 2))
        self.assertEqual(cm.exception.code, 8)

    def test_shapes_mix_known_answer(self):
        ctx = native.Context(1)
        basis = array('f', [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 2.0, 0.0, 0.0])
        up = array('f', [0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 2.0, 0.0, 0.0])     # moves vertex 1 up by 1
        side = array('f', [0.0, 0.0, 2.0, 1.0, 1.0, 0.0, 2.0, 0.0, 2.0])   # relative to up: moves 0 and 2 by z 2
        shapes = native.Shapes(basis, 2)
        self.assertEqual(shapes.set_key(0, up, basis), 1)
        self.assertEqual(shapes.set_key(1, side, up, weights=array('f', [1.0, 0.0, 0.5])), 2)
        out = shapes.mix(ctx, array('f', [0.5, 2.0]))
        self.assertClose(out, [0.0, 0.0, 4.0, 1.0, 0.5, 0.0, 2.0, 0.0, 2.0])
        with self.assertRaises(native.SkinlabError):
            shapes.mix(ctx, array('f', [0.5]))  # one value for two keys
        with self.assertRaises(native.SkinlabError):
            shapes.set_key(2, up, basis)
        with self.assertRaises(native.SkinlabError) as cm:
            shapes.set_key(0, up, basis, weights=array('f', [2.0, 0.0, 0.0]))  # a weight above 1
        self.assertIn(native.result_string(cm.exception.code), str(cm.exception))
        self.assertEqual(list(native.Shapes(basis, 0).mix(ctx, array('f'))), list(basis))

    def test_deform_positions(self):
        ctx = native.Context(1)
        bind, rest = small_bind()
        mats = array('f', translation(1.0, 0.0, 0.0) + translation(0.0, 2.0, 0.0))
        moved = array('f', [x + 0.25 for x in rest])
        got = bind.deform(ctx, 'LBS', mats, positions=moved)
        want = bind.deform(ctx, 'LBS', mats)
        self.assertClose(got, [w + 0.25 for w in want])  # pure translations: the input's offset carries over
        with self.assertRaises(native.SkinlabError):
            bind.deform(ctx, 'LBS', mats, positions=array('f', [0.0] * 3))  # one vertex for five
        moved[4] = float("nan")
        with self.assertRaises(native.SkinlabError) as cm:
            bind.deform(ctx, 'LBS', mats, positions=moved)
        self.assertEqual(cm.exception.code, 5)

    def test_sizes_checked_before_c(self):
        bind, rest = small_bind()
        ctx = native.Context(1)
        with self.assertRaises(native.SkinlabError):  # one bone's matrices for a two-bone bind
            bind.deform(ctx, 'LBS', array('f', identity()))
        with self.assertRaises(native.SkinlabError):  # output too short
            bind.deform(ctx, 'LBS', array('f', identity() * 2), array('f', [0.0] * 14))
        with self.assertRaises(native.SkinlabError):  # not array('f')
            bind.deform(ctx, 'LBS', identity() * 2)
        with self.assertRaises(native.SkinlabError):  # array('d')
            bind.deform(ctx, 'LBS', array('d', identity() * 2))
        with self.assertRaises(native.SkinlabError):  # offsets shorter than n_vertices + 1
            native.Bind(rest, native.uint_array([0, 1, 2]), native.uint_array([0, 0]), array('f', [1, 1]), 1)
        with self.assertRaises(native.SkinlabError):  # weights shorter than offsets[-1]
            native.Bind(rest, native.uint_array([0, 1, 2, 3, 4, 5]), native.uint_array([0] * 5), array('f', [1]), 1)
        with self.assertRaises(native.SkinlabError):  # a middle offset past the last one
            native.Bind(rest, native.uint_array([0, 9, 1, 2, 3, 4]), native.uint_array([0] * 4),
                        array('f', [1] * 4), 1)
        with self.assertRaises(native.SkinlabError):  # rest not a multiple of 3
            native.Bind(array('f', [0.0] * 4), native.uint_array([0, 0]), native.uint_array(), array('f'), 1)
        with self.assertRaises(native.SkinlabError):  # bone_rest too short
            native.Bind(rest, native.uint_array([0] * 6), native.uint_array(), array('f'), 2, array('f', identity()))

    def test_bone_rest_option_accepted(self):
        rest = array('f', [1.0, 0.0, 0.0])
        bind = native.Bind(rest, native.uint_array([0, 1]), native.uint_array([0]), array('f', [1.0]), 1,
                           array('f', translation(0.0, 0.0, 0.0)))
        out = bind.deform(native.Context(1), 'DQS', array('f', translation(0.0, 2.0, 0.0)))
        self.assertClose(out, [1, 2, 0])

    def test_vertex_without_weights_stays_put(self):
        rest = array('f', [1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
        bind = native.Bind(rest, native.uint_array([0, 0, 1]), native.uint_array([0]), array('f', [0.0]), 1)
        for method in ('LBS', 'DQS'):
            out = bind.deform(native.Context(1), method, array('f', translation(9.0, 9.0, 9.0)))
            self.assertClose(out, [1, 2, 3, 4, 5, 6])


class BatchTest(unittest.TestCase):
    """skl_deform_batch, skl_sparsify_weights and skl_influences_differ through the binding (core/native.py)."""

    def test_batch_equals_single_and_fails_alone(self):
        import ctypes
        ctx = native.context()
        binds = [small_bind(2)[0] for _ in range(3)]
        m = array('f', [1, 0, 0, 0.5, 0, 1, 0, 0, 0, 0, 1, 0,  0, -1, 0, 0, 1, 0, 0, 0, 0, 0, 1, 1])
        bad = array('f', m)
        bad[3] = float('nan')
        outs = [array('f', bytes(60)) for _ in binds]
        items = (native.BatchItem * 3)()
        for k, (b, out) in enumerate(zip(binds, outs)):
            it = items[k]
            it.bind = b._handle
            it.bone_matrices = native.address(bad if k == 1 else m)
            it.out_positions = native.address(out)
            it.n_bones, it.n_vertices, it.method = 2, 5, native.METHODS['DQS']
        self.assertEqual(native.deform_batch(ctx, items, 3), native.ERR_BATCH)
        self.assertEqual([items[k].result for k in range(3)], [0, 5, 0])  # 5: SKL_ERR_NOT_FINITE
        want = binds[0].deform(ctx, 'DQS', m)
        self.assertEqual(outs[0].tobytes(), want.tobytes())
        self.assertEqual(outs[2].tobytes(), want.tobytes())
        self.assertEqual(outs[1].tobytes(), bytes(60))  # the failed item's output untouched
        self.assertIsInstance(ctypes.sizeof(native.BatchItem), int)

    def test_sparsify(self):
        g0 = array('f', [0.5, 0.0, 1.0])
        g1 = array('f', [0.5, 2.0, 0.0])
        off, bones, w = native.sparsify([g0, None, g1], 3, native.uint_array([1, native.NO_BONE, 0]), 2)
        self.assertEqual(list(off), [0, 2, 3, 4])
        self.assertEqual(list(bones), [1, 0, 0, 1])
        self.assertEqual(list(w), [0.5, 0.5, 2.0, 1.0])
        with self.assertRaises(native.SkinlabError):
            native.sparsify([array('f', [float('nan')] * 3)], 3, native.uint_array([0]), 1)

    def test_influences_differ_as_the_bulk_form(self):
        # Influences read vertex by vertex (own order, zero weights kept) against the bulk read of the same groups
        # (dense a group, then sparsify: group order, zeros dropped): equal as sets, not in order; any change of
        # one weight is found at its vertex.
        import random
        rng = random.Random(7)
        n, n_groups = 300, 9
        gmap = [3, 0, native.NO_BONE, 5, 1, 4, 2, native.NO_BONE, 6]
        off, bones, weights, dense = [0], [], [], [array('f', bytes(4 * n)) for _ in range(n_groups)]
        for v in range(n):
            for g in rng.sample(range(n_groups), rng.randint(0, 5)):
                w = 0.0 if rng.random() < 0.2 else rng.uniform(0.01, 1.0)
                dense[g][v] = w
                if gmap[g] != native.NO_BONE:
                    bones.append(gmap[g])
                    weights.append(dense[g][v])
            off.append(len(bones))
        loop = (native.uint_array(off), native.uint_array(bones), array('f', weights))
        bulk = native.sparsify(dense, n, native.uint_array(gmap), 7)
        self.assertIsNone(native.influences_differ(loop, bulk, 7))
        self.assertIsNone(native.influences_differ(bulk, loop, 7))
        self.assertIsNone(native.influences_differ(loop, loop, 7, ordered=True))
        first = next(v for v in range(n) if sorted(bones[off[v]:off[v + 1]]) != bones[off[v]:off[v + 1]]
                     and all(weights[off[v]:off[v + 1]]))
        self.assertLessEqual(native.influences_differ(loop, bulk, 7, ordered=True), first)
        for v in (0, 17, n - 1):
            if off[v + 1] > off[v]:
                changed = array('f', weights)
                changed[off[v]] += 0.25
                self.assertEqual(native.influences_differ((loop[0], loop[1], changed), bulk, 7), v)
        with self.assertRaises(native.SkinlabError):
            native.influences_differ(loop, bulk, 6)  # bone 6 out of range
        with self.assertRaises(native.SkinlabError):
            native.influences_differ(loop, (bulk[0][:-1], bulk[1], bulk[2]), 7)  # another vertex count


class LibraryLoadTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="skinlab-native-")
        shutil.copy(os.path.join(CORE, "native.py"), self.tmp)

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def _fresh(self):
        mod = load_native(self.tmp, "skinlab_native_%d" % id(self))
        # where this copy looks for this computer's library: lib/PLATFORM/ beside it
        self.lib = mod.library_path(mod.platform_tag())
        os.makedirs(os.path.dirname(self.lib), exist_ok=True)
        return mod

    def test_missing_library_names_the_file(self):
        mod = self._fresh()  # importing never loads the library
        with self.assertRaises(mod.LibraryError) as cm:
            mod.abi_version()
        self.assertIn(self.lib, str(cm.exception))
        self.assertIn("C library is missing", str(cm.exception))
        self.assertTrue(issubclass(mod.LibraryError, mod.SkinlabError))

    def _build(self, source):
        cc = shutil.which("cc") or shutil.which("gcc")
        if cc is None:
            # CI installs a compiler: there a missing one is a failure, never a skip.
            if os.environ.get("CI") == "true":
                self.fail("no C compiler (cc or gcc) to build a stale library with")
            self.skipTest("no C compiler (cc or gcc) to build a stale library with")
        src = os.path.join(self.tmp, "stale.c")
        with open(src, "w") as f:
            f.write(source)
        subprocess.check_call([cc, "-shared", "-fPIC", "-o", self.lib, src])

    def test_wrong_abi_names_the_file(self):
        # Every symbol the binding declares, but an ABI version from the future.
        mod = self._fresh()
        body = "\n".join("int %s(void) { return 0; }" % n for n in mod._SIGNATURES if n != "skl_abi_version")
        self._build("unsigned skl_abi_version(void) { return %d; }\n%s\n" % (mod.ABI_VERSION + 1, body))
        with self.assertRaises(mod.LibraryError) as cm:
            mod.load()
        msg = str(cm.exception)
        self.assertIn(self.lib, msg)
        self.assertIn("ABI version %d" % (mod.ABI_VERSION + 1), msg)

    def test_missing_symbol_names_the_file(self):
        mod = self._fresh()
        self._build("unsigned skl_abi_version(void) { return %d; }\n" % mod.ABI_VERSION)
        with self.assertRaises(mod.LibraryError) as cm:
            mod.load()
        self.assertIn(self.lib, str(cm.exception))
        self.assertIn("stale", str(cm.exception))

    def test_not_a_library_names_the_file(self):
        mod = self._fresh()
        with open(self.lib, "w") as f:
            f.write("not an ELF file\n")
        with self.assertRaises(mod.LibraryError) as cm:
            mod.load()
        self.assertIn(self.lib, str(cm.exception))


def main():
    loader = unittest.defaultTestLoader
    suite = unittest.TestSuite()
    suite.addTests(loader.loadTestsFromModule(sys.modules[__name__]))
    sys.path.insert(0, HERE)
    for name in sorted(os.listdir(HERE)):
        if name.startswith("test_") and name.endswith(".py"):
            mod = importlib.import_module(name[:-3])
            suite.addTests(loader.loadTestsFromModule(mod))
            # Plain test_* functions too (a file may be written to run standalone without unittest classes).
            for attr in sorted(vars(mod)):
                fn = getattr(mod, attr)
                if attr.startswith("test_") and callable(fn) and not isinstance(fn, type):
                    suite.addTest(unittest.FunctionTestCase(fn, description="%s.%s" % (name[:-3], attr)))
    result = unittest.TextTestRunner(verbosity=2, stream=sys.stdout).run(suite)
    failed = len(result.failures) + len(result.errors) + len(result.unexpectedSuccesses)
    passed = result.testsRun - failed - len(result.skipped)
    print("%d passed, %d failed" % (passed, failed))
    return 0 if failed == 0 and result.testsRun > 0 else 1


if __name__ == "__main__":
    sys.exit(main())
