"""fallgen's phase decoders ported to PyTorch, for the benchmark's side-by-side (issue 5).

Reads what `fallgen export-decoder` writes (every tensor by its path in Burn's model, and one
reference fall), builds the same decoders from torch.nn parts, generates the reference fall
phase by phase as fallgen does, and checks every phase's frames against Burn's before it times
anything: a port that disagrees is not timed. Prints one JSON object.

    python benches/torch_decoder.py EXPORT.npz [--runs N] [--threads 1,2] [--check-only]

What has to match Burn 0.22.1 (src/vae/model.rs and burn-nn), and where the layouts differ:
- TransformerDecoder layers are post-norm (norm after each residual add), GELU (erf), layer
  norm epsilon 1e-5, no dropout at inference. Burn's norm_1/2/3 follow self-attention,
  cross-attention and the feed-forward, as torch's norm1/2/3 do.
- Burn stores a Linear's weight as [in, out]; torch as [out, in]. Burn's attention has separate
  query/key/value Linears; torch packs them into in_proj_weight.
- The positional table is Burn's: sin at even and cos at odd channels, timescale 10000,
  computed in float32; the decoder's queries are that table alone (zeros plus positions).
- A label set's bias is the sum of one embedding per attribute group; the initial pose is
  embedded and added (add) or concatenated with the latent and projected (concat); with
  `residual` the output is a change from the initial pose.
- With `memory_tokens` the memory is [joined, z, each label's embedding, pose] rather than the
  joined vector alone; with `query_condition` the joined vector is added to every query; with
  `full_band` (or, per phase, `full_band_by_phase`) the queries' table is model::full_band_table (frequencies falling geometrically
  from `full_band_max` rad a frame to 2 pi / 200), computed in float32.
- With `stop_gate` each row's change from the initial pose (six numbers a row) is scaled by
  sigmoid(gate(h) + stop_gate_open), a gate a row a frame.
- With `onset_by_phase` a phase's decoder reads each body area's onset off the joined vector,
  onset_scale * onset(joined) - onset_lead frames, and scales each row's change by
  sigmoid((frame - its area's onset) / onset_width) (`area_of_row` names each row's area).
"""

import argparse
import json
import math
import statistics
import sys
import time

import numpy as np
import torch
from torch import nn

JOINTS = 24  # the root translation is row 24 of a frame's 25 rows of six
TOLERANCE = 1e-4


def sinusoids(length: int, d: int) -> torch.Tensor:
    increment = np.float32(-math.log(10000.0) / d)
    table = np.zeros((length, d), dtype=np.float32)
    for k in range(0, d, 2):
        div = np.exp(np.float32(k) * increment, dtype=np.float32)
        t = np.arange(length, dtype=np.float32) * div
        table[:, k] = np.sin(t)
        table[:, k + 1] = np.cos(t)
    return torch.from_numpy(table)


