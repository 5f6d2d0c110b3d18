#!/usr/bin/env bash
# Exports dataset trials as BVH with the fallgen CLI and opens them with PyPI's bvhio: the joint
# positions it computes must match fallgen's own within a millimetre.
set -euo pipefail
fallgen=$1
python=$2
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for trial in trial_003 trial_077 trial_150; do
  body=$(grep "^$trial," data/dataset/manifest.csv | cut -d, -f3)
  "$fallgen" convert "data/dataset/$trial.npz" "$out/$trial.bvh" --body "$body" >/dev/null
  frames=$(grep "^$trial," data/dataset/manifest.csv | cut -d, -f5)
  {
    echo "{"
    sep=""
    for f in 0 $((frames / 3)) $((2 * frames / 3)) $((frames - 1)); do
      printf '%s"%s": %s\n' "$sep" "$f" "$("$fallgen" positions "data/dataset/$trial.npz" --frame "$f" --body "$body")"
      sep=","
    done
    echo "}"
  } > "$out/$trial.json"
  "$python" tests/tools/bvh_interop.py "$out/$trial.bvh" "$out/$trial.json"
done
