#!/bin/bash
# bench/run.sh - Skinlab's benchmarks; results in build/bench/.
#   bench/run.sh            kernel benchmark, then the Blender benchmark on every Blender tools/blender.sh finds
#   bench/run.sh kernel     only the kernel benchmark   (-> build/bench/kernel.json, kernel.md)
#   bench/run.sh blender    only the Blender benchmark  (-> build/bench/blender-VERSION.json, .md)
#   bench/run.sh methods    BLEND and COR beside LBS and DQS, and the COR precompute (-> build/bench/methods.json, .md)
# Extra arguments after the first go to the kernel benchmark (e.g. `bench/run.sh kernel --runs 15`).
# Needs build/lib/libskinlab.so and build/skinlab/ (./build.sh makes both). Exits non-zero if any part failed,
# after running the others.
set -uo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
OUT=build/bench
mkdir -p "$OUT"
what="${1:-all}"
[ $# -gt 0 ] && shift
status=0

kernel() {
  python3 bench/kernel/extract_glb.py data/gltf/CesiumMan.glb "$OUT/cesiumman.skin" &&
    make -s -C bench/kernel -j2 &&
    "$OUT/bench_kernel" --skin "$OUT/cesiumman.skin" --out "$OUT" "$@"
}

blender_all() {
  local found=0 name rc=0 ns=()
  # A private mount namespace: blender-chroot.sh unmounts the repository when a run ends, and a neighbour's run
  # ending (another engineer's, say) must not pull it away from under ours.
  if unshare --mount --propagation private true 2>/dev/null; then ns=(unshare --mount --propagation private); fi
  # One line a Blender: NAME VERSION; the script names its own output files from bpy.app.version.
  while read -r name _; do
    [ -n "$name" ] || continue
    found=1
    echo "== Blender benchmark on $name"
    "${ns[@]}" tools/blender.sh run "$name" --background --factory-startup --python-exit-code 1 \
      --python bench/blender/bench_blender.py -- --out "$PWD/$OUT" </dev/null || { echo "bench: Blender $name failed" >&2; rc=1; }
  done < <(tools/blender.sh list)
  [ "$found" = 1 ] || { echo "bench: no Blender found (tools/blender.sh list)" >&2; rc=1; }
  return $rc
}

case "$what" in
  all) kernel "$@" || status=1; blender_all || status=1 ;;
  kernel) kernel "$@" || status=1 ;;
  blender) blender_all || status=1 ;;
  methods) { make -s -C bench/kernel -j2 && "$OUT/bench_methods" --out "$OUT" "$@"; } || status=1 ;;
  *) echo "usage: bench/run.sh [all|kernel|blender|methods] [kernel options]" >&2; exit 2 ;;
esac
exit $status
