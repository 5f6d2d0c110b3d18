//! Capture from other rigs in (issue 13): excerpts of real third-party BVH files and rigs made
//! with bvhio from known motion (`tests/fixtures/capture/README.md`) open with the joint map,
//! units and up axis they have, and fallgen's joints follow the file's own, as an independent
//! reader (bvhio, `tests/tools/capture_fixtures.py positions`) places them.

use std::collections::HashMap;
use std::path::PathBuf;

use fallgen::motion::formats::bvh::{self, SAME_REST_DEG, target_rest};
use fallgen::motion::kinematics::{RestSkeleton, forward};
use fallgen::motion::skeleton::{JOINT_COUNT, JOINT_NAMES, children, joint};
use glam::Vec3;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/capture").join(name)
}

struct Case {
    file: &'static str,
    /// What the notes must say: the map, the units, the up axis.
    says: [&'static str; 3],
    metres: f32,
    z_up: bool,
}

const CASES: [Case; 6] = [
    Case {
        file: "cmu-01_01-mb.bvh",
        says: ["joint map: cmu,", "CMU's units", "Y up"],
        metres: 0.0254 / 0.45,
        z_up: false,
    },
    Case {
        file: "cmu-90_16-fall-mb.bvh",
        says: ["joint map: cmu,", "CMU's units", "Y up"],
        metres: 0.0254 / 0.45,
        z_up: false,
    },
    Case {
        file: "cmu-131_03-3dsmax.bvh",
        says: ["joint map: cmu-3dsmax,", "CMU's units", "Y up"],
        metres: 0.0254 / 0.45,
        z_up: false,
    },
    Case {
        file: "mass-walk-humanik.bvh",
        says: ["joint map: humanik,", "centimetres", "Y up"],
        metres: 0.01,
        z_up: false,
    },
    Case {
        file: "humanik-apose-zup-inches.bvh",
        says: ["joint map: humanik,", "inches", "Z up"],
        metres: 0.0254,
        z_up: true,
    },
    Case {
        file: "lafan1-bones-along-x.bvh",
        says: ["joint map: lafan1,", "centimetres", "Y up"],
        metres: 0.01,
        z_up: false,
    },
];

/// bvhio's joint positions: the frames sampled and, for each, every joint's position (file
/// units and axes).
fn bvhio_positions(case: &Case) -> (Vec<usize>, Vec<HashMap<String, Vec3>>) {
    let path = fixture(&case.file.replace(".bvh", ".positions.json"));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let frames = v["frames"].as_array().unwrap().iter().map(|f| f.as_u64().unwrap() as usize).collect();
    let to_y = |p: Vec3| if case.z_up { Vec3::new(p.x, p.z, -p.y) } else { p };
    let positions = v["positions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            f.as_object()
                .unwrap()
                .iter()
                .map(|(k, p)| {
                    let p = Vec3::new(
                        p[0].as_f64().unwrap() as f32,
                        p[1].as_f64().unwrap() as f32,
                        p[2].as_f64().unwrap() as f32,
                    );
                    (k.clone(), to_y(p) * case.metres)
                })
                .collect()
        })
        .collect();
    (frames, positions)
}

struct Read {
    clip: fallgen::motion::clip::Clip,
    notes: Vec<String>,
    /// The file's joint name of each SMPL joint.
    names: [Option<String>; JOINT_COUNT],
}

fn read(case: &Case, joints: &[&str]) -> Read {
    let path = fixture(case.file);
    let text = std::fs::read_to_string(&path).unwrap();
    let opened = bvh::read_noted(case.file, &text, None).unwrap_or_else(|e| panic!("{e}"));
    let (_, _, fit) = bvh::detect(joints).expect("a map fits");
    let mut names: [Option<String>; JOINT_COUNT] = Default::default();
    for (i, s) in fit.smpl_of.iter().enumerate() {
        if let Some(s) = s {
            names[*s] = Some(joints[i].to_string());
        }
    }
    Read { clip: opened.clip, notes: opened.notes, names }
}

/// SMPL's bones that a file draws: a joint and the next joint along its first child's line
/// that the file has too, not at the same place (CMU's `Neck` sits on its `Spine1`).
fn bones(names: &[Option<String>; JOINT_COUNT], file: &HashMap<String, Vec3>) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for s in 0..JOINT_COUNT {
        let Some(n) = &names[s] else { continue };
        if s == joint::PELVIS {
            continue;
        }
        let mut c = children(s).next();
        while let Some(k) = c {
            if names[k].as_ref().is_some_and(|m| (file[m] - file[n]).length() > 0.005) {
                out.push((s, k));
                break;
            }
            c = children(k).next();
        }
    }
    out
}

#[test]
fn each_file_says_its_map_units_and_up_axis() {
    for case in &CASES {
        let (_, positions) = bvhio_positions(case);
        let joints: Vec<&str> = positions[0].keys().map(String::as_str).collect();
        let r = read(case, &joints);
        let all = r.notes.join("\n");
        for want in case.says {
            assert!(all.contains(want), "{}: wanted '{want}' in:\n{all}", case.file);
        }
    }
}

