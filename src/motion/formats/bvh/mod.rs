//! BVH motion: read capture from any rig (its joint names mapped onto SMPL's, the map found
//! from the names when none is given; any rest pose, units and up axis), and write SMPL-named
//! BVH that standard tools open.
//!
//! Reading takes each mapped joint's world rotation (corrected for the file's rest pose, see
//! `retarget`) and expresses it relative to its SMPL parent, so joints the map leaves out
//! (extra spine joints, twist bones) fold into their neighbours.

mod maps;
mod parse;
mod retarget;

use std::fmt::Write as _;

use glam::Vec3;

use super::{FormatError, Opened};
use crate::motion::clip::{Clip, ClipSource};
use crate::motion::kinematics::{RestSkeleton, forward};
use crate::motion::rotation::{EulerOrder, quat_to_euler};
use crate::motion::skeleton::{JOINT_COUNT, JOINT_NAMES};
pub use maps::{Fit, JointMap, MIN_FOUND, detect, fit, shipped};
pub use parse::{Bvh, MAX_DEPTH, MAX_FRAMES, MAX_JOINTS};
pub use retarget::{SAME_REST_DEG, Up, target_rest};

/// Reads a BVH file into a clip (source: imported; BVH does not record where motion came from).
pub fn read(file: &str, text: &str, map: Option<&JointMap>) -> Result<Clip, FormatError> {
    read_noted(file, text, map).map(|i| i.clip)
}

/// Reads a BVH file through `map`, or the map that fits its joint names when none is given.
pub fn read_noted(file: &str, text: &str, map: Option<&JointMap>) -> Result<Opened, FormatError> {
    read_placed(file, text, map).map(|(opened, _, _)| opened)
}

/// A file's own skeleton as it plays, in fallgen's metres, Y up and floor: what the file draws
/// before retargeting, beside the clip read from it.
pub struct OwnSkeleton {
    pub names: Vec<String>,
    pub parents: Vec<Option<usize>>,
    /// Joint positions in each frame asked for.
    pub frames: Vec<Vec<Vec3>>,
}

/// Reads a BVH file as `read_noted` does, and its own skeleton in `frames` (past the last
/// frame: the last) beside it.
pub fn read_with_own(
    file: &str,
    text: &str,
    map: Option<&JointMap>,
    frames: &[usize],
) -> Result<(Opened, OwnSkeleton), FormatError> {
    let (opened, bvh, placement) = read_placed(file, text, map)?;
    let last = bvh.frame_count() - 1;
    let frames = frames
        .iter()
        .map(|f| bvh.world((*f).min(last)).1.into_iter().map(|p| placement.place(p)).collect())
        .collect();
    let own = OwnSkeleton {
        names: bvh.joints.iter().map(|j| j.name.clone()).collect(),
        parents: bvh.joints.iter().map(|j| j.parent).collect(),
        frames,
    };
    Ok((opened, own))
}

