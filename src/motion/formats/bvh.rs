//! BVH motion: read any joint order and channel order (SMPL-named skeletons directly, others
//! through a joint-name map), and write SMPL-named BVH that standard tools open.
//!
//! Reading takes each mapped joint's world rotation and expresses it relative to its SMPL
//! parent, so joints the map leaves out (extra spine joints, twist bones) fold into their
//! neighbours. The BVH rest pose must be a T-pose facing +Z, Y up, as SMPL's is.

use std::collections::HashMap;
use std::fmt::Write as _;

use glam::{Quat, Vec3};
use serde::Deserialize;

use super::FormatError;
use crate::motion::clip::{Clip, ClipSource};
use crate::motion::kinematics::{RestSkeleton, forward};
use crate::motion::rotation::{Axis, EulerOrder, quat_to_euler};
use crate::motion::skeleton::{JOINT_COUNT, JOINT_NAMES, PARENTS, joint_index};

#[derive(Clone, Copy, Debug, PartialEq)]
enum Channel {
    Position(Axis),
    Rotation(Axis),
}

#[derive(Clone, Debug)]
struct Joint {
    name: String,
    parent: Option<usize>,
    offset: Vec3,
    channels: Vec<Channel>,
}

/// A parsed BVH file.
#[derive(Clone, Debug)]
pub struct Bvh {
    joints: Vec<Joint>,
    /// End Site offsets, by parent joint.
    ends: Vec<(usize, Vec3)>,
    frame_time: f32,
    frames: Vec<Vec<f32>>,
}

/// Which BVH joint is which SMPL joint, and the unit of the file's lengths.
#[derive(Clone, Debug, Default, Deserialize)]
pub struct JointMap {
    /// BVH joint name -> SMPL joint name.
    pub joints: HashMap<String, String>,
    /// Metres per file unit; guessed from the skeleton's size when absent.
    #[serde(default)]
    pub scale: Option<f32>,
}

impl JointMap {
    pub fn from_json(file: &str, text: &str) -> Result<JointMap, FormatError> {
        let m: JointMap = serde_json::from_str(text).map_err(|e| {
            FormatError::new(file, format!("line {}", e.line()), format!("not a joint map: {e}"))
        })?;
        for (bvh, smpl) in &m.joints {
            if joint_index(smpl).is_none() {
                return Err(FormatError::new(
                    file,
                    format!("joint '{bvh}'"),
                    format!("maps to '{smpl}', which is not an SMPL joint name ({})", JOINT_NAMES.join(", ")),
                ));
            }
        }
        Ok(m)
    }
}

struct Lines<'a> {
    file: &'a str,
    tokens: Vec<(usize, &'a str)>,
    at: usize,
}

impl<'a> Lines<'a> {
    fn new(file: &'a str, text: &'a str) -> Lines<'a> {
        let tokens = text
            .lines()
            .enumerate()
            .flat_map(|(i, l)| l.split_whitespace().map(move |t| (i + 1, t)))
            .collect();
        Lines { file, tokens, at: 0 }
    }
    fn line(&self) -> usize {
        self.tokens.get(self.at).or(self.tokens.last()).map_or(1, |t| t.0)
    }
    fn err(&self, what: impl Into<String>) -> FormatError {
        FormatError::new(self.file, format!("line {}", self.line()), what)
    }
    fn next(&mut self, expected: &str) -> Result<&'a str, FormatError> {
        let t = self
            .tokens
            .get(self.at)
            .ok_or_else(|| self.err(format!("the file ends where {expected} was expected")))?;
        self.at += 1;
        Ok(t.1)
    }
    fn expect(&mut self, word: &str) -> Result<(), FormatError> {
        let got = self.next(&format!("'{word}'"))?;
        if got.eq_ignore_ascii_case(word) {
            Ok(())
        } else {
            self.at -= 1;
            Err(self.err(format!("expected '{word}', found '{got}'")))
        }
    }
    fn number(&mut self, what: &str) -> Result<f32, FormatError> {
        let t = self.next(what)?;
        match t.parse::<f32>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => {
                self.at -= 1;
                Err(self.err(format!("expected a number for {what}, found '{t}'")))
            }
        }
    }
    fn vec3(&mut self, what: &str) -> Result<Vec3, FormatError> {
        Ok(Vec3::new(self.number(what)?, self.number(what)?, self.number(what)?))
    }
}

