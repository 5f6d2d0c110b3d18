//! One training run with its files: a config file in; the shipped pair (`OUT.bin`, `OUT.json`),
//! the whole model (`OUT.vae.*`) and the loss log (`OUT.csv`) out; checkpoints on the way
//! (`OUT.ckpt.*`) and resuming from them. What the run says while it goes is the caller's
//! business, through a [`Sink`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use burn::prelude::*;

use super::{Extras, Hooks, LogRow, TrainFile};
use crate::error;
use crate::motion::body::{Body, BodyKind};
use crate::score::ontology::Ontology;
use crate::vae::VaeError;
use crate::vae::data::{self, Split};
use crate::vae::weights::{self, Weights, WeightsMeta, with_ext};

/// What a run tells whoever started it.
pub trait Sink {
    /// The run goes on from a checkpoint: with its optimisers' states too (`optimisers` Ok, so
    /// exactly as if it had not stopped), or with fresh Adam moments, and why.
    fn resumed(&mut self, _epoch: usize, _checkpoint: &Path, _optimisers: Result<(), &VaeError>) {}
    /// An epoch is done.
    fn epoch(&mut self, _row: &LogRow, _progress: &Progress) {}
    /// A checkpoint was written, or could not be (the run goes on either way).
    fn checkpoint(&mut self, _epoch: usize, _path: &Path, _written: Result<(), &VaeError>) {}
}

/// Where a run stands after an epoch.
pub struct Progress {
    pub epochs: usize,
    /// Optimiser steps an epoch, over all phases.
    pub steps_per_epoch: usize,
    /// At the pace of the epochs so far.
    pub seconds_left: f32,
}

/// A training run, set up: the config, the data split, the bodies and the model to train.
pub struct Run<'a> {
    pub config_name: String,
    pub file: TrainFile,
    pub out: PathBuf,
    pub baseline: bool,
    pub split: Split,
    pub bodies: &'a BTreeMap<BodyKind, Body>,
    pub device: Device,
    /// Threads sharing the phases' steps (`Hooks::workers`; None: as many as cores).
    pub workers: Option<usize>,
    meta: WeightsMeta,
}

/// What a finished run wrote.
pub struct Trained {
    pub meta: WeightsMeta,
    /// `OUT` (the pair is `OUT.bin` and `OUT.json`).
    pub out: PathBuf,
}

/// The loss log's columns, in the order `LogRow` serialises them.
fn csv_row(w: &mut csv::Writer<Vec<u8>>, row: &LogRow) {
    w.serialize(row).expect("a log row is plain numbers");
}

