//! The evaluation (issue 6): the recognizer (training, its weights file, its held-out
//! accuracy), and the comparison table of real data and the trained models on recognizer
//! metrics and plausibility.

pub mod metrics;
pub mod plausibility;
pub mod recognizer;

use std::collections::BTreeMap;
use std::path::Path;

use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use serde::{Deserialize, Serialize};

use crate::body::{Body, BodyKind};
use crate::contact::Capsules;
use crate::ontology::Ontology;
use crate::rng::Rng;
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

fn head_names(o: &Ontology) -> Vec<String> {
    o.groups().map(|(p, _, g)| format!("{}.{}", o.phases[p].name, g.name)).collect()
}

/// Each trial's phase spans at `fps`.
pub fn trial_spans(
    o: &Ontology,
    dir: &Path,
    fps: f32,
) -> Result<BTreeMap<String, Vec<(usize, usize)>>, String> {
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
    let heads = labels.first().map_or(0, |l| l.len());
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
pub fn held_out(o: &Ontology, dir: &Path, model: &Recognizer, fps: f32) -> Result<HeldOut, String> {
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
) -> Result<RecognizerWeights, String> {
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
    let ce = burn::nn::loss::CrossEntropyLossConfig::new().init(&device);
    for epoch in 0..t.epochs {
        let mut r = Rng::new(t.seed).fork(&format!("recognizer epoch {epoch}"));
        let mut order: Vec<usize> = (0..train.len()).collect();
        for i in (1..order.len()).rev() {
            order.swap(i, r.below(i + 1));
        }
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
            let lr =
                t.learning_rate * 0.5 * (1.0 + (std::f64::consts::PI * epoch as f64 / t.epochs as f64).cos());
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
    let manifest = std::fs::read(dir.join("manifest.json")).map_err(|e| e.to_string())?;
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
    pub fn write(&self, path: &Path) -> Result<(), String> {
        use crate::vae::weights::{model_bytes, with_ext};
        std::fs::write(with_ext(path, "bin"), model_bytes(&self.model)?).map_err(|e| e.to_string())?;
        std::fs::write(
            with_ext(path, "json"),
            serde_json::to_string_pretty(&self.meta).map_err(|e| e.to_string())?,
        )
        .map_err(|e| e.to_string())
    }

    pub fn read(path: &Path) -> Result<RecognizerWeights, String> {
        let f = crate::vae::weights::Pair::read(path)?;
        let meta: RecognizerMeta = serde_json::from_str(&f.json)
            .map_err(|e| format!("{}: not recognizer metadata ({e})", f.json_name))?;
        let model = crate::vae::weights::load_into(
            meta.config.init(&Device::flex()),
            &f.bin_name,
            &f.json_name,
            f.bin,
        )?;
        Ok(RecognizerWeights { meta, model })
    }
}

/// One row of the table.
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
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Table {
    pub heads: Vec<String>,
    pub repetitions: usize,
    pub generated_per_repetition: usize,
    pub rows: Vec<Row>,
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

impl Evaluation<'_> {
    /// Runs it: the "Real" row (held-out trials against the training trials), then one row per
    /// named weights file. `progress` hears what is being done.
    pub fn run(
        &self,
        models: &[(String, &crate::vae::weights::Weights)],
        progress: &mut dyn FnMut(&str),
    ) -> Result<Table, String> {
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
        let mut rows = Vec::new();

        progress("real data");
        let test_falls: Vec<Fall> =
            test.iter().map(|s| Fall { frames: &s.frames, phases: &spans[&s.trial] }).collect();
        let test_features = features(rec, &test_falls);
        let test_labels: Vec<Vec<usize>> = test.iter().map(|s| s.labels.clone()).collect();
        let (per, all) = accuracy(&predict(rec, &test_falls), &test_labels);
        let fid = metrics::fid(&test_features, &train_features);
        let mut r = Rng::new(self.seed).fork("real");
        let reps = self.repetitions.max(1);
        let div: Vec<f32> = (0..reps).map(|_| metrics::diversity(&test_features, 200, &mut r)).collect();
        let mm: Vec<f32> =
            (0..reps).map(|_| metrics::multimodality(&test_features, &test_labels, 20, &mut r)).collect();
        let mut real_plaus = Vec::new();
        for s in train.iter().chain(test.iter()) {
            let k = split.bodies[&s.trial];
            let mut clip = data::decode_clip(&s.trial, &s.frames, fps);
            clip.phases = spans[&s.trial]
                .iter()
                .zip(&self.o.phases)
                .map(|(&(start, end), p)| crate::clip::PhaseSpan {
                    phase: p.name.clone(),
                    start,
                    end,
                    labels: Vec::new(),
                })
                .collect();
            real_plaus.push(plausibility::measure(&clip, &self.bodies[&k], &capsules[&k]));
        }
        rows.push(Row {
            name: "Real (held-out vs training trials)".into(),
            fid: Interval { mean: fid, ci95: 0.0 },
            accuracy: Interval { mean: all, ci95: 0.0 },
            head_accuracy: per.iter().map(|&a| Interval { mean: a, ci95: 0.0 }).collect(),
            diversity: metrics::interval(&div),
            multimodality: metrics::interval(&mm),
            plausibility: plausibility::summarise(&real_plaus),
        });

        let device = Device::flex();
        for (name, w) in models {
            progress(name);
            let (mut fids, mut accs, mut divs, mut mms) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            let mut head_accs: Vec<Vec<f32>> = vec![Vec::new(); heads.len()];
            let mut plaus = Vec::new();
            for rep in 0..reps {
                let mut r = Rng::new(self.seed).fork(&format!("{name} {rep}"));
                let mut falls: Vec<(Vec<Frame>, Vec<(usize, usize)>)> = Vec::with_capacity(train.len());
                let mut labels = Vec::with_capacity(train.len());
                for s in train {
                    // The training trials' label sets: generated and real share a distribution.
                    let mut l = self.o.default_labels();
                    let mut k = 0;
                    for (p, g, _) in self.o.groups() {
                        l.choices[p][g] = s.labels[k];
                        k += 1;
                    }
                    let seeds: Vec<u64> =
                        (0..self.o.phases.len()).map(|_| r.next_u64() % 1_000_000).collect();
                    let raw = crate::vae::inference::generate_fall(w, &l, &seeds, &[], 1.0, &device);
                    let kind = split.bodies[&s.trial];
                    let clip = crate::vae::inference::settle(&raw, &self.bodies[&kind]);
                    if rep == 0 {
                        plaus.push(plausibility::measure(&clip, &self.bodies[&kind], &capsules[&kind]));
                    }
                    falls.push((data::encode(&clip), clip.phases.iter().map(|p| (p.start, p.end)).collect()));
                    labels.push(s.labels.clone());
                }
                let refs: Vec<Fall> = falls.iter().map(|(f, p)| Fall { frames: f, phases: p }).collect();
                let feats = features(rec, &refs);
                let (per, all) = accuracy(&predict(rec, &refs), &labels);
                fids.push(metrics::fid(&feats, &train_features));
                accs.push(all);
                for (h, a) in per.into_iter().enumerate() {
                    head_accs[h].push(a);
                }
                divs.push(metrics::diversity(&feats, 200, &mut r));
                mms.push(metrics::multimodality(&feats, &labels, 20, &mut r));
            }
            rows.push(Row {
                name: name.clone(),
                fid: metrics::interval(&fids),
                accuracy: metrics::interval(&accs),
                head_accuracy: head_accs.iter().map(|a| metrics::interval(a)).collect(),
                diversity: metrics::interval(&divs),
                multimodality: metrics::interval(&mms),
                plausibility: plausibility::summarise(&plaus),
            });
        }
        Ok(Table { heads, repetitions: reps, generated_per_repetition: train.len(), rows })
    }
}

impl Table {
    /// The table as a picture: FID, all-heads accuracy and diversity per row, with intervals.
    pub fn svg(&self) -> String {
        let names: Vec<&str> = self.rows.iter().map(|r| r.name.as_str()).collect();
        let col =
            |f: &dyn Fn(&Row) -> Interval| self.rows.iter().map(|r| f(r)).map(|i| (i.mean, i.ci95)).collect();
        crate::plot::bar_panels(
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

    /// The table as Markdown: the recognizer metrics, per-head accuracy, plausibility.
    pub fn markdown(&self) -> String {
        let iv = |i: &Interval, d: usize| {
            if i.ci95 > 0.0 {
                format!("{:.*} ± {:.*}", d, i.mean, d, i.ci95)
            } else {
                format!("{:.*}", d, i.mean)
            }
        };
        let mut s = String::new();
        s += "| | FID ↓ | Accuracy, all heads ↑ | Diversity → | Multimodality → |\n|---|---|---|---|---|\n";
        for r in &self.rows {
            s += &format!(
                "| {} | {} | {} | {} | {} |\n",
                r.name,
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
            s += &format!("| {} |", r.name);
            for a in &r.head_accuracy {
                s += &format!(" {} |", iv(a, 2));
            }
            s += "\n";
        }
        s += "\nPlausibility (means over clips; for the models, the first repetition's falls)\n\n";
        s += "| | floor depth (m) ↓ | self-penetration (m) ↓ | foot slide (m/s) ↓ | frames beyond joint limits ↓ | jerk (m/s³) ↓ | boundary jump (× typical step) ↓ | ends lying still ↑ |\n|---|---|---|---|---|---|---|---|\n";
        for r in &self.rows {
            let p = &r.plausibility;
            s += &format!(
                "| {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.1} | {:.2} | {:.2} |\n",
                r.name,
                p.floor_depth,
                p.self_depth,
                p.foot_slide,
                p.limit_frames,
                p.jerk,
                p.boundary_jump,
                p.ends_lying_still
            );
        }
        s
    }
}