fn channel(word: &str) -> Option<Channel> {
    let lower = word.to_ascii_lowercase();
    let axis = Axis::from_char(lower.chars().next()?)?;
    match &lower[1..] {
        "position" => Some(Channel::Position(axis)),
        "rotation" => Some(Channel::Rotation(axis)),
        _ => None,
    }
}

/// The most joints a BVH may have, and how deep they may nest: a full-body capture with
/// fingers has about 70, nested about 10 deep. The hierarchy is read recursively, so the depth
/// limit is what keeps a hostile file from running the stack out.
pub const MAX_JOINTS: usize = 1024;
pub const MAX_DEPTH: usize = 64;

fn parse_joint(
    l: &mut Lines,
    parent: Option<usize>,
    joints: &mut Vec<Joint>,
    ends: &mut Vec<(usize, Vec3)>,
    depth: usize,
) -> Result<(), FormatError> {
    if depth >= MAX_DEPTH {
        return Err(l.err(format!("joints nest more than {MAX_DEPTH} deep, the most fallgen reads")));
    }
    if joints.len() >= MAX_JOINTS {
        return Err(l.err(format!("more than {MAX_JOINTS} joints, the most fallgen reads")));
    }
    let name = l.next("a joint name")?.to_string();
    l.expect("{")?;
    l.expect("OFFSET")?;
    let offset = l.vec3("OFFSET")?;
    l.expect("CHANNELS")?;
    let n = l.number("the channel count")?;
    if !(0.0..=6.0).contains(&n) || n.fract() != 0.0 {
        return Err(l.err(format!("joint '{name}' has {n} channels; expected 0 to 6")));
    }
    let mut channels = Vec::new();
    for _ in 0..n as usize {
        let w = l.next("a channel name")?;
        channels.push(channel(w).ok_or_else(|| {
            l.at -= 1;
            l.err(format!("'{w}' is not a channel (Xposition .. Zrotation)"))
        })?);
    }
    let me = joints.len();
    joints.push(Joint { name, parent, offset, channels });
    loop {
        let word = l.next("JOINT, End Site or '}'")?;
        match word.to_ascii_uppercase().as_str() {
            "JOINT" => parse_joint(l, Some(me), joints, ends, depth + 1)?,
            "END" => {
                l.expect("Site")?;
                l.expect("{")?;
                l.expect("OFFSET")?;
                ends.push((me, l.vec3("End Site OFFSET")?));
                l.expect("}")?;
            }
            "}" => return Ok(()),
            _ => {
                l.at -= 1;
                return Err(l.err(format!("expected JOINT, End Site or '}}', found '{word}'")));
            }
        }
    }
}

/// The most frames a BVH may hold: 100,000 (over 13 minutes at 120 fps).
pub const MAX_FRAMES: usize = 100_000;

impl Bvh {
    pub fn parse(file: &str, text: &str) -> Result<Bvh, FormatError> {
        let mut l = Lines::new(file, text);
        l.expect("HIERARCHY")?;
        l.expect("ROOT")?;
        let (mut joints, mut ends) = (Vec::new(), Vec::new());
        parse_joint(&mut l, None, &mut joints, &mut ends, 0)?;
        l.expect("MOTION")?;
        l.expect("Frames:")?;
        let n = l.number("the frame count")?;
        if n < 1.0 || n.fract() != 0.0 {
            return Err(l.err(format!("'Frames: {n}': expected a whole number of frames, at least 1")));
        }
        l.expect("Frame")?;
        l.expect("Time:")?;
        let frame_time = l.number("the frame time")?;
        if !(1.0 / super::MAX_FPS..=1.0 / super::MIN_FPS).contains(&frame_time) {
            return Err(l.err(format!(
                "frame time {frame_time} s: fallgen reads {} to {} frames a second ({} to {} s a frame)",
                super::MIN_FPS,
                super::MAX_FPS,
                1.0 / super::MAX_FPS,
                1.0 / super::MIN_FPS
            )));
        }
        let width: usize = joints.iter().map(|j| j.channels.len()).sum();
        if width == 0 {
            return Err(l.err("no joint has channels: there is no motion to read".to_string()));
        }
        if n > MAX_FRAMES as f32 {
            return Err(
                l.err(format!("'Frames: {n}': more than {MAX_FRAMES} frames, the most fallgen reads"))
            );
        }
        // The header's count is not trusted before the values are there: nothing is allocated
        // for frames the file does not hold.
        let remaining = l.tokens.len() - l.at;
        if (n as usize).saturating_mul(width) > remaining {
            return Err(l.err(format!(
                "the file ends in frame {} of {n} (value {} of {width})",
                remaining / width + 1,
                remaining % width + 1
            )));
        }
        let mut frames = Vec::with_capacity(n as usize);
        for f in 0..n as usize {
            let mut row = Vec::with_capacity(width);
            for c in 0..width {
                if l.at >= l.tokens.len() {
                    return Err(l.err(format!(
                        "the file ends in frame {} of {n} (value {} of {width})",
                        f + 1,
                        c + 1
                    )));
                }
                row.push(l.number(&format!("frame {} value {}", f + 1, c + 1))?);
            }
            frames.push(row);
        }
        if l.at < l.tokens.len() {
            return Err(l.err(format!("more values than {n} frames of {width} channels")));
        }
        Ok(Bvh { joints, ends, frame_time, frames })
    }