impl<'a> Run<'a> {
    /// Reads the config (`epochs` overrides its count) and the dataset in `dir`; `device` is
    /// the autodiff device it trains on.
    pub fn new(
        config: &Path,
        out: &Path,
        baseline: bool,
        dir: &Path,
        bodies: &'a BTreeMap<BodyKind, Body>,
        epochs: Option<usize>,
        device: Device,
    ) -> Result<Run<'a>, VaeError> {
        let config_name = config.display().to_string();
        let mut file = TrainFile::from_toml(&config_name, &error::read_to_string(config)?)?;
        if let Some(e) = epochs {
            file.train.epochs = e;
        }
        let (lr, end) = (file.train.learning_rate, file.train.final_learning_rate.unwrap_or(0.0));
        if !(lr > 0.0 && lr <= 1.0 && (0.0..=lr).contains(&end)) {
            return Err(VaeError::Settings {
                file: config_name,
                what: format!("learning rates {lr} to {end}: need 0 < final <= start <= 1"),
            });
        }
        if file.train.critic_weight > 0.0 && file.train.critic.is_none() {
            return Err(VaeError::Settings {
                file: config_name,
                what: "critic_weight > 0 needs a critic".into(),
            });
        }
        let o = Ontology::falls();
        let split = Split::load(&o, dir, baseline, file.model.fps)?;
        let groups = crate::vae::model::VaeConfig::groups_for(&o, baseline);
        let variant = if baseline {
            "baseline".to_string()
        } else {
            format!("{:?}", file.model.combine).to_lowercase()
        };
        let manifest = error::read(&dir.join("manifest.json"))?;
        let meta = WeightsMeta {
            format: weights::FORMAT,
            variant,
            ontology: o.clone(),
            baseline,
            groups,
            settings: file.clone(),
            fps: file.model.fps,
            durations: data::DurationStats::from_samples(&o, &split.train_phases),
            start_frame: split.start_frame(),
            data_hash: weights::fnv(&manifest),
            final_losses: None,
            held_out_joint_error_mm: None,
            training_seconds: 0.0,
        };
        Ok(Run { config_name, file, out: out.to_path_buf(), baseline, split, bodies, device, workers: None, meta })
    }

    /// The critics the label loss reads, when the config asks for them.
    fn critics(&self) -> Result<Vec<crate::vae::critic::Critic>, VaeError> {
        let t = &self.file.train;
        if t.critic_weight <= 0.0 {
            return Ok(Vec::new());
        }
        t.critic
            .iter()
            .chain(&t.critic_ensemble)
            .map(|path| {
                let c = crate::vae::critic::CriticWeights::read(Path::new(path), &self.device)?;
                if c.meta.groups != self.meta.groups {
                    return Err(VaeError::Groups {
                        file: format!("{path}.json (the critic)"),
                        found: c.meta.groups,
                        expected: self.meta.groups.clone(),
                    });
                }
                Ok(c.model.no_grad())
            })
            .collect()
    }

    fn augmenter(&self) -> crate::vae::augment::Augmenter<'_> {
        crate::vae::augment::Augmenter::new(
            crate::vae::augment::AugmentConfig {
                keep_still: self.file.train.augment_keeps_still,
                ..Default::default()
            },
            self.bodies,
            &self.split.bodies,
            self.split.train.iter().flatten(),
        )
    }

    /// The model's phases by name (none for the baseline's one pair).
    fn phase_names(&self) -> Vec<String> {
        if self.baseline { Vec::new() } else { self.meta.ontology.phases.iter().map(|p| p.name.clone()).collect() }
    }

    /// What the loss terms read besides the batch, for training and for the profile alike.
    fn extras<'s>(
        &self,
        skin: &'s crate::vae::kinematics::SkinSample,
        critics: &'s [crate::vae::critic::Critic],
        phase_names: &'s [String],
    ) -> Extras<'s> {
        Extras {
            skin: Some(skin),
            critics,
            fps: self.file.model.fps,
            sides: super::EndSides::of(&self.meta.ontology),
            phase_names,
        }
    }

    /// The skin losses look at a sample of the male body's vertices (the reference's size).
    fn skin(&self) -> crate::vae::kinematics::SkinSample {
        crate::vae::kinematics::SkinSample::new(
            &self.bodies[&BodyKind::Male],
            self.file.train.vertex_stride,
            &self.device,
        )
    }

    /// Trains, from scratch or (`resume`) from `OUT.ckpt`, and writes the run's files.
    pub fn train(self, resume: bool, sink: &mut dyn Sink) -> Result<Trained, VaeError> {
        self.device.seed(self.file.train.seed);
        let mut model = self.file.vae_config(self.meta.groups.clone()).init(&self.device);
        let ckpt = with_ext(&self.out, "ckpt");
        let mut log = csv::WriterBuilder::new().has_headers(true).from_writer(Vec::new());
        let mut first_epoch = 0;
        let mut seconds_before = 0.0;
        let mut last_row = None;
        let mut optimizers = Vec::new();
        if resume {
            let (m, full) = weights::read_checkpoint(&ckpt, &self.device).map_err(|e| match e {
                // The one failure worth its own words: there is nothing to go on from.
                VaeError::Io(io) if io.source.kind() == std::io::ErrorKind::NotFound => VaeError::Settings {
                    file: io.path.display().to_string(),
                    what: "no checkpoint to resume from (one is written every `checkpoint_every` epochs)".into(),
                },
                e => e,
            })?;
            if m.settings.model != self.file.model
                || m.data_hash != self.meta.data_hash
                || m.baseline != self.baseline
            {
                return Err(VaeError::Settings {
                    file: ckpt.display().to_string(),
                    what: "made with another model config or dataset: cannot resume from it".into(),
                });
            }
            first_epoch = m.final_losses.as_ref().map_or(0, |r| r.epoch);
            seconds_before = m.training_seconds;
            model = full;
            // The log so far, each row again (the header comes with the first).
            let text = error::read_to_string(&with_ext(&ckpt, "csv"))?;
            for row in csv::Reader::from_reader(text.as_bytes()).deserialize::<LogRow>() {
                let row = row.map_err(|e| VaeError::Settings {
                    file: with_ext(&ckpt, "csv").display().to_string(),
                    what: format!("not a loss log ({e})"),
                })?;
                csv_row(&mut log, &row);
                last_row = Some(row);
            }
            // The optimisers' states, where the checkpoint has them and they are its; else the
            // run goes on from its weights with fresh moments, and says why: the checkpoint is
            // still worth going on from.
            let read = read_optimizers(&ckpt, first_epoch, model.phases.len()).map(|o| optimizers = o);
            sink.resumed(first_epoch, &ckpt, read.as_ref().copied());
        }
        let augmenter = self.augmenter();
        let augment = |s: &data::PhaseSample, r: &mut crate::rng::Rng| augmenter.augment(s, r);
        let skin = self.skin();
        let critics = self.critics()?;
        let steps_per_epoch: usize =
            self.split.train.iter().map(|p| p.len().div_ceil(self.file.train.batch.max(1))).sum();
        let epochs = self.file.train.epochs;
        let started = std::time::Instant::now();
        let last_row = std::cell::RefCell::new(last_row);
        let log = std::cell::RefCell::new(log);
        let sink = std::cell::RefCell::new(sink);
        let phase_names = self.phase_names();
        // Exposure splits the run at its epochs: the poses are drawn from the model there, and
        // the run goes on with the same optimisers, as if it had not stopped.
        let exposure = with_ext(&ckpt, "exposure.json");
        let exposure_epochs = &self.file.train.exposure_epochs;
        let draw = |model: &crate::vae::model::FallVae, epoch| {
            super::exposure::draw(
                &model.valid().to_device(&Device::flex()).decoders(),
                &self.split.train,
                &self.meta.start_frame,
                self.file.train.seed,
                epoch,
                std::thread::available_parallelism().map_or(1, std::num::NonZero::get),
                &Device::flex(),
            )
        };
        // Resumed: the poses drawn before the checkpoint were kept beside it; those due at its
        // epoch are drawn from it, as the run that did not stop drew them from the same model.
        let mut drawn = None;
        if let Some(&last) = exposure_epochs.iter().filter(|&&e| e < first_epoch).max() {
            drawn = Some(super::exposure::read(&exposure, &self.split.train, last)?);
        }
        if first_epoch > 0 && exposure_epochs.contains(&first_epoch) {
            drawn = Some(draw(&model, first_epoch));
        }
        let mut stops: Vec<usize> = exposure_epochs.iter().copied().filter(|&e| e > first_epoch).collect();
        stops.push(epochs);
        let mut from = first_epoch;
        for until in stops {
            let samples = drawn.as_ref().map(|d| super::exposure::apply(&self.split.train, d));
            let (trained, _, optims) = super::train(
                model,
                samples.as_ref().unwrap_or(&self.split.train),
                &self.file.train,
                !self.baseline,
                &self.device,
                &augment,
                self.extras(&skin, &critics, &phase_names),
                Hooks {
                    first_epoch: from,
                    optimizers,
                    workers: self.workers,
                    dropout: self.file.model.dropout > 0.0,
                    until: Some(until),
                    progress: &mut |row| {
                        let done = (row.epoch - first_epoch).max(1) as f32;
                        let seconds_left = started.elapsed().as_secs_f32() / done * (epochs - row.epoch) as f32;
                        csv_row(&mut log.borrow_mut(), row);
                        *last_row.borrow_mut() = Some(row.clone());
                        sink.borrow_mut().epoch(row, &Progress { epochs, steps_per_epoch, seconds_left });
                    },
                    checkpoint: &mut |m, epoch, states| {
                        let mut meta = self.meta.clone();
                        meta.final_losses = last_row.borrow().clone();
                        meta.training_seconds = seconds_before + started.elapsed().as_secs_f32();
                        // The model first, then its optimisers' file, which names the model's bytes
                        // by their hash: a run killed between the two leaves an optimisers' file
                        // that resuming sets aside, never one that loads as if it were this one's.
                        let written = weights::write_checkpoint(&meta, m, &ckpt)
                            .and_then(|()| write_optimizers(&ckpt, epoch, &states))
                            .and_then(|()| match &drawn {
                                Some(d) => super::exposure::write(&exposure, d),
                                None => Ok(()),
                            })
                            .and_then(|()| {
                                // The csv writer keeps rows in its own buffer until flushed: the log
                                // so far, not what happened to reach the Vec.
                                let mut log = log.borrow_mut();
                                log.flush().map_err(|e| error::IoError::new(&with_ext(&ckpt, "csv"), e))?;
                                let bytes = log.get_ref().clone();
                                Ok(error::write(&with_ext(&ckpt, "csv"), bytes)?)
                            });
                        sink.borrow_mut().checkpoint(epoch, &ckpt, written.as_ref().map(|_| ()));
                    },
                },
            );
            if until < epochs {
                drawn = Some(draw(&trained, until));
            }
            (model, optimizers, from) = (trained, optims, until);
        }
        let model = model.valid().to_device(&Device::flex());
        let mut meta = self.meta;
        // A dataset of a few trials of one's own may hold none out: no number then, not 0 mm.
        meta.held_out_joint_error_mm = (!self.split.test.iter().all(Vec::is_empty))
            .then(|| super::reconstruction_error_mm(&model, &self.split.test, !self.baseline));
        meta.final_losses = last_row.into_inner();
        meta.training_seconds = seconds_before + started.elapsed().as_secs_f32();
        Weights::write(&meta, &model.decoders(), &self.out)?;
        // The whole model too (encoders and decoders, outside what the page downloads): the
        // evaluation's reconstruction row needs the encoders.
        weights::write_checkpoint(&meta, &model, &with_ext(&self.out, "vae"))?;
        let log = log.into_inner().into_inner().expect("writing to memory cannot fail");
        error::write(&with_ext(&self.out, "csv"), log)?;
        for ext in ["ckpt.bin", "ckpt.json", "ckpt.csv", "ckpt.adam", "ckpt.adam.part", "ckpt.exposure.json"] {
            let _ = std::fs::remove_file(with_ext(&self.out, ext));
        }
        Ok(Trained { meta, out: self.out })
    }

    /// Instead of training: times `steps` steps of one phase (the glitch phase, or the
    /// baseline's only pair) part by part.
    pub fn profile(self, steps: usize) -> Result<Profile, VaeError> {
        self.device.seed(self.file.train.seed);
        let model = self.file.vae_config(self.meta.groups.clone()).init(&self.device);
        let augmenter = self.augmenter();
        let augment = |s: &data::PhaseSample, r: &mut crate::rng::Rng| augmenter.augment(s, r);
        let skin = self.skin();
        let critics = self.critics()?;
        let phase = self.split.train.len().min(2) - 1;
        let started = std::time::Instant::now();
        let steps = steps.max(2);
        let phase_names = self.phase_names();
        let parts = super::profile(
            model,
            &self.split.train[phase],
            phase,
            &self.file.train.in_phase(phase_names.get(phase).map(String::as_str)),
            !self.baseline,
            &self.device,
            &augment,
            self.extras(&skin, &critics, &phase_names),
            steps,
        );
        Ok(Profile {
            config: self.config_name,
            phase,
            batch: self.file.train.batch,
            steps,
            parts,
            seconds: started.elapsed().as_secs_f32(),
        })
    }
}

