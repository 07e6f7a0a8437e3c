"""The weight check's compare alone, side by side in one process: the Python pass Skinlab used before d39db99
(the loop's influences put into the bulk read's form, then compared) against the library's skl_influences_differ,
on the same influences of bench_blender.py's tree mesh, and the loop read (inputs.influences) they both follow.

    blender --background --factory-startup --python-exit-code 1 --python bench/blender/bench_weight_compare.py -- \
        [--size 100000] [--addon-path build]

Prints one line: vertices, the loop read's ms, each compare's median ms of 5 and their ratio. Exit 1 if the two
compares disagree.
"""
import argparse
import os
import sys
import time
from array import array

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import bench_blender as bb  # noqa: E402


def python_compare(influences, gmap, n_bones, native):
    """skins.canonical as it was: influences read vertex by vertex, in the bulk read's form (a dense array a group,
    then the library's sparsify)."""
    off, bones, weights = influences
    read = [g for g, b in enumerate(gmap) if b >= 0]
    column = {gmap[g]: i for i, g in enumerate(read)}
    n = len(off) - 1
    dense = [array('f', bytes(4 * n)) for _ in read]
    for v in range(n):
        for k in range(off[v], off[v + 1]):
            dense[column[bones[k]]][v] = weights[k]
    return tuple(native.sparsify(dense, n, native.uint_array(gmap[g] for g in read), n_bones))


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="bench_weight_compare.py")
    p.add_argument("--size", type=int, default=100000)
    p.add_argument("--addon-path", default=os.path.join(bb.REPO, "build"))
    args = p.parse_args(argv)
    skinlab = bb.enable_addon(args.addon_path)
    native = sys.modules[skinlab.__name__ + ".core.native"]
    inputs = sys.modules[skinlab.__name__ + ".skin.inputs"]
    skins = sys.modules[skinlab.__name__ + ".skin.skins"]
    bb.clear_scene()
    obj, _, _ = bb.build_scene(args.size)
    skinlab.add(obj, method='LBS')
    bpy.context.view_layer.update()
    x = skins.peek(obj).inputs  # bound from the bulk read: group order
    gmap = inputs.group_bone_map(obj, x.bone_names)
    t = time.perf_counter()
    loop = inputs.influences(obj.data, gmap)
    t_loop = time.perf_counter() - t
    mine = (x.offsets, x.bones, x.weights)
    py, c = [], []
    for _ in range(5):
        t = time.perf_counter()
        a = python_compare(loop, gmap, len(x.bone_names), native) != mine
        py.append(time.perf_counter() - t)
        t = time.perf_counter()
        b = native.influences_differ(loop, mine, len(x.bone_names)) is not None
        c.append(time.perf_counter() - t)
        if a != b or a:
            print("bench_weight_compare: the compares disagree (or differ): python %r, C %r" % (a, b))
            sys.exit(1)
    py.sort()
    c.sort()
    print("weight compare, Blender %s, %d vertices, %d groups, load %.1f: loop read %.1f ms; compare (median of 5) "
          "Python %.1f ms, C %.2f ms (%.0fx)" % (bpy.app.version_string, len(obj.data.vertices),
                                                  len(obj.vertex_groups), os.getloadavg()[0], 1e3 * t_loop,
                                                  1e3 * py[2], 1e3 * c[2], py[2] / c[2]))


if __name__ == "__main__":
    main()