/// Every bone of fallgen's body points as the file's bone does, give or take a constant angle:
/// the rest difference the reader keeps on purpose (under `SAME_REST_DEG`; more on the spine),
/// the same in every frame. The pelvis follows the file's path within a centimetre across
/// the floor, and within a centimetre of a constant shift in height (the floor found).
#[test]
fn fallgen_joints_follow_the_files_own() {
    let mut report = String::new();
    for case in &CASES {
        let (frames, positions) = bvhio_positions(case);
        let joints: Vec<&str> = positions[0].keys().map(String::as_str).collect();
        let r = read(case, &joints);
        let clip = &r.clip;
        let t = target_rest();
        let k = clip.pelvis_height / t.pelvis_height();
        let rest = RestSkeleton { joints: t.joints.map(|j| j * k) };
        let bones = bones(&r.names, &positions[0]);
        assert!(bones.len() >= 15, "{}: {} bones", case.file, bones.len());
        let mut angles: HashMap<(usize, usize), Vec<f32>> = HashMap::new();
        let mut lift = Vec::new();
        for (f, file) in frames.iter().zip(&positions) {
            let fk = forward(&rest, &clip.frame(*f)).positions;
            let at = |s: usize| file[r.names[s].as_ref().unwrap()];
            for &(s, c) in &bones {
                let a = (fk[c] - fk[s]).normalize();
                let b = (at(c) - at(s)).normalize();
                angles.entry((s, c)).or_default().push(a.angle_between(b).to_degrees());
            }
            let d = fk[0] - at(0);
            assert!(
                d.x.abs() < 0.01 && d.z.abs() < 0.01,
                "{} frame {f}: pelvis {} from the file's",
                case.file,
                d
            );
            lift.push(d.y);
        }
        let spread =
            lift.iter().cloned().fold(f32::MIN, f32::max) - lift.iter().cloned().fold(f32::MAX, f32::min);
        assert!(spread < 0.01, "{}: the pelvis's height departs from the file's by {spread} m", case.file);
        let mut worst = (0.0f32, 0.0f32, "");
        let mut kept = (0.0f32, "");
        for ((s, c), a) in &angles {
            let (lo, hi) = a.iter().fold((f32::MAX, f32::MIN), |(l, h), x| (l.min(*x), h.max(*x)));
            let limit = if matches!(*s, joint::SPINE1 | joint::SPINE2 | joint::SPINE3 | joint::NECK) {
                35.0
            } else {
                SAME_REST_DEG
            };
            assert!(
                hi - lo < 3.0,
                "{}: {}→{} turns {lo:.1}-{hi:.1}° from the file's",
                case.file,
                JOINT_NAMES[*s],
                JOINT_NAMES[*c]
            );
            assert!(
                hi < limit + 3.0,
                "{}: {}→{} is {hi:.1}° from the file's",
                case.file,
                JOINT_NAMES[*s],
                JOINT_NAMES[*c]
            );
            if hi - lo > worst.0 {
                worst = (hi - lo, hi, JOINT_NAMES[*s]);
            }
            if hi > kept.0 {
                kept = (hi, JOINT_NAMES[*s]);
            }
        }
        report += &format!(
            "{}: {} bones over {} frames; the most a bone's angle to the file's varies: {:.2}° ({}); the largest rest difference kept: {:.1}° ({}); pelvis height shift {:+.3} m\n",
            case.file,
            bones.len(),
            frames.len(),
            worst.0,
            worst.2,
            kept.0,
            kept.1,
            lift[0]
        );
    }
    eprintln!("{report}");
}

/// CMU's subject 90 falls on its face (trial 16): in fallgen it ends lying on the floor.
#[test]
fn a_real_fall_ends_lying_on_the_floor() {
    let case = &CASES[1];
    let (_, positions) = bvhio_positions(case);
    let joints: Vec<&str> = positions[0].keys().map(String::as_str).collect();
    let clip = read(case, &joints).clip;
    let t = target_rest();
    let rest = RestSkeleton { joints: t.joints.map(|j| j * clip.pelvis_height / t.pelvis_height()) };
    let first = forward(&rest, &clip.frame(0)).positions;
    let last = forward(&rest, &clip.frame(clip.frame_count() - 1)).positions;
    let high = |p: &[Vec3; JOINT_COUNT]| p.iter().map(|p| p.y).fold(f32::MIN, f32::max);
    let low = |p: &[Vec3; JOINT_COUNT]| p.iter().map(|p| p.y).fold(f32::MAX, f32::min);
    assert!(high(&first) > 1.3, "it starts standing: head at {}", high(&first));
    // Face down, its shins up as a body lands on its front.
    let torso = [joint::PELVIS, joint::SPINE1, joint::SPINE2, joint::SPINE3, joint::NECK, joint::HEAD];
    for j in torso {
        assert!(last[j].y < 0.35, "it ends lying: the {} at {} m", JOINT_NAMES[j], last[j].y);
    }
    assert!(low(&last) > -0.03 && low(&last) < 0.2, "on the floor: the lowest joint at {} m", low(&last));
    assert!(high(&last) < 0.7, "nothing stands up: the highest joint at {} m", high(&last));
}

/// The retargeting's target rest is the male body's, as baked.
#[test]
fn the_target_rest_is_the_male_bodys() {
    let b =
        fallgen::dataset::load_body(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/bodies/male.glb"))
            .unwrap();
    for j in 0..JOINT_COUNT {
        assert!((b.rest.joints[j] - target_rest().joints[j]).length() < 1e-3, "{}", JOINT_NAMES[j]);
    }
}
