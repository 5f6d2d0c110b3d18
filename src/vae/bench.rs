//! `fallgen bench-generate`: how long generating a whole fall takes natively (burn-flex), the
//! median of many runs after warm-up. scripts/bench puts it beside the browser's numbers.

use serde::Serialize;

use super::weights::Weights;
use crate::motion::body::Body;

/// Medians, milliseconds.
#[derive(Debug, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Bench {
    pub backend: &'static str,
    pub threads: usize,
    pub runs: usize,
    pub frames: usize,
    /// Generating a whole fall (three phases with their defaults).
    pub generate_ms: f64,
    /// Settling it on the floor.
    pub settle_ms: f64,
    /// The decoders alone, on the fall `export-decoder` writes: what benches/torch_decoder.py
    /// times in PyTorch.
    pub decode_ms: f64,
}

/// Threads burn-flex's matrix products may use: rayon's pool, which RAYON_NUM_THREADS sets.
fn rayon_threads() -> usize {
    std::env::var("RAYON_NUM_THREADS")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|&n| n > 0)
        .unwrap_or_else(|| std::thread::available_parallelism().map(std::num::NonZero::get).unwrap_or(1))
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Times `runs` runs of each, after three of warm-up.
pub fn run(w: &Weights, body: &Body, runs: usize) -> Bench {
    let runs = runs.max(1);
    let device = burn::prelude::Device::flex();
    let l = w.meta.ontology.default_labels();
    let (mut gen_ms, mut settle_ms) = (Vec::new(), Vec::new());
    let mut frames = 0;
    let ms = |t: std::time::Instant| t.elapsed().as_secs_f64() * 1000.0;
    for i in 0..runs + 3 {
        let seeds = [100 + i as u64, 200 + i as u64, 300 + i as u64];
        let t = std::time::Instant::now();
        let raw = super::inference::generate_fall(w, &l, &seeds, &[], 1.0, &device);
        let g = ms(t);
        let t = std::time::Instant::now();
        let clip = super::inference::settle(&raw, body);
        let s = ms(t);
        frames = clip.frame_count();
        if i >= 3 {
            gen_ms.push(g);
            settle_ms.push(s);
        }
    }
    let (reqs, _) = super::inference::requests(&w.meta, &l, &super::export::REFERENCE_SEEDS, &[]);
    let mut decode_ms = Vec::new();
    for i in 0..runs + 3 {
        let t = std::time::Instant::now();
        let phases =
            super::inference::generate(&w.model, &reqs, w.meta.start_frame, 1.0, !w.meta.baseline, &device);
        std::hint::black_box(phases);
        if i >= 3 {
            decode_ms.push(ms(t));
        }
    }
    Bench {
        backend: "burn-flex (native)",
        threads: rayon_threads(),
        runs,
        frames,
        generate_ms: median(&mut gen_ms),
        settle_ms: median(&mut settle_ms),
        decode_ms: median(&mut decode_ms),
    }
}
