//! `dataset check`: measures every trial (standing start, lying end, floor, feet, joint limits,
//! jumps, and a signature per label) against thresholds that every trial must meet.

use glam::{Vec3, Vec3Swizzles};
use rustfft::{FftPlanner, num_complex::Complex};

use crate::motion::body::Body;
use crate::motion::clip::Clip;
use crate::motion::kinematics::{JointTransforms, forward};
use crate::motion::skeleton::{JOINT_COUNT, joint::*, within_limits};
use crate::performer::ground::{Stance, foot_point};

/// Where a shake's tremor begins: its signature asks for most of the glitch's motion energy
/// above it (the performer's tremor is at 5-6 Hz, each joint a little off it).
pub const SHAKE_BAND_HZ: f32 = 4.0;

/// A measure, its value, and whether it passes.
#[derive(Clone, Debug, PartialEq)]
pub struct Measure {
    pub name: &'static str,
    pub value: f32,
    pub pass: bool,
    /// The rule, for the table's legend.
    pub rule: &'static str,
}

#[derive(Clone, Debug)]
pub struct TrialReport {
    pub trial: String,
    pub labels: String,
    pub measures: Vec<Measure>,
}

impl TrialReport {
    pub fn pass(&self) -> bool {
        self.measures.iter().all(|m| m.pass)
    }
    pub fn failures(&self) -> Vec<String> {
        self.measures
            .iter()
            .filter(|m| !m.pass)
            .map(|m| format!("{} = {:.3} (needs {})", m.name, m.value, m.rule))
            .collect()
    }
}

fn m(name: &'static str, value: f32, pass: bool, rule: &'static str) -> Measure {
    Measure { name, value, pass, rule }
}

fn phase<'a>(clip: &'a Clip, name: &str) -> Option<&'a crate::motion::clip::PhaseSpan> {
    clip.phases.iter().find(|p| p.phase == name)
}

fn label<'a>(clip: &'a Clip, group: &str) -> Option<&'a str> {
    clip.phases.iter().flat_map(|p| &p.labels).find(|l| l.group == group).map(|l| l.value.as_str())
}

/// Heading of the body (yaw of its forward axis), radians.
fn heading(fk: &JointTransforms) -> f32 {
    let f = fk.rotations[PELVIS] * Vec3::Z;
    f.x.atan2(f.z)
}

/// Measures one trial played on `body`.
pub fn check_trial(body: &Body, clip: &Clip) -> Vec<Measure> {
    let fps = clip.fps;
    let n = clip.frame_count();
    let ph = body.rest.pelvis_height();
    let fks: Vec<JointTransforms> =
        (0..n).map(|f| forward(&body.rest, &clip.sample_for_body(f as f32 / fps, ph))).collect();
    let pos = |f: usize, j: usize| fks[f].positions[j];
    let speed = |f: usize, j: usize| (pos(f + 1, j) - pos(f, j)).length() * fps;
    let mut out = Vec::new();

    // Standing still at the start.
    out.push(m(
        "start_pelvis",
        pos(0, PELVIS).y / ph,
        pos(0, PELVIS).y / ph > 0.9,
        "> 0.9 of standing height",
    ));
    let v0 = (0..5.min(n - 1)).map(|f| speed(f, PELVIS)).fold(0.0, f32::max);
    out.push(m("start_speed", v0, v0 < 0.05, "< 0.05 m/s"));
    let start_xz = pos(0, PELVIS).xz().length();
    out.push(m("start_origin", start_xz, start_xz < 0.05, "< 0.05 m from the origin"));

    // Lying still at the end.
    let last = n - 1;
    out.push(m("end_pelvis", pos(last, PELVIS).y, pos(last, PELVIS).y < 0.3, "< 0.3 m"));
    let trunk = (pos(last, NECK) - pos(last, PELVIS)).normalize();
    let trunk_deg = trunk.y.clamp(-1.0, 1.0).acos().to_degrees();
    out.push(m("end_trunk_deg", trunk_deg, trunk_deg > 65.0, "> 65 deg from vertical"));
    let vend = (0..JOINT_COUNT).map(|j| speed(last - 1, j)).sum::<f32>() / JOINT_COUNT as f32;
    out.push(m("end_speed", vend, vend < 0.02, "< 0.02 m/s"));

    // Floor.
    let low = fks.iter().map(|fk| body.lowest_point(fk, 1)).fold(f32::MAX, f32::min);
    out.push(m("lowest_vertex", low, low > -0.01, "> -0.01 m"));

    // Feet that bear weight do not slide.
    let mut stance = Stance::new(body);
    let bearing: Vec<[bool; 2]> = fks.iter().map(|fk| stance.step(body, fk)).collect();
    let mut slide = 0.0f32;
    for f in 0..n - 1 {
        for s in 0..2 {
            if bearing[f][s] && bearing[f + 1][s] {
                let (a, b) = (foot_point(&fks[f].positions, s), foot_point(&fks[f + 1].positions, s));
                slide = slide.max((b - a).length() * fps);
            }
        }
    }
    out.push(m("foot_slide", slide, slide < 0.3, "< 0.3 m/s while bearing weight"));

    let violations = clip
        .rotations
        .iter()
        .flat_map(|r| (1..JOINT_COUNT).filter(move |&j| !within_limits(j, r[j])))
        .count();
    out.push(m("limit_violations", violations as f32, violations == 0, "= 0"));

    let jump = (0..n - 1)
        .flat_map(|f| (0..JOINT_COUNT).map(move |j| (f, j)))
        .map(|(f, j)| speed(f, j) / fps)
        .fold(0.0, f32::max);
    out.push(m("max_jump", jump, jump < 0.33, "< 0.33 m a frame (10 m/s, a fast punch)"));

    signatures(clip, &fks, ph, &mut out);
    out
}