fn read_placed(
    file: &str,
    text: &str,
    map: Option<&JointMap>,
) -> Result<(Opened, Bvh, retarget::Placement), FormatError> {
    let bvh = Bvh::parse(file, text)?;
    let names: Vec<&str> = bvh.joints.iter().map(|j| j.name.as_str()).collect();
    let mut notes = Vec::new();
    let mut smpl_rest = false;
    let (fit, map) = match map {
        Some(m) => {
            let f = fit(Some(m), &names);
            if !f.smpl_of.contains(&Some(0)) {
                return Err(FormatError::new(file, "HIERARCHY", "the joint map names no BVH joint 'pelvis'"));
            }
            notes.push(format!("joint map: the one given ({} of {JOINT_COUNT} SMPL joints found)", f.found));
            (f, Some(m))
        }
        None => match detect(&names) {
            Some((name, m, f)) => {
                let about =
                    m.and_then(|m| m.about.clone()).unwrap_or_else(|| "SMPL's own joint names".into());
                notes.push(format!(
                    "joint map: {name}, {about} ({} of {JOINT_COUNT} SMPL joints found)",
                    f.found
                ));
                smpl_rest = m.is_none();
                (f, m)
            }
            None => {
                let shown: Vec<&str> = names.iter().take(6).copied().collect();
                return Err(FormatError::new(
                    file,
                    "HIERARCHY",
                    format!(
                        "no joint map fits its joint names ({}{}): none of SMPL's, CMU's, Mixamo's, LAFAN1's or HumanIK's finds the pelvis and {} joints; give a map (data/bvh-maps shows the form)",
                        shown.join(", "),
                        if names.len() > shown.len() { ", …" } else { "" },
                        MIN_FOUND
                    ),
                ));
            }
        },
    };
    let up = map.and_then(|m| m.up.as_deref()).and_then(Up::parse);
    let r = retarget::retarget(file, &bvh, &fit.smpl_of, map.and_then(|m| m.scale), up, smpl_rest)?;
    notes.extend(r.notes);
    notes.extend(bvh.notes.iter().cloned());
    let clip = Clip {
        name: file.rsplit('/').next().unwrap_or(file).to_string(),
        source: ClipSource::Imported,
        // Frame times are written rounded (1/30 s as 0.0333333): a rate that close to a whole
        // number is that number.
        fps: {
            let fps = 1.0 / bvh.frame_time;
            if (fps - fps.round()).abs() < 1e-3 * fps { fps.round() } else { fps }
        },
        trans: r.trans,
        rotations: r.rotations,
        pelvis_height: r.pelvis_height,
        phases: Vec::new(),
    };
    clip.validate().map_err(|e| FormatError::new(file, "MOTION", e.to_string()))?;
    Ok((Opened { clip, notes }, bvh, r.placement))
}