/// Where one training step's time goes (see [`super::profile`]).
pub struct Profile {
    pub config: String,
    pub phase: usize,
    pub batch: usize,
    pub steps: usize,
    /// The five parts of a step, then the two forward passes to compare with.
    pub parts: Vec<(&'static str, f64)>,
    pub seconds: f32,
}

impl Profile {
    /// As the table in docs/train-profile.md.
    pub fn markdown(&self) -> String {
        use std::fmt::Write as _;
        let step: f64 = self.parts[..5].iter().map(|x| x.1).sum();
        let mut s = format!(
            "One training step of `{}`, phase {}, batch {}, mean of {} steps after the first (ms; one thread):\n\n",
            self.config,
            self.phase,
            self.batch,
            self.steps - 1
        );
        s += "| part | ms | share of the step |\n|---|---|---|\n";
        for (i, (name, ms)) in self.parts.iter().enumerate() {
            let share = if i < 5 {
                format!("{:.0}%", 100.0 * ms / step)
            } else {
                "(compare with the forward pass)".into()
            };
            let _ = writeln!(s, "| {name} | {ms:.1} | {share} |");
        }
        let _ = writeln!(s, "| **the step** | **{step:.1}** | |");
        let _ = write!(s, "\n(profiled in {:.0} s)", self.seconds);
        s
    }
}

/// The FNV-1a hash of a checkpoint's model record, which its optimisers' file names.
fn model_hash(ckpt: &Path) -> Result<u64, VaeError> {
    Ok(crate::rng::fnv1a(&error::read(&with_ext(ckpt, "bin"))?))
}

/// Writes (or, with no states, removes) the checkpoint's optimisers' file, by way of a
/// temporary file, so that a run killed while writing leaves the last whole file or none.
fn write_optimizers(ckpt: &Path, epoch: usize, states: &[Vec<u8>]) -> Result<(), VaeError> {
    let adam = with_ext(ckpt, "adam");
    if states.is_empty() {
        return match std::fs::remove_file(&adam) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(error::IoError::new(&adam, e).into()),
            _ => Ok(()),
        };
    }
    let part = with_ext(ckpt, "adam.part");
    error::write(&part, weights::optimizer_states_bytes(epoch, model_hash(ckpt)?, states))?;
    std::fs::rename(&part, &adam).map_err(|e| error::IoError::new(&adam, e))?;
    Ok(())
}

/// The checkpoint's optimisers, one a phase, if its file is there, whole, and of this
/// checkpoint's model.
fn read_optimizers(ckpt: &Path, epoch: usize, phases: usize) -> Result<Vec<burn::optim::ModuleOptimizer>, VaeError> {
    let adam = with_ext(ckpt, "adam");
    let name = adam.display().to_string();
    if !adam.exists() {
        return Err(VaeError::Settings { file: name, what: "not there (a checkpoint from before they were kept)".into() });
    }
    let states = weights::read_optimizer_states(&name, &error::read(&adam)?, epoch, model_hash(ckpt)?, phases)?;
    states
        .into_iter()
        .map(|state| {
            // Burn's reader panics on some records it cannot use (a tensor without its
            // parameter's id): the file's hash has been checked, so only a forged one gets here.
            let loaded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                super::optimizer().from_bytes(burn::tensor::Bytes::from_bytes_vec(state))
            }));
            match loaded {
                Ok(Ok(o)) => Ok(o),
                Ok(Err(e)) => Err(VaeError::Record { file: name.clone(), reason: format!("{e:?}") }),
                Err(_) => Err(VaeError::Record { file: name.clone(), reason: "Burn could not read a state in it".into() }),
            }
        })
        .collect()
}
