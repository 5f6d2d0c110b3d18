#!/usr/bin/env python3
"""What the page's download weighs: every file a first visit fetches (the page's own requests
and the service worker's precache list), raw and gzip -9, and the wasm split by crate.

    breakdown.py DIST NAMED_WASM OUT_MD OUT_JSON

DIST is a `trunk build` output; NAMED_WASM the same wasm optimised as the build does it but
with its name section kept (`wasm-opt -g`, scripts/size makes it), whose function names give
each function's crate. A crate's gzip share is its functions' bodies compressed together: the
parts do not add up to the whole exactly, since gzip finds repeats across crates too.
"""
import collections, gzip, json, os, re, subprocess, sys


def leb(b, i):
    r = s = 0
    while True:
        x = b[i]
        i += 1
        r |= (x & 0x7F) << s
        s += 7
        if x < 0x80:
            return r, i


def sections(data):
    i, out = 8, []
    while i < len(data):
        sid = data[i]
        n, j = leb(data, i + 1)
        out.append((sid, j, n))
        i = j + n
    return out


SECTION_NAMES = {1: "types", 2: "imports", 3: "functions", 5: "memory", 6: "globals", 7: "exports",
                 9: "elements", 10: "code", 11: "data (fonts, tables, strings)", 12: "data count"}


def crate_of(name):
    """The crate a Rust function belongs to, from its name (demangled, as wasm-opt -g keeps it,
    or legacy-mangled): the first path's crate, so a trait impl counts for the crate of the type
    it is for, and a generic function for the crate that defines it."""
    if not name.startswith("_ZN"):
        s = re.sub(r"^(?:[<&*\[( ]|mut |dyn |const )+", "", name)
        m = re.match(r"([A-Za-z_][A-Za-z0-9_]*)::", s)
        if m:
            return m.group(1)
        return "(wasm-bindgen glue and other unnamed code)" if not s or s[0].isdigit() or s.startswith("__") else "(" + re.sub(r"[^A-Za-z_].*", "", s)[:24] + ")"
    m = re.match(r"(\d+)", name[3:])
    seg = name[3 + len(m.group(1)):3 + len(m.group(1)) + int(m.group(1))]
    seg = seg.replace("_$LT$", "").replace("$LT$", "")
    m = re.match(r"[A-Za-z_][A-Za-z0-9_]*", seg)
    c = m.group(0) if m else seg
    return c if c[0].islower() or c == "_" else "(trait impls on " + c + ")"


def wasm_breakdown(path):
    data = open(path, "rb").read()
    secs = sections(data)
    imports, names, bodies, other = 0, {}, [], collections.Counter()
    for sid, off, n in secs:
        b = data[off:off + n]
        if sid == 0:
            ln, j = leb(b, 0)
            cname = b[j:j + ln].decode()
            j += ln
            if cname == "name":
                while j < len(b):
                    kind = b[j]
                    size, j = leb(b, j + 1)
                    end = j + size
                    if kind == 1:
                        count, j = leb(b, j)
                        for _ in range(count):
                            idx, j = leb(b, j)
                            ln, j = leb(b, j)
                            names[idx] = b[j:j + ln].decode("utf8", "replace")
                            j += ln
                    j = end
            continue
        if sid == 2:
            count, j = leb(b, 0)
            for _ in range(count):
                ln, j = leb(b, j); j += ln
                ln, j = leb(b, j); j += ln
                kind = b[j]; j += 1
                if kind == 0:
                    _, j = leb(b, j); imports += 1
                elif kind == 1:
                    j += 1; flags = b[j]; j += 1; _, j = leb(b, j)
                    if flags & 1: _, j = leb(b, j)
                elif kind == 2:
                    flags = b[j]; j += 1; _, j = leb(b, j)
                    if flags & 1: _, j = leb(b, j)
                elif kind == 3:
                    j += 2
        if sid == 10:
            count, j = leb(b, 0)
            for k in range(count):
                size, j2 = leb(b, j)
                bodies.append((imports + k, b[j2:j2 + size]))
                j = j2 + size
        else:
            other[SECTION_NAMES.get(sid, f"section {sid}")] += n
    crates = collections.defaultdict(list)
    for idx, body in bodies:
        crates[crate_of(names.get(idx, "?"))].append(body)
    rows = [(c, sum(map(len, bs)), len(gzip.compress(b"".join(bs), 9))) for c, bs in crates.items()]
    rows.sort(key=lambda r: -r[2])
    return len(data), rows, other


def gz(path):
    """Raw and GNU gzip -9 sizes, as a static host's zlib compresses (benches/browser.mjs
    counts the same way)."""
    raw = os.path.getsize(path)
    return raw, len(subprocess.run(["gzip", "-9c", path], capture_output=True, check=True).stdout)


