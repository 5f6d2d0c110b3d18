//! The evaluation: real data and the trained models compared on the recognizer's metrics,
//! plausibility and the label signatures (this file draws and scores the falls); the
//! recognizer (`recognizer`, `recognition`), the metrics, the table (`table`), the models it
//! reads (`models`) and the check of generated falls (`generated`).

pub mod capture;
pub mod generated;
pub mod metrics;
pub mod models;
pub mod plausibility;
pub mod recognition;
pub mod recognizer;
pub mod table;

pub use recognition::{
    HeldOut, Misread, RecognizerMeta, RecognizerTraining, RecognizerWeights, accuracy, features, held_out,
    predict, train_recognizer,
};
pub use table::{Row, SeedRange, Table};

use recognition::head_names;
use table::combine_seeds;

use std::collections::BTreeMap;
use std::path::Path;

use burn::prelude::*;

use crate::motion::body::{Body, BodyKind};
use crate::motion::contact::Capsules;
use crate::rng::Rng;
use crate::score::ontology::Ontology;
use crate::vae::data::{self, Frame, PhaseSample, Split};
use metrics::Interval;
use recognizer::Fall;

/// What can go wrong evaluating: reading the dataset or a model.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error(transparent)]
    Io(#[from] crate::error::IoError),
    #[error(transparent)]
    Dataset(#[from] crate::dataset::DatasetError),
    #[error(transparent)]
    Vae(#[from] crate::vae::VaeError),
}

/// Each trial's phase spans at `fps`.
pub fn trial_spans(
    o: &Ontology,
    dir: &Path,
    fps: f32,
) -> Result<BTreeMap<String, Vec<(usize, usize)>>, EvalError> {
    let m = crate::dataset::read_manifest(dir)?;
    m.trials
        .iter()
        .map(|t| {
            let clip = crate::dataset::load_trial(o, dir, t)?.resample(fps);
            Ok((t.trial.clone(), clip.phases.iter().map(|p| (p.start, p.end)).collect()))
        })
        .collect()
}

/// One training seed of a model: its decoders and, where kept, the whole model (encoders too)
/// for the reconstruction row.
pub struct SeedModel<'a> {
    pub seed: u64,
    pub weights: &'a crate::vae::weights::Weights,
    pub vae: Option<&'a crate::vae::model::FallVae>,
}

/// A model of the table: its seeds, and which diagnostic rows it gets.
pub struct ModelRows<'a> {
    pub name: String,
    pub seeds: Vec<SeedModel<'a>>,
    /// Rows at temperature 0 and 0.5, and the reconstruction through the encoder's mean.
    pub diagnostics: bool,
    /// Best of k candidates per phase, read by this critic (never the recognizer).
    pub best_of: Option<(usize, &'a crate::vae::critic::Critic)>,
}

/// How a row's falls are drawn.
#[derive(Clone, Copy)]
enum Draw<'a> {
    Prior { temperature: f32 },
    BestOf { k: usize, critic: &'a crate::vae::critic::Critic },
    Reconstruct,
}

/// A fall to be scored: frames at the recognizer's rate, phase spans, labels, the body.
struct Drawn {
    /// How deep the skin went below the floor before settling, metres (real data: none).
    depth_before_settling: f32,
    frames: Vec<Frame>,
    phases: Vec<(usize, usize)>,
    labels: Vec<usize>,
    clip: crate::motion::clip::Clip,
    body: BodyKind,
}

/// What the evaluation compares: the real data and each model's weights.
pub struct Evaluation<'a> {
    pub o: &'a Ontology,
    pub dir: &'a Path,
    pub bodies: &'a BTreeMap<BodyKind, Body>,
    pub recognizer: &'a RecognizerWeights,
    pub repetitions: usize,
    pub seed: u64,
}

