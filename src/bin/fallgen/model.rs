//! Commands of the model: train it, generate with it, check and time what it makes.

use std::path::{Path, PathBuf};

use clap::Subcommand;
use fallgen::score::ontology::Ontology;
use fallgen::vae::training::run::{Progress, Run, Sink};

use crate::args::{self, Backend, Bodies, BodyArg, Critic, Data, Model};
use crate::say;

#[derive(Subcommand)]
pub enum Command {
    /// Train a model (the cyclic VAE or the ACTOR baseline) on the dataset's training split.
    Train {
        /// TOML with [model] and [train] tables (configs/*.toml).
        #[arg(long)]
        config: PathBuf,
        /// Writes OUT.bin (weights), OUT.json (metadata), OUT.csv (loss log), OUT.vae.* (the
        /// whole model).
        #[arg(long)]
        out: PathBuf,
        /// Train the ACTOR baseline (one pair over the whole fall) instead.
        #[arg(long)]
        baseline: bool,
        #[command(flatten)]
        data: Data,
        /// Override the config's epochs.
        #[arg(long)]
        epochs: Option<usize>,
        /// Go on from OUT.ckpt (written every `checkpoint_every` epochs).
        #[arg(long)]
        resume: bool,
        #[arg(long, value_enum, default_value = "flex")]
        backend: Backend,
        /// Instead of training, time this many steps of the glitch phase part by part and
        /// print where a step's time goes (Markdown).
        #[arg(long)]
        profile: Option<usize>,
        /// Threads sharing the phases' steps (at most one a phase; default: as many as cores).
        /// The weights do not depend on it: only how busy the cores are.
        #[arg(long)]
        workers: Option<usize>,
    },
    /// Train the critic (a per-phase temporal CNN that reads labels, for the label loss on
    /// prior samples; not the evaluation's recognizer).
    TrainCritic {
        #[arg(long, default_value = fallgen::vae::weights::CRITIC)]
        out: PathBuf,
        #[arg(long, default_value_t = 40)]
        epochs: usize,
        #[arg(long, default_value_t = 23)]
        seed: u64,
        #[arg(long, default_value_t = 15.0)]
        fps: f32,
        /// Read world joint positions instead of rotation rows: a reader of another family than
        /// the critics a model trains against, for judging models (`generate-check --critic`).
        #[arg(long)]
        positions: bool,
        #[command(flatten)]
        data: Data,
    },
    /// Generate a fall with trained weights, phase by phase; writes glb (the body and the fall
    /// as its animation), npz, bvh or json (by the extension of --out).
    Generate {
        #[command(flatten)]
        model: Model,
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
        #[arg(long, value_enum)]
        body: Option<BodyArg>,
        #[command(flatten)]
        bodies: Bodies,
        #[command(flatten)]
        critic: Critic,
        /// Frames a second of a glb, bvh or npz (default: a glb 30, the others the model's
        /// own); json keeps the model's.
        #[arg(long)]
        fps: Option<f32>,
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
        /// Critics (paths without extension, repeatable) whose reading of each generated phase
        /// is reported per head: the one the model trained against beside others.
        #[arg(long = "critic")]
        critics: Vec<PathBuf>,
        /// The real trials' signature rates are read from here.
        #[command(flatten)]
        data: Data,
    },
    /// Time generating whole falls natively (burn-flex): the median of `runs` after warm-up,
    /// printed as JSON (scripts/bench puts it beside the browser's numbers).
    BenchGenerate {
        #[command(flatten)]
        model: Model,
        #[arg(long, default_value_t = 30)]
        runs: usize,
        #[command(flatten)]
        bodies: Bodies,
        /// Time instead how generation grows with the fall's length (1-10 s a phase) and the
        /// number of falls made at once (1, 4, 16).
        #[arg(long)]
        growth: bool,
    },
    /// Rewrite shipped weights (decoders, or a critic) as training now writes them: floats in
    /// f16 (from the f32 checkpoint `NAME.vae` where there is one), and decoders with a memory
    /// of one token with their cross-attention's dead parts folded away. Says how far a fall
    /// moved.
    Compact {
        /// Weights paths without extension (weights/concat, weights/critic, ...).
        #[arg(required = true)]
        weights: Vec<PathBuf>,
    },
    /// Write the decoders' tensors by path and one reference fall (inputs and each phase's
    /// output) as .npz, for running the same decoder in another framework
    /// (benches/torch_decoder.py does, in PyTorch).
    ExportDecoder {
        #[command(flatten)]
        model: Model,
        #[arg(long)]
        out: PathBuf,
    },
}

