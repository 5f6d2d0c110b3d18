//! The fallgen command line: inspect bodies and render pictures for the docs.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use fallgen::body::{Body, BodyKind};
use fallgen::camera::OrbitCamera;
use fallgen::kinematics::Pose;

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
    },
    /// Generate a fall with trained weights, phase by phase; writes npz or bvh.
    Generate {
        /// The weights' path without extension (as given to `train --out`).
        #[arg(long)]
        weights: PathBuf,
        labels: String,
        /// One seed, or one per phase separated by dots (7.3.12).
        #[arg(long, default_value = "1")]
        seed: String,
        #[arg(long, default_value_t = 1.0)]
        temperature: f32,
        #[arg(long, default_value = "male")]
        body: String,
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
    let o = fallgen::ontology::Ontology::falls();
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
        DatasetCommand::Sheets { dir, bodies, out, trials, frames } => {
            let bodies = fallgen::dataset::load_bodies(&bodies)?;
            let m = fallgen::dataset::read_manifest(&dir)?;
            std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
            let mut index = String::from(
                "# Contact sheets\n\nMade by `fallgen dataset sheets`: for every value of every attribute group, \nframes spread over a few trials of the committed dataset (synthetic: the virtual performer), \none trial a row, time running left to right, the frames spread over the phase the attribute \nbelongs to.\n",
            );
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
                    for t in &picked {
                        let clip = fallgen::dataset::load_trial(&o, &dir, t)?;
                        // Frames spread over the phase this attribute belongs to.
                        let span = clip
                            .phases
                            .iter()
                            .find(|s| &s.phase == phase)
                            .map_or((0, clip.frame_count()), |s| (s.start, s.end));
                        let n = span.1 - span.0;
                        let picks: Vec<usize> =
                            (0..frames).map(|i| span.0 + i * (n - 1) / (frames - 1).max(1)).collect();
                        rows.push(fallgen::render::film_strip(
                            &bodies[&t.body],
                            &clip,
                            &picks,
                            1.1,
                            (110, 150),
                        ));
                    }
                    let file = format!("{phase}-{}-{}.png", group.name, v.name);
                    fallgen::render::write_png(&fallgen::render::sheet(&rows, 1), &out.join(&file))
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
fn read_motion(path: &std::path::Path, map: Option<&std::path::Path>) -> Result<fallgen::clip::Clip, String> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| format!("{name}: {e}"))?;
    let map = match map {
        Some(m) => {
            let t = std::fs::read_to_string(m).map_err(|e| format!("{}: {e}", m.display()))?;
            Some(
                fallgen::formats::bvh::JointMap::from_json(&m.display().to_string(), &t)
                    .map_err(|e| e.to_string())?,
            )
        }
        None => None,
    };
    fallgen::formats::open_motion(&name, &bytes, map.as_ref()).map_err(|e| e.to_string())
}

/// What `train` stores beside the weights: enough to rebuild the model and use it.
#[derive(serde::Serialize, serde::Deserialize)]
struct WeightsMeta {
    ontology: fallgen::ontology::Ontology,
    baseline: bool,
    groups: Vec<Vec<usize>>,
    settings: fallgen::vae::training::TrainFile,
    fps: f32,
    pelvis_height: f32,
    durations: fallgen::vae::data::DurationStats,
    start_frame: fallgen::vae::data::Frame,
    /// FNV-1a of the manifest the model was trained on.
    data_hash: String,
    final_losses: Option<fallgen::vae::training::LogRow>,
}

fn fnv(bytes: &[u8]) -> String {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for b in bytes {
        h = (h ^ *b as u64).wrapping_mul(0x100_0000_01b3);
    }
    format!("{h:016x}")
}

fn with_ext(p: &std::path::Path, ext: &str) -> PathBuf {
    let mut s = p.as_os_str().to_owned();
    s.push(format!(".{ext}"));
    PathBuf::from(s)
}

