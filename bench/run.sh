#!/bin/bash
# bench/run.sh - Skinlab's benchmarks; results in build/bench/.
#   bench/run.sh            kernel benchmark, then the Blender benchmark on every Blender tools/blender.sh finds
#   bench/run.sh kernel     only the kernel benchmark   (-> build/bench/kernel.json, kernel.md)
#   bench/run.sh blender    only the Blender benchmark  (-> build/bench/blender-VERSION.json, .md)
#   bench/run.sh methods    BLEND and COR beside LBS and DQS, and the COR precompute (-> build/bench/methods.json, .md)
#   bench/run.sh shapes     shape keys: a skin of the key mix against the same skin without keys (-> shapes.json, .md)
#   bench/run.sh flags      the block kernels per build of the library: -O2, -O3, each with -march=native, and
#                           csrc/Makefile's own flags (-> build/bench/flags.txt, flags.md)
#   bench/run.sh instructions  instructions a vertex of each block kernel under callgrind (AVX2: valgrind has no
#                           AVX-512), repeatable under any machine load (-> build/bench/instructions.txt, .md)
#   bench/run.sh shot       one rig, many meshes, against the floor of the design (-> build/bench/shot-VERSION.json, .md);
#                           extra arguments go to bench/blender/bench_shot.py (e.g. `bench/run.sh shot --shapes 200x5000`)
#                           Before it on each Blender, the viewport playback of 200x5000 (bench/blender/playback_shot.py,
#                           timer-driven frame steps in a real window on an Xvfb display), which bench_shot.py puts in its
#                           JSON and table; `bench/run.sh shot --no-playback ...` leaves it out
#   bench/run.sh playback   only the viewport playback (-> build/bench/playback-VERSION.json, .md)
#   bench/run.sh stack      a deformer before the skinning, and the mask, on every Blender (-> blender-stack-VERSION.*)
#   bench/run.sh weights    what a weight edit by a script costs Skinlab (read back, compared) (-> blender-weights-*)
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
  local script="${1:-bench/blender/bench_blender.py}" found=0 name rc=0 ns=()
  [ $# -gt 0 ] && shift
  # A private mount namespace: blender-chroot.sh unmounts the repository when a run ends, and a neighbour's run
  # ending (another engineer's, say) must not pull it away from under ours.
  if unshare --mount --propagation private true 2>/dev/null; then ns=(unshare --mount --propagation private); fi
  # One line a Blender: NAME VERSION; the script names its own output files from bpy.app.version.
  while read -r name _; do
    [ -n "$name" ] || continue
    found=1
    echo "== Blender benchmark on $name"
    "${ns[@]}" tools/blender.sh run "$name" --background --factory-startup --python-exit-code 1 \
      --python "$script" -- --out "$PWD/$OUT" "$@" </dev/null || { echo "bench: Blender $name failed" >&2; rc=1; }
  done < <(tools/blender.sh list)
  [ "$found" = 1 ] || { echo "bench: no Blender found (tools/blender.sh list)" >&2; rc=1; }
  return $rc
}

# The viewport playback of one Blender (NAME): Blender with a window on an Xvfb display of its own (tools/blender.sh
# passes DISPLAY into a chroot), bench/blender/playback_shot.py stepping frames from a timer. Writes
# OUT/playback-VERSION[-TAG].json; a hung window is killed after 15 minutes.
playback_one() {
  local name="$1" d xpid rc=0
  shift
  command -v Xvfb >/dev/null || { echo "bench: the playback needs Xvfb (Debian package xvfb)" >&2; return 1; }
  for d in $(seq 90 140); do [ -e "/tmp/.X$d-lock" ] || [ -e "/tmp/.X11-unix/X$d" ] || break; done
  Xvfb ":$d" -screen 0 960x600x24 -nolisten tcp >/dev/null 2>&1 &
  xpid=$!
  sleep 2
  DISPLAY=":$d" timeout -k 10 900 tools/blender.sh run "$name" --factory-startup --python-exit-code 1 \
    --python bench/blender/playback_shot.py -- --out "$PWD/$OUT" "$@" </dev/null || rc=1
  kill "$xpid" 2>/dev/null; wait "$xpid" 2>/dev/null
  [ $rc = 0 ] || echo "bench: playback on Blender $name failed" >&2
  return $rc
}