def main():
    dist, named, out_md, out_json = sys.argv[1:5]
    precache = json.load(open(os.path.join(dist, "precache.json")))["files"]
    files = sorted({"index.html" if f == "./" else f for f in precache} | {"sw.js", "precache.json"})
    listing = []
    for f in files:
        raw, z = gz(os.path.join(dist, f))
        listing.append({"file": f, "raw": raw, "gzip": z})
    listing.sort(key=lambda r: -r["gzip"])
    total = {"raw": sum(r["raw"] for r in listing), "gzip": sum(r["gzip"] for r in listing)}
    wasm_file = next(r for r in listing if r["file"].endswith("_bg.wasm"))
    named_size, rows, other = wasm_breakdown(named)
    code = sum(r[1] for r in rows)
    js = {"firstVisit": total, "files": listing,
          "wasm": {"file": wasm_file["file"], "raw": wasm_file["raw"], "gzip": wasm_file["gzip"],
                   "codeRaw": code, "sections": dict(other),
                   "crates": [{"crate": c, "raw": r, "gzip": z} for c, r, z in rows]}}
    json.dump(js, open(out_json, "w"), indent=1)
    mb = lambda n: f"{n / 1e6:.2f} MB" if n >= 1e5 else f"{n / 1e3:.1f} kB"
    md = ["# What the page downloads", "",
          "Written by `scripts/size` (and `scripts/bench`) from the release build; every number is",
          "gzip -9 unless it says raw. Do not edit by hand.", "",
          f"**A first visit: {mb(total['gzip'])}** ({mb(total['raw'])} raw): the files the page",
          "fetches for its first fall and those the service worker then keeps for offline use (its",
          "precache list); dataset trials are fetched only when opened.", "",
          "| file | gzip | raw | share |", "|---|---:|---:|---:|"]
    for r in listing:
        md.append(f"| `{r['file']}` | {mb(r['gzip'])} | {mb(r['raw'])} | {100 * r['gzip'] / total['gzip']:.0f}% |")
    md += ["", f"## The wasm by crate", "",
           f"{mb(wasm_file['raw'])} raw: code {mb(code)}, " +
           ", ".join(f"{k} {mb(v)}" for k, v in other.most_common() if v > 1000) + ".",
           "A function counts for the crate that defines it (a generic one instantiated elsewhere",
           "too); gzip per crate is its functions compressed together.", "",
           "| crate | gzip | raw code | what it is for |", "|---|---:|---:|---|"]
    what = {
        "burn_flex": "Burn's CPU backend: the decoders and the critic run on it",
        "naga": "shader translation (WGSL to GLSL) for the WebGL2 renderer",
        "wgpu_core": "wgpu's own implementation, behind the WebGL2 renderer",
        "wgpu_hal": "wgpu's WebGL2 layer", "glow": "WebGL bindings for wgpu",
        "wgpu": "the GPU API both renderers go through", "egui": "the panels and widgets",
        "epaint": "egui's tessellation", "eframe": "egui's web runner",
        "fallgen": "this project: score, motion, model, app",
        "harfrust": "text shaping (egui's text)", "skrifa": "font reading (egui's text)",
        "read_fonts": "font tables (egui's text)", "vello_cpu": "glyph rasterising (egui's text)",
        "fearless_simd": "SIMD for vello_cpu", "kurbo": "curves (egui's text)",
        "core": "Rust's core library (formatting, slices, floats)", "alloc": "Rust's allocation, strings, collections",
        "hashbrown": "hash maps", "serde_json": "JSON (weights metadata, manifest, presets)",
        "burn_std": "Burn's tensor storage", "burn_core": "Burn's modules", "burn_nn": "Burn's layers",
        "burn_tensor": "Burn's tensor API", "burn_dispatch": "Burn's backend dispatch",
        "gltf": "glTF bodies and exports", "gltf_json": "glTF bodies and exports",
        "js_sys": "JavaScript bindings", "web_sys": "browser bindings", "wasm_bindgen": "JavaScript bindings",
        "miniz_oxide": "npz (deflate)", "ciborium": "Burn's record metadata (CBOR)",
    }
    shown = 0
    for c, r, z in rows:
        if shown >= 30:
            break
        md.append(f"| `{c}` | {mb(z)} | {mb(r)} | {what.get(c, '')} |")
        shown += 1
    rest = rows[30:]
    if rest:
        md.append(f"| {len(rest)} more | {mb(sum(z for _, _, z in rest))} | {mb(sum(r for _, r, _ in rest))} | |")
    open(out_md, "w").write("\n".join(md) + "\n")
    print(f"size: first visit {total['gzip']} bytes gzip; {out_md}, {out_json}")


if __name__ == "__main__":
    main()
