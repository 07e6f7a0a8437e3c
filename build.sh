#!/bin/bash
# build.sh - Skinlab's one entry point.
#   ./build.sh          build the C library (warnings are errors) and the add-on folder + zip in build/
#   ./build.sh test     build, then run every test: C (plain, sanitizers, valgrind, fuzz), Python binding, Blender
#   ./build.sh bench    build, then run the kernel and Blender benchmarks (results in build/bench/)
#   ./build.sh demo     build, then render the default LBS-vs-DQS comparison into out/
#   ./build.sh soak     build, then the long soak run: 50,000 random steps on Blender 5.2 from fresh seeds, each
#                       checked against Blender's own Armature modifier (tests/soak/README.md; ARGS go to its driver)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")"
JOBS="$(nproc 2>/dev/null || echo 2)"

ensure_toolchain() {
  # The main job must work on a fresh Debian 12: fetch the C toolchain when it is missing (as root).
  command -v cc >/dev/null 2>&1 && command -v make >/dev/null 2>&1 && return 0
  if [ "$(id -u)" = 0 ]; then
    DEBIAN_FRONTEND=noninteractive apt-get update -q
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends build-essential
  else
    echo "build.sh: no C compiler or make; run as root, or: sudo apt-get install build-essential" >&2; exit 1
  fi
}

build() {
  make -s -C csrc -j"$JOBS" lib            # -> build/lib/libskinlab.so
  tools/package.sh                         # -> build/skinlab/ and build/skinlab-VERSION.zip
}

run_tests() {
  build
  # Every stage runs even when an earlier one failed, so one run shows every failure; the exit code says if any did.
  local failed=()
  tests/c/run.sh || failed+=("C")                   # unit tests; ASan+UBSan; valgrind; bounded libFuzzer run
  python3 tests/python/run.py || failed+=("Python") # the ctypes binding from a plain python3
  tests/blender/run.sh || failed+=("Blender")       # headless tests on every Blender found (all required in CI)
  if [ ${#failed[@]} -gt 0 ]; then echo "build.sh test: failed stages: ${failed[*]}" >&2; return 1; fi
  echo "build.sh test: every stage passed"
}

case "${1:-build}" in
  build) build ;;
  test) run_tests ;;
  bench) build; bench/run.sh ;;
  demo) ensure_toolchain; build; tools/demo.sh ;;
  soak) build; shift; python3 tests/soak/driver.py --blender sid --steps 50000 --fresh "$@" ;;
  *) echo "usage: ./build.sh [build|test|bench|demo|soak]" >&2; exit 2 ;;
esac
