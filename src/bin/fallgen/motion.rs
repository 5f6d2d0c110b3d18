//! Commands on bodies and motion files: inspect, convert, render.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use clap::Subcommand;
use fallgen::figures::render;
use fallgen::motion::clip::Clip;
use fallgen::motion::kinematics::{RestSkeleton, forward};
use fallgen::motion::skeleton::JOINT_NAMES;

use crate::args::{self, Bodies, BodyChoice};
use crate::say;

#[derive(Subcommand)]
pub enum Command {
    /// Print what a body file holds.
    BodyInfo { file: PathBuf },
    /// Convert motion between formats by file extension: reads npz (AMASS-style) and BVH,
    /// writes those, glTF binary (.glb: the body with the motion as its animation) and json.
    Convert {
        input: PathBuf,
        output: PathBuf,
        /// Frames a second of what is written (default: the input's own; a .glb 30).
        #[arg(long)]
        fps: Option<f32>,
        /// Joint-name map (JSON) for BVH skeletons that do not use SMPL's joint names.
        #[arg(long)]
        map: Option<PathBuf>,
        /// The body whose skeleton a written BVH carries.
        #[command(flatten)]
        body: BodyChoice,
    },
    /// Render a motion file (npz or bvh) as a film strip.
    Strip {
        input: PathBuf,
        #[command(flatten)]
        body: BodyChoice,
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
        #[command(flatten)]
        body: BodyChoice,
    },
    /// Picture a BVH file: frames of it in its own skeleton (top) and on fallgen's body
    /// (below), each pair from the same camera.
    CaptureFigure {
        input: PathBuf,
        #[arg(long)]
        map: Option<PathBuf>,
        #[command(flatten)]
        body: BodyChoice,
        #[arg(long, default_value = "docs/capture.png")]
        out: PathBuf,
        #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u16).range(1..=64))]
        frames: u16,
    },
    /// The virtual performer's falls beside real ones (motion files): time from standing to
    /// the floor, the pelvis's fastest drop, the fastest joint, time lying still at the end
    /// (markdown, to stdout and `--out`).
    CaptureTable {
        /// Real falls (BVH, npz, glb), each a row.
        files: Vec<PathBuf>,
        #[arg(long, default_value = "data/dataset")]
        dataset: PathBuf,
        #[arg(long, default_value = "docs/capture.md")]
        out: PathBuf,
        /// Also put the table into this file between `<!-- capture:begin -->` and
        /// `<!-- capture:end -->` (the README's).
        #[arg(long)]
        readme: Option<PathBuf>,
    },
    /// Render both shipped bodies, at rest and in a strong pose, from the front and the side.
    RenderBodies {
        #[command(flatten)]
        bodies: Bodies,
        #[arg(long, default_value = "docs/bodies.png")]
        out: PathBuf,
    },
}

/// A joint-name map from `--map`.
fn joint_map(map: Option<&Path>) -> anyhow::Result<Option<fallgen::motion::formats::bvh::JointMap>> {
    map.map(|m| {
        let text = fallgen::error::read_to_string(m)?;
        Ok(fallgen::motion::formats::bvh::JointMap::from_json(&m.display().to_string(), &text)?)
    })
    .transpose()
}

/// Reads a motion file (npz, glb or bvh) into a clip; `map` names a BVH's joints (else the map
/// that fits is found). What reading found (map, units, up axis) goes to stderr.
pub fn read_motion(path: &Path, map: Option<&Path>) -> anyhow::Result<Clip> {
    let name = path.display().to_string();
    let bytes = fallgen::error::read(path)?;
    let map = joint_map(map)?;
    let opened = fallgen::motion::formats::open_motion(&name, &bytes, map.as_ref())?;
    for n in &opened.notes {
        eprintln!("{name}: {n}");
    }
    Ok(opened.clip)
}

/// A film strip of `frames` frames spread over the whole clip.
pub fn strip(body: &fallgen::motion::body::Body, clip: &Clip, frames: usize, yaw: f32) -> render::Image {
    render::film_strip(body, clip, &render::spread(0, clip.frame_count(), frames), yaw, (200, 280))
}

pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::BodyInfo { file } => {
            let b = fallgen::dataset::load_body(&file)?;
            say!(
                "{}: {} vertices, {} triangles, height {:.3} m, pelvis {:.3} m",
                b.name,
                b.positions.len(),
                b.indices.len() / 3,
                b.height(),
                b.rest.pelvis_height()
            );
            for (j, p) in b.rest.joints.iter().enumerate() {
                say!("  {:>2} {:<15} {:7.3} {:7.3} {:7.3}", j, JOINT_NAMES[j], p.x, p.y, p.z);
            }
        }
        Command::Convert { input, output, map, body, fps } => {
            let clip = read_motion(&input, map.as_deref())?;
            let out_name = output.display().to_string();
            let b = body.load()?;
            let export = fallgen::motion::formats::Export { fps, ..Default::default() };
            let bytes = fallgen::motion::formats::save_motion(&out_name, &clip, &b, body.kind(), &export)?;
            args::write(&output, bytes)?;
            say!("{}: {} frames at {} fps -> {out_name}", input.display(), clip.frame_count(), clip.fps);
        }
        Command::Strip { input, body, out, frames } => {
            let clip = read_motion(&input, None)?;
            let b = body.load()?;
            render::write_png(&strip(&b, &clip, frames, 1.1), &out)?;
            say!("{}: {} frames, wrote {}", input.display(), clip.frame_count(), out.display());
        }
        Command::Positions { input, frame, map, body } => {
            let clip = read_motion(&input, map.as_deref())?;
            if frame >= clip.frame_count() {
                anyhow::bail!(
                    "{}: frame {frame} is past the last frame ({})",
                    input.display(),
                    clip.frame_count() - 1
                );
            }
            let b = body.load()?;
            // The clip on the body it was made for: scaled to its own pelvis height.
            let k = clip.pelvis_height / b.rest.pelvis_height();
            let rest = RestSkeleton { joints: b.rest.joints.map(|j| j * k) };
            let fk = forward(&rest, &clip.frame(frame));
            let joints: serde_json::Map<String, serde_json::Value> = fk
                .positions
                .iter()
                .enumerate()
                .map(|(j, p)| (JOINT_NAMES[j].to_string(), serde_json::json!([p.x, p.y, p.z])))
                .collect();
            say!("{}", serde_json::Value::Object(joints));
        }
        Command::CaptureFigure { input, map, body, out, frames } => {
            let name = input.display().to_string();
            let text = fallgen::error::read_to_string(&input)?;
            let map = joint_map(map.as_deref())?;
            // The frame count first (a cheap read), then the picked frames of its own skeleton.
            let count = fallgen::motion::formats::bvh::Bvh::parse(&name, &text)?.frame_count();
            let picked = render::spread(0, count, usize::from(frames));
            let (opened, own) =
                fallgen::motion::formats::bvh::read_with_own(&name, &text, map.as_ref(), &picked)?;
            for n in &opened.notes {
                eprintln!("{name}: {n}");
            }
            let b = body.load()?;
            let clip = &opened.clip;
            let size = (240, 300);
            let camera = |pelvis: glam::Vec3| fallgen::figures::camera::OrbitCamera {
                yaw: 0.6,
                pitch: 0.25,
                distance: 3.8,
                // Up with the body in a jump, never below the knees on the floor.
                target: glam::Vec3::new(pelvis.x, pelvis.y.clamp(0.5, 1.6), pelvis.z),
                follow: false,
            };
            let mut panels = Vec::new();
            for joints in &own.frames {
                // Framed on the file's root joint (its hips, or a reference below them).
                panels.push(render::skeleton(joints, &own.parents, &camera(joints[0]), size.0, size.1));
            }
            for &f in &picked {
                let pose = clip.frame_for_body(f, b.rest.pelvis_height());
                let at = forward(&b.rest, &pose).positions[0];
                panels.push(render::render(&b, &pose, &camera(at), size.0, size.1));
            }
            render::write_png(&render::sheet(&panels, picked.len()), &out)?;
            say!(
                "{name}: frames {picked:?} in its own skeleton and on the {} body -> {}",
                b.name,
                out.display()
            );
        }
        Command::CaptureTable { files, dataset, out, readme } => {
            use fallgen::eval::capture::{HEADER, measure, row};
            let o = fallgen::score::ontology::Ontology::falls();
            let m = fallgen::dataset::read_manifest(&dataset)?;
            let mut performer = Vec::new();
            for t in &m.trials {
                performer.push(measure(&fallgen::dataset::load_trial(&o, &dataset, t)?));
            }
            let mut table = format!(
                "{HEADER}\n{}\n",
                row("virtual performer (synthetic, the dataset's trials)", &performer)
            );
            for f in &files {
                let clip = read_motion(f, None)?;
                let name = f
                    .file_name()
                    .map_or_else(|| f.display().to_string(), |n| n.to_string_lossy().into_owned());
                table += &row(&format!("`{name}` ({} fps)", clip.fps), &[measure(&clip)]);
                table.push('\n');
            }
            args::write(&out, table.clone().into_bytes())?;
            if let Some(readme) = readme {
                let text = fallgen::error::read_to_string(&readme)?;
                let (begin, end) = ("<!-- capture:begin -->\n", "<!-- capture:end -->");
                let (Some(a), Some(b)) = (text.find(begin), text.find(end)) else {
                    anyhow::bail!("{}: no {begin:?} ... {end:?} block", readme.display());
                };
                let text = format!("{}{table}{}", &text[..a + begin.len()], &text[b..]);
                args::write(&readme, text.into_bytes())?;
            }
            say!("{table}");
        }
        Command::RenderBodies { bodies, out } => {
            let all: Vec<_> = bodies.load_all()?.into_values().collect();
            render::write_png(&render::bodies_figure(&all), &out).context("the bodies' picture")?;
            say!("wrote {}", out.display());
        }
    }
    Ok(())
}
