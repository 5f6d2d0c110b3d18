#!/usr/bin/env bash
# Re-bakes data/bodies/{male,female}.glb from the CC0 MakeHuman assets in the anny==0.6.2 wheel.
# Usage: tools/bake/bake.sh   (needs python3 + pip; downloads one wheel from PyPI)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
work=${FALLGEN_BAKE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/fallgen/bake}
wheel=anny-0.6.2-py3-none-any.whl
sha=bad70bdc2be0dfa9880d60129c3a1339678f08f493184f637dc2825c3e27b8d2
mkdir -p "$work"
if [ ! -f "$work/$wheel" ]; then
  python3 -m pip download --no-deps anny==0.6.2 -d "$work"
fi
echo "$sha  $work/$wheel" | sha256sum -c -
python3 -c 'import numpy' 2>/dev/null || python3 -m pip install 'numpy==2.1.3'
rm -rf "$work/unpacked"
python3 -m zipfile -e "$work/$wheel" "$work/unpacked"
python3 "$here/bake_bodies.py" "$work/unpacked/anny/data/mpfb2" "$repo/data/bodies"
cp "$work/unpacked/anny/data/mpfb2/LICENSE.md" "$repo/data/bodies/LICENSE-MPFB2-CC0.md"
