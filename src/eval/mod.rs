//! The evaluation (issue 6): the recognizer (training, its weights file, its held-out
//! accuracy), and the comparison table of real data and the trained models on recognizer
//! metrics and plausibility.

pub mod generated;
pub mod metrics;
pub mod models;
pub mod plausibility;
pub mod recognizer;

use std::collections::BTreeMap;
use std::path::Path;

use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use serde::{Deserialize, Serialize};

use crate::motion::body::{Body, BodyKind};
use crate::motion::contact::Capsules;
use crate::rng::Rng;
use crate::score::ontology::Ontology;
use crate::vae::data::{self, Frame, PhaseSample, Split};
use metrics::Interval;
use plausibility::PlausibilitySummary;
use recognizer::{Fall, Recognizer, RecognizerConfig};

/// How the recognizer is trained.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecognizerTraining {
    pub epochs: usize,
    pub batch: usize,
    pub learning_rate: f64,
    pub seed: u64,
    /// Frames a second the falls are seen at (the models' rate).
    pub fps: f32,
}

impl Default for RecognizerTraining {
    fn default() -> Self {
        RecognizerTraining { epochs: 80, batch: 16, learning_rate: 2e-3, seed: 11, fps: 15.0 }
    }
}

/// What `weights/recognizer.json` holds beside the weights.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RecognizerMeta {
    pub config: RecognizerConfig,
    pub training: RecognizerTraining,
    /// "phase.group" of each head, in order.
    pub heads: Vec<String>,
    /// Per-head accuracy on the held-out real trials.
    pub held_out_accuracy: Vec<f32>,
    pub data_hash: String,
    pub training_seconds: f32,
}

pub struct RecognizerWeights {
    pub meta: RecognizerMeta,
    pub model: Recognizer,
}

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