/// Smooths feature rows in time (a Gaussian of `sigma` frames, edges held): the real trials
/// with their sharp moments taken out, to show what smoothing alone costs.
fn smoothed(frames: &[Frame], sigma: f32) -> Vec<Frame> {
    let r = (3.0 * sigma).ceil() as isize;
    let w: Vec<f32> = (-r..=r).map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp()).collect();
    let n = frames.len() as isize;
    (0..n)
        .map(|t| {
            let mut f = [[0.0f32; 6]; data::ROWS];
            let mut total = 0.0;
            for (k, i) in (-r..=r).enumerate() {
                let src = &frames[(t + i).clamp(0, n - 1) as usize];
                total += w[k];
                for (a, b) in f.iter_mut().zip(src) {
                    for (x, y) in a.iter_mut().zip(b) {
                        *x += w[k] * y;
                    }
                }
            }
            for row in &mut f {
                for x in row.iter_mut() {
                    *x /= total;
                }
            }
            f
        })
        .collect()
}

/// Each label signature's key in the table: the measure, and for the impact's location the
/// value it was asked for.
fn signature_key(m: &crate::dataset::check::Measure, clip: &crate::motion::clip::Clip) -> String {
    if m.name == "impact_region_ok" {
        let loc = clip.phases.iter().flat_map(|p| &p.labels).find(|l| l.group == "location");
        format!("impact_first_{}", loc.map_or("?", |l| l.value.as_str()))
    } else {
        m.name.to_string()
    }
}

/// Share of clips passing each label signature.
pub fn signature_rates<'c>(
    clips: impl Iterator<Item = (&'c crate::motion::clip::Clip, &'c Body)>,
) -> BTreeMap<String, f32> {
    signature_tally(clips).into_iter().map(|(k, t)| (k, t.share())).collect()
}

/// One label signature over many clips: how many pass and what each measured, so that a
/// reader sees how far a failing value is from its threshold, not only that it fails.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SignatureTally {
    pub passed: usize,
    pub values: Vec<f32>,
}

impl SignatureTally {
    pub fn add(&mut self, m: &crate::dataset::check::Measure) {
        self.passed += usize::from(m.pass);
        self.values.push(m.value);
    }

    pub fn count(&self) -> usize {
        self.values.len()
    }

    pub fn share(&self) -> f32 {
        self.passed as f32 / self.count().max(1) as f32
    }

    /// The median measured value (NaN with none; a value that never came out stays infinite).
    pub fn median(&self) -> f32 {
        let mut v = self.values.clone();
        v.sort_by(f32::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f32::NAN)
    }
}

/// Each label signature's tally over `clips`, by its key (`signature_key`).
pub fn signature_tally<'c>(
    clips: impl Iterator<Item = (&'c crate::motion::clip::Clip, &'c Body)>,
) -> BTreeMap<String, SignatureTally> {
    let mut tally: BTreeMap<String, SignatureTally> = BTreeMap::new();
    for (clip, body) in clips {
        for m in crate::dataset::check::signature_measures(body, clip) {
            tally.entry(signature_key(&m, clip)).or_default().add(&m);
        }
    }
    tally
}

/// The label signatures of every dataset trial at `fps` (the rate falls are generated at).
pub fn real_signature_tally(
    o: &Ontology,
    dir: &Path,
    bodies: &BTreeMap<BodyKind, Body>,
    fps: f32,
) -> Result<BTreeMap<String, SignatureTally>, EvalError> {
    let m = crate::dataset::read_manifest(dir)?;
    let mut clips = Vec::new();
    for t in &m.trials {
        clips.push((crate::dataset::load_trial(o, dir, t)?.resample(fps), t.body));
    }
    Ok(signature_tally(clips.iter().map(|(c, k)| (c, &bodies[k]))))
}

