//! The fallgen command line: inspect bodies and render pictures for the docs.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use fallgen::figures::camera::OrbitCamera;
use fallgen::motion::body::{Body, BodyKind};
use fallgen::motion::kinematics::Pose;
use fallgen::vae::weights::with_ext;

/// Prints a line; a closed pipe (`fallgen ... | head`) just ends the output.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}

#[derive(Parser)]
#[command(name = "fallgen", about = "Design falls for performance", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print what a body file holds.
    BodyInfo { file: PathBuf },
    /// Perform one fall with the virtual performer and render it as a film strip.
    Perform {
        /// e.g. impact=head.shot&glitch=shake.fast&fall=release.back.extended
        labels: String,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value = "male")]
        body: String,
        #[arg(long, default_value = "data/bodies")]
        bodies: PathBuf,
        #[arg(long, default_value = "perform.png")]
        out: PathBuf,
        #[arg(long, default_value_t = 10)]
        frames: usize,
        #[arg(long, default_value_t = 1.1)]
        yaw: f32,
    },
    /// The synthetic falls dataset.
    Dataset {
        #[command(subcommand)]
        command: DatasetCommand,
    },
    /// Convert motion between AMASS-style npz and BVH (by file extension).
    Convert {
        input: PathBuf,
        output: PathBuf,
        /// Joint-name map (JSON) for BVH skeletons that do not use SMPL's joint names.
        #[arg(long)]
        map: Option<PathBuf>,
        /// The body whose skeleton a written BVH carries.
        #[arg(long, default_value = "male")]
        body: String,
        #[arg(long, default_value = "data/bodies")]
        bodies: PathBuf,
    },
    /// Render a motion file (npz or bvh) as a film strip.
    Strip {
        input: PathBuf,
        #[arg(long, default_value = "male")]
        body: String,
        #[arg(long, default_value = "data/bodies")]
        bodies: PathBuf,
        #[arg(long, default_value = "strip.png")]
        out: PathBuf,
        #[arg(long, default_value_t = 10)]
        frames: usize,
    },
    /// Print the world positions of the 24 joints in one frame of a motion file (JSON, metres).
    Positions {
        input: PathBuf,
        #[arg(long, default_value_t = 0)]
        frame: usize,
        #[arg(long)]
        map: Option<PathBuf>,
        #[arg(long, default_value = "male")]
        body: String,
        #[arg(long, default_value = "data/bodies")]
        bodies: PathBuf,
    },
    /// Train a model (the cyclic VAE or the ACTOR baseline) on the dataset's training split.
    Train {
        /// TOML with [model] and [train] tables (configs/*.toml).
        #[arg(long)]
        config: PathBuf,
        /// Writes OUT.bin (weights), OUT.json (metadata), OUT.csv (loss log).
        #[arg(long)]
        out: PathBuf,
        /// Train the ACTOR baseline (one pair over the whole fall) instead.
        #[arg(long)]
        baseline: bool,
        #[arg(long, default_value = "data/dataset")]
        dir: PathBuf,
        #[arg(long, default_value = "data/bodies")]
        bodies: PathBuf,
        /// Override the config's epochs.
        #[arg(long)]
        epochs: Option<usize>,
        /// Go on from OUT.ckpt (written every `checkpoint_every` epochs).
        #[arg(long)]
        resume: bool,
        /// `flex` (Burn's CPU backend) or `wgpu` (a GPU through wgpu; needs a build with
        /// `--features wgpu`).
        #[arg(long, default_value = "flex")]
        backend: String,
        /// Instead of training, time this many steps of the glitch phase part by part and
        /// print where a step's time goes (Markdown).
        #[arg(long)]
        profile: Option<usize>,
    },
    /// Train the critic (a per-phase temporal CNN that reads labels, for the label loss on
    /// prior samples; not the evaluation's recognizer).
    TrainCritic {
        #[arg(long, default_value = "weights/critic")]
        out: PathBuf,
        #[arg(long, default_value_t = 40)]
        epochs: usize,
        #[arg(long, default_value_t = 23)]
        seed: u64,
        #[arg(long, default_value_t = 15.0)]
        fps: f32,
        #[arg(long, default_value = "data/dataset")]
        dir: PathBuf,
        #[arg(long, default_value = "data/bodies")]
        bodies: PathBuf,
    },
    /// Generate a fall with trained weights, phase by phase; writes npz, bvh or json.
    Generate {
        /// The weights' path without extension (as given to `train --out`).
        #[arg(long, default_value = "weights/concat")]
        weights: PathBuf,
        /// A preset as the app's links hold it: impact=head.shot&glitch=stumble&fall=release
        /// (words not given keep their defaults; seed=7.3.12, dur=0.8,auto,2 and temp=0.5 too).
        labels: String,
        /// One seed, or one per phase separated by dots (7.3.12); default: the preset's.
        #[arg(long)]
        seed: Option<String>,
        /// Frames of each phase, dotted (40.60.90); default: the preset's durations, else the
        /// data's mean for the labels.
        #[arg(long)]
        frames: Option<String>,
        /// Default: the preset's (1).
        #[arg(long)]
        temperature: Option<f32>,
        /// The body it is settled on the floor for (and a BVH's skeleton); default: the
        /// preset's (male).
        #[arg(long)]
        body: Option<String>,
        #[arg(long, default_value = "data/bodies")]
        bodies: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
    /// Generate every label combination with a few seeds and check each fall (finite, above
    /// the floor, continuous across phases); fails if any fall fails.
    GenerateCheck {
        #[arg(long)]
        weights: PathBuf,
        #[arg(long, default_value_t = 2)]
        seeds: u64,
        /// Check only every n-th combination (1: all).
        #[arg(long, default_value_t = 1)]
        every: usize,
        #[arg(long, default_value_t = 1.0)]
        temperature: f32,
        #[arg(long, default_value = "data/bodies")]
        bodies: PathBuf,
    },
    /// Time generating whole falls natively (burn-flex): the median of `runs` after warm-up,
    /// printed as JSON (scripts/bench puts it beside the browser's numbers).
    BenchGenerate {
        #[arg(long, default_value = "weights/concat")]
        weights: PathBuf,
        #[arg(long, default_value_t = 30)]
        runs: usize,
        #[arg(long, default_value = "data/bodies")]
        bodies: PathBuf,
    },
    /// Write the decoders' tensors by path and one reference fall (inputs and each phase's
    /// output) as .npz, for running the same decoder in another framework
    /// (benches/torch_decoder.py does, in PyTorch).
    ExportDecoder {
        #[arg(long, default_value = "weights/concat")]
        weights: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
    /// Train the evaluation's recognizer (ST-GCN, one head per attribute group) on the
    /// training split; prints its held-out accuracy per head.
    TrainRecognizer {
        #[arg(long, default_value = "weights/recognizer")]
        out: PathBuf,
        #[arg(long)]
        epochs: Option<usize>,
        #[arg(long, default_value = "data/dataset")]
        dir: PathBuf,
        #[arg(long, default_value = "data/bodies")]
        bodies: PathBuf,
    },
    /// The shipped recognizer on the held-out real trials: each head's accuracy and confusion
    /// matrix (which values it takes for which).
    Recognize {
        #[arg(long, default_value = "weights/recognizer")]
        weights: PathBuf,
        #[arg(long, default_value = "data/dataset")]
        dir: PathBuf,
    },
    /// The evaluation table (Real, ACTOR baseline, ours by addition and by concatenation) from
    /// the shipped weights: writes OUT.md and OUT.json.
    Eval {
        #[arg(long, default_value = "docs/eval")]
        out: PathBuf,
        #[arg(long, default_value_t = 20)]
        repetitions: usize,
        #[arg(long, default_value = "weights")]
        weights: PathBuf,
        /// Also a row of the concatenation model drawing this many candidates a phase and
        /// keeping the one the critic reads best (1: no such row).
        #[arg(long, default_value_t = 4)]
        best_of: usize,
        #[arg(long, default_value = "weights/critic")]
        critic: PathBuf,
        #[arg(long, default_value = "data/dataset")]
        dir: PathBuf,
        #[arg(long, default_value = "data/bodies")]
        bodies: PathBuf,
    },
    /// Draw the loss curves of one or more training logs (CSV) as an SVG chart.
    PlotLosses {
        logs: Vec<PathBuf>,
        #[arg(long, default_value = "docs/losses.svg")]
        out: PathBuf,
    },
    /// Render both shipped bodies, at rest and in a strong pose, from the front and the side.
    RenderBodies {
        #[arg(long, default_value = "data/bodies")]
        bodies: PathBuf,
        #[arg(long, default_value = "docs/bodies.png")]
        out: PathBuf,
    },
}

#[derive(Subcommand)]
enum DatasetCommand {
    /// Perform every trial and write the npz files and manifests (byte for byte reproducible).
    Generate {
        #[arg(long, default_value = "data/dataset")]
        out: PathBuf,
        #[arg(long, default_value_t = fallgen::dataset::DEFAULT_TRIALS)]
        trials: usize,
        #[arg(long, default_value_t = fallgen::dataset::DEFAULT_SEED)]
        seed: u64,
        #[arg(long, default_value = "data/bodies")]
        bodies: PathBuf,
    },
    /// Render a contact sheet per attribute value (frames of a few trials) and an index page.
    Sheets {
        #[arg(long, default_value = "data/dataset")]
        dir: PathBuf,
        #[arg(long, default_value = "data/bodies")]
        bodies: PathBuf,
        #[arg(long, default_value = "docs/sheets")]
        out: PathBuf,
        /// Trials a sheet.
        #[arg(long, default_value_t = 3)]
        trials: usize,
        /// Frames a trial.
        #[arg(long, default_value_t = 6)]
        frames: usize,
        /// Under each sheet's real trials, falls generated by these weights for the same
        /// words at the same phase lengths (writes to docs/sheets-generated by default).
        #[arg(long)]
        weights: Option<PathBuf>,
    },
    /// Measure every trial and print the table; fails if any trial misses a threshold.
    Check {
        #[arg(long, default_value = "data/dataset")]
        dir: PathBuf,
        #[arg(long, default_value = "data/bodies")]
        bodies: PathBuf,
        /// Also write the table here (Markdown).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

fn dataset(command: DatasetCommand) -> Result<(), String> {
    let o = fallgen::score::ontology::Ontology::falls();
    match command {
        DatasetCommand::Generate { out, trials, seed, bodies } => {
            let bodies = fallgen::dataset::load_bodies(&bodies)?;
            let start = std::time::Instant::now();
            let m = fallgen::dataset::generate(&o, &bodies, &out, trials, seed)?;
            let frames: usize = m.trials.iter().map(|t| t.frames).sum();
            say!(
                "{} trials, {frames} frames, in {:.1} s: {}",
                m.trials.len(),
                start.elapsed().as_secs_f32(),
                out.display()
            );
        }
        DatasetCommand::Sheets { dir, bodies, out, trials, frames, weights } => {
            let bodies = fallgen::dataset::load_bodies(&bodies)?;
            let m = fallgen::dataset::read_manifest(&dir)?;
            let model = weights.as_ref().map(|w| load_weights(w)).transpose()?;
            let out = if model.is_some() && out == std::path::Path::new("docs/sheets") {
                PathBuf::from("docs/sheets-generated")
            } else {
                out
            };
            let device = burn::prelude::Device::flex();
            std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
            let mut index = String::from(
                "# Contact sheets\n\nMade by `fallgen dataset sheets`: for every value of every attribute group, \nframes spread over a few trials of the committed dataset (synthetic: the virtual performer), \none trial a row, time running left to right, the frames spread over the phase the attribute \nbelongs to.\n",
            );
            if let (Some(w), Some(path)) = (&model, &weights) {
                index += &format!(
                    "\nBelow the real trials' rows (the top {trials}), falls generated by `{}` ({} model, seed {}) for \nthe same words at the same phase lengths, on the same body, one per trial, latent seeds 1, 2, 3 \n(`fallgen dataset sheets --weights {}`). Generated falls run at the model's {} fps; the \nframes shown are at the same moments of the phase.\n",
                    path.display(),
                    w.meta.variant,
                    w.meta.settings.train.seed,
                    path.display(),
                    w.meta.fps
                );
            }
            for (p, _, group) in o.groups() {
                let phase = &o.phases[p].name;
                index += &format!("\n## {phase}: {}\n", group.name);
                for v in &group.values {
                    let picked: Vec<&fallgen::dataset::TrialEntry> = m
                        .trials
                        .iter()
                        .filter(|t| t.labels[phase][&group.name] == v.name)
                        .take(trials)
                        .collect();
                    let mut rows = Vec::new();
                    let mut made = Vec::new();
                    for (i, t) in picked.iter().enumerate() {
                        let clip = fallgen::dataset::load_trial(&o, &dir, t)?;
                        if let Some(w) = &model {
                            let l = fallgen::dataset::entry_labels(&o, t)?;
                            let lengths: Vec<Option<usize>> = clip
                                .phases
                                .iter()
                                .map(|s| {
                                    Some(
                                        (((s.end - s.start) as f32) * w.meta.fps / clip.fps).round().max(1.0)
                                            as usize,
                                    )
                                })
                                .collect();
                            let seeds: Vec<u64> =
                                (0..o.phases.len()).map(|p| (i as u64 + 1) * 10 + p as u64).collect();
                            let raw =
                                fallgen::vae::inference::generate_fall(w, &l, &seeds, &lengths, 1.0, &device);
                            made.push((fallgen::vae::inference::settle(&raw, &bodies[&t.body]), t.body));
                        }
                        rows.push(phase_strip(&bodies[&t.body], &clip, phase, frames));
                    }
                    for (clip, body) in &made {
                        rows.push(phase_strip(&bodies[body], clip, phase, frames));
                    }
                    let file = format!("{phase}-{}-{}.png", group.name, v.name);
                    fallgen::figures::render::write_png(
                        &fallgen::figures::render::sheet(&rows, 1),
                        &out.join(&file),
                    )
                    .map_err(|e| format!("{file}: {e}"))?;
                    let names: Vec<&str> = picked.iter().map(|t| t.trial.as_str()).collect();
                    index += &format!(
                        "\n**{}** ({}): {}\n\n![{}]({file})\n",
                        v.display(),
                        names.join(", "),
                        v.description,
                        v.display()
                    );
                }
            }
            std::fs::write(out.join("README.md"), index).map_err(|e| format!("{}: {e}", out.display()))?;
            say!(
                "wrote {} sheets to {}",
                o.groups().map(|(_, _, g)| g.values.len()).sum::<usize>(),
                out.display()
            );
        }
        DatasetCommand::Check { dir, bodies, out } => {
            let bodies = fallgen::dataset::load_bodies(&bodies)?;
            let m = fallgen::dataset::read_manifest(&dir)?;
            let mut reports = Vec::new();
            for t in &m.trials {
                let clip = fallgen::dataset::load_trial(&o, &dir, t)?;
                let labels = fallgen::dataset::entry_labels(&o, t)?;
                reports.push(fallgen::dataset::check::TrialReport {
                    trial: t.trial.clone(),
                    labels: o.describe(&labels),
                    measures: fallgen::dataset::check::check_trial(&bodies[&t.body], &clip),
                });
            }
            let table = fallgen::dataset::check::markdown(&reports);
            say!("{table}");
            if let Some(out) = out {
                let doc = format!(
                    "# Dataset check\n\nMade by `fallgen dataset check --out {}` on the committed dataset (synthetic: the virtual performer).\n\n{table}",
                    out.display()
                );
                std::fs::write(&out, doc).map_err(|e| format!("{}: {e}", out.display()))?;
            }
            let failed: Vec<String> = reports
                .iter()
                .filter(|r| !r.pass())
                .map(|r| format!("{}: {}", r.trial, r.failures().join("; ")))
                .collect();
            if !failed.is_empty() {
                return Err(format!("{} trials fail:\n{}", failed.len(), failed.join("\n")));
            }
        }
    }
    Ok(())
}

/// Reads a motion file (npz or bvh) into a clip.
/// A film strip of `frames` frames spread over one phase of a clip.
fn phase_strip(
    body: &Body,
    clip: &fallgen::motion::clip::Clip,
    phase: &str,
    frames: usize,
) -> fallgen::figures::render::Image {
    let span =
        clip.phases.iter().find(|s| s.phase == phase).map_or((0, clip.frame_count()), |s| (s.start, s.end));
    let n = span.1 - span.0;
    let picks: Vec<usize> =
        (0..frames).map(|i| span.0 + i * n.saturating_sub(1) / (frames - 1).max(1)).collect();
    fallgen::figures::render::film_strip(body, clip, &picks, 1.1, (110, 150))
}

fn read_motion(
    path: &std::path::Path,
    map: Option<&std::path::Path>,
) -> Result<fallgen::motion::clip::Clip, String> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| format!("{name}: {e}"))?;
    let map = match map {
        Some(m) => {
            let t = std::fs::read_to_string(m).map_err(|e| format!("{}: {e}", m.display()))?;
            Some(
                fallgen::motion::formats::bvh::JointMap::from_json(&m.display().to_string(), &t)
                    .map_err(|e| e.to_string())?,
            )
        }
        None => None,
    };
    fallgen::motion::formats::open_motion(&name, &bytes, map.as_ref()).map_err(|e| e.to_string())
}

fn train(
    config: &std::path::Path,
    out: &std::path::Path,
    baseline: bool,
    dir: &std::path::Path,
    bodies: &std::path::Path,
    epochs: Option<usize>,
    resume: bool,
    backend: &str,
    profile: Option<usize>,
) -> Result<(), String> {
    use burn::prelude::*;
    use fallgen::vae::weights::{Weights, WeightsMeta};
    use fallgen::vae::{data, training};
    let text = std::fs::read_to_string(config).map_err(|e| format!("{}: {e}", config.display()))?;
    let mut file = training::TrainFile::from_toml(&config.display().to_string(), &text)?;
    if let Some(e) = epochs {
        file.train.epochs = e;
    }
    let o = fallgen::score::ontology::Ontology::falls();
    let bodies = fallgen::dataset::load_bodies(bodies)?;
    let split = data::Split::load(&o, dir, baseline, file.model.fps)?;
    let groups = fallgen::vae::model::VaeConfig::groups_for(&o, baseline);
    let durations = data::DurationStats::from_samples(&o, &split.train_phases);
    let device = train_device(backend)?.autodiff();
    device.seed(file.train.seed);
    let cfg = file.vae_config(groups.clone());
    let mut model = cfg.init(&device);
    let variant =
        if baseline { "baseline".to_string() } else { format!("{:?}", file.model.combine).to_lowercase() };
    let manifest_bytes = std::fs::read(dir.join("manifest.json")).map_err(|e| e.to_string())?;
    let mut meta = WeightsMeta {
        format: fallgen::vae::weights::FORMAT,
        variant,
        ontology: o.clone(),
        baseline,
        groups,
        settings: file.clone(),
        fps: file.model.fps,
        durations,
        start_frame: split.start_frame(),
        data_hash: fallgen::vae::weights::fnv(&manifest_bytes),
        final_losses: None,
        held_out_joint_error_mm: None,
        training_seconds: 0.0,
    };
    let header =
        "epoch,params,kl,initial,initial_vertices,joints,vertices,floor,spectrum,critic,steps_per_s\n";
    let mut csv = String::from(header);
    let ckpt = with_ext(out, "ckpt");
    let mut first_epoch = 0;
    let mut seconds_before = 0.0;
    if resume {
        let (m, full) = fallgen::vae::weights::read_checkpoint(&ckpt, &device)
            .map_err(|e| format!("--resume: {e} (no checkpoint to resume from?)"))?;
        if m.settings.model != file.model || m.data_hash != meta.data_hash || m.baseline != baseline {
            return Err(format!(
                "--resume: {} was made with another model config or dataset",
                ckpt.display()
            ));
        }
        first_epoch = m.final_losses.as_ref().map_or(0, |r| r.epoch);
        seconds_before = m.training_seconds;
        model = full;
        let log = with_ext(&ckpt, "csv");
        csv = std::fs::read_to_string(&log).map_err(|e| format!("{}: {e}", log.display()))?;
        say!("resuming at epoch {first_epoch} from {}", ckpt.display());
    }
    let augmenter = data::Augmenter::new(
        data::AugmentConfig::default(),
        &bodies,
        &split.bodies,
        split.train.iter().flatten(),
    );
    let augment = |s: &data::PhaseSample, r: &mut fallgen::rng::Rng| augmenter.augment(s, r);
    let steps: usize = split.train.iter().map(|p| p.len().div_ceil(file.train.batch.max(1))).sum();
    let total = file.train.epochs;
    let started = std::time::Instant::now();
    // The skin losses look at a sample of the male body's vertices (the reference's size).
    let skin = fallgen::vae::kinematics::SkinSample::new(
        &bodies[&fallgen::motion::body::BodyKind::Male],
        file.train.vertex_stride,
        &device,
    );
    let row_csv = |row: &training::LogRow| {
        format!(
            "{},{},{},{},{},{},{},{},{},{},{}\n",
            row.epoch,
            row.params,
            row.kl,
            row.initial,
            row.initial_vertices,
            row.joints,
            row.vertices,
            row.floor,
            row.spectrum,
            row.critic,
            row.steps_per_s
        )
    };
    let last_row: std::cell::RefCell<Option<training::LogRow>> = std::cell::RefCell::new(None);
    let csv_cell = std::cell::RefCell::new(csv);
    let critic = match (&file.train.critic, file.train.critic_weight > 0.0) {
        (Some(path), true) => {
            let c = fallgen::vae::critic::CriticWeights::read(std::path::Path::new(path), &device)?;
            if c.meta.groups != meta.groups {
                return Err(format!("{path}: the critic reads other attribute groups than this model's"));
            }
            Some(c.model.no_grad())
        }
        (None, true) => return Err(format!("{}: critic_weight > 0 needs a critic", config.display())),
        _ => None,
    };
    if let Some(steps) = profile {
        let p = split.train.len().min(2) - 1;
        let started = std::time::Instant::now();
        let parts = training::profile(
            model,
            &split.train[p],
            p,
            &file.train,
            !baseline,
            &device,
            &augment,
            training::Extras { skin: Some(&skin), critic: critic.as_ref() },
            steps.max(2),
        );
        let step: f64 = parts[..5].iter().map(|x| x.1).sum();
        say!(
            "One training step of `{}`, phase {p}, batch {}, mean of {} steps after the first (ms; one thread):\n",
            config.display(),
            file.train.batch,
            steps.max(2) - 1
        );
        say!("| part | ms | share of the step |\n|---|---|---|");
        for (i, (name, ms)) in parts.iter().enumerate() {
            let share = if i < 5 {
                format!("{:.0}%", 100.0 * ms / step)
            } else {
                "(compare with the forward pass)".into()
            };
            say!("| {name} | {ms:.1} | {share} |");
        }
        say!("| **the step** | **{step:.1}** | |");
        say!("\n(profiled in {:.0} s)", started.elapsed().as_secs_f32());
        return Ok(());
    }
    let (model, _) = training::train(
        model,
        &split.train,
        &file.train,
        !baseline,
        &device,
        &augment,
        training::Extras { skin: Some(&skin), critic: critic.as_ref() },
        training::Hooks {
            first_epoch,
            progress: &mut |row| {
                let done = row.epoch - first_epoch;
                let left = started.elapsed().as_secs_f32() / done as f32 * (total - row.epoch) as f32;
                let bar = (row.epoch * 20 / total.max(1)).min(20);
                eprintln!(
                    "[{}{}] epoch {:>4}/{total}  params {:.5}  kl {:.3}  initial {:.5} ({:.5} on the skin)  joints {:.5}  vertices {:.5}  floor {:.6}  spectrum {:.5}  critic {:.4}  {:.1} steps/s ({steps} an epoch)  {:.0} s left",
                    "#".repeat(bar),
                    " ".repeat(20 - bar),
                    row.epoch,
                    row.params,
                    row.kl,
                    row.initial,
                    row.initial_vertices,
                    row.joints,
                    row.vertices,
                    row.floor,
                    row.spectrum,
                    row.critic,
                    row.steps_per_s,
                    left
                );
                csv_cell.borrow_mut().push_str(&row_csv(row));
                *last_row.borrow_mut() = Some(row.clone());
            },
            checkpoint: &mut |m, epoch| {
                let mut m_meta = meta.clone();
                m_meta.final_losses = last_row.borrow().clone();
                m_meta.training_seconds = seconds_before + started.elapsed().as_secs_f32();
                let saved = fallgen::vae::weights::write_checkpoint(&m_meta, m, &ckpt).and_then(|_| {
                    std::fs::write(with_ext(&ckpt, "csv"), csv_cell.borrow().as_bytes())
                        .map_err(|e| e.to_string())
                });
                match saved {
                    Ok(()) => eprintln!("checkpoint at epoch {epoch}: {}", ckpt.display()),
                    Err(e) => eprintln!("checkpoint at epoch {epoch} not written: {e}"),
                }
            },
        },
    );
    let model = model.valid().to_device(&Device::flex());
    meta.held_out_joint_error_mm = Some(training::reconstruction_error_mm(&model, &split.test, !baseline));
    meta.final_losses = last_row.into_inner();
    meta.training_seconds = seconds_before + started.elapsed().as_secs_f32();
    Weights::write(&meta, &model.decoders(), out)?;
    // The whole model too (encoders and decoders, outside what the page downloads): the
    // evaluation's reconstruction row needs the encoders.
    fallgen::vae::weights::write_checkpoint(&meta, &model, &with_ext(out, "vae"))?;
    std::fs::write(with_ext(out, "csv"), csv_cell.into_inner()).map_err(|e| e.to_string())?;
    for ext in ["ckpt.bin", "ckpt.json", "ckpt.csv"] {
        let _ = std::fs::remove_file(with_ext(out, ext));
    }
    say!(
        "trained in {:.0} s: {}.bin; held-out joint error {:.1} mm",
        meta.training_seconds,
        out.display(),
        meta.held_out_joint_error_mm.unwrap_or(f32::NAN)
    );
    Ok(())
}

/// The device training runs on.
fn train_device(backend: &str) -> Result<burn::prelude::Device, String> {
    match backend {
        "flex" => Ok(burn::prelude::Device::flex()),
        #[cfg(feature = "wgpu")]
        "wgpu" => Ok(burn::prelude::Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)),
        #[cfg(not(feature = "wgpu"))]
        "wgpu" => Err("this fallgen was built without the wgpu feature: cargo run --release --features wgpu -- train ...".into()),
        other => Err(format!("--backend {other}: flex or wgpu")),
    }
}