fn head_names(o: &Ontology) -> Vec<String> {
    o.groups().map(|(p, _, g)| format!("{}.{}", o.phases[p].name, g.name)).collect()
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

/// Recognizer features of falls, [N][C].
pub fn features(model: &Recognizer, falls: &[Fall]) -> Vec<Vec<f32>> {
    let device = Device::flex();
    let mut out = Vec::with_capacity(falls.len());
    for chunk in falls.chunks(16) {
        let (x, m) = recognizer::batch(chunk, model.phases(), &device);
        let f = model.features(x, m);
        let [b, c] = f.dims();
        let v: Vec<f32> = f.into_data().try_to_vec::<f32>().unwrap_or_default();
        out.extend((0..b).map(|i| v[i * c..(i + 1) * c].to_vec()));
    }
    out
}

/// Each head's predicted value for falls, [N][heads].
pub fn predict(model: &Recognizer, falls: &[Fall]) -> Vec<Vec<usize>> {
    let device = Device::flex();
    let mut out = Vec::with_capacity(falls.len());
    for chunk in falls.chunks(16) {
        let (x, m) = recognizer::batch(chunk, model.phases(), &device);
        let heads = model.heads(model.features(x, m));
        let preds: Vec<Vec<i64>> =
            heads.into_iter().map(|h| h.argmax(1).into_data().iter::<i64>().collect()).collect();
        for i in 0..chunk.len() {
            out.push(preds.iter().map(|p| p[i] as usize).collect());
        }
    }
    out
}

/// Per-head accuracy of predictions against labels.
pub fn accuracy(pred: &[Vec<usize>], labels: &[Vec<usize>]) -> (Vec<f32>, f32) {
    let heads = labels.first().map_or(0, Vec::len);
    let n = labels.len().max(1) as f32;
    let per: Vec<f32> = (0..heads)
        .map(|h| pred.iter().zip(labels).filter(|(p, l)| p[h] == l[h]).count() as f32 / n)
        .collect();
    let all = pred.iter().zip(labels).filter(|(p, l)| p == l).count() as f32 / n;
    (per, all)
}

/// The recognizer read on the held-out real trials: per-head accuracy and, per head, a
/// confusion matrix (row: the true value, column: the predicted one).
pub struct HeldOut {
    pub accuracy: Vec<f32>,
    pub confusion: Vec<Vec<Vec<usize>>>,
    /// Each misread: the trial, its labels, the head, the true and the predicted value.
    pub misreads: Vec<Misread>,
}

pub struct Misread {
    pub trial: String,
    pub labels: String,
    pub head: usize,
    pub truth: String,
    pub predicted: String,
}

/// Measures a recognizer on the dataset's held-out trials.
pub fn held_out(o: &Ontology, dir: &Path, model: &Recognizer, fps: f32) -> Result<HeldOut, EvalError> {
    let split = Split::load(o, dir, true, fps)?;
    Ok(read_trials(o, model, &split.test[0], &trial_spans(o, dir, fps)?))
}

/// The recognizer's reading of whole-fall samples (`spans`: each trial's phases).
fn read_trials(
    o: &Ontology,
    model: &Recognizer,
    test: &[PhaseSample],
    spans: &BTreeMap<String, Vec<(usize, usize)>>,
) -> HeldOut {
    let falls: Vec<Fall> =
        test.iter().map(|s| Fall { frames: &s.frames, phases: &spans[&s.trial] }).collect();
    let labels: Vec<Vec<usize>> = test.iter().map(|s| s.labels.clone()).collect();
    let pred = predict(model, &falls);
    let (accuracy, _) = accuracy(&pred, &labels);
    let groups: Vec<_> = o.groups().map(|(_, _, g)| g).collect();
    let confusion = groups
        .iter()
        .enumerate()
        .map(|(h, g)| {
            let mut m = vec![vec![0; g.values.len()]; g.values.len()];
            for (p, l) in pred.iter().zip(&labels) {
                m[l[h]][p[h]] += 1;
            }
            m
        })
        .collect();
    let mut misreads = Vec::new();
    for ((s, p), l) in test.iter().zip(&pred).zip(&labels) {
        for (h, g) in groups.iter().enumerate() {
            if p[h] != l[h] {
                misreads.push(Misread {
                    trial: s.trial.clone(),
                    labels: o.describe(&o.unflatten(&s.labels)),
                    head: h,
                    truth: g.values[l[h]].name.clone(),
                    predicted: g.values[p[h]].name.clone(),
                });
            }
        }
    }
    HeldOut { accuracy, confusion, misreads }
}

/// Trains the recognizer on the training split (with the models' augmentation) and measures
/// it on the held-out trials.
pub fn train_recognizer(
    o: &Ontology,
    dir: &Path,
    bodies: &BTreeMap<BodyKind, Body>,
    t: &RecognizerTraining,
    progress: &mut dyn FnMut(usize, f32, f32),
) -> Result<RecognizerWeights, EvalError> {
    let started = std::time::Instant::now();
    let split = Split::load(o, dir, true, t.fps)?;
    let (train, test) = (&split.train[0], &split.test[0]);
    let heads: Vec<usize> = o.groups().map(|(_, _, g)| g.values.len()).collect();
    let head_phases: Vec<usize> = o.groups().map(|(p, _, _)| p).collect();
    let config = RecognizerConfig::new(heads.clone(), head_phases, o.phases.len());
    let spans = trial_spans(o, dir, t.fps)?;
    let device = Device::flex().autodiff();
    device.seed(t.seed);
    let mut model = config.init(&device);
    let mut optim = AdamConfig::new().init();
    let augmenter = data::Augmenter::new(data::AugmentConfig::default(), bodies, &split.bodies, train.iter());
    let ce = nn::loss::CrossEntropyLossConfig::new().init(&device);
    for epoch in 0..t.epochs {
        let mut r = Rng::new(t.seed).fork(&format!("recognizer epoch {epoch}"));
        let order = r.permutation(train.len());
        let (mut loss_sum, mut correct, mut seen) = (0.0, 0usize, 0usize);
        for chunk in order.chunks(t.batch) {
            let samples: Vec<PhaseSample> = chunk
                .iter()
                .map(|&i| augmenter.augment(&train[i], &mut r).unwrap_or_else(|| train[i].clone()))
                .collect();
            let falls: Vec<Fall> =
                samples.iter().map(|s| Fall { frames: &s.frames, phases: &spans[&s.trial] }).collect();
            let (x, m) = recognizer::batch(&falls, o.phases.len(), &device);
            let logits = model.heads(model.features(x, m));
            let mut loss: Option<Tensor<1>> = None;
            for (h, l) in logits.iter().enumerate() {
                let target: Vec<i64> = samples.iter().map(|s| s.labels[h] as i64).collect();
                let target = Tensor::<1, Int>::from_data(TensorData::new(target, [samples.len()]), &device);
                let pred: Vec<i64> = l.clone().argmax(1).into_data().iter::<i64>().collect();
                correct += pred.iter().zip(&samples).filter(|(p, s)| **p as usize == s.labels[h]).count();
                seen += samples.len();
                let term = ce.forward(l.clone(), target);
                loss = Some(match loss {
                    Some(x) => x + term,
                    None => term,
                });
            }
            let loss = loss.expect("heads");
            loss_sum += loss.clone().into_scalar::<f32>();
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            let lr = crate::vae::training::cosine(t.learning_rate, 0.0, t.epochs, epoch);
            model = optim.step(lr, model, grads);
        }
        progress(
            epoch + 1,
            loss_sum / order.len().div_ceil(t.batch) as f32,
            correct as f32 / seen.max(1) as f32,
        );
    }
    let model = model.valid();
    let per = read_trials(o, &model, test, &spans).accuracy;
    let manifest = crate::error::read(&dir.join("manifest.json"))?;
    Ok(RecognizerWeights {
        meta: RecognizerMeta {
            config,
            training: t.clone(),
            heads: head_names(o),
            held_out_accuracy: per,
            data_hash: crate::vae::weights::fnv(&manifest),
            training_seconds: started.elapsed().as_secs_f32(),
        },
        model,
    })
}

impl RecognizerWeights {
    pub fn write(&self, path: &Path) -> Result<(), EvalError> {
        Ok(crate::vae::weights::Pair::write(path, &self.meta, &self.model)?)
    }

    pub fn read(path: &Path) -> Result<RecognizerWeights, EvalError> {
        let f = crate::vae::weights::Pair::read(path)?;
        let meta: RecognizerMeta = crate::vae::weights::parse_meta(&f.json_name, "recognizer", &f.json)?;
        let model = crate::vae::weights::load_into(
            meta.config.init(&Device::flex()),
            &f.bin_name,
            &f.json_name,
            f.bin,
        )?;
        Ok(RecognizerWeights { meta, model })
    }
}

/// One row of the table. For a model trained with several seeds, each interval's mean is the
/// mean over seeds, its ± the mean of the seeds' sampling intervals, and `range` the lowest
/// and highest seed's mean.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Row {
    pub name: String,
    pub fid: Interval,
    /// All heads right at once.
    pub accuracy: Interval,
    pub head_accuracy: Vec<Interval>,
    pub diversity: Interval,
    pub multimodality: Interval,
    pub plausibility: PlausibilitySummary,
    /// Share of falls whose label signature passes (`dataset::check`), per signature
    /// (the first repetition's falls).
    #[serde(default)]
    pub signatures: BTreeMap<String, f32>,
    /// Share of falls whose skin went more than 2 cm below the floor before settling.
    #[serde(default)]
    pub below_floor_before_settling: f32,
    /// Training seeds behind the row (empty for real data).
    #[serde(default)]
    pub seeds: Vec<u64>,
    /// Lowest and highest seed mean of FID, all-heads accuracy and diversity.
    #[serde(default)]
    pub range: Option<SeedRange>,
    /// A diagnostic row (not one of the compared models' plain sampling).
    #[serde(default)]
    pub diagnostic: bool,
}