    /// Rest positions of the joints (file units), root at its offset.
    fn rest_positions(&self) -> Vec<Vec3> {
        let mut p = vec![Vec3::ZERO; self.joints.len()];
        for (i, j) in self.joints.iter().enumerate() {
            p[i] = j.offset + j.parent.map_or(Vec3::ZERO, |q| p[q]);
        }
        p
    }

    /// The local rotation and (root) position of every joint in a frame.
    fn frame(&self, f: usize) -> (Vec<Quat>, Vec3) {
        let row = &self.frames[f];
        let mut at = 0;
        let mut rot = vec![Quat::IDENTITY; self.joints.len()];
        let mut root = Vec3::ZERO;
        for (i, j) in self.joints.iter().enumerate() {
            let mut q = Quat::IDENTITY;
            let mut pos = j.offset;
            let mut has_pos = false;
            for c in &j.channels {
                let v = row[at];
                at += 1;
                match c {
                    Channel::Rotation(a) => q *= Quat::from_axis_angle(a.unit(), v.to_radians()),
                    Channel::Position(a) => {
                        if !has_pos {
                            pos = Vec3::ZERO;
                            has_pos = true;
                        }
                        pos += a.unit() * v;
                    }
                }
            }
            rot[i] = q;
            if j.parent.is_none() {
                root = pos;
            }
        }
        (rot, root)
    }
}