fn load_weights(weights: &std::path::Path) -> Result<fallgen::vae::weights::Weights, String> {
    fallgen::vae::weights::Weights::read(weights, &burn::prelude::Device::flex())
}

fn generate_check(
    weights: &std::path::Path,
    seeds: u64,
    every: usize,
    temperature: f32,
    bodies: &std::path::Path,
) -> Result<(), String> {
    let w = load_weights(weights)?;
    let o = w.meta.ontology.clone();
    let all_bodies = fallgen::dataset::load_bodies(bodies)?;
    let device = burn::prelude::Device::flex();
    // Every combination, in order: an odometer over the groups.
    let groups: Vec<(usize, usize, usize)> = o.groups().map(|(p, g, gr)| (p, g, gr.values.len())).collect();
    let total: usize = groups.iter().map(|g| g.2).product();
    let (mut checked, mut failed) = (0usize, Vec::new());
    // What the model makes before settling on the floor, for the record.
    let (mut raw_below, mut raw_worst) = (0usize, 0.0f32);
    // Each label signature over the generated falls: (passed, asked).
    let mut signatures: std::collections::BTreeMap<String, (usize, usize)> = Default::default();
    for n in (0..total).step_by(every.max(1)) {
        let mut l = o.default_labels();
        let mut k = n;
        for &(p, g, count) in &groups {
            l.choices[p][g] = k % count;
            k /= count;
        }
        for seed in 1..=seeds {
            let seeds: Vec<u64> = (0..o.phases.len() as u64).map(|p| seed * 1000 + p).collect();
            let raw = fallgen::vae::inference::generate_fall(&w, &l, &seeds, &[], temperature, &device);
            // Alternate the bodies, so each sees half of the combinations.
            let (kind, body) =
                all_bodies.iter().nth((n / every.max(1) + seed as usize) % all_bodies.len()).unwrap();
            let deepest = fallgen::vae::inference::floor_depths(&raw, body).into_iter().fold(0.0, f32::max);
            if deepest > 0.02 {
                raw_below += 1;
            }
            raw_worst = raw_worst.max(deepest);
            let clip = fallgen::vae::inference::settle(&raw, body);
            for (k, v) in fallgen::eval::signature_rates(std::iter::once((&clip, body))) {
                let e = signatures.entry(k).or_default();
                e.0 += usize::from(v >= 1.0);
                e.1 += 1;
            }
            let problems = fallgen::vae::inference::problems(&clip, body);
            checked += 1;
            if !problems.is_empty() {
                failed.push(format!(
                    "{} seed {seed} ({}): {}",
                    o.describe(&l),
                    kind.name(),
                    problems.join("; ")
                ));
            }
        }
    }
    say!(
        "{checked} falls generated, {} with problems; before settling on the floor {raw_below} went more than 2 cm below it (deepest {:.3} m)",
        failed.len(),
        raw_worst
    );
    // Beside the real data's rates (the held-out and training trials at the model's rate).
    let dir = std::path::Path::new("data/dataset");
    let real = fallgen::eval::real_signature_rates(&o, dir, &all_bodies, w.meta.fps).unwrap_or_default();
    say!(
        "label signatures (share of falls asked for the value that pass; real trials at {} fps beside):",
        w.meta.fps
    );
    for (k, (p, n)) in &signatures {
        say!(
            "  {k:<24} {:.2} of {n:>5}   real {}",
            *p as f32 / (*n).max(1) as f32,
            real.get(k).map_or("-".to_string(), |r| format!("{r:.2}"))
        );
    }
    if failed.is_empty() { Ok(()) } else { Err(failed.into_iter().take(20).collect::<Vec<_>>().join("\n")) }
}

