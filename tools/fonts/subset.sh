#!/usr/bin/env bash
# Remakes data/fonts/ubuntu-light-fallgen.ttf, the page's one typeface: Ubuntu Light from the
# epaint_default_fonts crate Cargo.lock pins, cut to the characters the page shows by fontTools
# (pinned, from PyPI, in a venv of its own). The result is committed; this says how it was made.
# Usage: tools/fonts/subset.sh   (needs python3 and the crate in cargo's registry: cargo fetch)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
work=${FALLGEN_FONTS_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/fallgen/fonts}
version=$(grep -A1 '^name = "epaint_default_fonts"' "$repo/Cargo.lock" | sed -n 's/^version = "\(.*\)"/\1/p')
source=$(ls "${CARGO_HOME:-$HOME/.cargo}"/registry/src/*/"epaint_default_fonts-$version/fonts/Ubuntu-Light.ttf" | head -1)
echo "80307b8da7649aa4ee4d484b232140e3ce1ec0ca093073d3c53c8f5a5ced7a70  $source" | sha256sum -c -
if [ ! -x "$work/venv/bin/python" ]; then
  python3 -m venv "$work/venv"
  "$work/venv/bin/pip" install -q 'fonttools==4.68.0'
fi
"$work/venv/bin/python" "$here/subset.py" "$source" "$repo/data/fonts/ubuntu-light-fallgen.ttf"
install -m 644 "$(dirname "$source")/UFL.txt" "$repo/data/fonts/LICENSE-UFL-1.0.txt"
ls -l "$repo/data/fonts/"
