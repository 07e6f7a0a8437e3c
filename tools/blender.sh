#!/bin/bash
# blender.sh - find and run every Blender the project tests on.
#
#   tools/blender.sh list              # one line a Blender found: NAME VERSION (host 3.4.1, trixie 4.3.2, sid 5.2.2)
#   tools/blender.sh missing           # the expected Blenders that are not there, one a line
#   tools/blender.sh setup             # make the chroots (root; CI), reusing a cached one
#   tools/blender.sh run NAME ARGS...  # run that Blender; the repository is visible at the same path inside a chroot
#
# The chroots live outside the repository in $SKINLAB_CHROOTS (default /var/cache/skinlab), so a reused machine
# skips their set-up. Variables named SKINLAB_* and BLENDER_USER_* are passed into a chroot.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$HERE/.." && pwd)"
CHROOTS="${SKINLAB_CHROOTS:-/var/cache/skinlab}"
# name:suite pairs; the host's own Debian 12 Blender is "host".
SUITES="trixie sid"

has() {
  case "$1" in
    host) command -v blender >/dev/null 2>&1 ;;
    *) [ -x "$CHROOTS/$1/usr/bin/blender" ] ;;
  esac
}

version_of() {
  # Blender prints "Blender X.Y.Z" (maybe "LTS") on its first line.
  run_one "$1" --version 2>/dev/null | sed -n 's/^Blender \([0-9][0-9.]*\).*/\1/p' | head -n 1
}

run_one() {
  local name="$1"; shift
  if [ "$name" = host ]; then
    blender "$@"
  else
    # Bind the repository (and its build folder) at the same absolute path, so paths mean the same inside.
    local cwd="$PWD"; case "$cwd" in "$REPO"|"$REPO"/*) ;; *) cwd="$REPO" ;; esac
    mkdir -p "$CHROOTS/$name$REPO"
    # A private mount namespace: the chroot tool unmounts what it mounted when it ends, and a neighbour's run in the
    # same chroot must not lose /proc or the repository under it. DISPLAY goes in (an X server such as Xvfb: the
    # chroot shares the network namespace, so X's abstract socket reaches it), for benchmarks that need a window.
    unshare --mount --propagation private \
      "$HERE/blender-chroot.sh" run -b "$REPO:$REPO" "$CHROOTS/$name" /usr/bin/env -C "$cwd" \
      ${DISPLAY:+DISPLAY="$DISPLAY"} blender "$@"
  fi
}

case "${1:-}" in
  list)
    for n in host $SUITES; do
      if has "$n"; then echo "$n $(version_of "$n")"; fi
    done ;;
  missing)
    for n in host $SUITES; do has "$n" || echo "$n"; done ;;
  setup)
    for s in $SUITES; do "$HERE/blender-chroot.sh" setup "$s" "$CHROOTS/$s"; done ;;
  run)
    shift; [ $# -ge 1 ] || { echo "usage: $0 run NAME ARGS..." >&2; exit 2; }
    has "$1" || { echo "blender.sh: no Blender named $1 (see: $0 list)" >&2; exit 2; }
    run_one "$@" ;;
  *) echo "usage: $0 list | missing | setup | run NAME ARGS..." >&2; exit 2 ;;
esac
