//! BVH text to a joint hierarchy and its frames: any joint order, channel order and layout that
//! writers really produce, with every count checked against what the file holds.

use glam::{Quat, Vec3};

use super::super::FormatError;
use crate::motion::rotation::Axis;

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Channel {
    Position(Axis),
    Rotation(Axis),
}

#[derive(Clone, Debug)]
pub(super) struct Joint {
    pub name: String,
    pub parent: Option<usize>,
    pub offset: Vec3,
    pub channels: Vec<Channel>,
}

/// A parsed BVH file.
#[derive(Clone, Debug)]
pub struct Bvh {
    pub(super) joints: Vec<Joint>,
    /// End Site offsets, by parent joint.
    pub(super) ends: Vec<(usize, Vec3)>,
    pub(super) frame_time: f32,
    /// Channel values, `width` per frame.
    values: Vec<f32>,
    width: usize,
    /// What the reader met and worked around, for the user to read.
    pub(super) notes: Vec<String>,
}

/// Tokens, one line at a time: the frames of a long capture are not split up front.
struct Lines<'a> {
    file: &'a str,
    lines: Vec<&'a str>,
    /// The line the tokens come from (0-based) and the tokens of it not yet taken.
    row: usize,
    tokens: Vec<&'a str>,
    col: usize,
}

impl<'a> Lines<'a> {
    fn new(file: &'a str, text: &'a str) -> Lines<'a> {
        // A byte-order mark is not part of the first word; old Mac files end lines with CR alone.
        let text = text.trim_start_matches('\u{feff}');
        let lines: Vec<&str> =
            if text.contains('\n') { text.lines().collect() } else { text.split('\r').collect() };
        let tokens = lines.first().map_or_else(Vec::new, |l| l.split_whitespace().collect());
        Lines { file, lines, row: 0, tokens, col: 0 }
    }
    fn line(&self) -> usize {
        self.row.min(self.lines.len().saturating_sub(1)) + 1
    }
    fn err(&self, what: impl Into<String>) -> FormatError {
        FormatError::new(self.file, format!("line {}", self.line()), what)
    }
    fn next(&mut self, expected: &str) -> Result<&'a str, FormatError> {
        while self.col >= self.tokens.len() {
            if self.row + 1 >= self.lines.len() {
                return Err(self.err(format!("the file ends where {expected} was expected")));
            }
            self.row += 1;
            self.tokens = self.lines[self.row].split_whitespace().collect();
            self.col = 0;
        }
        self.col += 1;
        Ok(self.tokens[self.col - 1])
    }
    /// Puts the last token back (it is always from the current line).
    fn back(&mut self) {
        self.col -= 1;
    }
    fn expect(&mut self, word: &str) -> Result<(), FormatError> {
        let got = self.next(&format!("'{word}'"))?;
        if got.eq_ignore_ascii_case(word) {
            Ok(())
        } else {
            self.back();
            Err(self.err(format!("expected '{word}', found '{got}'")))
        }
    }
    fn number(&mut self, what: &str) -> Result<f32, FormatError> {
        let t = self.next(what)?;
        match t.parse::<f32>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => {
                self.back();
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
    match lower.get(1..)? {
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

/// The most frames a BVH may hold: 100,000 (over 13 minutes at 120 fps).
pub const MAX_FRAMES: usize = 100_000;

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
    // A joint without motion may leave out its CHANNELS line.
    let mut channels = Vec::new();
    if l.next("CHANNELS")?.eq_ignore_ascii_case("CHANNELS") {
        let n = l.number("the channel count")?;
        if !(0.0..=6.0).contains(&n) || n.fract() != 0.0 {
            return Err(l.err(format!("joint '{name}' has {n} channels; expected 0 to 6")));
        }
        for _ in 0..n as usize {
            let w = l.next("a channel name")?;
            channels.push(channel(w).ok_or_else(|| {
                l.back();
                l.err(format!("'{w}' is not a channel (Xposition .. Zrotation)"))
            })?);
        }
    } else {
        l.back();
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
                l.back();
                return Err(l.err(format!("expected JOINT, End Site or '}}', found '{word}'")));
            }
        }
    }
}

