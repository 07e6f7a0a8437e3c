#!/bin/bash
# demo.sh - render Skinlab's default LBS-vs-DQS comparison into out/ (./build.sh demo runs it after building).
#
#   tools/demo.sh                 # everything below, into out/ (SKINLAB_DEMO_OUT=DIR to change)
#   BLENDER=/path/blender tools/demo.sh
#
# On a fresh Debian 12 it first installs what it needs when missing (root only): Blender, numpy for Blender 3.4's
# glTF importer, and Mesa's EGL/GL for headless rendering. Renders (Workbench, small, about a minute on 2 cores):
#   arm-twist-sweep/, arm-bend-sweep/   the procedural arm twisting 0..180 and bending 0..120: LBS | DQS | heat map
#   arm-twist-turntable/                the twisted arm, camera orbiting 360: LBS | DQS | Blender's own DQS
#   arm-closeup-*/                      the elbow close up at 120 degrees of bend and 180 of twist
#   cesiumman-turntable/, cesiumman-elbow-*/   CesiumMan (data/gltf, CC-BY 4.0) mid-stride, and its elbow
#   pinocchio-elbow-twist180/           CesiumMan as rigged by Pinocchio (data/pinocchio), through Skinlab's importer
# Each folder holds frames/, tiles/, contact_sheet.png and a video (.mp4) where it has more than one frame.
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
  echo "demo: build/skinlab is missing (./build.sh): the LBS/DQS columns fall back to Blender's Armature modifier"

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
  grep -E '^(frame [0-9]+/|note:|turntable done)' "$LOG" | tail -n 1 | sed 's/^/  /'
}

CESIUM="$REPO/data/gltf/CesiumMan.glb"
render arm-twist-sweep       --input arm --sweep twist --twist 180 --orbit-frames 24 --methods lbs,dqs,heat --resolution 240x160
render arm-bend-sweep        --input arm --sweep bend --bend 120 --orbit-frames 24 --methods lbs,dqs,heat --resolution 240x160
render arm-twist-turntable   --input arm --twist 180 --orbit-frames 24 --methods lbs,dqs,armature --resolution 240x160
render arm-closeup-bend120   --input arm --bend 120 --closeup auto --methods lbs,dqs,heat --resolution 320x240
render arm-closeup-twist180  --input arm --twist 180 --closeup auto --methods lbs,dqs,heat --resolution 320x240
render cesiumman-turntable   --input "$CESIUM" --frame 17 --orbit-frames 24 --methods lbs,dqs,heat --resolution 160x240
render cesiumman-elbow-bend120  --input "$CESIUM" --bend 120 --closeup auto --methods lbs,dqs,heat --resolution 240x240
render cesiumman-elbow-twist180 --input "$CESIUM" --twist 180 --closeup auto --azimuth 0 --methods lbs,dqs,heat --resolution 240x240
# The same character rigged automatically by Pinocchio (data/pinocchio), read by Skinlab's importer.
PINO="$REPO/data/pinocchio/cesiumman/cesiumman_pinocchio_frame.obj"
if [ -f "$REPO/build/skinlab/io_pinocchio.py" ]; then
  render pinocchio-elbow-twist180 --input "$PINO" --twist 180 --closeup auto --methods lbs,dqs,heat --resolution 240x240
fi

# The character is other people's work: its license travels with the renders.
for f in "$OUT"/*/ATTRIBUTION.md; do cat "$f"; echo; done | awk 'BEGIN { RS = ""; ORS = "\n\n" } !seen[$0]++' >"$OUT/ATTRIBUTION.md"
{
  echo "Skinlab demo: LBS against DQS. Made by tools/demo.sh on $(date -u '+%Y-%m-%d %H:%M UTC')" \
    "with $("$BLENDER" --version 2>/dev/null | head -n 1)."
  echo "Columns: left LBS, then DQS, then a heat map (the DQS result coloured by its distance to LBS: blue 0, red the largest)"
  echo "or Blender's own Preserve Volume (arm-twist-turntable). The character's license: ATTRIBUTION.md."
  echo
  for d in "$OUT"/*/; do
    n=$(basename "$d")
    echo "$n: $(sed -n 's/^columns //p' "$d/info.txt"); pose $(sed -n 's/^pose //p' "$d/info.txt")"
  done
} >"$OUT/README.txt"

echo
echo "demo: done in $(( $(date +%s) - T0 )) s; the comparison is in $OUT:"
for d in "$OUT"/*/; do
  for f in "$d"contact_sheet.png "$d"*.mp4; do [ -f "$f" ] && echo "  $f"; done
  [ -f "$d/frames/frame_0001.png" ] && [ ! -f "$d/frames/frame_0002.png" ] && echo "  $d"frames/frame_0001.png
done
echo "  $OUT/README.txt (what each folder shows), $OUT/ATTRIBUTION.md (CesiumMan's license), $LOG"
