#!/bin/bash
# tests/c/run.sh - the C library's checks.
#   tests/c/run.sh              all: plain tests, ASan+UBSan tests, valgrind, a bounded libFuzzer run, cross
#   tests/c/run.sh plain|asan|valgrind|cross
#     cross: the shipped libraries of build/dist/ (make -C csrc dist): linux-x64 natively and in a Debian 11 root
#     (glibc 2.31), linux-arm64 under qemu-aarch64, windows-x64 under wine; each at its default SIMD level and with
#     SKINLAB_SIMD=scalar
#   tests/c/run.sh fuzz [SECONDS]   (default $SKINLAB_FUZZ_SECONDS, else 20)
# Exits non-zero on any failure.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
OUT=build/tests
mkdir -p "$OUT"

# The closing line of a test run must read exactly "N passed, 0 failed".
check_summary() {
  local log=$1
  if ! tail -n 1 "$log" | tr -d '\r' | grep -Eqx '[0-9]+ passed, 0 failed'; then  # \r: Windows programs
    echo "FAILED: $log does not end with 'N passed, 0 failed'" >&2
    return 1
  fi
}

# One test program at the default SIMD level, then at avx2 and scalar: run_simd_levels NAME "what it tests".
run_simd_levels() {
  local name="$1" level
  echo "== C tests of $2 (plain, then SKINLAB_SIMD=avx2 and scalar)"
  build/tests/test_$name 2>&1 | tee "$OUT/$name.log"
  check_summary "$OUT/$name.log" || return 1
  for level in avx2 scalar; do
    SKINLAB_SIMD=$level build/tests/test_$name > "$OUT/$name-$level.log" 2>&1 || { cat "$OUT/$name-$level.log"; return 1; }
    check_summary "$OUT/$name-$level.log" || return 1
    tail -n 1 "$OUT/$name-$level.log"
  done
}

run_plain() {
  echo "== C tests (plain)"
  make -s -C csrc -j2 lib test
  build/tests/test_skinlab 2>&1 | tee "$OUT/plain.log"
  check_summary "$OUT/plain.log"
  # Each lower SIMD level on its own: the default contexts take AVX-512 where the CPU has it, so the AVX2 kernels
  # (and binds without shared-bone blocks) get a whole run too; scalar puts every context on the portable kernels.
  local level
  for level in avx2 scalar; do
    echo "== C tests (plain, SKINLAB_SIMD=$level)"
    SKINLAB_SIMD=$level build/tests/test_skinlab > "$OUT/plain-$level.log" 2>&1 || { cat "$OUT/plain-$level.log"; return 1; }
    check_summary "$OUT/plain-$level.log"
    tail -n 1 "$OUT/plain-$level.log"
  done
  run_simd_levels methods "BLEND and COR" || return 1
  run_simd_levels batch "the batch calls" || return 1
  run_simd_levels shapes "shape keys and skl_deform_positions" || return 1
  run_simd_levels stack "the Armature modifier's stack" || return 1
}

run_asan() {
  echo "== C tests (ASan + UBSan)"
  make -s -C csrc -j2 test-asan
  ASAN_OPTIONS=detect_leaks=1:halt_on_error=1:abort_on_error=0 \
  UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
    build/tests/test_skinlab_asan 2>&1 | tee "$OUT/asan.log"
  check_summary "$OUT/asan.log"
  ASAN_OPTIONS=detect_leaks=1:halt_on_error=1:abort_on_error=0 \
  UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
    build/tests/test_methods_asan 2>&1 | tee "$OUT/methods-asan.log"
  check_summary "$OUT/methods-asan.log"
  ASAN_OPTIONS=detect_leaks=1:halt_on_error=1:abort_on_error=0 \
  UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
    build/tests/test_batch_asan 2>&1 | tee "$OUT/batch-asan.log"
  check_summary "$OUT/batch-asan.log"
  ASAN_OPTIONS=detect_leaks=1:halt_on_error=1:abort_on_error=0 \
  UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
    build/tests/test_stack_asan 2>&1 | tee "$OUT/stack-asan.log"
  check_summary "$OUT/stack-asan.log"
  ASAN_OPTIONS=detect_leaks=1:halt_on_error=1:abort_on_error=0 \
  UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
    build/tests/test_shapes_asan 2>&1 | tee "$OUT/shapes-asan.log"
  check_summary "$OUT/shapes-asan.log"
}

run_valgrind() {
  echo "== C tests (valgrind memcheck)"
  make -s -C csrc -j2 lib test
  SKINLAB_UNDER_VALGRIND=1 valgrind -q --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite,indirect \
    build/tests/test_skinlab 2>&1 | tee "$OUT/valgrind.log"
  check_summary "$OUT/valgrind.log"
  valgrind -q --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite,indirect \
    build/tests/test_methods 2>&1 | tee "$OUT/methods-valgrind.log"
  check_summary "$OUT/methods-valgrind.log"
  valgrind -q --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite,indirect \
    build/tests/test_batch 2>&1 | tee "$OUT/batch-valgrind.log"
  check_summary "$OUT/batch-valgrind.log"
  valgrind -q --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite,indirect \
    build/tests/test_stack 2>&1 | tee "$OUT/stack-valgrind.log"
  check_summary "$OUT/stack-valgrind.log"
  valgrind -q --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite,indirect \
    build/tests/test_shapes 2>&1 | tee "$OUT/shapes-valgrind.log"
  check_summary "$OUT/shapes-valgrind.log"
}

