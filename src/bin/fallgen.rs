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