impl Evaluation<'_> {
    /// Runs it: the "Real" rows (held-out trials against the training trials, and the same
    /// smoothed in time), then each model's rows. Every generated fall is asked for at the
    /// phase lengths of the training trial it stands for, as ACTOR's protocol does.
    pub fn run(&self, models: &[ModelRows], progress: &mut dyn FnMut(&str)) -> Result<Table, EvalError> {
        let fps = self.recognizer.meta.training.fps;
        let split = Split::load(self.o, self.dir, true, fps)?;
        let (train, test) = (&split.train[0], &split.test[0]);
        let rec = &self.recognizer.model;
        let capsules = Capsules::fit_all(self.bodies);
        let spans = trial_spans(self.o, self.dir, fps)?;
        let train_falls: Vec<Fall> =
            train.iter().map(|s| Fall { frames: &s.frames, phases: &spans[&s.trial] }).collect();
        let train_features = features(rec, &train_falls);
        let heads = head_names(self.o);
        let reps = self.repetitions.max(1);
        let mut rows = Vec::new();

        let real_clip = |s: &PhaseSample, frames: &[Frame]| {
            let mut clip = data::decode_clip(&s.trial, frames, fps);
            clip.source = crate::motion::clip::ClipSource::Synthetic;
            let labels = self.o.unflatten(&s.labels);
            clip.phases = spans[&s.trial]
                .iter()
                .zip(&self.o.phases)
                .enumerate()
                .map(|(p, (&(start, end), ph))| crate::motion::clip::PhaseSpan {
                    phase: ph.name.clone(),
                    start,
                    end,
                    labels: self.o.phase_labels(&labels, p),
                })
                .collect();
            clip
        };
        for (name, sigma) in [
            ("Real (held-out vs training trials)", None),
            ("Real, smoothed in time (diagnostic)", Some(1.5f32)),
        ] {
            progress(name);
            let drawn: Vec<Drawn> = test
                .iter()
                .map(|s| {
                    let frames = sigma.map_or_else(|| s.frames.clone(), |sg| smoothed(&s.frames, sg));
                    Drawn {
                        depth_before_settling: 0.0,
                        clip: real_clip(s, &frames),
                        frames,
                        phases: spans[&s.trial].clone(),
                        labels: s.labels.clone(),
                        body: split.bodies[&s.trial],
                    }
                })
                .collect();
            let mut row = self.score(name, &[drawn], &train_features, &capsules);
            row.diagnostic = sigma.is_some();
            if sigma.is_none() {
                // Plausibility of the real data: all trials, training and held out.
                let all: Vec<_> = train
                    .iter()
                    .chain(test.iter())
                    .map(|s| {
                        let k = split.bodies[&s.trial];
                        plausibility::measure(&real_clip(s, &s.frames), &self.bodies[&k], &capsules[&k])
                    })
                    .collect();
                row.plausibility = plausibility::summarise(&all);
            }
            rows.push(row);
        }

        for m in models {
            let mut variants: Vec<(String, Draw, usize, bool)> =
                vec![(m.name.clone(), Draw::Prior { temperature: 1.0 }, reps, false)];
            if let Some((k, critic)) = m.best_of {
                variants.push((
                    format!(
                        "{}, best of {k} by the {}",
                        m.name,
                        if critic.reads_positions() { "positions reader" } else { "critic" }
                    ),
                    Draw::BestOf { k, critic },
                    // Half the repetitions: each costs k times the decoding.
                    (reps / 2).max(1),
                    false,
                ));
            }
            if m.diagnostics {
                variants.push((
                    format!("{}, temperature 0.5", m.name),
                    Draw::Prior { temperature: 0.5 },
                    reps.min(5),
                    true,
                ));
                variants.push((
                    format!("{}, temperature 0", m.name),
                    Draw::Prior { temperature: 0.0 },
                    1,
                    true,
                ));
                if m.seeds.iter().any(|s| s.vae.is_some()) {
                    variants.push((
                        format!("{}, held-out trials through the encoder's mean", m.name),
                        Draw::Reconstruct,
                        1,
                        true,
                    ));
                }
            }
            for (name, draw, n_reps, diagnostic) in variants {
                progress(&name);
                // The seeds side by side, a thread each (the machine has two cores).
                let per_seed: Vec<Row> = std::thread::scope(|scope| {
                    let handles: Vec<_> = m
                        .seeds
                        .iter()
                        .map(|sm| {
                            let (name, split, spans, train_features, capsules) =
                                (&name, &split, &spans, &train_features, &capsules);
                            scope.spawn(move || {
                                let sets: Vec<Vec<Drawn>> = match draw {
                                    Draw::Reconstruct => {
                                        vec![self.reconstruct(sm.weights, sm.vae?, test, split)]
                                    }
                                    _ => (0..n_reps)
                                        .map(|rep| {
                                            let stream = format!("{} {rep}", m.name);
                                            self.draw(sm.weights, draw, train, split, spans, &stream, fps)
                                        })
                                        .collect(),
                                };
                                let mut row = self.score(name, &sets, train_features, capsules);
                                row.seeds = vec![sm.seed];
                                Some(row)
                            })
                        })
                        .collect();
                    handles
                        .into_iter()
                        .filter_map(|h| h.join().expect("an evaluation thread panicked"))
                        .collect()
                });
                let mut row = combine_seeds(&name, per_seed);
                row.diagnostic = diagnostic;
                rows.push(row);
            }
        }
        Ok(Table { heads, repetitions: reps, generated_per_repetition: train.len(), rows })
    }

    /// One repetition of a model's falls: one for every training trial's label set, at that
    /// trial's phase lengths, settled on its body.
    #[allow(clippy::too_many_arguments)]
    fn draw(
        &self,
        w: &crate::vae::weights::Weights,
        draw: Draw,
        train: &[PhaseSample],
        split: &Split,
        spans: &BTreeMap<String, Vec<(usize, usize)>>,
        stream: &str,
        fps: f32,
    ) -> Vec<Drawn> {
        let device = Device::flex();
        let mut r = Rng::new(self.seed).fork(stream);
        train
            .iter()
            .map(|s| {
                let l = self.o.unflatten(&s.labels);
                let seeds: Vec<u64> = (0..self.o.phases.len()).map(|_| r.next_u64() % 1_000_000).collect();
                // The real trial's lengths, at the model's rate.
                let k = w.meta.fps / fps;
                let frames: Vec<Option<usize>> = spans[&s.trial]
                    .iter()
                    .map(|&(a, b)| Some((((b - a) as f32) * k).round().max(1.0) as usize))
                    .collect();
                let raw = match draw {
                    Draw::Prior { temperature } => {
                        crate::vae::inference::generate_fall(w, &l, &seeds, &frames, temperature, &device)
                    }
                    Draw::BestOf { k, critic } => crate::vae::inference::generate_fall_picked(
                        w,
                        Some(critic),
                        &l,
                        &seeds,
                        &frames,
                        1.0,
                        k,
                        &device,
                    ),
                    Draw::Reconstruct => unreachable!("reconstruction has its own path"),
                };
                let kind = split.bodies[&s.trial];
                let raw = raw.resample(fps);
                let depth = crate::vae::inference::floor_depths(&raw, &self.bodies[&kind])
                    .into_iter()
                    .fold(0.0, f32::max);
                let clip = crate::vae::inference::settle(&raw, &self.bodies[&kind]);
                Drawn {
                    depth_before_settling: depth,
                    frames: data::encode(&clip),
                    phases: clip.phases.iter().map(|p| (p.start, p.end)).collect(),
                    labels: s.labels.clone(),
                    clip,
                    body: kind,
                }
            })
            .collect()
    }

    /// The held-out trials through each phase's encoder mean and decoder (with the true
    /// initial pose), chained as generation chains them: what the model can express at best.
    fn reconstruct(
        &self,
        w: &crate::vae::weights::Weights,
        vae: &crate::vae::model::FallVae,
        test: &[PhaseSample],
        split: &Split,
    ) -> Vec<Drawn> {
        let device = Device::flex();
        let fps = w.meta.fps;
        let Ok(manifest) = crate::dataset::read_manifest(self.dir) else { return Vec::new() };
        test.iter()
            .filter_map(|s| {
                let entry = manifest.trials.iter().find(|t| t.trial == s.trial)?;
                let clip = crate::dataset::load_trial(self.o, self.dir, entry).ok()?.resample(fps);
                let rows = data::encode(&clip);
                let labels = self.o.unflatten(&s.labels);
                let samples: Vec<PhaseSample> = if w.meta.baseline {
                    vec![data::whole_sample(&s.trial, &clip, &labels)]
                } else {
                    data::phase_samples(self.o, &s.trial, &clip, &labels)
                };
                let mut phases: Vec<Vec<Frame>> = Vec::new();
                for (p, ps) in samples.iter().enumerate() {
                    let b = crate::vae::training::batch(&[ps], &device);
                    let pair = &vae.phases[p];
                    let latent = pair.encoder.encode(b.frames.clone(), b.pad.clone(), &b.labels);
                    let recon = pair.decoder.decode(
                        latent.mu,
                        &b.labels,
                        (!w.meta.baseline).then(|| b.initial.clone()),
                        b.pad,
                    );
                    // Placed where the real phase starts (phase samples are relative to it).
                    let start =
                        if p == 0 || w.meta.baseline { rows[0] } else { rows[clip.phases[p].start - 1] };
                    phases.push(crate::vae::inference::place_phase(
                        &recon.into_data().try_to_vec::<f32>().unwrap_or_default(),
                        &start,
                    ));
                }
                let lengths: Vec<usize> = clip.phases.iter().map(|p| p.end - p.start).collect();
                let raw = crate::vae::inference::assemble(&w.meta, &labels, &phases, &lengths);
                let kind = split.bodies[&s.trial];
                let raw = raw.resample(self.recognizer.meta.training.fps);
                let depth = crate::vae::inference::floor_depths(&raw, &self.bodies[&kind])
                    .into_iter()
                    .fold(0.0, f32::max);
                let settled = crate::vae::inference::settle(&raw, &self.bodies[&kind]);
                Some(Drawn {
                    depth_before_settling: depth,
                    frames: data::encode(&settled),
                    phases: settled.phases.iter().map(|p| (p.start, p.end)).collect(),
                    labels: s.labels.clone(),
                    clip: settled,
                    body: kind,
                })
            })
            .collect()
    }

    /// Scores repetitions of drawn falls: FID against the training trials, accuracy, diversity,
    /// multimodality over the repetitions; plausibility and signatures on the first.
    fn score(
        &self,
        name: &str,
        sets: &[Vec<Drawn>],
        train_features: &[Vec<f32>],
        capsules: &BTreeMap<BodyKind, Capsules>,
    ) -> Row {
        let rec = &self.recognizer.model;
        let heads = head_names(self.o).len();
        let (mut fids, mut accs, mut divs, mut mms) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut head_accs: Vec<Vec<f32>> = vec![Vec::new(); heads];
        let mut r = Rng::new(self.seed).fork(&format!("score {name}"));
        for set in sets {
            let refs: Vec<Fall> = set.iter().map(|d| Fall { frames: &d.frames, phases: &d.phases }).collect();
            let labels: Vec<Vec<usize>> = set.iter().map(|d| d.labels.clone()).collect();
            let feats = features(rec, &refs);
            let (per, all) = accuracy(&predict(rec, &refs), &labels);
            fids.push(metrics::fid(&feats, train_features));
            accs.push(all);
            for (h, a) in per.into_iter().enumerate() {
                head_accs[h].push(a);
            }
            divs.push(metrics::diversity(&feats, 200, &mut r));
            mms.push(metrics::multimodality(&feats, &labels, 20, &mut r));
        }
        let first = sets.first().map(Vec::as_slice).unwrap_or(&[]);
        let plaus: Vec<_> = first
            .iter()
            .map(|d| plausibility::measure(&d.clip, &self.bodies[&d.body], &capsules[&d.body]))
            .collect();
        let fixed = |xs: &[f32]| {
            if xs.len() > 1 {
                metrics::interval(xs)
            } else {
                Interval { mean: xs.first().copied().unwrap_or(0.0), ci95: 0.0 }
            }
        };
        Row {
            name: name.to_string(),
            fid: fixed(&fids),
            accuracy: fixed(&accs),
            head_accuracy: head_accs.iter().map(|a| fixed(a)).collect(),
            diversity: fixed(&divs),
            multimodality: fixed(&mms),
            plausibility: plausibility::summarise(&plaus),
            signatures: signature_rates(first.iter().map(|d| (&d.clip, &self.bodies[&d.body]))),
            below_floor_before_settling: first.iter().filter(|d| d.depth_before_settling > 0.02).count()
                as f32
                / first.len().max(1) as f32,
            seeds: Vec::new(),
            range: None,
            diagnostic: false,
        }
    }
}