fn train(
    config: &std::path::Path,
    out: &std::path::Path,
    baseline: bool,
    dir: &std::path::Path,
    bodies: &std::path::Path,
    epochs: Option<usize>,
) -> Result<(), String> {
    use burn::prelude::*;
    use fallgen::vae::{data, training};
    let text = std::fs::read_to_string(config).map_err(|e| format!("{}: {e}", config.display()))?;
    let mut file = training::TrainFile::from_toml(&config.display().to_string(), &text)?;
    if let Some(e) = epochs {
        file.train.epochs = e;
    }
    let o = fallgen::ontology::Ontology::falls();
    let bodies = fallgen::dataset::load_bodies(bodies)?;
    let m = fallgen::dataset::read_manifest(dir)?;
    let groups = fallgen::vae::model::VaeConfig::groups_for(&o, baseline);
    let mut phases: Vec<Vec<data::PhaseSample>> = vec![Vec::new(); groups.len()];
    let mut all = Vec::new();
    let mut pelvis = std::collections::HashMap::new();
    for t in m.trials.iter().filter(|t| !data::held_out(&t.trial)) {
        let clip = fallgen::dataset::load_trial(&o, dir, t)?;
        let labels = fallgen::dataset::entry_labels(&o, t)?;
        pelvis.insert(t.trial.clone(), (t.body, clip.pelvis_height));
        let s = data::phase_samples(&o, &t.trial, &clip, &labels);
        all.extend(s.iter().cloned());
        if baseline {
            phases[0].push(data::whole_sample(&t.trial, &clip, &labels));
        } else {
            for x in s {
                phases[x.phase].push(x);
            }
        }
    }
    let durations = data::DurationStats::from_samples(&o, &all);
    let start_frame = all.iter().find(|s| s.phase == 0).map(|s| s.frames[0]).ok_or("no training samples")?;
    let device = Device::flex().autodiff();
    device.seed(file.train.seed);
    let cfg = file.vae_config(groups.clone());
    let aug = data::AugmentConfig::default();
    let augment = |s: &data::PhaseSample, r: &mut fallgen::rng::Rng| {
        let (body, ph) = pelvis[&s.trial];
        data::augment(s, &aug, &bodies[&body], ph, r)
    };
    let steps: usize = phases.iter().map(|p| p.len().div_ceil(file.train.batch.max(1))).sum();
    let total = file.train.epochs;
    let started = std::time::Instant::now();
    let mut csv = String::from("epoch,params,kl,initial,joints,vertices,steps_per_s\n");
    // The skin loss looks at a sample of the male body's vertices.
    let skin = fallgen::vae::kinematics::SkinSample::new(
        &bodies[&fallgen::body::BodyKind::Male],
        file.train.vertex_stride,
        &device,
    );
    let (model, log) = training::train(
        cfg.init(&device),
        &phases,
        &file.train,
        !baseline,
        &device,
        &augment,
        Some(&skin),
        &mut |row| {
            let left = started.elapsed().as_secs_f32() / row.epoch as f32 * (total - row.epoch) as f32;
            eprintln!(
                "epoch {:>4}/{total}  params {:.5}  kl {:.3}  initial {:.5}  joints {:.5}  vertices {:.5}  {:.1} steps/s ({steps} a epoch)  {:.0} s left",
                row.epoch, row.params, row.kl, row.initial, row.joints, row.vertices, row.steps_per_s, left
            );
            csv += &format!(
                "{},{},{},{},{},{},{}\n",
                row.epoch, row.params, row.kl, row.initial, row.joints, row.vertices, row.steps_per_s
            );
        },
    );
    if let Some(parent) = out.parent() {
        std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
    }
    let bytes =
        model.valid().into_record().into_bytes().map_err(|e| format!("saving weights: {e:?}"))?.to_vec();
    std::fs::write(with_ext(out, "bin"), bytes).map_err(|e| format!("{}: {e}", out.display()))?;
    let manifest_bytes = std::fs::read(dir.join("manifest.json")).map_err(|e| e.to_string())?;
    let meta = WeightsMeta {
        ontology: o,
        baseline,
        groups,
        settings: file,
        fps: m.fps,
        pelvis_height: bodies[&fallgen::body::BodyKind::Male].rest.pelvis_height(),
        durations,
        start_frame,
        data_hash: fnv(&manifest_bytes),
        final_losses: log.last().cloned(),
    };
    std::fs::write(with_ext(out, "json"), serde_json::to_string_pretty(&meta).unwrap())
        .map_err(|e| e.to_string())?;
    std::fs::write(with_ext(out, "csv"), csv).map_err(|e| e.to_string())?;
    say!("trained in {:.0} s: {}.bin", started.elapsed().as_secs_f32(), out.display());
    Ok(())
}