# One test program of another platform at its default SIMD level and with SKINLAB_SIMD=scalar: "$1" names the
# platform, the rest is the command line, ending with the program.
run_levels() {
  local name=$1; shift
  local prog="${*: -1}" level log
  prog=${prog##*/}
  for level in default scalar; do
    log="$OUT/cross-$name-$prog-$level.log"
    if [ "$level" = default ]; then "$@" > "$log" 2>&1 || { cat "$log"; return 1; }
    else SKINLAB_SIMD=$level "$@" > "$log" 2>&1 || { cat "$log"; return 1; }; fi
    check_summary "$log" || return 1  # (errexit is off in a function called before ||)
    echo "   $name $prog ($level): $(tail -n 1 "$log" | tr -d '\r')"
  done
}

run_cross() {
  echo "== C tests of the shipped libraries (build/dist): linux-x64, linux-arm64 under qemu, windows-x64 under wine"
  make -s -C csrc -j2 lib test dist-linux-x64 dist-test-linux-arm64 dist-test-windows-x64
  local prog
  # The host's test programs against the glibc-2.28 build (LD_LIBRARY_PATH comes before their RUNPATH).
  for prog in test_skinlab test_methods test_batch test_shapes; do
    run_levels linux-x64 env LD_LIBRARY_PATH=build/dist/linux-x64 "build/tests/$prog" || return 1
  done
  # qemu-user runs the arm64 programs with Debian's arm64 libc as their root.
  for prog in test_skinlab test_methods test_batch test_shapes; do
    run_levels linux-arm64 qemu-aarch64 -L /usr/aarch64-linux-gnu "build/dist/linux-arm64/tests/$prog" || return 1
  done
  # wine: a prefix of our own in build/ (made on first use, about 30 s); skinlab.dll sits beside the programs.
  export WINEPREFIX="$PWD/build/wine" WINEDEBUG=-all WINEDLLOVERRIDES="mscoree,mshtml="
  [ -f "$WINEPREFIX/system.reg" ] || wineboot -i > "$OUT/wineboot.log" 2>&1 || { cat "$OUT/wineboot.log"; return 1; }
  for prog in test_skinlab test_methods test_batch test_shapes; do
    run_levels windows-x64 wine "build/dist/windows-x64/tests/$prog.exe" || return 1
  done
  # The linux-x64 library on Debian 11 (glibc 2.31, older than the 2.34 a plain build on Debian 12 needs), with the
  # programs built against glibc 2.28 as well: a bare Debian 11 root that ./build.sh setup makes; the programs run
  # there from a folder of their own in its /tmp.
  local old="${SKINLAB_CACHE:-/var/cache/skinlab}/bullseye"
  if [ -e "$old/etc/debian_version" ] && [ "$(id -u)" = 0 ]; then
    make -s -C csrc dist-test-linux-x64-glibc
    local dir
    dir=$(mktemp -d "$old/tmp/skinlab-tests.XXXXXX")
    cp build/dist/linux-x64/libskinlab.so build/dist/linux-x64/tests-glibc-2.28/* "$dir/"
    # /proc in the root (glibc reads the CPU count there), in a mount namespace of its own that goes with the run
    for prog in test_skinlab test_methods; do
      run_levels "debian-$(cat "$old/etc/debian_version")" unshare --mount --propagation private sh -c \
        'mount -t proc proc "$1/proc" && exec chroot "$1" /usr/bin/env LD_LIBRARY_PATH="$2" "$2/$3"' _ \
        "$old" "/tmp/${dir##*/}" "$prog" || { rm -rf "$dir"; return 1; }
    done
    rm -rf "$dir"
  else
    local why="no Debian 11 root at $old (./build.sh setup test makes it, as root)"
    [ "$(id -u)" = 0 ] || why="chroot needs root"
    if [ "${CI:-}" = true ]; then echo "FAILED: the glibc 2.31 run: $why" >&2; return 1; fi
    echo "   SKIPPED: linux-x64 on Debian 11: $why"
  fi
}

run_fuzz() {
  local secs=${1:-${SKINLAB_FUZZ_SECONDS:-20}}
  echo "== libFuzzer (${secs} s)"
  make -s -C csrc -j2 fuzz
  mkdir -p "$OUT/fuzz-corpus"
  # Seeds: a few byte patterns so the first runs already reach bind and deform.
  printf '\x20\x03\x06\x00\x03\x01\x02\x03\x04\x05\x06\x07\x08' > "$OUT/fuzz-corpus/seed-small"
  printf '\x40\x05\x0e\x00%0300d' 0 | tr 0 '\021' > "$OUT/fuzz-corpus/seed-dqs"
  ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
    build/tests/fuzz_skinlab -max_total_time="$secs" -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$OUT/" "$OUT/fuzz-corpus" 2>&1 | tail -n 25
  return "${PIPESTATUS[0]}"
}

case "${1:-all}" in
  plain) run_plain ;;
  asan) run_asan ;;
  valgrind) run_valgrind ;;
  fuzz) run_fuzz "${2:-}" ;;
  cross) run_cross ;;
  all) run_plain; run_asan; run_valgrind; run_fuzz "${2:-}"; run_cross ;;
  *) echo "usage: tests/c/run.sh [all|plain|asan|valgrind|cross|fuzz [SECONDS]]" >&2; exit 2 ;;
esac
echo "tests/c/run.sh ${1:-all}: OK"