playback_all() {
  local name rc=0
  while read -r name _; do
    [ -n "$name" ] || continue
    echo "== Viewport playback on $name"
    playback_one "$name" "$@" || rc=1
  done < <(tools/blender.sh list)
  return $rc
}

# bench_shot.py on every Blender, each after its viewport playback (unless --no-playback), whose JSON it takes in.
shot_all() {
  local play=1 a args=() tag="" name v rc=0 ns=()
  for a in "$@"; do
    if [ "$a" = --no-playback ]; then play=0; else args+=("$a"); fi
  done
  set -- "${args[@]}"
  while [ $# -gt 0 ]; do [ "$1" = --tag ] && tag="-${2:-}"; shift; done
  if unshare --mount --propagation private true 2>/dev/null; then ns=(unshare --mount --propagation private); fi
  while read -r name v; do
    [ -n "$name" ] || continue
    local extra=()
    if [ $play = 1 ]; then
      echo "== Viewport playback on $name"
      rm -f "$OUT/playback-$v$tag.json"
      if playback_one "$name" ${tag:+--tag "${tag#-}"}; then extra=(--playback "$PWD/$OUT/playback-$v$tag.json")
      else rc=1; fi
    fi
    echo "== Shot benchmark on $name"
    "${ns[@]}" tools/blender.sh run "$name" --background --factory-startup --python-exit-code 1 \
      --python bench/blender/bench_shot.py -- --out "$PWD/$OUT" "${args[@]}" "${extra[@]}" </dev/null ||
      { echo "bench: Blender $name failed" >&2; rc=1; }
  done < <(tools/blender.sh list)
  return $rc
}

# One library a variant in build/bench/flags/NAME/lib, the same bench_flags loaded against each (LD_LIBRARY_PATH
# comes before its RUNPATH), the variants interleaved over ROUNDS rounds; each case's figure is the median over the
# rounds of its per-round median (the calling thread's CPU time, 1 thread).
flags() {
  local rounds=3 v f name
  local -a variants=("O2:-O2" "O3:-O3" "O2-native:-O2 -march=native" "O3-native:-O3 -march=native" "shipped:")
  make -s -C bench/kernel -j2 "$PWD/$OUT/bench_flags" || return 1
  for v in "${variants[@]}"; do
    name=${v%%:*} f=${v#*:}
    if [ "$name" = shipped ]; then  # the Makefile's own flags (its per-file choices included)
      make -s -C csrc -j2 lib BUILD="$PWD/$OUT/flags/$name" || return 1
    else  # one set of flags for every file
      make -s -C csrc -j2 lib BUILD="$PWD/$OUT/flags/$name" "CFLAGS_LIB=\$(BASE) $f" OPT_kernels_avx2= || return 1
    fi
  done
  : > "$OUT/flags.txt"
  for ((r = 0; r < rounds; r++)); do
    for v in "${variants[@]}"; do
      name=${v%%:*}
      LD_LIBRARY_PATH="$PWD/$OUT/flags/$name/lib" "$OUT/bench_flags" "$@" "$name" >> "$OUT/flags.txt" || return 1
    done
  done
  {
    echo "# Block kernels by build flags"
    echo
    echo "$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2-), $(date -u +%Y-%m-%dT%H:%M:%SZ), load average $(cut -d' ' -f1 /proc/loadavg)."
    echo "Tree mesh, 1 thread, CPU time of the calling thread (ms), median of $rounds interleaved rounds; the AVX2 rows are"
    echo "the AVX2 kernels (SKL_CONTEXT_FORCE_AVX2) on this CPU. Ratio: the variant's time over -O2's."
    echo
    echo "| method | outputs | kernels | O2 ms | O3 | O2 -march=native | O3 -march=native | shipped (csrc/Makefile) |"
    echo "|---|---|---|---|---|---|---|---|"
    awk '{k=$2" "$3" "$4; v[k" "$1]=v[k" "$1]" "$5; keys[k]=1}
      function med(s,   a, n, i, j, t) { n = split(s, a, " "); for (i = 1; i <= n; i++) for (j = i + 1; j <= n; j++)
        if (a[j] + 0 < a[i] + 0) { t = a[i]; a[i] = a[j]; a[j] = t }; return a[int((n + 1) / 2)] }
      END { for (k in keys) { b = med(v[k" O2"]); split(k, p, " ");
        printf "| %s | %s | %s | %.2f | %.2f | %.2f | %.2f | %.2f |\n", p[1], p[2], p[3], b, med(v[k" O3"]) / b,
          med(v[k" O2-native"]) / b, med(v[k" O3-native"]) / b, med(v[k" shipped"]) / b } }' "$OUT/flags.txt" | sort
  } > "$OUT/flags.md"
  cat "$OUT/flags.md"
}

# Each case in its own callgrind run of bench_instr: instructions of R deforms (nothing else: the program zeroes and
# dumps callgrind's counters around them) over R x vertices. Extra arguments go to bench_instr (--vertices, --reps).
instructions() {
  local mesh method outputs pose cg ir line
  command -v valgrind >/dev/null || { echo "bench: instructions needs valgrind (Debian package valgrind)" >&2; return 1; }
  python3 bench/kernel/extract_glb.py data/gltf/CesiumMan.glb "$OUT/cesiumman.skin" &&
    make -s -C bench/kernel "$PWD/$OUT/bench_instr" || return 1
  cg=$(mktemp -d)
  : > "$OUT/instructions.txt"
  for mesh in tree cesiumman; do
    for outputs in positions normals; do
      for method in lbs dqs; do
        for pose in rigid $([ $method = dqs ] && echo wide wide-strongest); do
          line=$(valgrind --tool=callgrind --callgrind-out-file="$cg/out" "$OUT/bench_instr" --skin "$OUT/cesiumman.skin" \
            "$@" $mesh $method $outputs default $pose 2>/dev/null) || { rm -rf "$cg"; echo "bench: bench_instr failed" >&2; return 1; }
          ir=$(awk '/^summary:/ {print $2}' "$cg/out.1")
          # line: vertices N reps R simd S
          echo "$mesh $method $outputs $pose $ir $line" >> "$OUT/instructions.txt"
          rm -f "$cg"/out*
        done
      done
    done
  done
  rm -rf "$cg"
  {
    echo "# Instructions a vertex (callgrind)"
    echo
    echo "$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2-), $(date -u +%Y-%m-%dT%H:%M:%SZ), commit $(git rev-parse --short HEAD 2>/dev/null)."
    echo "Instructions of the deforms alone over deforms x vertices, 1 thread, under valgrind $(valgrind --version | sed 's/valgrind-//'),"
    echo "whose CPU has no AVX-512: these are the AVX2 kernels (the context's level is in the last column)."
    echo
    echo "| mesh | method | outputs | pose | instructions a vertex | vertices | level |"
    echo "|---|---|---|---|---|---|---|"
    awk '{printf "| %s | %s | %s | %s | %.1f | %s | %s |\n", $1, toupper($2), $3, $4, $5 / ($7 * $9), $7, $11}' "$OUT/instructions.txt"
  } > "$OUT/instructions.md"
  cat "$OUT/instructions.md"
}

case "$what" in
  all) kernel "$@" || status=1; blender_all || status=1; shot_all || status=1 ;;
  kernel) kernel "$@" || status=1 ;;
  blender) blender_all || status=1 ;;
  stack) blender_all bench/blender/bench_stack.py || status=1 ;;
  weights) blender_all bench/blender/bench_weights.py "$@" || status=1 ;;
  methods) { make -s -C bench/kernel -j2 && "$OUT/bench_methods" --out "$OUT" "$@"; } || status=1 ;;
  shapes) { make -s -C bench/kernel -j2 && "$OUT/bench_shapes" --out "$OUT" "$@"; } || status=1 ;;
  flags) flags "$@" || status=1 ;;
  shot) shot_all "$@" || status=1 ;;
  playback) playback_all "$@" || status=1 ;;
  instructions) instructions "$@" || status=1 ;;
  *) echo "usage: bench/run.sh [all|kernel|blender|methods|flags|instructions|shot|playback|stack|shapes|weights] [options]" >&2; exit 2 ;;
esac
exit $status