fn generate_check(
    weights: &std::path::Path,
    seeds: u64,
    every: usize,
    bodies: &std::path::Path,
) -> Result<(), String> {
    let (meta, model) = load_weights(weights)?;
    let o = meta.ontology.clone();
    let body = body_named(bodies, "male")?;
    // Every combination, in order: an odometer over the groups.
    let groups: Vec<(usize, usize, usize)> = o.groups().map(|(p, g, gr)| (p, g, gr.values.len())).collect();
    let total: usize = groups.iter().map(|g| g.2).product();
    let (mut checked, mut failed) = (0usize, Vec::new());
    for n in (0..total).step_by(every.max(1)) {
        let mut l = o.default_labels();
        let mut k = n;
        for &(p, g, count) in &groups {
            l.choices[p][g] = k % count;
            k /= count;
        }
        for seed in 1..=seeds {
            let seeds: Vec<u64> = (0..o.phases.len() as u64).map(|p| seed * 1000 + p).collect();
            let clip = generated_clip(&meta, &model, &l, &seeds, 1.0);
            let problems = fallgen::vae::inference::problems(&clip, &body);
            checked += 1;
            if !problems.is_empty() {
                failed.push(format!("{} seed {seed}: {}", o.describe(&l), problems.join("; ")));
            }
        }
    }
    say!("{checked} falls generated, {} with problems", failed.len());
    if failed.is_empty() { Ok(()) } else { Err(failed.into_iter().take(20).collect::<Vec<_>>().join("\n")) }
}

fn load_weights(weights: &std::path::Path) -> Result<(WeightsMeta, fallgen::vae::model::FallVae), String> {
    use burn::prelude::*;
    use burn::store::ModuleRecord;
    let meta_path = with_ext(weights, "json");
    let text = std::fs::read_to_string(&meta_path).map_err(|e| format!("{}: {e}", meta_path.display()))?;
    let meta: WeightsMeta = serde_json::from_str(&text)
        .map_err(|e| format!("{}: not fallgen weights metadata ({e})", meta_path.display()))?;
    let cfg = meta.settings.vae_config(meta.groups.clone());
    let bin = with_ext(weights, "bin");
    let bytes = std::fs::read(&bin).map_err(|e| format!("{}: {e}", bin.display()))?;
    let record = ModuleRecord::from_bytes(burn::tensor::Bytes::from_bytes_vec(bytes))
        .map_err(|e| format!("{}: not a weights file ({e:?})", bin.display()))?;
    let model = cfg.init(&Device::flex()).try_load_record(record).map_err(|e| {
        format!("{}: the weights do not fit the model in {} ({e:?})", bin.display(), meta_path.display())
    })?;
    Ok((meta, model))
}

/// A fall from trained weights, phase by phase, with the data's default phase lengths.
fn generated_clip(
    meta: &WeightsMeta,
    model: &fallgen::vae::model::FallVae,
    l: &fallgen::ontology::LabelSet,
    seeds: &[u64],
    temperature: f32,
) -> fallgen::clip::Clip {
    use burn::prelude::*;
    use fallgen::vae::{data, inference};
    let o = &meta.ontology;
    let device = Device::flex();
    let requests: Vec<inference::PhaseRequest> = if meta.baseline {
        let flat: Vec<usize> = l.choices.iter().flatten().copied().collect();
        let frames = (0..o.phases.len()).map(|p| meta.durations.default_frames(o, p, &l.choices[p])).sum();
        vec![inference::PhaseRequest { labels: flat, frames, seed: seeds[0] }]
    } else {
        (0..o.phases.len())
            .map(|p| inference::PhaseRequest {
                labels: l.choices[p].clone(),
                frames: meta.durations.default_frames(o, p, &l.choices[p]),
                seed: *seeds.get(p).unwrap_or(&seeds[0]),
            })
            .collect()
    };
    let phases =
        inference::generate(model, &requests, meta.start_frame, temperature, !meta.baseline, &device);
    let frames: Vec<data::Frame> = phases.iter().flatten().copied().collect();
    let mut clip = data::decode_clip(&o.describe(l), &frames, meta.fps, meta.pelvis_height);
    if !meta.baseline {
        let mut start = 0;
        for (p, f) in phases.iter().enumerate() {
            clip.phases.push(fallgen::clip::PhaseSpan {
                phase: o.phases[p].name.clone(),
                start,
                end: start + f.len(),
                labels: o.phase_labels(l, p),
            });
            start += f.len();
        }
    }
    clip
}

