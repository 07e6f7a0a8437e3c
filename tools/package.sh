#!/bin/bash
# package.sh - stage the add-on and zip it.
#
#   tools/package.sh        build/skinlab/: the add-on's .py files, blender_manifest.toml, and this machine's
#                           library (build/lib/) in core/lib/PLATFORM/ (what the tests and the demo run)
#   tools/package.sh dist   from the libraries in build/dist/PLATFORM/ (make -C csrc dist), in build/dist/:
#     skinlab-VERSION-PLATFORM.zip  one a platform (linux_x64, macos_arm64, ...), named as Blender's
#                                   `extension build --split-platforms` names them, each with its own library and
#                                   `platforms` in its manifest: for Blender 4.2+ (Get Extensions > Install from Disk)
#     skinlab-VERSION.zip           all six libraries: Blender 3.4-4.1 (Add-ons > Install) on any of those
#                                   platforms, and an extension for all of them on 4.2+
#
# Each zip has skinlab/ at its top. PLATFORM is Blender's name ("linux-x64"); core/native.py picks the library.
# VERSION comes from blender_manifest.toml; bl_info in addon/__init__.py must agree (checked here).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

PLATFORMS="windows-x64 windows-arm64 macos-arm64 macos-x64 linux-x64 linux-arm64"
lib_file() { case "$1" in windows-*) echo skinlab.dll ;; macos-*) echo libskinlab.dylib ;; *) echo libskinlab.so ;; esac; }

VERSION=$(sed -n 's/^version *= *"\([0-9][0-9.]*\)".*/\1/p' blender_manifest.toml | head -n 1)
[ -n "$VERSION" ] || { echo "package.sh: no version in blender_manifest.toml" >&2; exit 1; }
BL_INFO=$(sed -n 's/^ *"version": *(\([0-9]*\), *\([0-9]*\), *\([0-9]*\)).*/\1.\2.\3/p' addon/__init__.py | head -n 1)
[ "$BL_INFO" = "$VERSION" ] || {
  echo "package.sh: bl_info version $BL_INFO differs from the manifest's $VERSION" >&2; exit 1; }
grep -q '^platforms = \[' blender_manifest.toml || { echo "package.sh: no platforms line in the manifest" >&2; exit 1; }

# stage DIR PLATFORM:LIBRARY...: the add-on in DIR, each library in core/lib/PLATFORM/, and the manifest's
# platforms listing exactly those.
stage() {
  local dir=$1; shift
  rm -rf "$dir"
  mkdir -p "$dir"
  (cd addon && find . -name '*.py' -not -path '*/__pycache__/*') | while read -r f; do
    mkdir -p "$dir/$(dirname "$f")"; cp "addon/$f" "$dir/$f"
  done
  local list="" p lib
  for pl in "$@"; do
    p=${pl%%:*}; lib=${pl#*:}
    [ -f "$lib" ] || { echo "package.sh: $lib is missing (make -C csrc $( [ "$lib" = build/lib/libskinlab.so ] && echo lib || echo "dist-$p"))" >&2; exit 1; }
    mkdir -p "$dir/core/lib/$p"
    cp "$lib" "$dir/core/lib/$p/$(lib_file "$p")"
    list="$list${list:+, }\"$p\""
  done
  sed "s/^platforms = \[.*/platforms = [$list]/" blender_manifest.toml > "$dir/blender_manifest.toml"
}

# zip_stage DIR ZIP: DIR's contents under DIR's name, sorted, with fixed times (a reproducible zip).
zip_stage() {
  rm -f "$2"
  python3 - "$1" "$2" <<'PY'
import os, sys, zipfile
stage, out = sys.argv[1], sys.argv[2]
top = os.path.basename(stage)
names = sorted(os.path.relpath(os.path.join(d, f), stage).replace(os.sep, "/")
               for d, _, files in os.walk(stage) for f in files)
with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
    for name in names:
        info = zipfile.ZipInfo(top + "/" + name, date_time=(2020, 1, 1, 0, 0, 0))
        info.compress_type = zipfile.ZIP_DEFLATED
        info.external_attr = (0o755 if name.endswith((".so", ".dylib", ".dll")) else 0o644) << 16
        with open(os.path.join(stage, name), "rb") as f:
            z.writestr(info, f.read())
PY
}

case "${1:-stage}" in
  stage)
    # This machine's platform, as the add-on's loader names it.
    HOST=$(python3 -c 'import runpy, sys; print(runpy.run_path(sys.argv[1])["platform_tag"]())' addon/core/native.py)
    [ "$HOST" != None ] || { echo "package.sh: Skinlab has no build for this machine's platform" >&2; exit 1; }
    stage build/skinlab "$HOST:${SKINLAB_LIB:-build/lib/libskinlab.so}"  # SKINLAB_LIB: stage another build
    echo "package.sh: build/skinlab/ ($HOST)"
    ;;
  dist)
    all=()
    for p in $PLATFORMS; do
      all+=("$p:build/dist/$p/$(lib_file "$p")")
      stage "build/dist/stage/$p/skinlab" "$p:build/dist/$p/$(lib_file "$p")"
      zip_stage "build/dist/stage/$p/skinlab" "build/dist/skinlab-$VERSION-${p/-/_}.zip"
    done
    stage build/dist/stage/all/skinlab "${all[@]}"
    zip_stage build/dist/stage/all/skinlab "build/dist/skinlab-$VERSION.zip"
    echo "package.sh: build/dist/skinlab-$VERSION.zip (all platforms) and one zip a platform:"
    ls build/dist/skinlab-"$VERSION"-*.zip | sed 's/^/  /'
    ;;
  *) echo "usage: tools/package.sh [stage|dist]" >&2; exit 2 ;;
esac