/// The label signatures alone (the measures that say whether a clip reads as its words), for
/// any clip with labelled phases: dataset trials and generated falls alike.
pub fn signature_measures(body: &Body, clip: &Clip) -> Vec<Measure> {
    let n = clip.frame_count();
    if n < 3 {
        return Vec::new();
    }
    let ph = body.rest.pelvis_height();
    let fks: Vec<JointTransforms> =
        (0..n).map(|f| forward(&body.rest, &clip.sample_for_body(f as f32 / clip.fps, ph))).collect();
    let mut out = Vec::new();
    signatures(clip, &fks, ph, &mut out);
    out
}

fn signatures(clip: &Clip, fks: &[JointTransforms], ph: f32, out: &mut Vec<Measure>) {
    let fps = clip.fps;
    let n = fks.len();
    let pos = |f: usize, j: usize| fks[f].positions[j];
    if let Some(g) = phase(clip, "glitch") {
        let (a, b) = (g.start, g.end.min(n - 1));
        match label(clip, "glitch") {
            Some("spin") => {
                let mut turned = 0.0f32;
                for f in a..b {
                    let mut d = heading(&fks[f + 1]) - heading(&fks[f]);
                    d = (d + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI;
                    turned += d;
                }
                let deg = turned.abs().to_degrees();
                out.push(m("spin_yaw_deg", deg, deg > 150.0, "> 150 deg turned in the glitch"));
            }
            Some("freeze") => {
                let (s, e) = (a + (b - a) / 5, b - (b - a) / 5);
                let v = (s..e)
                    .flat_map(|f| (0..JOINT_COUNT).map(move |j| (f, j)))
                    .map(|(f, j)| (pos(f + 1, j) - pos(f, j)).length() * fps)
                    .sum::<f32>()
                    / ((e - s) * JOINT_COUNT).max(1) as f32;
                out.push(m("freeze_speed", v, v < 0.01, "< 0.01 m/s mid-glitch"));
            }
            Some("shake") => {
                let frac = high_band_fraction(clip, fks, a, b, SHAKE_BAND_HZ);
                out.push(m("shake_above_4hz", frac, frac > 0.4, "> 0.4 of motion energy above 4 Hz"));
            }
            Some("stumble") => {
                let d =
                    (a..=b).map(|f| (pos(f, PELVIS).xz() - pos(a, PELVIS).xz()).length()).fold(0.0, f32::max);
                out.push(m("stumble_travel", d, d > 0.2, "> 0.2 m from where the glitch began"));
            }
            Some("flail") => {
                let v = (a..b)
                    .map(|f| {
                        (pos(f + 1, LEFT_WRIST) - pos(f, LEFT_WRIST))
                            .length()
                            .max((pos(f + 1, RIGHT_WRIST) - pos(f, RIGHT_WRIST)).length())
                            * fps
                    })
                    .fold(0.0, f32::max);
                out.push(m("flail_wrist_speed", v, v > 2.0, "> 2 m/s"));
            }
            _ => {}
        }
    }
    if let Some(fl) = phase(clip, "fall") {
        let (a, b) = (fl.start, fl.end.min(n - 1));
        let descent =
            (a..b).find(|&f| pos(f, PELVIS).y < 0.5 * ph).map_or(f32::INFINITY, |f| (f - a) as f32 / fps);
        match label(clip, "fall") {
            Some("let_go") => {
                let k = a + (b - a) * 2 / 5;
                let acc = (a + 1..k.min(n - 2))
                    .map(|f| {
                        -(pos(f + 1, PELVIS).y - 2.0 * pos(f, PELVIS).y + pos(f - 1, PELVIS).y) * fps * fps
                    })
                    .fold(0.0, f32::max);
                out.push(m("let_go_drop_accel", acc, acc > 4.0, "> 4 m/s^2 downward"));
            }
            Some("suspend") => {
                out.push(m("suspend_descent_s", descent, descent > 1.2, "> 1.2 s to half height"));
            }
            Some("release") => {
                out.push(m("release_descent_s", descent, descent < 1.2, "< 1.2 s to half height"));
            }
            Some("hinge") => {
                // Flat like a door: the thigh stays in line with the trunk as the body goes down.
                let worst = (a..b)
                    .take_while(|&f| pos(f, PELVIS).y > 0.4 * ph)
                    .filter(|&f| pos(f, PELVIS).y < 0.8 * ph)
                    .map(|f| {
                        let trunk = (pos(f, NECK) - pos(f, PELVIS)).normalize();
                        let thigh =
                            ((pos(f, LEFT_KNEE) + pos(f, RIGHT_KNEE)) * 0.5 - pos(f, PELVIS)).normalize();
                        180.0 - trunk.dot(thigh).clamp(-1.0, 1.0).acos().to_degrees()
                    })
                    .fold(0.0, f32::max);
                out.push(m(
                    "hinge_hip_bend_deg",
                    worst,
                    worst < 55.0,
                    "< 55 deg hip bend from 80% to 40% height (folding falls: 70-110)",
                ));
            }
            Some("surrender") => {
                let kneel = (a..b).any(|f| {
                    let knee = pos(f, LEFT_KNEE).y.min(pos(f, RIGHT_KNEE).y);
                    knee < 0.12 && (pos(f, NECK) - pos(f, PELVIS)).normalize().y > 0.7
                });
                out.push(m("surrender_kneels", kneel as u8 as f32, kneel, "kneels upright at some point"));
            }
            _ => {}
        }
    }
    let last = n - 1;
    let face = fks[last].rotations[PELVIS] * Vec3::Z;
    match label(clip, "end_position") {
        Some("back") => out.push(m("end_face_up", face.y, face.y > 0.5, "> 0.5 (face up)")),
        Some("front") => out.push(m("end_face_down", -face.y, face.y < -0.5, "> 0.5 (face down)")),
        _ => {}
    }
    let height = (pos(0, HEAD) - (pos(0, LEFT_ANKLE) + pos(0, RIGHT_ANKLE)) * 0.5).length();
    let reach = (pos(last, HEAD) - (pos(last, LEFT_ANKLE) + pos(last, RIGHT_ANKLE)) * 0.5).length() / height;
    match label(clip, "end_shape") {
        Some("extended") => {
            out.push(m("end_extended", reach, reach > 0.85, "> 0.85 of standing head-ankle span"));
        }
        Some("crumpled") => {
            out.push(m("end_crumpled", reach, reach < 0.85, "< 0.85 of standing head-ankle span"));
        }
        _ => {}
    }
    if let (Some(imp), Some(loc)) = (phase(clip, "impact"), label(clip, "location")) {
        let region = impact_region(clip, imp.start, imp.end.min(n - 1));
        let ok = region == loc;
        out.push(m("impact_region_ok", ok as u8 as f32, ok, "the area that moves first = the location"));
    }
}

/// The site of initiation (the paper's definition of the impact): the body area whose chain
/// starts turning first (one side at a time for arms and legs), ties going to the faster.
fn impact_region(clip: &Clip, a: usize, b: usize) -> &'static str {
    first_area(&impact_chains(clip, a, b))
}