#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct SeedRange {
    pub fid: (f32, f32),
    pub accuracy: (f32, f32),
    pub diversity: (f32, f32),
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Table {
    pub heads: Vec<String>,
    pub repetitions: usize,
    pub generated_per_repetition: usize,
    pub rows: Vec<Row>,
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
    let mut tally: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    for (clip, body) in clips {
        for m in crate::dataset::check::signature_measures(body, clip) {
            let e = tally.entry(signature_key(&m, clip)).or_default();
            e.0 += usize::from(m.pass);
            e.1 += 1;
        }
    }
    tally.into_iter().map(|(k, (p, n))| (k, p as f32 / n.max(1) as f32)).collect()
}

/// The label signatures of every dataset trial at `fps` (the rate falls are generated at).
pub fn real_signature_rates(
    o: &Ontology,
    dir: &Path,
    bodies: &BTreeMap<BodyKind, Body>,
    fps: f32,
) -> Result<BTreeMap<String, f32>, EvalError> {
    let m = crate::dataset::read_manifest(dir)?;
    let mut clips = Vec::new();
    for t in &m.trials {
        clips.push((crate::dataset::load_trial(o, dir, t)?.resample(fps), t.body));
    }
    Ok(signature_rates(clips.iter().map(|(c, k)| (c, &bodies[k]))))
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
        let capsules: BTreeMap<BodyKind, Capsules> =
            self.bodies.iter().map(|(k, b)| (*k, Capsules::fit(b))).collect();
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
                    format!("{}, best of {k} by the critic", m.name),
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

/// A model's rows over its training seeds: means over seeds, the seeds' mean sampling
/// interval, and the range of the seed means.
fn combine_seeds(name: &str, rows: Vec<Row>) -> Row {
    if rows.len() == 1 {
        let mut r = rows.into_iter().next().expect("one row");
        r.name = name.to_string();
        return r;
    }
    let n = rows.len().max(1) as f32;
    let avg = |f: &dyn Fn(&Row) -> Interval| Interval {
        mean: rows.iter().map(|r| f(r).mean).sum::<f32>() / n,
        ci95: rows.iter().map(|r| f(r).ci95).sum::<f32>() / n,
    };
    let span = |f: &dyn Fn(&Row) -> f32| {
        rows.iter().map(f).fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)))
    };
    let heads = rows.first().map_or(0, |r| r.head_accuracy.len());
    let mut signatures: BTreeMap<String, f32> = BTreeMap::new();
    for r in &rows {
        for (k, v) in &r.signatures {
            *signatures.entry(k.clone()).or_default() += v / n;
        }
    }
    Row {
        name: name.to_string(),
        fid: avg(&|r| r.fid),
        accuracy: avg(&|r| r.accuracy),
        head_accuracy: (0..heads).map(|h| avg(&|r| r.head_accuracy[h])).collect(),
        diversity: avg(&|r| r.diversity),
        multimodality: avg(&|r| r.multimodality),
        plausibility: plausibility::mean_of(&rows.iter().map(|r| r.plausibility.clone()).collect::<Vec<_>>()),
        signatures,
        below_floor_before_settling: rows.iter().map(|r| r.below_floor_before_settling).sum::<f32>() / n,
        seeds: rows.iter().flat_map(|r| r.seeds.clone()).collect(),
        range: Some(SeedRange {
            fid: span(&|r| r.fid.mean),
            accuracy: span(&|r| r.accuracy.mean),
            diversity: span(&|r| r.diversity.mean),
        }),
        diagnostic: false,
    }
}

