#!/bin/bash
# bare-check.sh - the README's two commands on a bare Debian 12, as root, from a clean clone of main.
#
#   tools/bare-check.sh [--repo DIR] [--root DIR] [--keep] [--only demo|test]
#
# Makes a fresh `debootstrap --variant=minbase bookworm` root (default /var/tmp/skinlab-bare, replaced each run),
# clones DIR's main (default: this repository) into it, and runs in it, as root with a clean environment and CI
# unset: `./build.sh demo`, then `./build.sh test`. Each must install what it needs by itself: the root starts with
# no compiler, no python3, no Blender, no chroots, no Zig. Then it reports, for each command, the exit code, the
# time, what it installed, and the test counts; a skipped test counts as a failure here (each names a missing
# tool). Exits non-zero if either command failed. Needs root, debootstrap and git on this machine; takes a long
# time (tens of minutes: the packages, two Blender chroots, every test) and about 8 GB under --root.
#
# The root gets this machine's /etc/resolv.conf, its apt setting that accepts the mirror's snapshot dates
# (Acquire::Check-Valid-Until false) and its local certificate authorities (/usr/local/share/ca-certificates),
# the facts of this network a fresh machine here also has. Mounts (/proc,
# /sys, /dev) live in a private mount namespace, so they go away with it.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$HERE/.." && pwd)"
ROOT=/var/tmp/skinlab-bare
KEEP=0
ONLY="demo test"
while [ $# -gt 0 ]; do
  case "$1" in
    --repo) REPO="$(cd "$2" && pwd)"; shift 2 ;;
    --root) ROOT="$2"; shift 2 ;;
    --keep) KEEP=1; shift ;;
    --only) ONLY="$2"; shift 2 ;;
    *) echo "usage: tools/bare-check.sh [--repo DIR] [--root DIR] [--keep] [--only demo|test]" >&2; exit 2 ;;
  esac
done
[ "$(id -u)" = 0 ] || { echo "bare-check: run as root (debootstrap, chroot)" >&2; exit 2; }
command -v debootstrap >/dev/null && command -v git >/dev/null || {
  echo "bare-check: needs debootstrap and git: apt-get install debootstrap git" >&2; exit 2; }
MIRROR="${MIRROR:-http://deb.debian.org/debian}"
LOGS="$ROOT.logs"

# Never delete a root something is still mounted in (a Blender chroot's /proc, say).
if [ -d "$ROOT" ]; then
  if findmnt -rn -o TARGET | grep -q "^$ROOT/"; then
    echo "bare-check: something is still mounted under $ROOT (findmnt | grep $ROOT); not deleting it" >&2; exit 1
  fi
  rm -rf "$ROOT"
fi
rm -rf "$LOGS"
mkdir -p "$LOGS"
T0=$(date +%s)
echo "bare-check: debootstrap --variant=minbase bookworm $ROOT"
debootstrap --variant=minbase bookworm "$ROOT" "$MIRROR" > "$LOGS/debootstrap.log" 2>&1 || {
  tail -n 20 "$LOGS/debootstrap.log"; exit 1; }
echo 'Acquire::Check-Valid-Until "false";' > "$ROOT/etc/apt/apt.conf.d/99snapshot-mirror"
cp -L /etc/resolv.conf "$ROOT/etc/resolv.conf"
# This network's TLS proxy signs with certificate authorities this machine trusts (npm reaches the registry through
# it): the root trusts them too once its ca-certificates package is installed, as a fresh machine here does.
if ls /usr/local/share/ca-certificates/*.crt >/dev/null 2>&1; then
  mkdir -p "$ROOT/usr/local/share/ca-certificates"
  cp /usr/local/share/ca-certificates/*.crt "$ROOT/usr/local/share/ca-certificates/"
fi
for t in python3 cc blender valgrind clang npm; do  # it must really be bare
  if chroot "$ROOT" /usr/bin/env PATH=/usr/sbin:/usr/bin:/sbin:/bin sh -c "command -v $t" >/dev/null; then
    echo "bare-check: the minbase root already has $t" >&2; exit 1; fi
done
git clone -q --branch main "$REPO" "$ROOT/root/skinlab"
echo "bare-check: cloned $(git -C "$ROOT/root/skinlab" log -1 --format='%h %s' | cut -c1-100)"

# run_inside NAME: ./build.sh NAME in the root, its output in $LOGS/NAME.log.
run_inside() {
  local name=$1 t rc=0
  t=$(date +%s)
  echo "bare-check: ./build.sh $name ($(date -u +%H:%M:%S) UTC; log $LOGS/$name.log)"
  unshare --mount --propagation private /bin/bash -c '
    set -e
    R=$1; shift
    mount --bind "$R" "$R"                       # a mount point at /, which unshare inside needs
    mount -t proc proc "$R/proc"
    mount -t sysfs sysfs "$R/sys"
    mount --rbind /dev "$R/dev"
    mount -t tmpfs tmpfs "$R/tmp"
    exec chroot "$R" /usr/bin/env -i HOME=/root TERM=dumb LANG=C.UTF-8 \
      PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
      /bin/bash -c "cd /root/skinlab && ./build.sh $1"' _ "$ROOT" "$name" > "$LOGS/$name.log" 2>&1 || rc=$?
  echo "$rc $(( $(date +%s) - t ))" > "$LOGS/$name.result"
  echo "bare-check: ./build.sh $name exited $rc after $(( $(date +%s) - t )) s"
}

for c in $ONLY; do run_inside "$c"; done

echo
echo "=== bare-check report ($(date -u '+%Y-%m-%d %H:%M UTC'), $(( $(date +%s) - T0 )) s in all)"
status=0
for c in $ONLY; do
  read -r rc secs < "$LOGS/$c.result"
  log="$LOGS/$c.log"
  echo "./build.sh $c: exit $rc, $secs s"
  { grep -E '^build.sh: (installing|fetching|set-up)' "$log" || true; } | sed 's/^/  /' | cut -c1-200
  case "$c" in
    demo)
      { grep -E '^demo: done' "$log" || true; } | sed 's/^/  /'
      n=$(find "$ROOT/root/skinlab/out" -name contact_sheet.png 2>/dev/null | wc -l)
      echo "  contact sheets in out/: $n"
      [ "$rc" = 0 ] && [ "$n" -gt 0 ] || status=1
      ;;
    test)
      # the closing line of each stage, and any skip (under a bare root nothing may be missing)
      { grep -E '^(tests/c/run.sh all: OK|[0-9]+ passed, [0-9]+ failed|run.sh: .* skipped|build.sh test: .*)' "$log" ||
        true; } | sed 's/^/  /'
      skips=$(grep -Ec '(\<[1-9][0-9]* skipped|skipped=[1-9]|\.\.\. skipped|SKIPPED)' "$log" || true)
      echo "  lines reporting skipped tests: $skips"
      [ "$rc" = 0 ] && [ "$skips" = 0 ] || status=1
      ;;
  esac
  [ "$rc" = 0 ] || { echo "  last lines:"; tail -n 15 "$log" | sed 's/^/    /'; }
done
echo "logs: $LOGS/"
if [ "$KEEP" = 0 ]; then
  if findmnt -rn -o TARGET | grep -q "^$ROOT/"; then echo "bare-check: mounts left under $ROOT: kept"; else rm -rf "$ROOT"; fi
fi
echo "bare-check: $([ $status = 0 ] && echo PASSED || echo FAILED)"
exit $status