/// Reads a BVH file into a clip (source: imported; BVH does not record where motion came from).
pub fn read(file: &str, text: &str, map: Option<&JointMap>) -> Result<Clip, FormatError> {
    let bvh = Bvh::parse(file, text)?;
    let smpl_of: Vec<Option<usize>> = bvh
        .joints
        .iter()
        .map(|j| match map {
            Some(m) => m.joints.get(&j.name).and_then(|s| joint_index(s)),
            None => joint_index(&j.name),
        })
        .collect();
    let mut seen = [false; JOINT_COUNT];
    for (i, s) in smpl_of.iter().enumerate() {
        if let Some(s) = s {
            if seen[*s] {
                return Err(FormatError::new(
                    file,
                    format!("joint '{}'", bvh.joints[i].name),
                    format!("is the second joint mapped to '{}'", JOINT_NAMES[*s]),
                ));
            }
            seen[*s] = true;
        }
    }
    if !seen[0] {
        let hint = if map.is_some() {
            "the joint map names no BVH joint 'pelvis'"
        } else {
            "no joint is named 'pelvis'; give a joint-name map for other skeletons"
        };
        return Err(FormatError::new(file, "HIERARCHY", hint));
    }
    let rest = bvh.rest_positions();
    let pelvis = smpl_of.iter().position(|s| *s == Some(0)).unwrap();
    // The lowest rest point (joints and end sites) is the floor.
    let mut lowest = rest.iter().map(|p| p.y).fold(f32::MAX, f32::min);
    for (parent, off) in &bvh.ends {
        lowest = lowest.min(rest[*parent].y + off.y);
    }
    let height_units = rest[pelvis].y - lowest;
    let scale = map.and_then(|m| m.scale).unwrap_or(if height_units > 10.0 { 0.01 } else { 1.0 });
    let pelvis_height = height_units * scale;
    if !(0.2..3.0).contains(&pelvis_height) {
        return Err(FormatError::new(
            file,
            "HIERARCHY",
            format!(
                "the pelvis stands {pelvis_height:.2} m above the lowest point at rest; expected a human skeleton (set 'scale' in a joint map)"
            ),
        ));
    }
    let mut rotations = Vec::with_capacity(bvh.frames.len());
    let mut trans = Vec::with_capacity(bvh.frames.len());
    for f in 0..bvh.frames.len() {
        let (local, root) = bvh.frame(f);
        // World rotations and positions of the BVH joints.
        let mut world = vec![Quat::IDENTITY; bvh.joints.len()];
        let mut wpos = vec![Vec3::ZERO; bvh.joints.len()];
        for (i, j) in bvh.joints.iter().enumerate() {
            match j.parent {
                None => {
                    world[i] = local[i];
                    wpos[i] = root;
                }
                Some(p) => {
                    world[i] = world[p] * local[i];
                    wpos[i] = wpos[p] + world[p] * j.offset;
                }
            }
        }
        let mut smpl_world = [Quat::IDENTITY; JOINT_COUNT];
        for (i, s) in smpl_of.iter().enumerate() {
            if let Some(s) = s {
                smpl_world[*s] = world[i];
            }
        }
        // SMPL joints the file lacks turn with their parent.
        for j in 1..JOINT_COUNT {
            if !seen[j] {
                smpl_world[j] = smpl_world[PARENTS[j].unwrap()];
            }
        }
        let mut r = [Quat::IDENTITY; JOINT_COUNT];
        for j in 0..JOINT_COUNT {
            r[j] = match PARENTS[j] {
                None => smpl_world[j],
                Some(p) => (smpl_world[p].inverse() * smpl_world[j]).normalize(),
            };
        }
        rotations.push(r);
        // The floor is y = 0; trans is the pelvis displacement from its rest placement.
        let p = wpos[pelvis] * scale;
        trans.push(Vec3::new(p.x, p.y - pelvis_height, p.z));
    }
    let clip = Clip {
        name: file.rsplit('/').next().unwrap_or(file).to_string(),
        source: ClipSource::Imported,
        // Frame times are written rounded (1/30 s as 0.0333333): a rate that close to a whole
        // number is that number.
        fps: {
            let fps = 1.0 / bvh.frame_time;
            if (fps - fps.round()).abs() < 1e-3 * fps { fps.round() } else { fps }
        },
        trans,
        rotations,
        pelvis_height,
        phases: Vec::new(),
    };
    clip.validate().map_err(|e| FormatError::new(file, "MOTION", e.to_string()))?;
    Ok(clip)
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
        // Chest 20 + Twist 10 degrees about X: the neck (after spine1's unmapped SMPL children)
        // carries the Twist joint's turn.
        let spine1 = clip.rotations[1][crate::motion::skeleton::joint::SPINE1];
        assert!((spine1.angle_between(Quat::IDENTITY).to_degrees() - 20.0).abs() < 1e-3);
        let neck = clip.rotations[1][crate::motion::skeleton::joint::NECK];
        assert!((neck.angle_between(Quat::IDENTITY).to_degrees() - 10.0).abs() < 1e-3);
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
            (good.replacen("Frames: 150", "Frames: 151", 1), "the file ends in frame 151 of 151"),
            (
                good.lines()
                    .map(|l| if l.starts_with("Frame Time") { "Frame Time: -1" } else { l })
                    .collect::<Vec<_>>()
                    .join("\n"),
                "frame time -1 s",
            ),
            (good.replacen("ROOT pelvis", "ROOT hips", 1), "no joint is named 'pelvis'"),
            // A count in the header is checked before anything is allocated for it.
            (good.replacen("Frames: 150", "Frames: 4000000000", 1), "more than 100000 frames"),
            (good.replacen("Frames: 150", "Frames: 90000", 1), "the file ends in frame 151 of 90000"),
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
}
