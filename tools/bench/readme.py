#!/usr/bin/env python3
"""Writes the README's benchmark tables from docs/bench.json (scripts/bench runs it): the block
between `<!-- bench:begin -->` and `<!-- bench:end -->` is replaced, nothing else.

    readme.py docs/bench.json README.md
"""
import json, math, sys

b = json.load(open(sys.argv[1]))
readme = sys.argv[2]
web, gpu = b["browser"]["webgl"], b["browser"]["webgpu"]
plain = b.get("browserNoSimd", {}).get("webgl")


def ms(v, d=1):
    return "–" if v is None else f"{v:.{d}f} ms"


def mb(n):
    return f"{n / 1e6:.2f} MB"


def verdict(value, limit):
    return "met" if value is not None and value <= limit else f"**missed** by {value - limit:.2f}" if value is not None else "not measured"


def per_view(a, b, limit):
    """The verdict for both views: one word when they agree."""
    va, vb = verdict(a, limit), verdict(b, limit)
    return va if va == vb else f"WebGL2 {va}, WebGPU {vb}"


def marks(x):
    m = x.get("marksMs", {})
    return " / ".join(f"{m[k] / 1000:.2f} s" if k in m else "–" for k in ("wasm", "start", "first-paint", "body", "model"))


def visits(x):
    v = x.get("firstFallVisitsMs", [x["firstFallMs"]])
    return f"{x['firstFallMs'] / 1000:.2f} s [{min(v) / 1000:.2f}–{max(v) / 1000:.2f}]"


def exponent(rows, x, y):
    """The slope of log(y) against log(x) from the second row to the last: 1 is linear, 2 quadratic."""
    a, z = rows[1], rows[-1]
    return math.log(z[y] / a[y]) / math.log(z[x] / a[x])


first_visit = max(web["transferred"]["gzip"], gpu["transferred"]["gzip"])
frame_ui = max(web["frameCost"]["uiMs"], gpu["frameCost"]["uiMs"])
out = [
    f"Measured by `scripts/bench` on {b['machine']}, {b['date']}; medians. In the page the",
    "model runs on the CPU (burn-flex compiled to wasm, one thread) under both renderers;",
    "the renderers are Chromium's software ones here (SwiftShader): they say nothing of a",
    "laptop's GPU, and no session of this project had a GPU machine to measure one.",
    "",
    "| | WebGL2 view | WebGPU view | target | |",
    "|---|---:|---:|---:|---|",
    f"| a first visit, gzip: everything, the offline cache included ({web['transferred']['requests']} requests, {web['transferred']['notModified']} answered 304) | {mb(web['transferred']['gzip'])} | {mb(gpu['transferred']['gzip'])} | ≤ 4 MB | {verdict(first_visit / 1e6, 4.0)} |",
    f"| of which the page's own, up to its first fall (the offline cache then adds the other body and what the page did not fetch) | {mb(web['transferred']['pageGzip'])} | {mb(gpu['transferred']['pageGzip'])} | | |",
    f"| navigation to the first fall on screen on its body (localhost; the median of {len(web.get('firstFallVisitsMs', [0]))} first visits, each in a new browser profile [fastest–slowest]) | {visits(web)} | {visits(gpu)} | ≤ 1.0 s | {per_view(web['firstFallMs'] / 1000, gpu['firstFallMs'] / 1000, 1.0)} |",
    f"| of which: the wasm running / the renderer up (eframe started) / the first frame painted (nothing of the fall in it yet) / the body in / the model in | {marks(web)} | {marks(gpu)} | | |",
    f"| the app's own CPU time a frame while a fall plays (`uiMs`: playback, panels, the figures' matrices), median / 95th | {ms(web['frameCost']['uiMs'], 2)} / {ms(web['frameCost']['uiMsP95'], 2)} | {ms(gpu['frameCost']['uiMs'], 2)} / {ms(gpu['frameCost']['uiMsP95'], 2)} | ≤ 4 ms median | {verdict(frame_ui, 4.0)} |",
    f"| eframe's whole frame on the CPU (that, tessellation, issuing the draw calls), median / 95th | {ms(web['frameCost']['frameMs'], 2)} / {ms(web['frameCost']['frameMsP95'], 2)} | {ms(gpu['frameCost']['frameMs'], 2)} / {ms(gpu['frameCost']['frameMsP95'], 2)} | | |",
    f"| the interval between frames (SwiftShader drawing on the CPU) | {ms(web['frameIntervalMsMedian'])} | {ms(gpu['frameIntervalMsMedian'])} | | |",
    f"| a whole fall generated in the page (compute / from the call to the fall on screen) | {ms(web['generateComputeMs'])} / {ms(web['generateWallMs'])} | {ms(gpu['generateComputeMs'])} / {ms(gpu['generateWallMs'])} | ≤ 15 ms (issue 11) | {per_view(web['generateComputeMs'], gpu['generateComputeMs'], 15)} |",
    f"| of the generation, the critic's reading of the three phases (\"reads as\") | {ms(web['criticReadMs'], 2)} | {ms(gpu['criticReadMs'], 2)} | | |",
    f"| settling it on the body (skinning every frame's vertices on the CPU) | {ms(web['settleMs'])} | {ms(gpu['settleMs'])} | | |",
]
if "captureOpenMs" in web:
    cap = max(web["captureOpenMs"], gpu["captureOpenMs"])
    out.append(
        f"| opening a long capture: a BVH of {web.get('captureFrames') or 4500} frames at 120 fps ({mb(web['captureBytes'])}, 31 joints), from `openFile` to the clip on screen (read, map found, retargeted, drawn) | {ms(web['captureOpenMs'], 0)} | {ms(gpu['captureOpenMs'], 0)} | ≤ 1 s (issue 13) | {verdict(cap / 1000, 1.0)} |"
    )
