#!/bin/bash
# package.sh - stage the add-on and zip it (called by ./build.sh after the library is built).
#
#   build/skinlab/              the add-on's packages (addon/) + blender_manifest.toml + libskinlab.so next to
#                               core/native.py
#   build/skinlab-VERSION.zip   skinlab/ at its top: Install from Disk on 3.4-4.1, an extension on 4.2+
#
# VERSION comes from blender_manifest.toml; bl_info in addon/__init__.py must agree (checked here).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

LIB="${SKINLAB_LIB:-build/lib/libskinlab.so}"  # SKINLAB_LIB: package another build of it
STAGE="build/skinlab"
[ -f "$LIB" ] || { echo "package.sh: $LIB is missing: run make -C csrc lib first" >&2; exit 1; }

VERSION=$(sed -n 's/^version *= *"\([0-9][0-9.]*\)".*/\1/p' blender_manifest.toml | head -n 1)
[ -n "$VERSION" ] || { echo "package.sh: no version in blender_manifest.toml" >&2; exit 1; }
BL_INFO=$(sed -n 's/^ *"version": *(\([0-9]*\), *\([0-9]*\), *\([0-9]*\)).*/\1.\2.\3/p' addon/__init__.py | head -n 1)
[ "$BL_INFO" = "$VERSION" ] || {
  echo "package.sh: bl_info version $BL_INFO differs from the manifest's $VERSION" >&2; exit 1; }

rm -rf "$STAGE"
mkdir -p "$STAGE"
(cd addon && find . -name '*.py' -not -path '*/__pycache__/*') | while read -r f; do
  mkdir -p "$STAGE/$(dirname "$f")"; cp "addon/$f" "$STAGE/$f"
done
cp blender_manifest.toml "$STAGE/"
cp "$LIB" "$STAGE/core/"

ZIP="build/skinlab-$VERSION.zip"
rm -f "$ZIP"
# python3's zipfile: always there, and the entries come out sorted with fixed times (a reproducible zip).
python3 - "$STAGE" "$ZIP" <<'PY'
import os, sys, zipfile
stage, out = sys.argv[1], sys.argv[2]
top = os.path.basename(stage)
names = sorted(os.path.relpath(os.path.join(d, f), stage).replace(os.sep, "/")
               for d, _, files in os.walk(stage) for f in files)
with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
    for name in names:
        path = os.path.join(stage, name)
        info = zipfile.ZipInfo(top + "/" + name, date_time=(2020, 1, 1, 0, 0, 0))
        info.compress_type = zipfile.ZIP_DEFLATED
        info.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
        with open(path, "rb") as f:
            z.writestr(info, f.read())
PY
echo "package.sh: $STAGE/ and $ZIP"
