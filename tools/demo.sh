#!/bin/bash
# demo.sh - render Skinlab's default LBS-vs-DQS comparison into out/ (./build.sh demo runs it after building).
#
#   tools/demo.sh                 # everything below, into out/ (SKINLAB_DEMO_OUT=DIR to change)
#   BLENDER=/path/blender tools/demo.sh
#
# On a fresh Debian 12 it first installs what it needs when missing (root only): Blender, numpy for Blender 3.4's
# glTF importer, and Mesa's EGL/GL for headless rendering. Renders with Workbench at review size
# (SKINLAB_DEMO_PREVIEW=1: small and fast), by tools/turntable.py and the add-on's comparison renderer:
#   cesiumman-turntable/   CesiumMan (data/gltf, CC-BY 4.0) mid-stride, a 5 s orbit at 24 fps: Skinlab LBS | DQS |
#                          Blender's Preserve Volume | heat
#   cesiumman-clip/        its walk clip side by side
#   arm-twist-sweep/, arm-bend-sweep/   the procedural arm twisting 0..180 and bending 0..120 (LBS | DQS | CoR | heat)
#   arm-closeup-*/, cesiumman-elbow-*/, pinocchio-elbow-twist180/   joint close-ups (into the bend, along the
#                          twist) with where the joint is and its cross-section; the last is CesiumMan as rigged by
#                          Pinocchio (data/pinocchio), through Skinlab's importer
# Each folder holds frames/, contact_sheet.png, info.json and a video (.mp4) where it has more than one frame.
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
OUT="${SKINLAB_DEMO_OUT:-$REPO/out}"
BLENDER="${BLENDER:-blender}"

missing_packages() {
  local pkgs=()
  command -v "$BLENDER" >/dev/null 2>&1 || pkgs+=(blender)
  # Debian's Blender 3.4 runs the system python3: its glTF importer needs python3-numpy.
  for p in python3-numpy libegl1 libegl-mesa0 libopengl0 libgl1 libgl1-mesa-dri; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || pkgs+=("$p")
  done
  echo "${pkgs[@]:-}"
}

if command -v dpkg-query >/dev/null 2>&1; then
  need="$(missing_packages)"
  if [ -n "$need" ]; then
    if [ "$(id -u)" = 0 ]; then
      echo "demo: installing $need"
      DEBIAN_FRONTEND=noninteractive apt-get update -q
      # shellcheck disable=SC2086 # a word list
      DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $need
    else
      echo "demo: missing packages: $need; run as root, or: sudo apt-get install $need" >&2
      command -v "$BLENDER" >/dev/null 2>&1 || exit 1
    fi
  fi
fi
command -v "$BLENDER" >/dev/null 2>&1 || { echo "demo: no Blender ($BLENDER) found" >&2; exit 1; }
[ -f "$REPO/build/skinlab/__init__.py" ] ||
  { echo "demo: build/skinlab is missing: run ./build.sh demo (it builds first)" >&2; exit 1; }

mkdir -p "$OUT"
LOG="$OUT/demo.log"
: >"$LOG"
T0=$(date +%s)

render() {
  # render NAME TURNTABLE-ARGS...: one tools/turntable.py run into $OUT/NAME; its progress lines go to the terminal.
  local name="$1"; shift
  echo "demo: $name"
  rm -rf "${OUT:?}/$name"
  if ! "$BLENDER" --background --factory-startup --python-exit-code 1 --python "$REPO/tools/turntable.py" -- \
      --out "$OUT/$name" "$@" >>"$LOG" 2>&1; then
    tail -n 20 "$LOG" >&2
    echo "demo: $name failed (whole log: $LOG)" >&2
    exit 1
  fi
  grep -E '^(comparison: frame [0-9]+/|note:|turntable done)' "$LOG" | tail -n 1 | sed 's/^/  /'
}

CESIUM="$REPO/data/gltf/CesiumMan.glb"
# Review size by default (frames at least 1280 pixels wide, sheets that fit 1920x1080); SKINLAB_DEMO_PREVIEW=1 renders
# the same jobs small and fast.
PREVIEW=()
[ "${SKINLAB_DEMO_PREVIEW:-0}" = 1 ] && PREVIEW=(--preview)
render cesiumman-turntable   --input "$CESIUM" --frame 17 --methods lbs,dqs,armature,heat "${PREVIEW[@]}"
render cesiumman-clip        --input "$CESIUM" --clip --methods lbs,dqs,heat "${PREVIEW[@]}"
render arm-twist-sweep       --input arm --sweep twist --twist 180 --methods lbs,dqs,cor,heat "${PREVIEW[@]}"
render arm-bend-sweep        --input arm --sweep bend --bend 120 --methods lbs,dqs,cor,heat "${PREVIEW[@]}"
render arm-closeup-bend120   --input arm --bend 120 --closeup auto --methods lbs,dqs,cor,heat "${PREVIEW[@]}"
render arm-closeup-twist180  --input arm --twist 180 --closeup auto --methods lbs,dqs,cor,heat "${PREVIEW[@]}"
render cesiumman-elbow-bend120  --input "$CESIUM" --bend 120 --closeup auto --methods lbs,dqs,cor,heat "${PREVIEW[@]}"
render cesiumman-elbow-twist180 --input "$CESIUM" --twist 180 --closeup auto --methods lbs,dqs,cor,heat "${PREVIEW[@]}"
# The same character rigged automatically by Pinocchio (data/pinocchio), read by Skinlab's importer.
PINO="$REPO/data/pinocchio/cesiumman/cesiumman_pinocchio_frame.obj"
render pinocchio-elbow-twist180 --input "$PINO" --twist 180 --closeup auto --methods lbs,dqs,cor,heat "${PREVIEW[@]}"

# The character is other people's work: its license travels with the renders.
for f in "$OUT"/*/ATTRIBUTION.md; do cat "$f"; echo; done | awk 'BEGIN { RS = ""; ORS = "\n\n" } !seen[$0]++' >"$OUT/ATTRIBUTION.md"
{
  echo "Skinlab demo: skinning methods side by side. Made by tools/demo.sh on $(date -u '+%Y-%m-%d %H:%M UTC')" \
    "with $("$BLENDER" --version 2>/dev/null | head -n 1)."
  echo "Each folder: frames/ (PNG), contact_sheet.png, a video where there is more than one frame, info.json."
  echo "Every tile is labelled in its header band; the heat column is the DQS result coloured by its distance to LBS,"
  echo "at one scale for the whole folder (5% of the character's height, in the legend under the tiles)."
  echo "The character's license: ATTRIBUTION.md."
  echo
  for d in "$OUT"/*/; do
    n=$(basename "$d")
    echo "$n: $(cat "$d/info.txt")"
  done
} >"$OUT/README.txt"

echo
echo "demo: done in $(( $(date +%s) - T0 )) s; the comparison is in $OUT:"
for d in "$OUT"/*/; do
  for f in "$d"contact_sheet.png "$d"*.mp4; do [ -f "$f" ] && echo "  $f"; done
done
echo "  $OUT/README.txt (what each folder shows), $OUT/ATTRIBUTION.md (CesiumMan's license), $LOG"