/// Training's progress on stderr: a bar, the losses, the time left.
struct Terminal;

impl Sink for Terminal {
    fn resumed(&mut self, epoch: usize, checkpoint: &Path, optimisers: Result<(), &fallgen::vae::VaeError>) {
        match optimisers {
            Ok(()) => {
                say!("resuming at epoch {epoch} from {}, its optimisers' states too", checkpoint.display());
            }
            Err(e) => {
                say!(
                    "resuming at epoch {epoch} from {} with fresh optimisers, so not as the uninterrupted run would (their states: {})",
                    checkpoint.display(),
                    fallgen::error::report(e)
                );
            }
        }
    }

    fn epoch(&mut self, row: &fallgen::vae::config::LogRow, p: &Progress) {
        let bar = (row.epoch * 20 / p.epochs.max(1)).min(20);
        eprintln!(
            "[{}{}] epoch {:>4}/{}  params {:.5}  kl {:.3}  initial {:.5} ({:.5} on the skin)  joints {:.5}  vertices {:.5}  floor {:.6}  spectrum {:.5}  critic {:.4}  limits {:.5}  ending {:.4}  low {:.5}  side {:.5}  feet {:.5}  floor (prior) {:.5}  spectrum (prior) {:.5}  band (prior) {:.5}  speed (prior) {:.5}  {:.1} steps/s ({} an epoch)  {:.0} s left",
            "#".repeat(bar),
            " ".repeat(20 - bar),
            row.epoch,
            p.epochs,
            row.params,
            row.kl,
            row.initial,
            row.initial_vertices,
            row.joints,
            row.vertices,
            row.floor,
            row.spectrum,
            row.critic,
            row.limits,
            row.ending,
            row.ending_low,
            row.ending_side,
            row.feet,
            row.floor_prior,
            row.spectrum_prior,
            row.band_prior,
            row.speed_prior,
            row.steps_per_s,
            p.steps_per_epoch,
            p.seconds_left
        );
    }

    fn checkpoint(&mut self, epoch: usize, path: &Path, written: Result<(), &fallgen::vae::VaeError>) {
        match written {
            Ok(()) => eprintln!("checkpoint at epoch {epoch}: {}", path.display()),
            Err(e) => eprintln!("checkpoint at epoch {epoch} not written: {}", fallgen::error::report(e)),
        }
    }
}

/// "7.3.12" -> [7, 3, 12].
fn dotted<T: std::str::FromStr>(what: &str, text: &str) -> anyhow::Result<Vec<T>> {
    text.split('.')
        .map(|s| s.parse::<T>().map_err(|_| anyhow::anyhow!("{what} '{text}': numbers separated by dots")))
        .collect()
}

pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Train { config, out, baseline, data, epochs, resume, backend, profile, workers } => {
            let bodies = data.bodies.load_all()?;
            let device = backend.device()?.autodiff();
            let mut run = Run::new(&config, &out, baseline, data.dir(), &bodies, epochs, device)?;
            run.workers = workers;
            if let Some(steps) = profile {
                say!("{}", run.profile(steps)?.markdown());
                return Ok(());
            }
            let trained = run.train(resume, &mut Terminal)?;
            let held_out = trained.meta.held_out_joint_error_mm.map_or_else(
                || "no held-out trials to measure it on".to_string(),
                |mm| format!("held-out joint error {mm:.1} mm"),
            );
            say!(
                "trained in {:.0} s: {}.bin; {held_out}",
                trained.meta.training_seconds,
                trained.out.display()
            );
        }
        Command::TrainCritic { out, epochs, seed, fps, positions, data } => {
            let o = Ontology::falls();
            let bodies = data.bodies.load_all()?;
            let w = fallgen::vae::critic::training::train(
                &o,
                data.dir(),
                &bodies,
                fps,
                epochs,
                seed,
                positions,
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
        Command::Generate { model, labels, seed, frames, temperature, body, bodies, critic, fps, out } => {
            generate(
                &model.weights,
                &labels,
                seed,
                frames,
                temperature,
                body,
                &bodies,
                &critic.critic,
                fps,
                &out,
            )?;
        }
        Command::GenerateCheck { weights, seeds, every, temperature, critics, data } => {
            let w = args::weights(&weights)?;
            let bodies = data.bodies.load_all()?;
            let device = burn::prelude::Device::flex();
            let critic_weights = critics
                .iter()
                .map(|p| fallgen::vae::critic::CriticWeights::read(p, &device))
                .collect::<Result<Vec<_>, _>>()?;
            let models: Vec<&fallgen::vae::critic::Critic> =
                critic_weights.iter().map(|c| &c.model).collect();
            let c = fallgen::eval::generated::check(&w, &bodies, seeds, every, temperature, &models);
            if c.every != every.max(1) {
                say!(
                    "--every {every} raised to {}: a stride that shares a factor with a group's size asks only some of its values",
                    c.every
                );
            }
            say!(
                "{} falls generated, {} with problems; before settling on the floor {} went more than 2 cm below it (deepest {:.3} m)",
                c.checked,
                c.failed.len(),
                c.raw_below,
                c.raw_worst
            );
            say!(
                "more than 2 cm below the floor before settling: frames by phase {}; falls by body {}; falls by the last phase's words {}",
                share_list(&c.below_by_phase, 3),
                share_list(&c.below_by_body, 2),
                share_list(&c.below_by_word, 2)
            );
            // Beside the real data's (the held-out and training trials at the model's rate).
            let real = fallgen::eval::real_signature_tally(&w.meta.ontology, data.dir(), &bodies, w.meta.fps)
                .unwrap_or_default();
            say!(
                "label signatures (share of falls asked for the value that pass, and the median measured; real trials at {} fps beside):",
                w.meta.fps
            );
            for (k, t) in &c.signatures {
                let r = real.get(k);
                say!(
                    "  {k:<24} {:.2} of {:>5}   real {}   median {:.3} (real {})",
                    t.share(),
                    t.count(),
                    r.map_or("-".to_string(), |r| format!("{:.2}", r.share())),
                    t.median(),
                    r.map_or("-".to_string(), |r| format!("{:.3}", r.median()))
                );
            }
            // One number a model: how the page's model is chosen (README, *The model*).
            let shares: Vec<f32> = c.signatures.values().map(fallgen::eval::SignatureTally::share).collect();
            say!(
                "mean share that pass, over the {} signatures: {:.3}",
                shares.len(),
                shares.iter().sum::<f32>() / shares.len().max(1) as f32
            );
            let data_p = fallgen::eval::generated::training_plausibility(
                &w.meta.ontology,
                data.dir(),
                &bodies,
                w.meta.fps,
            )
            .unwrap_or_default();
            let (g, r) = (&c.plausibility, &data_p.0);
            say!(
                "plausibility (the training trials at {} fps beside): jerk {:.1} m/s^3 ({:.1}), ending lying still {:.2} ({:.2}), frames beyond joint limits {:.3} ({:.3}), foot slide {:.3} m/s ({:.3})",
                w.meta.fps,
                g.jerk,
                r.jerk,
                g.ends_lying_still,
                r.ends_lying_still,
                g.limit_frames,
                r.limit_frames,
                g.foot_slide,
                r.foot_slide
            );
            say!("ending lying still, by the last phase's words: {}", share_list(&c.endings, 2));
            let mut joints: Vec<(&&str, &usize)> = c.limits_by_joint.iter().collect();
            joints.sort_by(|a, b| b.1.cmp(a.1));
            let joints: Vec<String> = joints.iter().take(6).map(|(j, n)| format!("{j} {n}")).collect();
            say!(
                "frames beyond joint limits, by phase: {}; the joints most often beyond (frames): {}",
                share_list(&c.limits_by_phase, 3),
                joints.join(", ")
            );
            say!(
                "falls with a frame beyond a joint limit, by the last phase's words: {}",
                share_list(&c.limits_by_word, 2)
            );
            let mean = |(s, n): &(f32, usize)| *s / (*n).max(1) as f32;
            let slides: Vec<String> = c
                .foot_slide_by_phase
                .iter()
                .map(|(k, v)| {
                    let real = data_p.1.get(k).map_or("-".to_string(), |r| format!("{:.3}", mean(r)));
                    format!("{k} {:.3} ({real})", mean(v))
                })
                .collect();
            say!("foot slide by phase, m/s (the training trials beside): {}", slides.join(", "));
            // Which area an impact moved first, and when each began (frames after the
            // impact's start), beside every trial's: the asked area late, or another early.
            let real_onsets =
                fallgen::eval::generated::real_impact_onsets(&w.meta.ontology, data.dir(), w.meta.fps)
                    .unwrap_or_default();
            let onsets: Vec<String> = c
                .impact_onsets
                .iter()
                .map(|(asked, t)| {
                    let r = real_onsets.get(asked).cloned().unwrap_or_default();
                    // Every impact tallies every area (moving or not), so these are all four.
                    let areas: Vec<&str> = t.starts.keys().copied().collect();
                    let firsts: Vec<String> = areas
                        .iter()
                        .filter(|a| t.first_share(a) > 0.0 || r.first_share(a) > 0.0)
                        .map(|a| format!("{a} {:.2} ({:.2})", t.first_share(a), r.first_share(a)))
                        .collect();
                    let frame = |s: Option<f32>| s.map_or("-".to_string(), |f| format!("{f:.1}"));
                    let starts: Vec<String> = areas
                        .iter()
                        .map(|a| format!("{a} {} ({})", frame(t.mean_start(a)), frame(r.mean_start(a))))
                        .collect();
                    format!(
                        "{asked} asked, {} impacts: first {}; moving from frame {}",
                        t.impacts,
                        firsts.join(", "),
                        starts.join(", ")
                    )
                })
                .collect();
            say!(
                "impacts, the area that moved first and when each began (the trials beside): {}",
                onsets.join("; ")
            );
            for (path, reads) in critics.iter().zip(&c.critic_reads) {
                say!("read as asked by the critic {}: {}", path.display(), share_list(reads, 2));
            }
            for (path, confusion) in critics.iter().zip(&c.critic_confusion) {
                // Only the words read otherwise in some fall, each with what it was read as.
                let lost: Vec<String> = confusion
                    .iter()
                    .filter_map(|(asked, reads)| {
                        let word = asked.rsplit(' ').next().unwrap_or("");
                        let n: usize = reads.values().sum();
                        let right = reads.get(word).copied().unwrap_or(0);
                        (right < n).then(|| {
                            let instead: Vec<String> = reads
                                .iter()
                                .filter(|(v, _)| v.as_str() != word)
                                .map(|(v, k)| format!("{v} {k}"))
                                .collect();
                            format!("{asked} {right}/{n} (else {})", instead.join(", "))
                        })
                    })
                    .collect();
                say!("words the critic {} reads otherwise: {}", path.display(), lost.join("; "));
            }
            if !critics.is_empty() && !w.meta.baseline {
                // Where a head is lost: the training trials' phases drawn from the prior from
                // their own initial poses, at their own lengths and at the asked ones.
                let split = fallgen::vae::data::Split::load(&w.meta.ontology, data.dir(), false, w.meta.fps)?;
                let from = fallgen::eval::generated::reads_from_trials(&w, &split, &models, temperature);
                for (path, [real, own, asked]) in critics.iter().zip(&from) {
                    say!(
                        "the training trials' phases, {}: their own frames {}; drawn from their initial poses at their own lengths {}; at the asked lengths {}",
                        path.display(),
                        share_list(real, 2),
                        share_list(own, 2),
                        share_list(asked, 2)
                    );
                }
            }
            if !c.failed.is_empty() {
                anyhow::bail!("{}", c.failed.into_iter().take(20).collect::<Vec<_>>().join("\n"));
            }
        }
        Command::BenchGenerate { model, runs, bodies, growth: true } => {
            let _ = bodies;
            let w = args::weights(&model.weights)?;
            let start = std::time::Instant::now();
            let now = || start.elapsed().as_secs_f64() * 1000.0;
            say!("{}", serde_json::to_string(&fallgen::vae::bench::growth(&w, runs, &now))?);
        }
        Command::BenchGenerate { model, runs, bodies, growth: false } => {
            let w = args::weights(&model.weights)?;
            let body = bodies.load(fallgen::motion::body::BodyKind::Male)?;
            say!("{}", serde_json::to_string(&fallgen::vae::bench::run(&w, &body, runs))?);
        }
        Command::Compact { weights } => {
            for path in weights {
                compact(&path)?;
            }
        }
        Command::ExportDecoder { model, out } => {
            let w = args::weights(&model.weights)?;
            let bytes = fallgen::vae::export::decoder_npz(&w, 1.0, &burn::prelude::Device::flex())?;
            args::write(&out, bytes)?;
            say!(
                "{}: {} decoders of {} and a reference fall",
                out.display(),
                w.model.phases.len(),
                model.weights.display()
            );
        }
    }
    Ok(())
}

