//! Generation's benchmarks: `fallgen bench-generate` (a whole fall natively, burn-flex, the
//! median of many runs after warm-up) and how its time grows with a fall's length and with
//! the number of falls made at once, natively and in the page (`fallgen.benchGrowth()`).
//! scripts/bench puts them beside the browser's numbers.

use serde::{Deserialize, Serialize};

use super::weights::Weights;
#[cfg(not(target_arch = "wasm32"))]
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
#[cfg(not(target_arch = "wasm32"))]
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
#[cfg(not(target_arch = "wasm32"))]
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

/// Seconds per phase the length rows ask for.
pub const GROWTH_SECONDS: [f32; 4] = [1.0, 2.0, 5.0, 10.0];

/// Falls at once the count rows make: one, and the studio's side by side (4) and more (16).
pub const GROWTH_FALLS: [usize; 3] = [1, 4, 16];

/// How generation's time grows (medians, milliseconds).
#[derive(Debug, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Growth {
    pub runs: usize,
    /// One fall, every phase `seconds_per_phase` long.
    pub by_length: Vec<LengthRow>,
    /// Falls of the default score at its default lengths, with seeds of their own.
    pub by_falls: Vec<FallsRow>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct LengthRow {
    pub seconds_per_phase: f32,
    /// Frames in the whole fall.
    pub frames: usize,
    pub ms: f64,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct FallsRow {
    pub falls: usize,
    /// Each phase of all the falls as one batch through its decoder.
    pub batched_ms: f64,
    /// One fall after another, as [`super::inference::generate_fall`] makes each.
    pub one_by_one_ms: f64,
}

/// Times the growth rows, `runs` runs each after one of warm-up; `now` is a clock in
/// milliseconds (the browser's `performance.now()` in the page).
pub fn growth(w: &Weights, runs: usize, now: &dyn Fn() -> f64) -> Growth {
    use super::inference::{generate_fall, generate_falls};
    let runs = runs.max(1);
    let device = burn::prelude::Device::flex();
    let l = w.meta.ontology.default_labels();
    let phases = w.meta.ontology.phases.len();
    let time = |f: &mut dyn FnMut(usize)| {
        let mut ms = Vec::new();
        for i in 0..=runs {
            let t = now();
            f(i);
            if i > 0 {
                ms.push(now() - t);
            }
        }
        median(&mut ms)
    };
    let seeds = |i: usize, k: usize| vec![1000 * i as u64 + k as u64, 7 + k as u64, 11 + k as u64];
    let by_length = GROWTH_SECONDS
        .iter()
        .map(|&s| {
            let n = ((s * w.meta.fps).round() as usize).clamp(1, w.meta.settings.model.max_frames);
            let frames = vec![Some(n); phases];
            let mut made = 0;
            let ms =
                time(&mut |i| made = generate_fall(w, &l, &seeds(i, 0), &frames, 1.0, &device).frame_count());
            LengthRow { seconds_per_phase: s, frames: made, ms }
        })
        .collect();
    let by_falls = GROWTH_FALLS
        .iter()
        .map(|&n| {
            let lists = |i: usize| (0..n).map(|k| seeds(i, k)).collect::<Vec<_>>();
            let batched_ms = time(&mut |i| {
                std::hint::black_box(generate_falls(w, &l, &lists(i), &[], 1.0, &device));
            });
            let one_by_one_ms = time(&mut |i| {
                for s in lists(i) {
                    std::hint::black_box(generate_fall(w, &l, &s, &[], 1.0, &device));
                }
            });
            FallsRow { falls: n, batched_ms, one_by_one_ms }
        })
        .collect();
    Growth { runs, by_length, by_falls }
}