impl Table {
    /// The table as a picture: FID, all-heads accuracy and diversity per row, with intervals.
    pub fn svg(&self) -> String {
        let names: Vec<&str> = self.rows.iter().map(|r| r.name.as_str()).collect();
        let col = |f: &dyn Fn(&Row) -> Interval| self.rows.iter().map(f).map(|i| (i.mean, i.ci95)).collect();
        crate::figures::plot::bar_panels(
            &format!("fallgen evaluation ({} repetitions, recognizer features)", self.repetitions),
            &names,
            &[
                ("FID (lower is better)", col(&|r| r.fid)),
                ("accuracy, all heads (higher)", col(&|r| r.accuracy)),
                ("diversity (near real)", col(&|r| r.diversity)),
                ("multimodality (near real)", col(&|r| r.multimodality)),
            ],
        )
    }

    /// The table as Markdown: the recognizer metrics, per-head accuracy, plausibility, the
    /// label signatures. Diagnostic rows are in italics.
    pub fn markdown(&self) -> String {
        let iv = |i: &Interval, d: usize| {
            if i.ci95 > 0.0 {
                format!("{:.*} ± {:.*}", d, i.mean, d, i.ci95)
            } else {
                format!("{:.*}", d, i.mean)
            }
        };
        let span = |r: (f32, f32), d: usize| format!(" [{:.*}–{:.*}]", d, r.0, d, r.1);
        let name = |r: &Row| {
            let seeds = if r.seeds.len() > 1 {
                format!(" (seeds {})", r.seeds.iter().map(ToString::to_string).collect::<Vec<_>>().join(", "))
            } else if r.seeds.len() == 1 {
                format!(" (seed {})", r.seeds[0])
            } else {
                String::new()
            };
            if r.diagnostic { format!("*{}{seeds}*", r.name) } else { format!("{}{seeds}", r.name) }
        };
        let mut s = String::new();
        s += "| | FID ↓ | Accuracy, all heads ↑ | Diversity → | Multimodality → |\n|---|---|---|---|---|\n";
        for r in &self.rows {
            let (fr, ar, dr) = r.range.map_or((String::new(), String::new(), String::new()), |x| {
                (span(x.fid, 1), span(x.accuracy, 3), span(x.diversity, 2))
            });
            s += &format!(
                "| {} | {}{fr} | {}{ar} | {}{dr} | {} |\n",
                name(r),
                iv(&r.fid, 2),
                iv(&r.accuracy, 3),
                iv(&r.diversity, 2),
                iv(&r.multimodality, 2)
            );
        }
        s += "\nPer-head accuracy ↑\n\n| |";
        for h in &self.heads {
            s += &format!(" {h} |");
        }
        s += "\n|---|";
        s += &"---|".repeat(self.heads.len());
        s += "\n";
        for r in &self.rows {
            s += &format!("| {} |", name(r));
            for a in &r.head_accuracy {
                s += &format!(" {} |", iv(a, 2));
            }
            s += "\n";
        }
        s += "\nPlausibility (means over clips; for the models, the first repetition's falls)\n\n";
        s += "| | floor depth (m) ↓ | self-penetration (m) ↓ | foot slide (m/s) ↓ | frames beyond joint limits ↓ | jerk (m/s³) | boundary jump (× typical step) ↓ | ends lying still ↑ | > 2 cm below the floor before settling ↓ |\n|---|---|---|---|---|---|---|---|---|\n";
        for r in &self.rows {
            let p = &r.plausibility;
            s += &format!(
                "| {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.1} | {:.2} | {:.2} | {:.2} |\n",
                name(r),
                p.floor_depth,
                p.self_depth,
                p.foot_slide,
                p.limit_frames,
                p.jerk,
                p.boundary_jump,
                p.ends_lying_still,
                r.below_floor_before_settling
            );
        }
        let keys: Vec<&String> = {
            let mut k: Vec<&String> = self.rows.iter().flat_map(|r| r.signatures.keys()).collect();
            k.sort();
            k.dedup();
            k
        };
        if !keys.is_empty() {
            s += "\nLabel signatures (`dataset check`'s measures, read at the models' 15 fps): share of falls asked for that value whose signature passes ↑\n\n| |";
            for k in &keys {
                s += &format!(" {k} |");
            }
            s += "\n|---|";
            s += &"---|".repeat(keys.len());
            s += "\n";
            for r in &self.rows {
                s += &format!("| {} |", name(r));
                for k in &keys {
                    s += &r.signatures.get(*k).map_or(" – |".to_string(), |v| format!(" {v:.2} |"));
                }
                s += "\n";
            }
        }
        s
    }
}
