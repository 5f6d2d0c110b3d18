//! Live generation in the page: the shipped decoders on Burn's CPU backend (burn-flex) or on
//! WebGPU (burn-wgpu on the page's own GPU device), a preset's phases generated one at a time
//! (so a fall that is playing never stalls for a whole run), and the phases of the last run
//! kept, so a change regenerates only the phase it touches and the ones after it.

use std::cell::RefCell;
use std::rc::Rc;

use burn::prelude::*;

use crate::vae::model::FallDecoder;

use crate::motion::clip::Clip;
use crate::score::preset::Preset;
use crate::vae::critic::Critic;
use crate::vae::data::Frame;
use crate::vae::inference::{self, PhaseReading, PhaseRequest};
use crate::vae::weights::Weights;

/// What one phase was made from: if a new preset asks the same, its frames are reused.
#[derive(Clone, Debug, PartialEq)]
struct PhaseKey {
    labels: Vec<usize>,
    frames: usize,
    seed: u64,
    temperature: f32,
    pick: usize,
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
    /// What the critic reads in each phase (empty without a critic).
    pub readings: Vec<PhaseReading>,
    /// Of `phase_ms`, the critic's reading of the phases, ms.
    pub read_ms: f64,
}

/// Burn could not read a phase back from the GPU (its errors are not `std::error::Error`,
/// so their text is kept).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct ReadbackError(String);

/// A phase on the GPU: its values arrive when the browser has read them back.
type Pending = Rc<RefCell<Option<Result<Vec<f32>, ReadbackError>>>>;

struct Job {
    preset: Preset,
    /// The phase being computed on the GPU, and when it was started.
    pending: Option<(Pending, f64)>,
    requests: Vec<PhaseRequest>,
    lengths: Vec<usize>,
    next: usize,
    phases: Vec<Vec<Frame>>,
    readings: Vec<PhaseReading>,
    keys: Vec<PhaseKey>,
    started: f64,
    phase_ms: Vec<f64>,
    generated: Vec<usize>,
    ticket: Option<u32>,
    /// Of the phases' time, the critic's reading.
    read_ms: f64,
}

/// The decoders on WebGPU.
pub struct Gpu {
    pub device: Device,
    pub model: FallDecoder,
    /// The adapter, as the browser names it.
    pub adapter: String,
}

pub struct Generator {
    /// The weights, on the CPU (always there: the fallback).
    pub weights: Weights,
    cpu: Device,
    gpu: Option<Gpu>,
    /// Problems met on the GPU (each made the generator fall back to the CPU).
    pub failures: Vec<String>,
    /// Phases, readings and keys of the last finished run.
    phases: Vec<Vec<Frame>>,
    readings: Vec<PhaseReading>,
    keys: Vec<PhaseKey>,
    job: Option<Job>,
    /// The critic that reads each phase (and picks the best of several candidates), once
    /// loaded; it runs on the CPU whatever the decoders run on.
    critic: Option<Critic>,
}

pub fn now_ms() -> f64 {
    web_sys::window().and_then(|w| w.performance()).map_or(0.0, |p| p.now())
}

/// A mark on the browser's performance timeline (`fallgen:NAME`), where the page's start-up
/// can be read (the benchmark reads them: benches/browser.mjs).
pub fn mark(name: &str) {
    if let Some(p) = web_sys::window().and_then(|w| w.performance()) {
        let _ = p.mark(&format!("fallgen:{name}"));
    }
}

impl Generator {
    pub fn new(weights: Weights) -> Generator {
        Generator {
            weights,
            cpu: Device::flex(),
            gpu: None,
            failures: Vec::new(),
            phases: Vec::new(),
            readings: Vec::new(),
            keys: Vec::new(),
            job: None,
            critic: None,
        }
    }

    /// The critic, from now on: the last run's phases are read at once (and made again next
    /// time if they asked for candidates that could not be picked without it).
    pub fn set_critic(&mut self, critic: Critic) {
        let labels: Vec<Vec<usize>> = self.keys.iter().map(|k| k.labels.clone()).collect();
        self.readings = self.read_all(&critic, &self.phases, &labels);
        if self.keys.iter().any(|k| k.pick > 1) {
            self.keys.clear();
            self.phases.clear();
            self.readings.clear();
        }
        self.critic = Some(critic);
    }