impl Bvh {
    pub fn parse(file: &str, text: &str) -> Result<Bvh, FormatError> {
        let mut l = Lines::new(file, text);
        let mut notes = Vec::new();
        l.expect("HIERARCHY")?;
        l.expect("ROOT")?;
        let (mut joints, mut ends) = (Vec::new(), Vec::new());
        parse_joint(&mut l, None, &mut joints, &mut ends, 0)?;
        // A second skeleton (a prop, another performer) is refused, not silently dropped.
        if l.next("MOTION")?.eq_ignore_ascii_case("ROOT") {
            return Err(l.err("a second ROOT: fallgen reads one skeleton a file"));
        }
        l.back();
        l.expect("MOTION")?;
        l.expect("Frames:")?;
        let declared = l.number("the frame count")?;
        if declared < 0.0 || declared.fract() != 0.0 {
            return Err(l.err(format!("'Frames: {declared}': expected a whole number of frames")));
        }
        // A count disagreeing with the data is read past (below); one past the limit is not a
        // capture.
        if declared > MAX_FRAMES as f32 {
            return Err(l.err(format!(
                "'Frames: {declared}': more than {MAX_FRAMES} frames, the most fallgen reads"
            )));
        }
        l.expect("Frame")?;
        l.expect("Time:")?;
        let frame_time = l.number("the frame time")?;
        if !(1.0 / super::super::MAX_FPS..=1.0 / super::super::MIN_FPS).contains(&frame_time) {
            return Err(l.err(format!(
                "frame time {frame_time} s: fallgen reads {} to {} frames a second ({} to {} s a frame)",
                super::super::MIN_FPS,
                super::super::MAX_FPS,
                1.0 / super::super::MAX_FPS,
                1.0 / super::super::MIN_FPS
            )));
        }
        if l.col < l.tokens.len() {
            return Err(l.err(format!(
                "'{}' after the frame time: frames start on a line of their own",
                l.tokens[l.col]
            )));
        }
        let width: usize = joints.iter().map(|j| j.channels.len()).sum();
        if width == 0 {
            return Err(l.err("no joint has channels: there is no motion to read"));
        }
        // One frame a line. The header's count is not trusted: what the file holds is read,
        // and a disagreement is said.
        let mut values = Vec::new();
        let mut frames = 0usize;
        let mut short_last = None;
        let rows: Vec<(usize, &str)> = l.lines[l.row + 1..]
            .iter()
            .enumerate()
            .map(|(i, t)| (l.row + 2 + i, *t))
            .filter(|(_, t)| !t.trim().is_empty())
            .collect();
        for (k, (line, row)) in rows.iter().enumerate() {
            if frames >= MAX_FRAMES {
                return Err(FormatError::new(
                    file,
                    format!("line {line}"),
                    format!("more than {MAX_FRAMES} frames, the most fallgen reads"),
                ));
            }
            let start = values.len();
            for (c, t) in row.split_whitespace().enumerate() {
                match t.parse::<f32>() {
                    Ok(v) if v.is_finite() && c < width => values.push(v),
                    Ok(v) if v.is_finite() => {
                        return Err(FormatError::new(
                            file,
                            format!("line {line}"),
                            format!("frame {} has more than {width} values, one per channel", frames + 1),
                        ));
                    }
                    _ => {
                        return Err(FormatError::new(
                            file,
                            format!("line {line}"),
                            format!(
                                "expected a number for frame {} value {}, found '{t}'",
                                frames + 1,
                                c + 1
                            ),
                        ));
                    }
                }
            }
            let got = values.len() - start;
            if got < width {
                if k + 1 == rows.len() {
                    // A file cut off in its last frame: the whole frames are there.
                    values.truncate(start);
                    short_last = Some((*line, got));
                    break;
                }
                return Err(FormatError::new(
                    file,
                    format!("line {line}"),
                    format!("frame {} has {got} values; the hierarchy has {width} channels", frames + 1),
                ));
            }
            frames += 1;
        }
        if frames == 0 {
            return Err(FormatError::new(file, "MOTION", "no whole frame of motion in the file"));
        }
        if let Some((line, got)) = short_last {
            notes.push(format!(
                "the last frame (line {line}) is cut off after {got} of its {width} values: left out"
            ));
        }
        if declared as usize != frames {
            notes.push(format!("the header says {declared} frames; the file holds {frames}, all read"));
        }
        Ok(Bvh { joints, ends, frame_time, values, width, notes })
    }

    pub fn frame_count(&self) -> usize {
        self.values.len() / self.width
    }

    /// Rest positions of the joints (file units), root at its offset.
    pub(super) fn rest_positions(&self) -> Vec<Vec3> {
        let mut p = vec![Vec3::ZERO; self.joints.len()];
        for (i, j) in self.joints.iter().enumerate() {
            p[i] = j.offset + j.parent.map_or(Vec3::ZERO, |q| p[q]);
        }
        p
    }

    /// The world rotation and position of every joint in frame `f` (file units and axes).
    /// Position channels, on the root or on any joint, place the joint in its parent's frame
    /// instead of its offset, as BVH writers use them.
    pub(super) fn world(&self, f: usize) -> (Vec<Quat>, Vec<Vec3>) {
        let row = &self.values[f * self.width..(f + 1) * self.width];
        let mut at = 0;
        let n = self.joints.len();
        let (mut rot, mut pos) = (vec![Quat::IDENTITY; n], vec![Vec3::ZERO; n]);
        for (i, j) in self.joints.iter().enumerate() {
            let mut q = Quat::IDENTITY;
            let mut local = j.offset;
            let mut has_pos = false;
            for c in &j.channels {
                let v = row[at];
                at += 1;
                match c {
                    // Channels compose in the order listed: any rotation order, per joint.
                    Channel::Rotation(a) => q *= Quat::from_axis_angle(a.unit(), v.to_radians()),
                    Channel::Position(a) => {
                        if !has_pos {
                            local = Vec3::ZERO;
                            has_pos = true;
                        }
                        local += a.unit() * v;
                    }
                }
            }
            match j.parent {
                None => {
                    rot[i] = q;
                    pos[i] = local;
                }
                Some(p) => {
                    rot[i] = rot[p] * q;
                    pos[i] = pos[p] + rot[p] * local;
                }
            }
        }
        (rot, pos)
    }
}
