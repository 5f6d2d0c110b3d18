//! The recognizer as the evaluation uses it: how it is trained (on the training split, with
//! the models' augmentation), its weights file, reading falls with it, and its accuracy on the
//! held-out real trials. The network itself is in `recognizer`.

use std::collections::BTreeMap;
use std::path::Path;

use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use serde::{Deserialize, Serialize};

use super::recognizer::{self, Fall, Recognizer, RecognizerConfig};
use super::{EvalError, trial_spans};
use crate::motion::body::{Body, BodyKind};
use crate::rng::Rng;
use crate::score::ontology::Ontology;
use crate::vae::data::{PhaseSample, Split};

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

pub(super) fn head_names(o: &Ontology) -> Vec<String> {
    o.groups().map(|(p, _, g)| format!("{}.{}", o.phases[p].name, g.name)).collect()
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
    let augmenter = crate::vae::augment::Augmenter::new(crate::vae::augment::AugmentConfig::default(), bodies, &split.bodies, train.iter());
    let ce = nn::loss::CrossEntropyLossConfig::new().init(&device);
    for epoch in 0..t.epochs {
        let mut r = Rng::new(t.seed).fork(&format!("recognizer epoch {epoch}"));
        // Burn's schedule is stepped from its start: once an epoch, not once a batch.
        let lr = crate::vae::training::cosine(t.learning_rate, 0.0, t.epochs, epoch);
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
        Ok(crate::vae::weights::Pair::write(path, &self.meta, &self.model, crate::vae::weights::Precision::Full)?)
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