    /// The critic's reading of each of a run's phases, chained from the start pose.
    fn read_all(&self, critic: &Critic, phases: &[Vec<Frame>], labels: &[Vec<usize>]) -> Vec<PhaseReading> {
        inference::read_fall(critic, &self.weights.meta, phases, labels, &self.cpu)
    }

    /// The critic, taken out (to go with a model that reads the same words).
    pub fn take_critic(&mut self) -> Option<Critic> {
        self.critic.take()
    }

    /// What the critic read in the last finished run.
    pub fn readings(&self) -> &[PhaseReading] {
        &self.readings
    }

    pub fn has_critic(&self) -> bool {
        self.critic.is_some()
    }

    /// Runs the decoders on WebGPU from now on (None: on the CPU). The next run makes every
    /// phase afresh: the two backends agree only within rounding.
    pub fn set_gpu(&mut self, gpu: Option<Gpu>) {
        self.gpu = gpu;
        self.phases.clear();
        self.readings.clear();
        self.keys.clear();
        if let Some(job) = self.job.as_mut() {
            job.pending = None;
            job.next = 0;
            job.phases.clear();
            job.readings.clear();
            job.phase_ms.clear();
            job.generated.clear();
        }
    }

    pub fn on_gpu(&self) -> bool {
        self.gpu.is_some()
    }

    /// The backend the decoders run on, for people.
    pub fn inference(&self) -> String {
        match &self.gpu {
            Some(g) => format!("WebGPU (burn-wgpu, {})", g.adapter),
            None => "CPU (burn-flex)".to_string(),
        }
    }

    /// Waiting for the GPU: stepping again now would do nothing.
    pub fn waiting(&self) -> bool {
        self.job.as_ref().is_some_and(|j| j.pending.as_ref().is_some_and(|(p, _)| p.borrow().is_none()))
    }

    pub fn fps(&self) -> f32 {
        self.weights.meta.fps
    }

    /// Frames of each phase for a preset (its durations, or the data's typical lengths).
    pub fn frames_for(&self, preset: &Preset) -> Vec<Option<usize>> {
        preset.frames(self.fps())
    }

    /// What this model cannot make as the preset asks, named (what was asked, what is used).
    pub fn limit_notices(&self, preset: &Preset) -> Vec<String> {
        inference::limit_notices(&self.weights.meta, &preset.labels, &preset.seeds, &self.frames_for(preset))
    }

    /// The typical length of each phase for the preset's labels, seconds.
    pub fn default_seconds(&self, preset: &Preset) -> Vec<f32> {
        let meta = &self.weights.meta;
        (0..meta.ontology.phases.len())
            .map(|p| {
                meta.durations.default_frames(&meta.ontology, p, &preset.labels.choices[p]) as f32 / meta.fps
            })
            .collect()
    }

    pub fn busy(&self) -> bool {
        self.job.is_some()
    }