if plain:
    out += [
        "",
        "wasm SIMD (`simd128`, `.cargo/config.toml`; in every current browser) against the same build without it",
        "(`scripts/bench` builds both), WebGL2 view:",
        "",
        "| | with simd128 | without | |",
        "|---|---:|---:|---|",
        f"| generate a whole fall (the decoders) | {ms(web['generateComputeMs'], 2)} | {ms(plain['generateComputeMs'], 2)} | {plain['generateComputeMs'] / web['generateComputeMs']:.2f}x |",
        f"| settle it on the body (the skinning) | {ms(web['settleMs'], 2)} | {ms(plain['settleMs'], 2)} | {plain['settleMs'] / web['settleMs']:.2f}x |",
        f"| 16 falls in one batch | {ms(web['growth']['byFalls'][-1]['batchedMs'])} | {ms(plain['growth']['byFalls'][-1]['batchedMs'])} | {plain['growth']['byFalls'][-1]['batchedMs'] / web['growth']['byFalls'][-1]['batchedMs']:.2f}x |",
        f"| the wasm, gzip | {mb(web['transferred']['files'][next(k for k in web['transferred']['files'] if k.endswith('.wasm'))]['gzip'])} | {mb(plain['wasmGzip'])} | |",
    ]
n = b["native"]
out += [
    "",
    "Natively (release build, burn-flex), the same fall: "
    f"the decoders alone {n['decodeMs']:.2f} ms, the whole fall {n['generateMs']:.2f} ms, settling it {n['settleMs']:.2f} ms "
    f"(one thread: {b['native1Thread']['generateMs']:.2f} ms); the same decoders in {b['pytorch']['backend']}: "
    + ", ".join(f"{v:.2f} ms on {t} thread{'s' if t != '1' else ''}" for t, v in b["pytorch"]["generateMsByThreads"].items()) + ".",
    "",
    "**How generation grows.** With the fall's length (every phase as long as the row says):",
    "",
    "| seconds a phase | frames | natively | in the page | page, per frame |",
    "|---:|---:|---:|---:|---:|",
]
ng, pg = b["nativeGrowth"], web["growth"]
for nr, pr in zip(ng["byLength"], pg["byLength"]):
    out.append(f"| {nr['secondsPerPhase']:g} s | {nr['frames']} | {ms(nr['ms'], 2)} | {ms(pr['ms'], 2)} | {pr['ms'] / pr['frames'] * 1000:.0f} µs |")
e_native = exponent(ng["byLength"], "frames", "ms")
e_page = exponent(pg["byLength"], "frames", "ms")
out += [
    "",
    f"From 2 s to 10 s a phase the time grows as frames^{e_native:.2f} natively and frames^{e_page:.2f} in the page",
    "(1 is linear, 2 quadratic). Each decoder layer does work linear in the frames (the",
    "projections and the feed-forward, d 64 to 128) and work quadratic in them (self-attention: a",
    "frames × frames score matrix per head); at these sizes the linear part and the fixed cost per",
    "operation dominate, and the quadratic part shows only at the long end.",
    "",
    "With the number of falls made at once (the studio's variations: one score, seeds of their own):",
    "",
    "| falls | natively, one batch | natively, one by one | in the page, one batch | in the page, one by one |",
    "|---:|---:|---:|---:|---:|",
]
for nr, pr in zip(ng["byFalls"], pg["byFalls"]):
    out.append(f"| {nr['falls']} | {ms(nr['batchedMs'], 2)} | {ms(nr['oneByOneMs'], 2)} | {ms(pr['batchedMs'], 2)} | {ms(pr['oneByOneMs'], 2)} |")
e_batch = exponent(pg["byFalls"], "falls", "batchedMs")
out += [
    "",
    f"One by one is linear by construction; one batch grows as falls^{e_batch:.2f} in the page: the",
    "per-operation cost is paid once for the whole batch, the arithmetic once per fall.",
]
text = open(readme).read()
begin, end = "<!-- bench:begin -->", "<!-- bench:end -->"
i, j = text.index(begin) + len(begin), text.index(end)
open(readme, "w").write(text[:i] + "\n" + "\n".join(out) + "\n" + text[j:])
print(f"readme: the benchmark tables in {readme} from {sys.argv[1]}")