/// Writes a clip as BVH on `rest` (centimetres, Y up, SMPL joint names, ZXY rotation channels).
pub fn write(clip: &Clip, rest: &RestSkeleton) -> String {
    const CM: f32 = 100.0;
    let order = EulerOrder::intrinsic("ZXY").unwrap();
    let mut s = String::from("HIERARCHY\n");
    // Rest joint positions as the clip's body had them: scale the given skeleton so its pelvis
    // stands at the clip's pelvis height.
    let k = clip.pelvis_height / rest.pelvis_height();
    let fk = forward(rest, &crate::motion::kinematics::Pose::rest());
    // Motion values go in the order the hierarchy lists the joints (depth first).
    let mut order_dfs = Vec::with_capacity(JOINT_COUNT);
    fn write_joint(
        s: &mut String,
        order_dfs: &mut Vec<usize>,
        j: usize,
        depth: usize,
        rest: &RestSkeleton,
        k: f32,
        fk: &[Vec3; JOINT_COUNT],
    ) {
        order_dfs.push(j);
        let pad = "  ".repeat(depth);
        let off = if j == 0 { Vec3::ZERO } else { rest.offset(j) * k };
        let kind = if j == 0 { "ROOT" } else { "JOINT" };
        let _ = writeln!(s, "{pad}{kind} {}\n{pad}{{", JOINT_NAMES[j]);
        let _ = writeln!(s, "{pad}  OFFSET {:.5} {:.5} {:.5}", off.x * CM, off.y * CM, off.z * CM);
        if j == 0 {
            let _ =
                writeln!(s, "{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation");
        } else {
            let _ = writeln!(s, "{pad}  CHANNELS 3 Zrotation Xrotation Yrotation");
        }
        let kids: Vec<usize> = crate::motion::skeleton::children(j).collect();
        for c in &kids {
            write_joint(s, order_dfs, *c, depth + 1, rest, k, fk);
        }
        if kids.is_empty() {
            // Feet end on the floor, so a reader finds the floor at rest; others a little beyond.
            let end = if j == crate::motion::skeleton::joint::LEFT_FOOT
                || j == crate::motion::skeleton::joint::RIGHT_FOOT
            {
                Vec3::new(0.0, -fk[j].y * k, 0.04)
            } else {
                rest.offset(j).normalize_or(Vec3::Y) * 0.05
            };
            let _ = writeln!(
                s,
                "{pad}  End Site\n{pad}  {{\n{pad}    OFFSET {:.5} {:.5} {:.5}\n{pad}  }}",
                end.x * CM,
                end.y * CM,
                end.z * CM
            );
        }
        let _ = writeln!(s, "{pad}}}");
    }
    write_joint(&mut s, &mut order_dfs, 0, 0, rest, k, &fk.positions);
    let _ = writeln!(s, "MOTION\nFrames: {}\nFrame Time: {:.10}", clip.frame_count(), 1.0 / clip.fps as f64);
    let pelvis_rest_y = clip.pelvis_height;
    for f in 0..clip.frame_count() {
        let t = clip.trans[f];
        let p = (Vec3::new(rest.joints[0].x * k, pelvis_rest_y, rest.joints[0].z * k) + t) * CM;
        let _ = write!(s, "{:.5} {:.5} {:.5}", p.x, p.y, p.z);
        for &j in &order_dfs {
            let e = quat_to_euler(order, clip.rotations[f][j]);
            let _ = write!(s, " {:.6} {:.6} {:.6}", e[0].to_degrees(), e[1].to_degrees(), e[2].to_degrees());
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;

    fn joint_positions(clip: &Clip, rest: &RestSkeleton) -> Vec<[Vec3; JOINT_COUNT]> {
        (0..clip.frame_count())
            .map(|f| {
                forward(rest, &clip.sample_for_body(f as f32 / clip.fps, rest.pelvis_height())).positions
            })
            .collect()
    }

    #[test]
    fn round_trip_keeps_joint_positions_within_a_millimetre() {
        let clip = crate::motion::demo::demo_clip();
        let rest = RestSkeleton::reference();
        let text = write(&clip, &rest);
        let back = read("demo.bvh", &text, None).unwrap();
        assert_eq!(back.frame_count(), clip.frame_count());
        assert!((back.fps - clip.fps).abs() < 1e-3);
        assert!((back.pelvis_height - clip.pelvis_height).abs() < 1e-4);
        for (a, b) in joint_positions(&clip, &rest).iter().zip(joint_positions(&back, &rest)) {
            for j in 0..JOINT_COUNT {
                assert!((a[j] - b[j]).length() < 1e-3, "joint {j}: {} vs {}", a[j], b[j]);
            }
        }
    }

    #[test]
    fn other_skeletons_map_by_name_and_fold_extra_joints() {
        // A two-joint spine where SMPL has three, other names, X-first channel order, metres.
        let text = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation\n JOINT Chest\n {\n  OFFSET 0 0.3 0\n  CHANNELS 3 Xrotation Yrotation Zrotation\n  JOINT Twist\n  {\n   OFFSET 0 0.1 0\n   CHANNELS 3 Xrotation Yrotation Zrotation\n   JOINT Neck\n   {\n    OFFSET 0 0.2 0\n    CHANNELS 3 Xrotation Yrotation Zrotation\n    End Site\n    {\n     OFFSET 0 0.1 0\n    }\n   }\n  }\n }\n JOINT LeftLeg\n {\n  OFFSET 0.1 0 0\n  CHANNELS 3 Xrotation Yrotation Zrotation\n  End Site\n  {\n   OFFSET 0 -0.9 0\n  }\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.04\n0 0.9 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n0.5 0.9 0 0 0 0 20 0 0 10 0 0 0 0 0 30 0 0\n";
        let map = JointMap::from_json(
            "m.json",
            r#"{"joints": {"Hips": "pelvis", "Chest": "spine1", "Neck": "neck", "LeftLeg": "left_hip"}}"#,
        )
        .unwrap();
        let clip = read("other.bvh", text, Some(&map)).unwrap();
        assert_eq!(clip.frame_count(), 2);
        assert!((clip.fps - 25.0).abs() < 1e-3);
        assert!((clip.pelvis_height - 0.9).abs() < 1e-4);
        assert!((clip.trans[1].x - 0.5).abs() < 1e-6);
        // Chest 20 + Twist 10 degrees about X. SMPL's spine1 points where the file's Neck is
        // (Chest 0.1 at 20°, then Twist 0.2 at 30°: 26.7°), and the neck, as the file's Neck,
        // has turned 30° in all: the unmapped Twist folds into the joints around it.
        use crate::motion::skeleton::joint::{NECK, SPINE1, SPINE2, SPINE3};
        let r = &clip.rotations[1];
        let spine1 = r[SPINE1];
        let bent = (0.1 * 20f32.to_radians().sin() + 0.2 * 30f32.to_radians().sin())
            .atan2(0.1 * 20f32.to_radians().cos() + 0.2 * 30f32.to_radians().cos())
            .to_degrees();
        assert!((spine1.angle_between(Quat::IDENTITY).to_degrees() - bent).abs() < 0.05, "{spine1}");
        let neck_world = r[0] * spine1 * r[SPINE2] * r[SPINE3] * r[NECK];
        assert!((neck_world.angle_between(Quat::IDENTITY).to_degrees() - 30.0).abs() < 1e-3);
        assert!(
            (clip.rotations[1][crate::motion::skeleton::joint::LEFT_HIP]
                .angle_between(Quat::IDENTITY)
                .to_degrees()
                - 30.0)
                .abs()
                < 1e-3
        );
    }

    /// A hierarchy nested past the limit (here 100,000 deep, which would run the stack out) or
    /// wider than it is refused with the limit named.
    #[test]
    fn a_hierarchy_past_the_limits_is_refused() {
        let deep = format!(
            "HIERARCHY\nROOT a\n{{ OFFSET 0 0 0 CHANNELS 0\n{}",
            "JOINT b { OFFSET 0 0 0 CHANNELS 0\n".repeat(100_000)
        );
        let e = Bvh::parse("deep.bvh", &deep).unwrap_err().to_string();
        assert!(e.contains("deep.bvh") && e.contains(&format!("{MAX_DEPTH} deep")), "{e}");
        let wide = format!(
            "HIERARCHY\nROOT a\n{{ OFFSET 0 0 0 CHANNELS 0\n{}}}\nMOTION\nFrames: 0\nFrame Time: 0.1\n",
            "JOINT b { OFFSET 0 0 0 CHANNELS 0 }\n".repeat(MAX_JOINTS + 1)
        );
        let e = Bvh::parse("wide.bvh", &wide).unwrap_err().to_string();
        assert!(e.contains(&format!("{MAX_JOINTS} joints")), "{e}");
    }

    #[test]
    fn malformed_files_name_the_line_and_what_was_expected() {
        let good = write(&crate::motion::demo::demo_clip(), &RestSkeleton::reference());
        let header_lines = good.lines().position(|l| l.starts_with("Frame Time")).unwrap() + 1;
        let more = format!("line {}: frame 1 has more than 75 values", header_lines + 1);
        let fewer = format!("line {}: frame 1 has 2 values; the hierarchy has 75 channels", header_lines + 1);
        let cases: Vec<(String, &str)> = vec![
            ("nothing here".to_string(), "line 1: expected 'HIERARCHY'"),
            (
                good.replacen("OFFSET 0.00000 0.00000 0.00000", "OFFSET 0 zero 0", 1),
                "line 4: expected a number for OFFSET, found 'zero'",
            ),
            (
                good.replacen("CHANNELS 3 Zrotation", "CHANNELS 3 Wrotation", 1),
                "'Wrotation' is not a channel",
            ),
            (
                good.lines()
                    .map(|l| if l.starts_with("Frame Time") { "Frame Time: -1" } else { l })
                    .collect::<Vec<_>>()
                    .join("\n"),
                "frame time -1 s",
            ),
            (
                good.replacen("ROOT pelvis", "ROOT hips", 1),
                "no joint map fits its joint names (hips, left_hip",
            ),
            // A count in the header is checked before anything is allocated for it.
            (good.replacen("Frames: 150", "Frames: 4000000000", 1), "more than 100000 frames"),
            (
                good[..good.find("Frame Time").unwrap()].to_string() + "Frame Time: 0.03\n",
                "MOTION: no whole frame of motion",
            ),
            (good.replacen("0.0333333333\n", "0.0333333333\n1 2 3 ", 1), &more),
            (good.replacen("0.0333333333\n", "0.0333333333\n1 2\n", 1), &fewer),
        ];
        for (text, want) in cases {
            let e = match read("bad.bvh", &text, None) {
                Ok(_) => panic!("read a broken file without complaint (wanted '{want}')"),
                Err(e) => e.to_string(),
            };
            assert!(e.starts_with("bad.bvh: "), "{e}");
            assert!(e.contains(want), "wanted '{want}' in: {e}");
        }
        assert!(
            JointMap::from_json("m.json", r#"{"joints": {"Hips": "hips"}}"#)
                .unwrap_err()
                .to_string()
                .contains("not an SMPL joint name")
        );
        assert!(JointMap::from_json("m.json", "{").unwrap_err().to_string().starts_with("m.json: line 1"));
    }
    /// A header's frame count that disagrees with the data, and a last frame cut off: all
    /// whole frames are read, and the notes say so.
    #[test]
    fn what_is_there_is_read_and_said() {
        let good = write(&crate::motion::demo::demo_clip(), &RestSkeleton::reference());
        let n = crate::motion::demo::demo_clip().frame_count();
        let more = good.replacen(&format!("Frames: {n}"), &format!("Frames: {}", n + 7), 1);
        let r = read_noted("more.bvh", &more, None).unwrap();
        assert_eq!(r.clip.frame_count(), n);
        assert!(
            r.notes
                .iter()
                .any(|s| s.contains(&format!("the header says {} frames; the file holds {n}", n + 7))),
            "{:?}",
            r.notes
        );
        // Cut in the middle of the last frame's line, CRLF line endings and no final newline.
        let cut = good.trim_end().rsplit_once(' ').unwrap().0.replace('\n', "\r\n");
        let r = read_noted("cut.bvh", &cut, None).unwrap();
        assert_eq!(r.clip.frame_count(), n - 1);
        assert!(
            r.notes.iter().any(|s| s.contains("is cut off after 74 of its 75 values: left out")),
            "{:?}",
            r.notes
        );
    }
    /// A rig standing in its own T-pose, its spine, neck and head drawn straight up from the
    /// pelvis as many rigs draw them, reads as SMPL standing in its rest: every joint within a
    /// degree of SMPL's rest, not a torso tilted by the difference in how the spine is drawn.
    #[test]
    fn a_rig_in_its_t_pose_with_a_straight_spine_reads_as_smpl_at_rest() {
        use crate::motion::skeleton::joint;
        let mut clip = crate::motion::demo::demo_clip();
        for r in &mut clip.rotations {
            *r = [Quat::IDENTITY; JOINT_COUNT];
        }
        for t in &mut clip.trans {
            *t = Vec3::ZERO;
        }
        let mut rest = target_rest();
        for j in [joint::SPINE1, joint::SPINE2, joint::SPINE3, joint::NECK, joint::HEAD] {
            rest.joints[j].z = rest.joints[0].z;
        }
        let mut text = write(&clip, &rest);
        let map =
            JointMap::from_json("humanik", include_str!("../../../../data/bvh-maps/humanik.json")).unwrap();
        for (theirs, smpl) in &map.joints {
            for kind in ["ROOT", "JOINT"] {
                text = text.replace(&format!("{kind} {smpl}\n"), &format!("{kind} {theirs}\n"));
            }
        }
        let r = read_noted("straight.bvh", &text, None).unwrap();
        assert!(r.notes.iter().any(|n| n.starts_with("joint map: humanik")), "{:?}", r.notes);
        for (j, q) in r.clip.rotations[0].iter().enumerate() {
            let deg = q.angle_between(Quat::IDENTITY).to_degrees();
            assert!(deg < 1.0, "{} turned {deg:.1}° ({:?})", JOINT_NAMES[j], r.notes);
        }
    }
}