    /// Starts making the fall for `preset`, replacing a run under way; gives the ticket of the
    /// run it replaced, which its caller must answer.
    #[must_use]
    pub fn start(&mut self, preset: &Preset, ticket: Option<u32>) -> Option<u32> {
        let replaced = self.job.take().and_then(|j| j.ticket);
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
                pick: preset.pick,
            })
            .collect();
        // Phases before the first changed one are kept as they were.
        let same = keys
            .iter()
            .zip(&self.keys)
            .take_while(|(a, b)| a == b)
            .count()
            .min(self.phases.len())
            .min(if self.critic.is_some() { self.readings.len() } else { usize::MAX });
        self.job = Some(Job {
            preset: preset.clone(),
            requests,
            lengths,
            pending: None,
            next: same,
            phases: self.phases[..same].to_vec(),
            readings: self.readings[..same.min(self.readings.len())].to_vec(),
            keys,
            started: now_ms(),
            phase_ms: Vec::new(),
            generated: Vec::new(),
            ticket,
            read_ms: 0.0,
        });
        replaced
    }

    /// Generates one phase of the run under way (on the GPU: starts it, or takes it when it
    /// is back); gives the fall when the run is done.
    pub fn step(&mut self) -> Option<Made> {
        let job = self.job.as_mut()?;
        if job.next < job.requests.len() {
            let start = self.weights.meta.start_frame;
            let initial = job.phases.last().and_then(|p| p.last()).copied().unwrap_or(start);
            let p = job.next;
            let uses_initial = !self.weights.meta.baseline;
            let frames = match (&self.gpu, job.pending.take()) {
                (None, _) => {
                    let t0 = now_ms();
                    let frames = match (&self.critic, job.preset.pick > 1 && uses_initial) {
                        (Some(critic), true) => inference::generate_best_of(
                            &self.weights.model,
                            critic,
                            std::slice::from_ref(&job.requests[p]),
                            initial,
                            job.preset.temperature,
                            uses_initial,
                            job.preset.pick,
                            &self.cpu,
                            p,
                        )
                        .pop()
                        .unwrap_or_default(),
                        _ => inference::generate_phase(
                            &self.weights.model,
                            p,
                            &job.requests[p],
                            &initial,
                            job.preset.temperature,
                            uses_initial,
                            &self.cpu,
                        ),
                    };
                    Some((frames, t0))
                }
                (Some(gpu), None) => {
                    let recon = inference::decode_phase(
                        &gpu.model,
                        p,
                        &job.requests[p],
                        &initial,
                        job.preset.temperature,
                        uses_initial,
                        &gpu.device,
                    );
                    let cell: Pending = Rc::default();
                    let out = cell.clone();
                    wasm_bindgen_futures::spawn_local(async move {
                        let values = recon
                            .into_data_async()
                            .await
                            .map_err(|e| ReadbackError(format!("{e:?}")))
                            .and_then(|d| d.try_to_vec::<f32>().map_err(|e| ReadbackError(format!("{e:?}"))));
                        *out.borrow_mut() = Some(values);
                    });
                    job.pending = Some((cell, now_ms()));
                    None
                }
                (Some(_), Some((cell, t0))) => {
                    let got = cell.borrow_mut().take();
                    match got {
                        None => {
                            job.pending = Some((cell, t0));
                            None
                        }
                        Some(Ok(values)) => Some((inference::place_phase(&values, &initial), t0)),
                        Some(Err(e)) => {
                            // The GPU failed (a lost device, say): the CPU takes over and makes
                            // this run from its start.
                            self.failures.push(format!(
                                "WebGPU failed ({e}); the model runs on the CPU (burn-flex) from now on"
                            ));
                            self.set_gpu(None);
                            return None;
                        }
                    }
                }
            };
            let (frames, t0) = frames?;
            if let (Some(critic), false) = (&self.critic, self.weights.meta.baseline) {
                let r0 = now_ms();
                job.readings.push(inference::read_phase(
                    critic,
                    p,
                    &frames,
                    &initial,
                    &job.requests[p].labels,
                    &self.cpu,
                ));
                job.read_ms += now_ms() - r0;
            }
            job.phases.push(frames);
            job.phase_ms.push(now_ms() - t0);
            job.generated.push(p);
            job.next += 1;
            if job.next < job.requests.len() {
                return None;
            }
        }
        let mut job = self.job.take()?;
        if let Some(critic) = &self.critic
            && job.readings.len() < job.phases.len()
        {
            // The critic arrived while this run was under way.
            let labels: Vec<Vec<usize>> = job.requests.iter().map(|r| r.labels.clone()).collect();
            job.readings = self.read_all(critic, &job.phases, &labels);
        }
        let clip = inference::assemble(&self.weights.meta, &job.preset.labels, &job.phases, &job.lengths);
        self.phases = job.phases;
        self.readings = job.readings.clone();
        self.keys = job.keys;
        Some(Made {
            readings: job.readings,
            clip,
            phase_ms: job.phase_ms,
            total_ms: now_ms() - job.started,
            generated: job.generated,
            ticket: job.ticket,
            read_ms: job.read_ms,
        })
    }
}