fn bench_generate(weights: &std::path::Path, runs: usize, bodies: &std::path::Path) -> Result<(), String> {
    let w = load_weights(weights)?;
    let body = body_named(bodies, "male")?;
    let device = burn::prelude::Device::flex();
    let l = w.meta.ontology.default_labels();
    let (mut gen_ms, mut settle_ms) = (Vec::new(), Vec::new());
    let mut frames = 0;
    for i in 0..runs + 3 {
        let seeds = [100 + i as u64, 200 + i as u64, 300 + i as u64];
        let t = std::time::Instant::now();
        let raw = fallgen::vae::inference::generate_fall(&w, &l, &seeds, &[], 1.0, &device);
        let g = t.elapsed().as_secs_f64() * 1000.0;
        let t = std::time::Instant::now();
        let clip = fallgen::vae::inference::settle(&raw, &body);
        let s = t.elapsed().as_secs_f64() * 1000.0;
        frames = clip.frame_count();
        if i >= 3 {
            gen_ms.push(g);
            settle_ms.push(s);
        }
    }
    // The decoders alone, phase by phase, on the fall `export-decoder` writes: what
    // benches/torch_decoder.py times in PyTorch.
    let (reqs, _) =
        fallgen::vae::inference::requests(&w.meta, &l, &fallgen::vae::export::REFERENCE_SEEDS, &[]);
    let mut decode_ms = Vec::new();
    for i in 0..runs + 3 {
        let t = std::time::Instant::now();
        let phases = fallgen::vae::inference::generate(
            &w.model,
            &reqs,
            w.meta.start_frame,
            1.0,
            !w.meta.baseline,
            &device,
        );
        std::hint::black_box(phases);
        if i >= 3 {
            decode_ms.push(t.elapsed().as_secs_f64() * 1000.0);
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(|a, b| a.total_cmp(b));
        v[v.len() / 2]
    };
    say!(
        "{}",
        serde_json::json!({
            "backend": "burn-flex (native)",
            "threads": rayon_threads(),
            "runs": runs,
            "frames": frames,
            "generateMs": median(&mut gen_ms),
            "settleMs": median(&mut settle_ms),
            "decodeMs": median(&mut decode_ms),
        })
    );
    Ok(())
}

/// Threads burn-flex's matrix products may use: rayon's pool, which RAYON_NUM_THREADS sets.
fn rayon_threads() -> usize {
    std::env::var("RAYON_NUM_THREADS")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|&n| n > 0)
        .unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1))
}