/// Of [`impact_chains`]' areas, the one that began first, ties going to the faster.
fn first_area(chains: &[(&'static str, usize, f32); 4]) -> &'static str {
    chains.iter().min_by(|x, y| x.1.cmp(&y.1).then(y.2.total_cmp(&x.2))).map_or("torso", |c| c.0)
}

/// Each body area's chain over frames a..b: (area, the first frame it turns faster than
/// [`MOVING`], `usize::MAX` if never; its summed turn over the three frames from there).
fn impact_chains(clip: &Clip, a: usize, b: usize) -> [(&'static str, usize, f32); 4] {
    let chains: [(&str, &[&[usize]]); 4] = [
        ("head", &[&[NECK, HEAD]]),
        ("torso", &[&[PELVIS, SPINE1, SPINE2, SPINE3]]),
        (
            "arms",
            &[
                &[LEFT_COLLAR, LEFT_SHOULDER, LEFT_ELBOW, LEFT_WRIST],
                &[RIGHT_COLLAR, RIGHT_SHOULDER, RIGHT_ELBOW, RIGHT_WRIST],
            ],
        ),
        // Hips are left out: a planted leg turns at the hip whenever the pelvis tilts.
        ("legs", &[&[LEFT_KNEE, LEFT_ANKLE], &[RIGHT_KNEE, RIGHT_ANKLE]]),
    ];
    let ang = |f: usize, j: usize| clip.rotations[f + 1][j].angle_between(clip.rotations[f][j]);
    chains.map(|(name, sides)| {
        let start = sides
            .iter()
            .filter_map(|chain| (a..b).find(|&f| chain.iter().map(|&j| ang(f, j)).sum::<f32>() > MOVING))
            .min()
            .unwrap_or(usize::MAX);
        let speed = sides
            .iter()
            .map(|chain| {
                (start..start.saturating_add(3).min(b))
                    .map(|f| chain.iter().map(|&j| ang(f, j)).sum::<f32>())
                    .sum::<f32>()
            })
            .fold(0.0, f32::max);
        (name, start, speed)
    })
}

/// Turning faster than this (radians a frame, summed over a chain) is moving.
const MOVING: f32 = 0.03;

/// How a clip's impact begins: the location asked, the area that moved first, and each
/// area's first moving frame after the impact's start (`None`: it never moved in the impact).
/// What the `impact_region_ok` signature reads, spelt out: whether a lost impact moved its
/// area late or another early.
pub struct ImpactOnset {
    pub asked: String,
    pub first: &'static str,
    pub starts: [(&'static str, Option<usize>); 4],
}

/// [`ImpactOnset`] of a clip with an impact phase and a location label.
pub fn impact_onset(clip: &Clip) -> Option<ImpactOnset> {
    let n = clip.rotations.len();
    let (imp, loc) = (phase(clip, "impact")?, label(clip, "location")?);
    if n < 2 {
        return None;
    }
    let (a, b) = (imp.start, imp.end.min(n - 1));
    let chains = impact_chains(clip, a, b);
    Some(ImpactOnset {
        asked: loc.to_string(),
        first: first_area(&chains),
        starts: chains.map(|(name, start, _)| (name, (start != usize::MAX).then(|| start - a))),
    })
}

/// Fraction of the spectral energy of joint velocities above `hz`, over frames a..b.
fn high_band_fraction(clip: &Clip, fks: &[JointTransforms], a: usize, b: usize, hz: f32) -> f32 {
    let len = b - a;
    if len < 8 {
        return 0.0;
    }
    let fft = FftPlanner::<f32>::new().plan_fft_forward(len);
    let (mut hi, mut all) = (0.0, 0.0);
    for j in
        [SPINE3, NECK, HEAD, LEFT_ELBOW, RIGHT_ELBOW, LEFT_WRIST, RIGHT_WRIST, LEFT_SHOULDER, RIGHT_SHOULDER]
    {
        for axis in 0..3 {
            let mut buf: Vec<Complex<f32>> = (a..b)
                .map(|f| {
                    let d = fks[f + 1].positions[j] - fks[f].positions[j];
                    Complex::new(d[axis] * clip.fps, 0.0)
                })
                .collect();
            fft.process(&mut buf);
            for (k, c) in buf.iter().enumerate().take(len / 2 + 1).skip(1) {
                let f = k as f32 * clip.fps / len as f32;
                let e = c.norm_sqr();
                all += e;
                if f > hz {
                    hi += e;
                }
            }
        }
    }
    if all > 0.0 { hi / all } else { 0.0 }
}

/// Measures every trial of the dataset in `dir`.
pub fn check_dataset(
    o: &crate::score::ontology::Ontology,
    dir: &std::path::Path,
    bodies: &std::collections::BTreeMap<crate::motion::body::BodyKind, Body>,
) -> Result<Vec<TrialReport>, super::DatasetError> {
    let m = super::read_manifest(dir)?;
    let mut reports = Vec::new();
    for t in &m.trials {
        let clip = super::load_trial(o, dir, t)?;
        let labels = super::entry_labels(o, t)?;
        reports.push(TrialReport {
            trial: t.trial.clone(),
            labels: o.describe(&labels),
            measures: check_trial(&bodies[&t.body], &clip),
        });
    }
    Ok(reports)
}

/// The check as a page of its own (docs/dataset-check.md); `out` is where it is written.
pub fn document(reports: &[TrialReport], out: &std::path::Path) -> String {
    format!(
        "# Dataset check\n\nMade by `fallgen dataset check --out {}` on the committed dataset (synthetic: the virtual performer).\n\n{}",
        out.display(),
        markdown(reports)
    )
}

/// The Markdown table of a dataset check.
pub fn markdown(reports: &[TrialReport]) -> String {
    let mut names: Vec<(&str, &str)> = Vec::new();
    for r in reports {
        for x in &r.measures {
            if !names.iter().any(|(n, _)| *n == x.name) {
                names.push((x.name, x.rule));
            }
        }
    }
    let passed = reports.iter().filter(|r| r.pass()).count();
    let mut s = format!(
        "{passed} of {} trials pass every measure.\n\n| measure | rule | min | max | trials |\n|---|---|---|---|---|\n",
        reports.len()
    );
    for (name, rule) in &names {
        let vals: Vec<f32> = reports
            .iter()
            .flat_map(|r| r.measures.iter().filter(|x| x.name == *name).map(|x| x.value))
            .collect();
        let min = vals.iter().cloned().fold(f32::INFINITY, f32::min);
        let max = vals.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
        s += &format!("| {name} | {rule} | {min:.3} | {max:.3} | {} |\n", vals.len());
    }
    let core = [
        "start_pelvis",
        "start_speed",
        "end_pelvis",
        "end_trunk_deg",
        "end_speed",
        "lowest_vertex",
        "foot_slide",
        "limit_violations",
        "max_jump",
    ];
    s += "\n| trial | labels | ";
    s += &core.join(" | ");
    s += " | signatures | pass |\n|---|---|";
    s += &"---|".repeat(core.len() + 2);
    s += "\n";
    for r in reports {
        let get = |n: &str| {
            r.measures.iter().find(|x| x.name == n).map_or("".into(), |x| format!("{:.3}", x.value))
        };
        let sig: Vec<String> = r
            .measures
            .iter()
            .filter(|x| !core.contains(&x.name))
            .map(|x| format!("{} {:.2}", x.name, x.value))
            .collect();
        s += &format!(
            "| {} | {} | {} | {} | {} |\n",
            r.trial,
            r.labels,
            core.map(get).join(" | "),
            sig.join(", "),
            if r.pass() { "yes" } else { "**no**" }
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::clip::{ClipSource, Label, PhaseSpan};
    use glam::Quat;

    /// A standing clip whose torso starts bending at frame `torso` and right arm at `arm`
    /// (0.1 rad a frame at each joint of the chain), its impact asked at the torso.
    fn clip(torso: usize, arm: usize) -> Clip {
        let n = 12;
        let rotations = (0..n)
            .map(|f: usize| {
                let mut r = [Quat::IDENTITY; JOINT_COUNT];
                for j in [PELVIS, SPINE1, SPINE2, SPINE3] {
                    r[j] = Quat::from_rotation_x(0.1 * f.saturating_sub(torso) as f32);
                }
                r[RIGHT_SHOULDER] = Quat::from_rotation_z(0.1 * f.saturating_sub(arm) as f32);
                r
            })
            .collect();
        Clip {
            name: "t".into(),
            source: ClipSource::Generated,
            fps: 15.0,
            trans: vec![Vec3::ZERO; n],
            rotations,
            pelvis_height: 0.9,
            phases: vec![PhaseSpan {
                phase: "impact".into(),
                start: 2,
                end: n,
                labels: vec![Label { group: "location".into(), value: "torso".into() }],
            }],
        }
    }

    #[test]
    fn an_impact_onset_names_the_first_area_and_when_each_began() {
        let o = impact_onset(&clip(4, 7)).unwrap();
        assert_eq!((o.asked.as_str(), o.first), ("torso", "torso"));
        // Frames after the impact's start (2): the torso turns from frame 4 to 5, the arm
        // from 7 to 8; the head and legs never move.
        assert_eq!(o.starts, [("head", None), ("torso", Some(2)), ("arms", Some(5)), ("legs", None)]);
        let late = impact_onset(&clip(8, 5)).unwrap();
        assert_eq!(late.first, "arms");
        assert_eq!(late.starts[1], ("torso", Some(6)));
    }
}
