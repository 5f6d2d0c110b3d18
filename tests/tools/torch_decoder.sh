#!/usr/bin/env bash
# The PyTorch port of the decoders (benches/torch_decoder.py) against Burn: for each shipped
# variant, the frames it generates from the exported tensors must equal fallgen's within 1e-4;
# and an export with one tensor changed must be refused, so the check can fail.
set -euo pipefail
fallgen=$1
python=$2
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for variant in concat concat-critic concat-critic-alone add baseline; do
  "$fallgen" export-decoder --weights "weights/$variant" --out "$out/$variant.npz" >/dev/null
  "$python" benches/torch_decoder.py "$out/$variant.npz" --check-only
done
"$python" - "$out/concat.npz" "$out/broken.npz" <<'PY'
import sys, numpy as np
z = dict(np.load(sys.argv[1]))
# The second layer's feed-forward, scaled by 5%: a port that loads it must see the difference.
k = "param/phases.1.decoder.layers.1.pwff.linear_outer.weight"
z[k] = z[k] * 1.05
np.savez(sys.argv[2], **z)
PY
if "$python" benches/torch_decoder.py "$out/broken.npz" --check-only; then
  echo "the port accepted an export whose tensors are not the model's" >&2
  exit 1
fi
echo "the PyTorch port refuses a changed tensor, as it should"