/// "7.3.12" -> [7, 3, 12].
fn dotted<T: std::str::FromStr>(what: &str, text: &str) -> Result<Vec<T>, String> {
    text.split('.')
        .map(|s| s.parse::<T>().map_err(|_| format!("{what} '{text}': numbers separated by dots")))
        .collect()
}

#[allow(clippy::too_many_arguments)]
fn generate(
    weights: &std::path::Path,
    labels: &str,
    seed: Option<&str>,
    frames: Option<&str>,
    temperature: Option<f32>,
    body: Option<&str>,
    bodies: &std::path::Path,
    out: &std::path::Path,
) -> Result<(), String> {
    let w = load_weights(weights)?;
    let o = &w.meta.ontology;
    use fallgen::score::preset::{Limits, Preset};
    let (preset, notices) = Preset::parse_over(&Preset::default_for(o), o, &Limits::default(), labels);
    if !notices.is_empty() {
        return Err(format!("'{labels}': {}", notices.join("; ")));
    }
    let l = preset.labels.clone();
    let seeds: Vec<u64> = match seed {
        Some(s) => dotted("seed", s)?,
        None => preset.seeds.clone(),
    };
    let lengths: Vec<Option<usize>> = match frames {
        Some(f) => dotted::<usize>("frames", f)?.into_iter().map(Some).collect(),
        None => preset.frames(w.meta.fps),
    };
    let temperature = temperature.unwrap_or(preset.temperature);
    let max = w.meta.settings.model.max_frames;
    if let Some(bad) = lengths.iter().flatten().find(|&&n| n == 0 || n > max) {
        return Err(format!("frames: {bad} is not a phase length this model makes (1 to {max})"));
    }
    if !(0.0..=10.0).contains(&temperature) {
        return Err(format!("temperature {temperature}: use 0 (the mean fall) to about 2"));
    }
    let device = burn::prelude::Device::flex();
    let critic = if preset.pick > 1 {
        Some(fallgen::vae::critic::CriticWeights::read(std::path::Path::new("weights/critic"), &device)?)
    } else {
        None
    };
    let raw = fallgen::vae::inference::generate_fall_picked(
        &w,
        critic.as_ref().map(|c| &c.model),
        &l,
        &seeds,
        &lengths,
        temperature,
        preset.pick,
        &device,
    );
    let body = body.unwrap_or(preset.body.name());
    let b = body_named(bodies, body)?;
    let clip = fallgen::vae::inference::settle(&raw, &b);
    let out_name = out.display().to_string();
    let bytes = match out.extension().and_then(|e| e.to_str()).unwrap_or("") {
        "npz" => fallgen::motion::formats::amass::write(&clip, body),
        "bvh" => fallgen::motion::formats::bvh::write(&clip, &b.rest).into_bytes(),
        "json" => clip.frames_json().to_string().into_bytes(),
        _ => return Err(format!("{out_name}: write .npz, .bvh or .json")),
    };
    std::fs::write(out, bytes).map_err(|e| format!("{out_name}: {e}"))?;
    say!("{}: {} frames at {} fps -> {out_name}", clip.name, clip.frame_count(), clip.fps);
    Ok(())
}