def full_band(length: int, d: int, top: float) -> torch.Tensor:
    pairs = max(d // 2, 1)
    low = np.float32(2.0 * math.pi / 200.0)
    table = np.zeros((length, d), dtype=np.float32)
    for k in range(d):
        pair = k // 2
        w = np.float32(top) * (low / np.float32(top)) ** np.float32(pair / max(pairs - 1, 1))
        a = np.float32(w) * np.arange(length, dtype=np.float32)
        table[:, k] = np.sin(a) if k % 2 == 0 else np.cos(a)
    return torch.from_numpy(table)


class PhaseDecoder(nn.Module):
    def __init__(self, cfg: dict, groups: list[int], full_band_here: bool, onset_here: bool = False):
        super().__init__()
        d, f = cfg["d_model"], cfg["features"]
        self.residual = cfg["residual"]
        self.bias = nn.ModuleList(nn.Embedding(n, d) for n in groups)
        self.initial = nn.Linear(f, d) if cfg["combine"] != "none" else None
        self.join = nn.Linear(2 * d, d) if cfg["combine"] == "concat" else None
        layer = nn.TransformerDecoderLayer(
            d, cfg["heads"], cfg["d_ff"], dropout=0.0, activation="gelu",
            layer_norm_eps=1e-5, batch_first=True, norm_first=False,
        )
        self.decoder = nn.TransformerDecoder(layer, cfg["layers"])
        self.out = nn.Linear(d, f)
        self.gate = nn.Linear(d, f // 6) if cfg.get("stop_gate", False) and self.residual else None
        self.gate_open = cfg.get("stop_gate_open", 0.0)
        areas = cfg.get("area_of_row", [])
        self.onset = nn.Linear(d, max(areas) + 1) if onset_here else None
        if onset_here:
            self.register_buffer("area_of_row", torch.tensor(areas, dtype=torch.long))
            self.onset_lead, self.onset_scale = cfg["onset_lead"], cfg["onset_scale"]
            self.onset_width = cfg["onset_width"]
        self.memory_tokens = cfg.get("memory_tokens", False)
        self.query_condition = cfg.get("query_condition", False)
        if full_band_here:
            table = full_band(cfg["max_frames"] + 2, d, cfg["full_band_max"])
        else:
            table = sinusoids(cfg["max_frames"] + 2, d)
        self.register_buffer("positions", table)

    def forward(self, z, labels, initial, frames: int):
        joined = z
        for g, table in enumerate(self.bias):
            joined = joined + table(labels[:, g])
        base, pose = None, None
        if self.initial is not None and initial is not None:
            if self.residual:
                base = initial.unsqueeze(1)
            pose = self.initial(initial)
            joined = self.join(torch.cat([joined, pose], 1)) if self.join is not None else joined + pose
        if self.memory_tokens:
            tokens = [joined, z] + [table(labels[:, g]) for g, table in enumerate(self.bias)]
            if pose is not None:
                tokens.append(pose)
            memory = torch.stack(tokens, 1)
        else:
            memory = joined.unsqueeze(1)
        queries = self.positions[:frames].unsqueeze(0).expand(z.shape[0], -1, -1)
        if self.query_condition:
            queries = queries + joined.unsqueeze(1)
        h = self.decoder(queries, memory)
        out = self.out(h)
        if self.gate is not None:
            out = out * torch.sigmoid(self.gate(h) + self.gate_open).repeat_interleave(6, dim=-1)
        if self.onset is not None:
            at = self.onset(joined) * self.onset_scale - self.onset_lead
            rows = at[:, self.area_of_row].unsqueeze(1)
            t = torch.arange(frames, dtype=torch.float32).view(1, -1, 1)
            out = out * torch.sigmoid((t - rows) / self.onset_width).repeat_interleave(6, dim=-1)
        return out + base if base is not None else out


def load(npz) -> tuple[list[PhaseDecoder], dict, str]:
    cfg = json.loads(str(npz["config"]))
    variant = str(npz["variant"])
    params = {k[len("param/"):]: torch.from_numpy(np.array(npz[k])) for k in npz.files if k.startswith("param/")}
    phases = sorted({int(k.split(".")[1]) for k in params})
    decoders = []
    for p in phases:
        pre = f"phases.{p}."
        groups = sorted(int(k.split(".")[3]) for k in params if k.startswith(pre + "bias.") and k.endswith(".weight"))
        counts = [params[f"{pre}bias.{g}.weight"].shape[0] for g in groups]
        by_phase = cfg.get("full_band_by_phase") or [cfg.get("full_band", False)] * len(phases)
        onsets = cfg.get("onset_by_phase") or [False] * len(phases)
        m = PhaseDecoder(cfg, counts, bool(by_phase[p]), bool(onsets[p]))
        state = {}
        for g in groups:
            state[f"bias.{g}.weight"] = params[f"{pre}bias.{g}.weight"]
        for name in ("initial", "join", "out", "gate", "onset"):
            if f"{pre}{name}.weight" in params:
                state[f"{name}.weight"] = params[f"{pre}{name}.weight"].T
                state[f"{name}.bias"] = params[f"{pre}{name}.bias"]
        for i in range(cfg["layers"]):
            b, t = f"{pre}decoder.layers.{i}.", f"decoder.layers.{i}."
            for burn_attn, torch_attn in (("self_attn", "self_attn"), ("cross_attn", "multihead_attn")):
                a = b + burn_attn + "."
                state[f"{t}{torch_attn}.in_proj_weight"] = torch.cat([params[a + x + ".weight"].T for x in ("query", "key", "value")])
                state[f"{t}{torch_attn}.in_proj_bias"] = torch.cat([params[a + x + ".bias"] for x in ("query", "key", "value")])
                state[f"{t}{torch_attn}.out_proj.weight"] = params[a + "output.weight"].T
                state[f"{t}{torch_attn}.out_proj.bias"] = params[a + "output.bias"]
            state[f"{t}linear1.weight"] = params[b + "pwff.linear_inner.weight"].T
            state[f"{t}linear1.bias"] = params[b + "pwff.linear_inner.bias"]
            state[f"{t}linear2.weight"] = params[b + "pwff.linear_outer.weight"].T
            state[f"{t}linear2.bias"] = params[b + "pwff.linear_outer.bias"]
            for n in (1, 2, 3):
                state[f"{t}norm{n}.weight"] = params[f"{b}norm_{n}.gamma"]
                state[f"{t}norm{n}.bias"] = params[f"{b}norm_{n}.beta"]
        state["positions"] = m.positions
        if m.onset is not None:
            state["area_of_row"] = m.area_of_row
        # strict: a tensor left over or missing means the port is not the model.
        m.load_state_dict({k: v.contiguous() for k, v in state.items()}, strict=True)
        decoders.append(m.eval())
    return decoders, cfg, variant


def generate(decoders, requests, start: np.ndarray, uses_initial: bool) -> list[np.ndarray]:
    """Phase by phase, as fallgen's vae::inference::generate: each decoder starts from the last
    frame before it, centred over the origin, and its frames are moved back to where it stands."""
    out, initial = [], start
    for m, (labels, z, frames) in zip(decoders, requests):
        centred = initial.copy()
        centred[JOINTS, 0] = 0.0
        centred[JOINTS, 2] = 0.0
        init = torch.from_numpy(centred.reshape(1, -1)) if uses_initial else None
        raw = m(torch.from_numpy(z[None]), torch.from_numpy(labels[None]), init, frames)[0].numpy()
        placed = raw.reshape(frames, JOINTS + 1, 6).copy()
        placed[:, JOINTS, 0] += initial[JOINTS, 0]
        placed[:, JOINTS, 2] += initial[JOINTS, 2]
        out.append(placed.reshape(frames, -1))
        initial = placed[-1]
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("export")
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--check-only", action="store_true")
    a = ap.parse_args()
    npz = np.load(a.export)
    decoders, cfg, variant = load(npz)
    requests = []
    for p in range(len(decoders)):
        ref = np.array(npz[f"phase{p}/frames"])
        requests.append((np.array(npz[f"phase{p}/labels"]), np.array(npz[f"phase{p}/z"]), ref.shape[0]))
    start = np.array(npz["start"], dtype=np.float32)
    uses_initial = variant != "baseline"
    with torch.inference_mode():
        ours = generate(decoders, requests, start, uses_initial)
    diff = max(float(np.abs(o - np.array(npz[f"phase{p}/frames"])).max()) for p, o in enumerate(ours))
    result = {
        "backend": f"PyTorch {torch.__version__} (CPU)",
        "variant": variant,
        "frames": sum(r[2] for r in requests),
        "maxAbsDiff": diff,
        "tolerance": TOLERANCE,
    }
    if diff > TOLERANCE:
        result["error"] = f"the PyTorch port's frames differ from Burn's by {diff:.3g} (> {TOLERANCE}): not timed"
        print(json.dumps(result))
        return 1
    if not a.check_only:
        timings = {}
        for n in [int(x) for x in a.threads.split(",")]:
            torch.set_num_threads(n)
            ms = []
            with torch.inference_mode():
                for i in range(a.runs + 3):
                    t = time.perf_counter()
                    generate(decoders, requests, start, uses_initial)
                    if i >= 3:
                        ms.append((time.perf_counter() - t) * 1000.0)
            timings[str(n)] = statistics.median(ms)
        result["runs"] = a.runs
        result["generateMsByThreads"] = timings
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