fn generate(
    weights: &std::path::Path,
    labels: &str,
    seed: &str,
    temperature: f32,
    body: &str,
    bodies: &std::path::Path,
    out: &std::path::Path,
) -> Result<(), String> {
    let (meta, model) = load_weights(weights)?;
    let l = meta.ontology.parse(labels).map_err(|e| e.to_string())?;
    let seeds: Vec<u64> = seed
        .split('.')
        .map(|s| s.parse::<u64>().map_err(|_| format!("seed '{seed}': numbers separated by dots")))
        .collect::<Result<_, _>>()?;
    let clip = generated_clip(&meta, &model, &l, &seeds, temperature);
    let b = body_named(bodies, body)?;
    let out_name = out.display().to_string();
    let bytes = match out.extension().and_then(|e| e.to_str()).unwrap_or("") {
        "npz" => fallgen::formats::amass::write(&clip, body),
        "bvh" => fallgen::formats::bvh::write(&clip, &b.rest).into_bytes(),
        _ => return Err(format!("{out_name}: write .npz or .bvh")),
    };
    std::fs::write(out, bytes).map_err(|e| format!("{out_name}: {e}"))?;
    say!("{}: {} frames -> {out_name}", clip.name, clip.frame_count());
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
                    fallgen::skeleton::JOINT_NAMES[j],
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
            let o = fallgen::ontology::Ontology::falls();
            let l = o.parse(&labels).map_err(|e| e.to_string())?;
            let clip = fallgen::performer::perform(&o, &l, &b, seed).map_err(|e| e.to_string())?;
            let n = clip.frame_count();
            let picks: Vec<usize> = (0..frames).map(|i| i * (n - 1) / (frames - 1).max(1)).collect();
            fallgen::render::write_png(
                &fallgen::render::film_strip(&b, &clip, &picks, yaw, (200, 280)),
                &out,
            )
            .map_err(|e| format!("{}: {e}", out.display()))?;
            let spans: Vec<String> =
                clip.phases.iter().map(|p| format!("{} {}..{}", p.phase, p.start, p.end)).collect();
            say!("{}: {} frames ({}), wrote {}", clip.name, n, spans.join(", "), out.display());
        }
        Command::Dataset { command } => dataset(command)?,
        Command::GenerateCheck { weights, seeds, every, bodies } => {
            generate_check(&weights, seeds, every, &bodies)?
        }
        Command::PlotLosses { logs, out } => {
            let mut series = Vec::new();
            for log in &logs {
                let name = log.display().to_string();
                let text = std::fs::read_to_string(log).map_err(|e| format!("{name}: {e}"))?;
                let stem = log.file_stem().and_then(|s| s.to_str()).unwrap_or("log");
                for mut s in fallgen::plot::csv_series(&name, &text, &["steps_per_s"])? {
                    if logs.len() > 1 {
                        s.name = format!("{stem} {}", s.name);
                    }
                    series.push(s);
                }
            }
            std::fs::write(&out, fallgen::plot::log_chart("training losses (log scale)", "epoch", &series))
                .map_err(|e| format!("{}: {e}", out.display()))?;
            say!("wrote {}", out.display());
        }
        Command::Train { config, out, baseline, dir, bodies, epochs } => {
            train(&config, &out, baseline, &dir, &bodies, epochs)?
        }
        Command::Generate { weights, labels, seed, temperature, body, bodies, out } => {
            generate(&weights, &labels, &seed, temperature, &body, &bodies, &out)?
        }
        Command::Convert { input, output, map, body, bodies } => {
            let clip = read_motion(&input, map.as_deref())?;
            let out_name = output.display().to_string();
            let bytes =
                match output.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase().as_str()
                {
                    "npz" => fallgen::formats::amass::write(&clip, &body),
                    "bvh" => {
                        fallgen::formats::bvh::write(&clip, &body_named(&bodies, &body)?.rest).into_bytes()
                    }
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
            fallgen::render::write_png(
                &fallgen::render::film_strip(&b, &clip, &picks, 1.1, (200, 280)),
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
            let rest = fallgen::kinematics::RestSkeleton { joints: b.rest.joints.map(|j| j * k) };
            let fk = fallgen::kinematics::forward(&rest, &clip.frame(frame));
            let joints: serde_json::Map<String, serde_json::Value> = fk
                .positions
                .iter()
                .enumerate()
                .map(|(j, p)| {
                    (fallgen::skeleton::JOINT_NAMES[j].to_string(), serde_json::json!([p.x, p.y, p.z]))
                })
                .collect();
            say!("{}", serde_json::Value::Object(joints));
        }
        Command::RenderBodies { bodies, out } => {
            let mut panels = Vec::new();
            for kind in BodyKind::ALL {
                let body = load(&bodies.join(kind.file_name()))?;
                for mut pose in [Pose::rest(), fallgen::demo::strong_pose()] {
                    fallgen::demo::rest_on_floor(&body.rest, &mut pose);
                    for yaw in [0.0f32, 1.2] {
                        let cam = OrbitCamera {
                            yaw,
                            pitch: 0.12,
                            distance: 3.6,
                            target: glam::Vec3::new(0.0, 0.85, 0.0),
                            follow: false,
                        };
                        panels.push(fallgen::render::render(&body, &pose, &cam, 360, 480));
                    }
                }
            }
            if let Some(dir) = out.parent() {
                std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            }
            fallgen::render::write_png(&fallgen::render::sheet(&panels, 4), &out)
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