/// Rewrites `path` (decoders or a critic, told apart by their metadata) in f16.
fn compact(path: &Path) -> anyhow::Result<()> {
    use fallgen::vae::weights::{Pair, Weights, with_ext};
    let device = burn::prelude::Device::flex();
    let before = std::fs::metadata(with_ext(path, "bin"))?.len();
    let pair = Pair::read(path)?;
    // Decoders' metadata names their variant; a critic's does not.
    let decoders =
        serde_json::from_str::<serde_json::Value>(&pair.json).is_ok_and(|v| v.get("variant").is_some());
    if decoders {
        let w = Weights::from_bytes(&pair.json_name, &pair.json, &pair.bin_name, pair.bin, &device)?;
        let fall = |w: &Weights| {
            let l = w.meta.ontology.default_labels();
            fallgen::vae::inference::generate_fall(w, &l, &[1, 2, 3], &[], 1.0, &device)
        };
        let was = fall(&w);
        // From the f32 checkpoint where training left one: f16 is then rounded once, from the
        // weights as trained, not again from an earlier rounding.
        let checkpoint = with_ext(path, "vae");
        let model = if with_ext(&checkpoint, "bin").exists() {
            fallgen::vae::weights::read_checkpoint(&checkpoint, &device)?.1.decoders()
        } else {
            w.model.clone()
        };
        Weights::write(&w.meta, &model, path)?;
        let moved = was.largest_joint_gap(
            &fall(&Weights::read(path, &device)?),
            &fallgen::motion::kinematics::RestSkeleton::reference(),
        );
        say!(
            "{}: {before} -> {} bytes; the default fall moved at most {:.2} mm",
            path.display(),
            std::fs::metadata(with_ext(path, "bin"))?.len(),
            moved * 1000.0
        );
    } else {
        let c = fallgen::vae::critic::CriticWeights::from_bytes(
            &pair.json_name,
            &pair.json,
            &pair.bin_name,
            pair.bin,
            &device,
        )?;
        c.write(path)?;
        say!("{}: {before} -> {} bytes", path.display(), std::fs::metadata(with_ext(path, "bin"))?.len());
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn generate(
    weights: &Path,
    labels: &str,
    seed: Option<String>,
    frames: Option<String>,
    temperature: Option<f32>,
    body: Option<BodyArg>,
    bodies: &Bodies,
    critic: &Path,
    fps: Option<f32>,
    out: &Path,
) -> anyhow::Result<()> {
    use fallgen::score::preset::{Limits, Preset};
    let w = args::weights(weights)?;
    let o = &w.meta.ontology;
    let (preset, notices) = Preset::parse_over(&Preset::default_for(o), o, &Limits::default(), labels);
    if !notices.is_empty() {
        anyhow::bail!("'{labels}': {}", notices.join("; "));
    }
    let seeds: Vec<u64> = match seed {
        Some(s) => dotted("seed", &s)?,
        None => preset.seeds.clone(),
    };
    let lengths: Vec<Option<usize>> = match frames {
        Some(f) => dotted::<usize>("frames", &f)?.into_iter().map(Some).collect(),
        None => preset.frames(w.meta.fps),
    };
    let temperature = temperature.unwrap_or(preset.temperature);
    let max = w.meta.settings.model.max_frames;
    if let Some(bad) = lengths.iter().flatten().find(|&&n| n == 0 || n > max) {
        anyhow::bail!("frames: {bad} is not a phase length this model makes (1 to {max})");
    }
    if !(0.0..=10.0).contains(&temperature) {
        anyhow::bail!("temperature {temperature}: use 0 (the mean fall) to about 2");
    }
    let device = burn::prelude::Device::flex();
    let critic = if preset.pick > 1 {
        Some(fallgen::vae::critic::CriticWeights::read(critic, &device)?)
    } else {
        None
    };
    let raw = fallgen::vae::inference::generate_fall_picked(
        &w,
        critic.as_ref().map(|c| &c.model),
        &preset.labels,
        &seeds,
        &lengths,
        temperature,
        preset.pick,
        &device,
    );
    let kind = body.map_or(preset.body, Into::into);
    let b = bodies.load(kind)?;
    let clip = fallgen::vae::inference::settle(&raw, &b);
    let out_name = out.display().to_string();
    // The preset in a .glb, so the file leads back to its link.
    let export =
        fallgen::motion::formats::Export { fps, extras: serde_json::json!({ "preset": preset.fragment(o) }) };
    let bytes = fallgen::motion::formats::save_motion(&out_name, &clip, &b, kind, &export)?;
    args::write(out, bytes)?;
    say!("{}: {} frames at {} fps -> {out_name}", clip.name, clip.frame_count(), clip.fps);
    Ok(())
}

/// "key share, ..." for counts of (those that pass, all), each share to `digits` decimals.
fn share_list(counts: &std::collections::BTreeMap<String, (usize, usize)>, digits: usize) -> String {
    let parts: Vec<String> = counts
        .iter()
        .map(|(k, (ok, n))| format!("{k} {:.digits$}", *ok as f32 / (*n).max(1) as f32))
        .collect();
    parts.join(", ")
}