fn body_named(bodies: &std::path::Path, name: &str) -> Result<Body, String> {
    let kind = BodyKind::from_name(name).ok_or_else(|| format!("no body named '{name}' (male, female)"))?;
    load(&bodies.join(kind.file_name()))
}

fn load(path: &std::path::Path) -> Result<Body, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    Body::from_glb(&path.display().to_string(), &bytes).map_err(|e| e.to_string())
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::BodyInfo { file } => {
            let b = load(&file)?;
            say!(
                "{}: {} vertices, {} triangles, height {:.3} m, pelvis {:.3} m",
                b.name,
                b.positions.len(),
                b.indices.len() / 3,
                b.height(),
                b.rest.pelvis_height()
            );
            for (j, p) in b.rest.joints.iter().enumerate() {
                say!(
                    "  {:>2} {:<15} {:7.3} {:7.3} {:7.3}",
                    j,
                    fallgen::motion::skeleton::JOINT_NAMES[j],
                    p.x,
                    p.y,
                    p.z
                );
            }
        }
        Command::Perform { labels, seed, body, bodies, out, frames, yaw } => {
            let kind =
                BodyKind::from_name(&body).ok_or_else(|| format!("no body named '{body}' (male, female)"))?;
            let b = load(&bodies.join(kind.file_name()))?;
            let o = fallgen::score::ontology::Ontology::falls();
            let l = o.parse(&labels).map_err(|e| e.to_string())?;
            let clip = fallgen::performer::perform(&o, &l, &b, seed).map_err(|e| e.to_string())?;
            let n = clip.frame_count();
            let picks: Vec<usize> = (0..frames).map(|i| i * (n - 1) / (frames - 1).max(1)).collect();
            fallgen::figures::render::write_png(
                &fallgen::figures::render::film_strip(&b, &clip, &picks, yaw, (200, 280)),
                &out,
            )
            .map_err(|e| format!("{}: {e}", out.display()))?;
            let spans: Vec<String> =
                clip.phases.iter().map(|p| format!("{} {}..{}", p.phase, p.start, p.end)).collect();
            say!("{}: {} frames ({}), wrote {}", clip.name, n, spans.join(", "), out.display());
        }
        Command::Dataset { command } => dataset(command)?,
        Command::GenerateCheck { weights, seeds, every, temperature, bodies } => {
            generate_check(&weights, seeds, every, temperature, &bodies)?
        }
        Command::BenchGenerate { weights, runs, bodies } => bench_generate(&weights, runs, &bodies)?,
        Command::ExportDecoder { weights, out } => {
            let w = load_weights(&weights)?;
            let bytes = fallgen::vae::export::decoder_npz(&w, 1.0, &burn::prelude::Device::flex())?;
            std::fs::write(&out, bytes).map_err(|e| format!("{}: {e}", out.display()))?;
            say!(
                "{}: {} decoders of {} and a reference fall",
                out.display(),
                w.model.phases.len(),
                weights.display()
            );
        }
        Command::TrainCritic { out, epochs, seed, fps, dir, bodies } => {
            let o = fallgen::score::ontology::Ontology::falls();
            let bodies = fallgen::dataset::load_bodies(&bodies)?;
            let w = fallgen::vae::critic::training::train(
                &o,
                &dir,
                &bodies,
                fps,
                epochs,
                seed,
                &mut |e, loss| eprintln!("critic epoch {e:>3}/{epochs}  loss {loss:.4}"),
            )?;
            w.write(&out)?;
            let heads: Vec<String> = w
                .meta
                .heads
                .iter()
                .zip(&w.meta.held_out_accuracy)
                .map(|(h, a)| format!("{h} {a:.2}"))
                .collect();
            say!(
                "critic in {:.0} s: {}.bin; held out: {}",
                w.meta.training_seconds,
                out.display(),
                heads.join(", ")
            );
        }
        Command::TrainRecognizer { out, epochs, dir, bodies } => {
            let o = fallgen::score::ontology::Ontology::falls();
            let bodies = fallgen::dataset::load_bodies(&bodies)?;
            let mut t = fallgen::eval::RecognizerTraining::default();
            if let Some(e) = epochs {
                t.epochs = e;
            }
            let total = t.epochs;
            let w = fallgen::eval::train_recognizer(&o, &dir, &bodies, &t, &mut |epoch, loss, acc| {
                eprintln!("epoch {epoch:>3}/{total}  loss {loss:.4}  training accuracy {acc:.3}")
            })?;
            w.write(&out)?;
            for (h, a) in w.meta.heads.iter().zip(&w.meta.held_out_accuracy) {
                say!("{h:<24} held-out accuracy {a:.3}");
            }
            say!("trained in {:.0} s: {}.bin", w.meta.training_seconds, out.display());
        }
        Command::Recognize { weights, dir } => {
            let o = fallgen::score::ontology::Ontology::falls();
            let rec = fallgen::eval::RecognizerWeights::read(&weights)?;
            let h = fallgen::eval::held_out(&o, &dir, &rec.model, rec.meta.training.fps)?;
            for (((name, a), m), (_, _, g)) in
                rec.meta.heads.iter().zip(&h.accuracy).zip(&h.confusion).zip(o.groups())
            {
                say!("{name}: held-out accuracy {a:.3} (rows: true value, columns: predicted)");
                let w = g.values.iter().map(|v| v.name.len()).max().unwrap_or(4).max(4);
                say!(
                    "  {:w$} {}",
                    "",
                    g.values.iter().map(|v| format!("{:>5.5}", v.name)).collect::<Vec<_>>().join(" ")
                );
                for (v, row) in g.values.iter().zip(m) {
                    say!(
                        "  {:w$} {}",
                        v.name,
                        row.iter().map(|c| format!("{c:>5}")).collect::<Vec<_>>().join(" ")
                    );
                }
            }
            say!("misread trials:");
            for m in &h.misreads {
                say!(
                    "  {} {}: {} read as {} ({})",
                    m.trial,
                    rec.meta.heads[m.head],
                    m.truth,
                    m.predicted,
                    m.labels
                );
            }
        }
        Command::Eval { out, repetitions, weights, dir, bodies, best_of, critic } => {
            let o = fallgen::score::ontology::Ontology::falls();
            let bodies = fallgen::dataset::load_bodies(&bodies)?;
            let rec = fallgen::eval::RecognizerWeights::read(&weights.join("recognizer"))?;
            let device = burn::prelude::Device::flex();
            // Each model's shipped seed (weights/NAME) and any further training seeds
            // (weights/seeds/NAME-SEED), with the whole model where it was kept (NAME.vae).
            let mut loaded = Vec::new();
            for (name, file) in [
                ("ACTOR baseline", "baseline"),
                ("Ours (addition)", "add"),
                ("Ours (concatenation)", "concat"),
                ("Ours (concatenation), critic and spectrum terms", "concat-critic"),
            ] {
                let mut paths = vec![weights.join(file)];
                if let Ok(entries) = std::fs::read_dir(weights.join("seeds")) {
                    let mut more: Vec<std::path::PathBuf> = entries
                        .flatten()
                        .map(|e| e.path())
                        .filter(|p| {
                            p.extension().is_some_and(|x| x == "json")
                                && !p.to_string_lossy().ends_with(".vae.json")
                                && p.file_stem().is_some_and(|s| {
                                    // NAME-SEED: a number after the name, so concat-critic-8 is
                                    // not a seed of concat.
                                    s.to_string_lossy()
                                        .strip_prefix(&format!("{file}-"))
                                        .is_some_and(|seed| seed.parse::<u64>().is_ok())
                                })
                        })
                        .map(|p| p.with_extension(""))
                        .collect();
                    more.sort();
                    paths.extend(more);
                }
                let mut seeds = Vec::new();
                for path in paths {
                    let w = fallgen::vae::weights::Weights::read(&path, &device)?;
                    let vae = fallgen::vae::weights::read_checkpoint(&with_ext(&path, "vae"), &device)
                        .ok()
                        .map(|(_, m)| m);
                    seeds.push((w.meta.settings.train.seed, w, vae));
                }
                loaded.push((name.to_string(), file, seeds));
            }
            let critic = if best_of > 1 {
                Some(fallgen::vae::critic::CriticWeights::read(&critic, &device)?)
            } else {
                None
            };
            let models: Vec<fallgen::eval::ModelRows> = loaded
                .iter()
                .map(|(n, file, seeds)| fallgen::eval::ModelRows {
                    name: n.clone(),
                    seeds: seeds
                        .iter()
                        .map(|(seed, w, vae)| fallgen::eval::SeedModel {
                            seed: *seed,
                            weights: w,
                            vae: vae.as_ref(),
                        })
                        .collect(),
                    diagnostics: *file == "concat-critic",
                    best_of: critic
                        .as_ref()
                        .filter(|_| *file == "concat-critic")
                        .map(|c| (best_of, &c.model)),
                })
                .collect();
            let started = std::time::Instant::now();
            let table = fallgen::eval::Evaluation {
                o: &o,
                dir: &dir,
                bodies: &bodies,
                recognizer: &rec,
                repetitions,
                seed: 2024,
            }
            .run(&models, &mut |what| {
                eprintln!("evaluating {what} ({:.0} s)", started.elapsed().as_secs_f32())
            })?;
            let md = table.markdown();
            std::fs::write(with_ext(&out, "md"), &md).map_err(|e| e.to_string())?;
            std::fs::write(with_ext(&out, "svg"), table.svg()).map_err(|e| e.to_string())?;
            std::fs::write(
                with_ext(&out, "json"),
                serde_json::to_string_pretty(&table).map_err(|e| e.to_string())?,
            )
            .map_err(|e| e.to_string())?;
            say!("{md}");
            say!("evaluated in {:.0} s: {}.md", started.elapsed().as_secs_f32(), out.display());
        }
        Command::PlotLosses { logs, out } => {
            let mut series = Vec::new();
            for log in &logs {
                let name = log.display().to_string();
                let text = std::fs::read_to_string(log).map_err(|e| format!("{name}: {e}"))?;
                let stem = log.file_stem().and_then(|s| s.to_str()).unwrap_or("log");
                for mut s in fallgen::figures::plot::csv_series(&name, &text, &["steps_per_s"])? {
                    if logs.len() > 1 {
                        s.name = format!("{stem} {}", s.name);
                    }
                    series.push(s);
                }
            }
            std::fs::write(
                &out,
                fallgen::figures::plot::log_chart("training losses (log scale)", "epoch", &series),
            )
            .map_err(|e| format!("{}: {e}", out.display()))?;
            say!("wrote {}", out.display());
        }
        Command::Train { config, out, baseline, dir, bodies, epochs, resume, backend, profile } => {
            train(&config, &out, baseline, &dir, &bodies, epochs, resume, &backend, profile)?
        }
        Command::Generate { weights, labels, seed, frames, temperature, body, bodies, out } => generate(
            &weights,
            &labels,
            seed.as_deref(),
            frames.as_deref(),
            temperature,
            body.as_deref(),
            &bodies,
            &out,
        )?,
        Command::Convert { input, output, map, body, bodies } => {
            let clip = read_motion(&input, map.as_deref())?;
            let out_name = output.display().to_string();
            let bytes =
                match output.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase().as_str()
                {
                    "npz" => fallgen::motion::formats::amass::write(&clip, &body),
                    "bvh" => fallgen::motion::formats::bvh::write(&clip, &body_named(&bodies, &body)?.rest)
                        .into_bytes(),
                    _ => return Err(format!("{out_name}: write .npz or .bvh")),
                };
            std::fs::write(&output, bytes).map_err(|e| format!("{out_name}: {e}"))?;
            say!("{}: {} frames at {} fps -> {out_name}", input.display(), clip.frame_count(), clip.fps);
        }
        Command::Strip { input, body, bodies, out, frames } => {
            let clip = read_motion(&input, None)?;
            let b = body_named(&bodies, &body)?;
            let n = clip.frame_count();
            let picks: Vec<usize> = (0..frames).map(|i| i * (n - 1) / (frames - 1).max(1)).collect();
            fallgen::figures::render::write_png(
                &fallgen::figures::render::film_strip(&b, &clip, &picks, 1.1, (200, 280)),
                &out,
            )
            .map_err(|e| format!("{}: {e}", out.display()))?;
            say!("{}: {n} frames, wrote {}", input.display(), out.display());
        }
        Command::Positions { input, frame, map, body, bodies } => {
            let clip = read_motion(&input, map.as_deref())?;
            if frame >= clip.frame_count() {
                return Err(format!(
                    "{}: frame {frame} is past the last frame ({})",
                    input.display(),
                    clip.frame_count() - 1
                ));
            }
            let b = body_named(&bodies, &body)?;
            // The clip on the body it was made for: scaled to its own pelvis height.
            let k = clip.pelvis_height / b.rest.pelvis_height();
            let rest = fallgen::motion::kinematics::RestSkeleton { joints: b.rest.joints.map(|j| j * k) };
            let fk = fallgen::motion::kinematics::forward(&rest, &clip.frame(frame));
            let joints: serde_json::Map<String, serde_json::Value> = fk
                .positions
                .iter()
                .enumerate()
                .map(|(j, p)| {
                    (
                        fallgen::motion::skeleton::JOINT_NAMES[j].to_string(),
                        serde_json::json!([p.x, p.y, p.z]),
                    )
                })
                .collect();
            say!("{}", serde_json::Value::Object(joints));
        }
        Command::RenderBodies { bodies, out } => {
            let mut panels = Vec::new();
            for kind in BodyKind::ALL {
                let body = load(&bodies.join(kind.file_name()))?;
                for mut pose in [Pose::rest(), fallgen::motion::demo::strong_pose()] {
                    fallgen::motion::demo::rest_on_floor(&body.rest, &mut pose);
                    for yaw in [0.0f32, 1.2] {
                        let cam = OrbitCamera {
                            yaw,
                            pitch: 0.12,
                            distance: 3.6,
                            target: glam::Vec3::new(0.0, 0.85, 0.0),
                            follow: false,
                        };
                        panels.push(fallgen::figures::render::render(&body, &pose, &cam, 360, 480));
                    }
                }
            }
            if let Some(dir) = out.parent() {
                std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            }
            fallgen::figures::render::write_png(&fallgen::figures::render::sheet(&panels, 4), &out)
                .map_err(|e| format!("{}: {e}", out.display()))?;
            say!("wrote {}", out.display());
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("fallgen: {e}");
            ExitCode::FAILURE
        }
    }
}
