//! Live generation in the page: the shipped decoders on Burn's CPU backend, a preset's phases
//! generated one per frame (so a fall that is playing never stalls for a whole run), and the
//! phases of the last run kept, so a change regenerates only the phase it touches and the
//! ones after it.

use burn::prelude::*;

use crate::clip::Clip;
use crate::preset::Preset;
use crate::vae::data::Frame;
use crate::vae::inference::{self, PhaseRequest};
use crate::vae::weights::Weights;

/// What one phase was made from: if a new preset asks the same, its frames are reused.
#[derive(Clone, Debug, PartialEq)]
struct PhaseKey {
    labels: Vec<usize>,
    frames: usize,
    seed: u64,
    temperature: f32,
}

/// A finished run: the clip and how long it took.
pub struct Made {
    pub clip: Clip,
    /// Milliseconds per generated phase (reused phases are not listed).
    pub phase_ms: Vec<f64>,
    pub total_ms: f64,
    /// Phases generated afresh (from the first that changed).
    pub generated: Vec<usize>,
    /// The request this answers (a JS `generate()` call), if any.
    pub ticket: Option<u32>,
}

struct Job {
    preset: Preset,
    requests: Vec<PhaseRequest>,
    lengths: Vec<usize>,
    next: usize,
    phases: Vec<Vec<Frame>>,
    keys: Vec<PhaseKey>,
    started: f64,
    phase_ms: Vec<f64>,
    generated: Vec<usize>,
    ticket: Option<u32>,
}

pub struct Generator {
    pub weights: Weights,
    device: Device,
    /// Phases and keys of the last finished run.
    phases: Vec<Vec<Frame>>,
    keys: Vec<PhaseKey>,
    job: Option<Job>,
}

pub fn now_ms() -> f64 {
    web_sys::window().and_then(|w| w.performance()).map_or(0.0, |p| p.now())
}

impl Generator {
    pub fn new(weights: Weights) -> Generator {
        Generator { weights, device: Device::flex(), phases: Vec::new(), keys: Vec::new(), job: None }
    }

    pub fn fps(&self) -> f32 {
        self.weights.meta.fps
    }

    /// Frames of each phase for a preset (its durations, or the data's typical lengths).
    pub fn frames_for(&self, preset: &Preset) -> Vec<Option<usize>> {
        preset.frames(self.fps())
    }

    /// The typical length of each phase for the preset's labels, seconds.
    pub fn default_seconds(&self, preset: &Preset) -> Vec<f32> {
        let meta = &self.weights.meta;
        (0..meta.ontology.phases.len())
            .map(|p| meta.durations.default_frames(&meta.ontology, p, &preset.labels.choices[p]) as f32 / meta.fps)
            .collect()
    }

    pub fn busy(&self) -> bool {
        self.job.is_some()
    }

    /// Starts making the fall for `preset` (replacing a run under way).
    pub fn start(&mut self, preset: &Preset, ticket: Option<u32>) {
        let frames = self.frames_for(preset);
        let (requests, lengths) =
            inference::requests(&self.weights.meta, &preset.labels, &preset.seeds, &frames);
        let keys: Vec<PhaseKey> = requests
            .iter()
            .map(|r| PhaseKey {
                labels: r.labels.clone(),
                frames: r.frames,
                seed: r.seed,
                temperature: preset.temperature,
            })
            .collect();
        // Phases before the first changed one are kept as they were.
        let same = keys.iter().zip(&self.keys).take_while(|(a, b)| a == b).count().min(self.phases.len());
        self.job = Some(Job {
            preset: preset.clone(),
            requests,
            lengths,
            next: same,
            phases: self.phases[..same].to_vec(),
            keys,
            started: now_ms(),
            phase_ms: Vec::new(),
            generated: Vec::new(),
            ticket,
        });
    }

    /// Generates one phase of the run under way; gives the fall when the run is done.
    pub fn step(&mut self) -> Option<Made> {
        let job = self.job.as_mut()?;
        if job.next < job.requests.len() {
            let t0 = now_ms();
            let start = self.weights.meta.start_frame;
            let initial = job.phases.last().and_then(|p| p.last()).copied().unwrap_or(start);
            let p = job.next;
            let frames = inference::generate_phase(
                &self.weights.model,
                p,
                &job.requests[p],
                &initial,
                job.preset.temperature,
                !self.weights.meta.baseline,
                &self.device,
            );
            job.phases.push(frames);
            job.phase_ms.push(now_ms() - t0);
            job.generated.push(p);
            job.next += 1;
            if job.next < job.requests.len() {
                return None;
            }
        }
        let job = self.job.take()?;
        let clip = inference::assemble(&self.weights.meta, &job.preset.labels, &job.phases, &job.lengths);
        self.phases = job.phases;
        self.keys = job.keys;
        Some(Made {
            clip,
            phase_ms: job.phase_ms,
            total_ms: now_ms() - job.started,
            generated: job.generated,
            ticket: job.ticket,
        })
    }
}
