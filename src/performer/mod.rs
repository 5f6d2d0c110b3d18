//! The virtual performer: performs one fall from a label set, a body and a seed. Kinematic:
//! each word of the score is a way of moving written over a pose description (`spec`), then
//! put on the floor with planted feet (`ground`).
//!
//! Why this file is long: it is the score's vocabulary as motion, one function a phase
//! (`impact`, `glitch`, `fall`) with one arm a word, each a few lines of keyed poses. Split by
//! word it would scatter what a reader compares (how a push differs from a shot), and every
//! arm shares the phase's timing and random draws.

pub mod ground;
pub mod spec;

use std::f32::consts::{FRAC_PI_2, PI};

use crate::motion::body::Body;
use crate::motion::clip::{Clip, ClipSource, PhaseSpan};
use crate::rng::Rng;
use crate::score::ontology::{LabelSet, Ontology};
use spec::{Spec, standing};

/// Frames a second of the dataset (the paper's ~30 fps).
pub const FPS: f32 = 30.0;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PerformError {
    #[error("the performer cannot perform {group} = '{value}': it knows {known}")]
    Unknown { group: String, value: String, known: String },
    #[error(transparent)]
    Labels(#[from] crate::score::ontology::OntologyError),
}

/// The label values the performer reads, by name.
struct Score<'a> {
    location: &'a str,
    quality: &'a str,
    glitch: &'a str,
    speed: &'a str,
    fall: &'a str,
    end_back: bool,
    end_extended: bool,
}

fn read<'a>(
    o: &'a Ontology,
    l: &LabelSet,
    phase: &str,
    group: &str,
    known: &[&str],
) -> Result<&'a str, PerformError> {
    let v = o.value(l, phase, group).ok_or_else(|| PerformError::Unknown {
        group: format!("{phase}.{group}"),
        value: "(missing)".into(),
        known: known.join(", "),
    })?;
    if !known.contains(&v) {
        return Err(PerformError::Unknown {
            group: format!("{phase}.{group}"),
            value: v.into(),
            known: known.join(", "),
        });
    }
    Ok(v)
}

fn secs(s: f32) -> usize {
    (s * FPS).round().max(1.0) as usize
}

fn smoothstep(t: f32) -> f32 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Performs a fall. The clip starts standing still at the origin, facing +Z.
pub fn perform(o: &Ontology, labels: &LabelSet, body: &Body, seed: u64) -> Result<Clip, PerformError> {
    o.check(labels)?;
    let score = Score {
        location: read(o, labels, "impact", "location", &["head", "torso", "arms", "legs"])?,
        quality: read(
            o,
            labels,
            "impact",
            "quality",
            &["push", "prick", "shot", "contraction", "explosion"],
        )?,
        glitch: read(
            o,
            labels,
            "glitch",
            "glitch",
            &["shake", "flail", "flash", "stutter", "contort", "stumble", "spin", "freeze"],
        )?,
        speed: read(o, labels, "glitch", "glitch_speed", &["slow", "medium", "fast"])?,
        fall: read(o, labels, "fall", "fall", &["release", "let_go", "hinge", "surrender", "suspend"])?,
        end_back: read(o, labels, "fall", "end_position", &["back", "front"])? == "back",
        end_extended: read(o, labels, "fall", "end_shape", &["extended", "crumpled"])? == "extended",
    };
    let rng = Rng::new(seed);
    let mut stance = standing();
    {
        let mut r = rng.fork("stance");
        for s in 0..2 {
            stance.arm_raise[s] += r.range(-0.08, 0.12);
            stance.elbow[s] += r.range(-0.05, 0.2);
            stance.hip_abd[s] += r.range(0.0, 0.06);
        }
        stance.head_turn = r.range(-0.1, 0.1);
        stance.spine_flex = r.range(-0.05, 0.08);
    }

    let mut specs = impact(&score, &stance, &mut rng.fork("impact"));
    let impact_end = specs.len();
    let p1 = *specs.last().unwrap();
    specs.extend(glitch(&score, &p1, &mut rng.fork("glitch")));
    let glitch_end = specs.len();
    let p2 = *specs.last().unwrap();
    specs.extend(fall(&score, &p2, &mut rng.fork("fall")));
    smooth_boundaries(&mut specs, &[impact_end, glitch_end]);

    let poses = ground::realise(body, &specs);
    // The phases the performer performs, by name; the ontology decides their order and labels.
    let performed =
        [("impact", 0, impact_end), ("glitch", impact_end, glitch_end), ("fall", glitch_end, poses.len())];
    let mut phases = Vec::with_capacity(o.phases.len());
    for (i, p) in o.phases.iter().enumerate() {
        let &(_, start, end) =
            performed.iter().find(|(name, _, _)| *name == p.name).ok_or_else(|| PerformError::Unknown {
                group: "phase".into(),
                value: p.name.clone(),
                known: performed.map(|x| x.0).join(", "),
            })?;
        phases.push(PhaseSpan { phase: p.name.clone(), start, end, labels: o.phase_labels(labels, i) });
    }
    Ok(Clip {
        name: format!("{} (seed {seed})", o.describe(labels)),
        source: ClipSource::Synthetic,
        fps: FPS,
        trans: poses.iter().map(|p| p.trans).collect(),
        rotations: poses.iter().map(|p| p.rotations).collect(),
        pelvis_height: body.rest.pelvis_height(),
        phases,
    })
}

/// Averages specs over a few frames around each phase boundary, so velocity carries across.
fn smooth_boundaries(specs: &mut [Spec], boundaries: &[usize]) {
    let src = specs.to_vec();
    let w = [1.0, 4.0, 6.0, 4.0, 1.0];
    for &b in boundaries {
        for i in b.saturating_sub(4)..(b + 4).min(src.len()) {
            let mut acc = Spec::default();
            let mut total = 0.0;
            for (k, wk) in w.iter().enumerate() {
                let j = (i + k).saturating_sub(2).min(src.len() - 1);
                acc = acc.add_scaled(&src[j], *wk);
                total += wk;
            }
            specs[i] = Spec::default().add_scaled(&acc, 1.0 / total);
        }
    }
}

/// The impact: standing still, then the labelled area is acted on with the labelled quality.
fn impact(score: &Score, stance: &Spec, r: &mut Rng) -> Vec<Spec> {
    let lead = secs(r.range(0.35, 0.7));
    let side = r.below(2);
    let dir = r.sign();
    let amp = r.range(0.8, 1.2);
    let mut d = Spec::default();
    // Delay (frames) of each part of the body after the impact: the impacted area moves first,
    // the rest reacts a moment later (an explosion radiates hop by hop).
    let primary = ["head", "torso", "arms", "legs"].iter().position(|l| *l == score.location).unwrap_or(1);
    let mut spread = [0usize; 4]; // head, torso, arms, legs
    match (score.location, score.quality) {
        ("head", "push") => {
            d.neck_flex = 0.55 * dir;
            d.head_tilt = r.range(-0.3, 0.3);
            d.pitch = 0.07 * dir;
            d.spine_flex = 0.12 * dir;
        }
        ("head", "prick") => {
            d.head_turn = 0.35 * dir;
            d.neck_flex = r.range(-0.15, 0.15);
            d.collar = [0.1, 0.1];
        }
        ("head", "shot") => {
            d.neck_flex = -0.75;
            d.head_tilt = r.range(-0.25, 0.25);
            d.spine_flex = -0.22;
            d.arm_raise = [0.35, 0.35];
            d.pitch = -0.05;
        }
        ("head", "contraction") => {
            // The hollowing is in the neck and upper chest; the arms barely join it, so the
            // head reads as the site.
            d.neck_flex = 0.9;
            d.head_tilt = r.range(-0.2, 0.2);
            d.spine_flex = 0.15;
            d.collar = [0.15, 0.15];
            d.arm_fwd = [0.2, 0.2];
            d.elbow = [0.3, 0.3];
        }
        ("torso", "push") => {
            d.pitch = 0.2 * dir;
            d.spine_flex = 0.35 * dir;
            d.arm_fwd = [-0.4 * dir, -0.4 * dir];
            d.arm_raise = [0.3, 0.3];
            d.knee = [0.15, 0.15];
        }
        ("torso", "prick") => {
            d.spine_side = 0.28 * dir;
            d.spine_twist = 0.15 * dir;
            d.elbow = [0.3, 0.3];
        }
        ("torso", "shot") => {
            d.spine_flex = 0.65;
            d.pitch = -0.1;
            d.neck_flex = 0.35;
            d.arm_fwd = [0.6, 0.6];
            d.elbow = [0.6, 0.6];
            d.knee = [0.2, 0.2];
        }
        ("torso", "contraction") => {
            d.spine_flex = 0.85;
            d.pitch = 0.12;
            d.knee = [0.35, 0.35];
            d.hip_flex = [0.35, 0.35];
            d.arm_fwd = [0.9, 0.9];
            d.elbow = [1.2, 1.2];
            d.neck_flex = 0.45;
        }
        ("arms", "push") => {
            d.arm_raise[side] = 0.9;
            d.arm_fwd[side] = -0.7 * dir;
            d.spine_twist = if side == 0 { 0.3 } else { -0.3 } * dir;
            d.collar[side] = 0.2;
        }
        ("arms", "prick") => {
            d.elbow[side] = 0.7;
            d.wrist[side] = 0.5;
            d.arm_raise[side] = 0.3;
            d.collar[side] = 0.15;
        }
        ("arms", "shot") => {
            d.arm_raise[side] = 0.85;
            d.arm_fwd[side] = -0.5;
            d.elbow[side] = 0.3;
            d.spine_twist = if side == 0 { 0.4 } else { -0.4 };
            d.spine_side = if side == 0 { 0.2 } else { -0.2 };
        }
        ("arms", "contraction") => {
            d.elbow[side] = 1.9;
            d.arm_fwd[side] = 1.1;
            d.collar[side] = 0.3;
            d.spine_side = if side == 0 { 0.25 } else { -0.25 };
            d.spine_flex = 0.25;
        }
        ("legs", "push") => {
            d.hip_flex[side] = -0.45;
            d.knee[side] = 0.55;
            d.pitch = 0.1;
            d.arm_raise = [0.4, 0.4];
        }
        ("legs", "prick") => {
            d.knee[side] = 0.6;
            d.hip_flex[side] = 0.35;
            d.ankle[side] = 0.3;
        }
        ("legs", "shot") => {
            d.knee[side] = 1.0;
            d.hip_flex[side] = 0.25;
            d.roll = if side == 0 { -0.12 } else { 0.12 };
            d.arm_raise = [0.5, 0.5];
        }
        ("legs", "contraction") => {
            d.hip_flex[side] = 1.1;
            d.knee[side] = 1.5;
            d.spine_flex = 0.35;
            d.arm_fwd = [0.5, 0.5];
        }
        (loc, "explosion") => {
            // Bursts outward from the impact: the impacted part first, the rest a hop later.
            d.neck_flex = -0.5;
            d.spine_flex = -0.4;
            d.arm_raise = [1.15, 1.15];
            d.arm_fwd = [-0.35, -0.35];
            d.elbow = [0.0, 0.0];
            d.hip_abd = [0.18, 0.18];
            d.knee = [0.35, 0.35];
            d.ankle = [0.25, 0.25];
            let order: [usize; 4] = match loc {
                "head" => [0, 1, 2, 3],
                "torso" => [1, 0, 1, 2],
                "arms" => [2, 1, 0, 2],
                _ => [3, 2, 2, 0],
            };
            spread = order.map(|hops| hops * 3);
        }
        _ => unreachable!("every location and quality is matched above"),
    }
    // Envelope: attack seconds, hold seconds, residual, decay seconds, overshoot.
    let (attack, hold, residual, decay) = match score.quality {
        // A shove moves the part and lets it spring partly back; a contraction draws in slowly
        // and stays hollowed.
        "push" => (r.range(0.18, 0.26), r.range(0.15, 0.25), 0.4, 0.35),
        "prick" => (2.0 / FPS, 0.02, 0.1, 0.12),
        "shot" => (r.range(3.0, 4.0) / FPS, 0.05, 0.45, 0.35),
        "contraction" => (r.range(0.45, 0.6), r.range(0.15, 0.25), 0.9, 0.8),
        _ => (r.range(5.0, 6.0) / FPS, 0.04, 0.35, 0.3),
    };
    if score.quality != "explosion" {
        let lag = ((0.6 * attack * FPS).round() as usize).max(4);
        spread = [lag; 4];
        spread[primary] = 0;
    }
    let response = secs(r.range(0.8, 1.15));
    let mut out = vec![*stance; lead];
    for f in 0..response {
        let t = f as f32 / FPS;
        let part = |delay: usize| {
            let t = t - delay as f32 / FPS;
            // Reactions of the rest of the body are slower than the impact itself.
            let attack = if delay > 0 && score.quality != "explosion" {
                (2.0 * attack).max(5.0 / FPS)
            } else {
                attack
            };
            if t < 0.0 {
                0.0
            } else if t < attack {
                smoothstep(t / attack)
            } else if t < attack + hold {
                1.0
            } else {
                residual + (1.0 - residual) * (-(t - attack - hold) / decay).exp()
            }
        };
        let mut dd = d;
        let (eh, et, ea, el) = (part(spread[0]), part(spread[1]), part(spread[2]), part(spread[3]));
        scale_parts(&mut dd, eh, et, ea, el);
        // The whole body's lean answers the impact a moment later, as the legs do (a planted
        // leg bends whenever the pelvis tilts).
        let lean = part(spread[3].max(spread.iter().copied().max().unwrap_or(0)).max(4));
        dd.pitch = d.pitch * lean;
        dd.roll = d.roll * lean;
        out.push(stance.add_scaled(&dd, amp));
    }
    out
}

/// Scales the head, torso, arm and leg parts of a spec separately.
fn scale_parts(d: &mut Spec, head: f32, torso: f32, arms: f32, legs: f32) {
    d.neck_flex *= head;
    d.head_turn *= head;
    d.head_tilt *= head;
    d.pitch *= torso;
    d.roll *= torso;
    d.spine_flex *= torso;
    d.spine_side *= torso;
    d.spine_twist *= torso;
    for s in 0..2 {
        d.arm_raise[s] *= arms;
        d.arm_fwd[s] *= arms;
        d.arm_twist[s] *= arms;
        d.elbow[s] *= arms;
        d.wrist[s] *= arms;
        d.collar[s] *= arms;
        d.hip_flex[s] *= legs;
        d.hip_abd[s] *= legs;
        d.hip_twist[s] *= legs;
        d.knee[s] *= legs;
        d.ankle[s] *= legs;
    }
}

/// Glitch speed as a rate factor.
fn rate(speed: &str) -> f32 {
    match speed {
        "slow" => 0.5,
        "medium" => 1.0,
        _ => 2.0,
    }
}

/// The glitch, layered on the pose the impact left.
fn glitch(score: &Score, base: &Spec, r: &mut Rng) -> Vec<Spec> {
    let k = rate(score.speed);
    let n = secs(match score.speed {
        "slow" => r.range(2.2, 2.8),
        "medium" => r.range(1.6, 2.1),
        _ => r.range(1.2, 1.5),
    });
    let dur = n as f32 / FPS;
    // Oscillations fade in and out so the glitch joins what comes before and after; the large
    // ones (flinging arms, steps) take longer to build up.
    let build = if matches!(score.glitch, "flail" | "stumble") { 0.3 } else { 0.12 };
    let fade = |t: f32| smoothstep(t / build) * smoothstep((dur - t) / 0.2);
    let mut out = Vec::with_capacity(n);
    match score.glitch {
        "shake" => {
            // Under the 7.5 Hz the models and the recognizer see at 15 fps, so the tempo reads.
            let f0 = r.range(5.2, 6.0) * k.powf(0.25);
            let ph: Vec<f32> = (0..12).map(|_| r.range(0.0, 2.0 * PI)).collect();
            let a = r.range(0.8, 1.2) * k.powf(0.3);
            for i in 0..n {
                let t = (i + 1) as f32 / FPS;
                let w = |j: usize, m: f32| (2.0 * PI * f0 * m * t + ph[j]).sin() * fade(t) * a;
                let mut d = Spec::default();
                d.spine_side = 0.07 * w(0, 1.0);
                d.spine_twist = 0.06 * w(1, 1.13);
                d.neck_flex = 0.09 * w(2, 0.91);
                d.head_tilt = 0.08 * w(3, 1.07);
                d.arm_raise = [0.13 * w(4, 1.21), 0.13 * w(5, 0.87)];
                d.elbow = [0.16 * w(6, 1.3), 0.16 * w(7, 1.17)];
                d.knee = [0.05 * w(8, 0.95).abs(), 0.05 * w(9, 1.05).abs()];
                d.spine_flex = 0.05 * w(10, 1.4);
                d.wrist = [0.2 * w(11, 1.5), 0.2 * w(11, 1.45)];
                out.push(base.add_scaled(&d, 1.0));
            }
        }
        "flail" => {
            let f0 = r.range(0.9, 1.3) * k.sqrt();
            let ph: Vec<f32> = (0..8).map(|_| r.range(0.0, 2.0 * PI)).collect();
            for i in 0..n {
                let t = (i + 1) as f32 / FPS;
                let e = fade(t);
                let w = |j: usize, m: f32| (2.0 * PI * f0 * m * t + ph[j]).sin();
                let mut d = Spec::default();
                d.arm_raise = [(0.9 + 0.8 * w(0, 1.0)) * e, (0.9 + 0.8 * w(1, 0.93)) * e];
                d.arm_fwd = [0.9 * w(2, 0.71) * e, 0.9 * w(3, 0.77) * e];
                d.elbow = [0.5 * (1.0 + w(4, 1.3)) * e, 0.5 * (1.0 + w(5, 1.2)) * e];
                d.spine_twist = 0.35 * w(6, 0.5) * e;
                d.spine_side = 0.18 * w(7, 0.6) * e;
                d.head_turn = 0.3 * w(2, 0.55) * e;
                d.neck_flex = -0.2 * e;
                out.push(base.add_scaled(&d, 1.0));
            }
        }
        "flash" => {
            let at = r.range(0.25, 0.4) * dur;
            let len = r.range(0.5, 0.65) / k.powf(0.35);
            let mut d = Spec::default();
            d.arm_raise = [1.1, 1.1];
            d.arm_fwd = [-0.4, -0.4];
            d.spine_flex = -0.35;
            d.neck_flex = -0.35;
            d.hip_abd = [0.12, 0.12];
            d.elbow = [0.0, 0.0];
            for i in 0..n {
                let t = (i + 1) as f32 / FPS;
                let u = (t - at) / len;
                // One brief burst: a fast open, a slower close.
                let e = if u < 0.0 {
                    0.0
                } else if u < 0.3 {
                    smoothstep(u / 0.3)
                } else {
                    1.0 - smoothstep((u - 0.3) / 0.7)
                };
                out.push(base.add_scaled(&d, e));
            }
        }
        "stutter" => {
            let mut d = Spec::default();
            d.spine_twist = r.range(0.4, 0.6) * r.sign();
            d.spine_flex = r.range(0.3, 0.55);
            d.pitch = 0.08;
            d.knee = [0.3, 0.3];
            d.hip_flex = [0.25, 0.25];
            d.arm_raise = [r.range(0.3, 1.2), r.range(0.3, 1.2)];
            d.neck_flex = 0.3;
            let steps = match score.speed {
                "slow" => 3,
                "medium" => 5,
                _ => 8,
            } + r.below(2);
            let step = dur / steps as f32;
            let moving = 0.3;
            for i in 0..n {
                let t = (i + 1) as f32 / FPS;
                let s = (t / step).floor();
                let u = ((t - s * step) / step / moving).min(1.0);
                // Jerky: each burst moves fast and stops dead.
                let p = ((s + smoothstep(u)) / steps as f32).min(1.0);
                out.push(base.add_scaled(&d, p));
            }
        }
        "contort" => {
            let sgn = r.sign();
            let mut d = Spec::default();
            d.spine_twist = 0.8 * sgn;
            d.spine_side = 0.4 * -sgn;
            d.head_turn = 0.8 * -sgn;
            d.head_tilt = 0.4 * sgn;
            d.hip_twist = [0.35 * sgn, -0.25 * sgn];
            d.arm_twist = [1.0, -0.8];
            d.arm_raise = [r.range(0.5, 1.8), r.range(0.5, 1.8)];
            d.arm_fwd = [r.range(-0.6, 0.9), r.range(-0.6, 0.9)];
            d.elbow = [1.3, 0.9];
            d.wrist = [0.8, -0.7];
            d.knee = [0.35, 0.2];
            d.spine_flex = 0.25;
            for i in 0..n {
                let t = (i + 1) as f32 / FPS;
                // The twist winds up in a time set by the speed, then holds with a tremor.
                let p = smoothstep(t * k / 1.3) + 0.04 * (2.0 * PI * 1.3 * k * t).sin() * fade(t);
                out.push(base.add_scaled(&d, p));
            }
        }
        "stumble" => {
            // Off-balance steps: the swing leg lifts and reaches, the body lurches over it.
            let back = r.chance(0.35);
            let dir = if back { -1.0 } else { 1.0 };
            let steps = match score.speed {
                "slow" => 2,
                "medium" => 3,
                _ => 4,
            };
            let step = dur / steps as f32;
            let h = r.range(0.26, 0.34);
            let first = r.below(2);
            let ph = r.range(0.0, 2.0 * PI);
            for i in 0..n {
                let t = (i + 1) as f32 / FPS;
                let s = ((t / step).floor() as usize).min(steps - 1);
                let u = ((t - s as f32 * step) / step).clamp(0.0, 1.0);
                let swing = (first + s) % 2;
                let stance = 1 - swing;
                let e = fade(t);
                let mut d = Spec::default();
                let prev = if s == 0 { 0.0 } else { 1.0 };
                d.hip_flex[swing] = dir * h * (-prev + (1.0 + prev) * smoothstep(u)) * e;
                d.hip_flex[stance] =
                    dir * h * (1.0 - 2.0 * smoothstep(u)) * if s == 0 { smoothstep(u) } else { 1.0 } * e;
                d.knee[swing] = 0.8 * (PI * u).sin() * e;
                d.ankle[swing] = -0.2 * (PI * u).sin() * e;
                // The lurch is in the trunk: tilting the pelvis would tilt both legs and leave
                // one foot hanging above the floor.
                d.spine_side = 0.12 * (PI * (t / step) + ph).sin() * e;
                // Quicker steps swing the arms less (they keep up, no faster than a real lurch).
                let swing_arm = 0.5 / k.sqrt();
                d.arm_raise = [
                    (0.7 + swing_arm * (2.0 * PI * t / step + ph).sin()) * e,
                    (0.7 - swing_arm * (2.0 * PI * t / step + ph).sin()) * e,
                ];
                d.arm_fwd = [0.4 * dir * e, 0.4 * dir * e];
                d.spine_flex = 0.3 * dir * e;
                out.push(base.add_scaled(&d, 1.0));
            }
        }
        "spin" => {
            let turns = r.range(0.7, 1.1) * k.powf(0.3);
            let sgn = r.sign();
            let pivot = r.below(2);
            let free = 1 - pivot;
            for i in 0..n {
                let t = (i + 1) as f32 / FPS;
                let u = t / dur;
                let mut d = Spec::default();
                d.yaw = sgn * 2.0 * PI * turns * smoothstep(u);
                let e = fade(t);
                // The free foot leaves the floor, the body turns on the other.
                d.hip_flex[free] = 0.3 * e;
                d.knee[free] = 0.7 * e;
                d.arm_raise = [0.7 * e, 0.7 * e];
                d.head_turn = -sgn * 0.3 * e;
                d.spine_twist = -sgn * 0.15 * e;
                out.push(base.add_scaled(&d, 1.0));
            }
        }
        _ => {
            // freeze: caught mid-motion, the body locks into a held tension (snapped into at
            // once when fast, settled into when slow) and then stays still.
            let mut d = Spec::default();
            d.knee = [0.2, 0.2];
            d.spine_flex = 0.15;
            d.neck_flex = 0.15;
            d.arm_raise = [r.range(0.15, 0.35), r.range(0.15, 0.35)];
            d.elbow = [0.35, 0.35];
            let entry = match score.speed {
                "slow" => 0.4,
                "medium" => 0.25,
                _ => 0.12,
            };
            for i in 0..n {
                let t = (i + 1) as f32 / FPS;
                out.push(base.add_scaled(&d, smoothstep(t / entry)));
            }
        }
    }
    out
}

/// The end pose: lying on the back or the front, extended or crumpled.
fn end_pose(score: &Score, from: &Spec, r: &mut Rng) -> Spec {
    let mut e = Spec { yaw: from.yaw, shift: from.shift, ..Spec::default() };
    e.pitch = if score.end_back { -FRAC_PI_2 } else { FRAC_PI_2 };
    e.ankle = [0.4, 0.4];
    if score.end_back && score.end_extended {
        e.arm_raise = [r.range(1.1, 2.5), r.range(1.1, 2.5)];
        e.elbow = [r.range(0.0, 0.4), r.range(0.0, 0.4)];
        e.hip_abd = [r.range(0.05, 0.25), r.range(0.05, 0.25)];
        e.knee = [r.range(0.0, 0.1), r.range(0.0, 0.1)];
        e.head_turn = r.range(-0.6, 0.6);
    } else if score.end_back {
        e.pitch += 0.05;
        e.roll = r.range(-0.35, 0.35);
        e.hip_flex = [r.range(0.7, 1.2), r.range(0.5, 1.2)];
        e.knee = [r.range(1.4, 1.9), r.range(1.2, 1.9)];
        e.hip_abd = [0.3, -0.1];
        e.hip_twist = [0.3, -0.3];
        e.spine_flex = 0.35;
        e.arm_raise = [0.5, 0.4];
        e.arm_fwd = [1.2, 1.0];
        e.elbow = [1.8, 1.6];
        e.neck_flex = 0.35;
        e.head_turn = r.range(-0.5, 0.5);
    } else if score.end_extended {
        e.arm_raise = [r.range(1.6, 2.7), r.range(1.6, 2.7)];
        // Straight arms: face down, a bent elbow would prop the body up.
        e.elbow = [r.range(0.0, 0.15), r.range(0.0, 0.15)];
        e.hip_abd = [r.range(0.05, 0.25), r.range(0.05, 0.25)];
        e.ankle = [0.9, 0.9];
        e.head_turn = 1.2 * r.sign();
        e.neck_flex = -0.2;
    } else {
        // Face down, knees bent with the shins off the floor, the trunk curled to one side,
        // arms along the body (a bent elbow would prop the body up off the floor).
        e.roll = r.range(0.05, 0.25);
        e.hip_flex = [r.range(-0.05, 0.1), r.range(-0.05, 0.1)];
        e.hip_abd = [r.range(0.15, 0.35), r.range(0.0, 0.2)];
        e.knee = [r.range(1.3, 1.7), r.range(0.9, 1.4)];
        e.spine_side = r.range(0.25, 0.4);
        e.arm_raise = [r.range(0.1, 0.4), r.range(0.1, 0.6)];
        e.elbow = [r.range(0.0, 0.3), r.range(0.0, 0.3)];
        e.ankle = [0.6, 0.6];
        e.head_turn = 1.1 * r.sign();
    }
    if r.chance(0.5) {
        let (yaw, shift) = (e.yaw, e.shift);
        e = e.mirrored();
        e.yaw = yaw;
        e.shift = shift;
    }
    e
}

/// An easing curve over 0..1.
type Easing = fn(f32) -> f32;

/// Keys of the passage to the floor: its duration, the keys (time from 0 to 1, pose) and the
/// easing between them.
fn fall_keys(score: &Score, from: &Spec, end: &Spec, r: &mut Rng) -> (f32, Vec<(f32, Spec)>, Easing) {
    let base = Spec { yaw: from.yaw, shift: from.shift, ..Spec::default() };
    let back = score.end_back;
    let jit = |r: &mut Rng, x: f32| x * r.range(0.85, 1.15);
    let mut keys = Vec::new();
    let (dur, warp): (f32, fn(f32) -> f32) = match score.fall {
        "release" => {
            let mut k1 = base;
            k1.knee = [jit(r, 1.3), jit(r, 1.2)];
            k1.hip_flex = [jit(r, 1.0), jit(r, 0.9)];
            k1.ankle = [-0.35, -0.35];
            k1.spine_flex = 0.5;
            k1.neck_flex = 0.5;
            k1.arm_raise = [0.1, 0.1];
            k1.elbow = [0.3, 0.3];
            k1.pitch = if back { 0.1 } else { 0.3 };
            let mut k2 = base;
            if back {
                k2.hip_flex = [1.5, 1.4];
                k2.knee = [1.7, 1.5];
                k2.pitch = -0.6;
                k2.spine_flex = 0.45;
                k2.neck_flex = 0.3;
                k2.arm_raise = [0.3, 0.3];
            } else {
                k2.knee = [2.0, 1.9];
                k2.hip_flex = [0.9, 0.8];
                k2.pitch = 0.45;
                k2.spine_flex = 0.4;
                k2.arm_fwd = [0.8, 0.8];
                k2.ankle = [0.6, 0.6];
            }
            keys.push((0.35, k1));
            keys.push((0.68, k2));
            (r.range(1.1, 1.5), |t| t.powf(1.4))
        }
        "let_go" => {
            let mut k1 = base;
            k1.knee = [jit(r, 2.0), jit(r, 1.9)];
            k1.hip_flex = [jit(r, 1.5), jit(r, 1.4)];
            k1.ankle = [-0.4, -0.4];
            k1.arm_raise = [from.arm_raise[0] + 0.6, from.arm_raise[1] + 0.6];
            k1.spine_flex = 0.2;
            let mut k2 = base;
            if back {
                k2.pitch = -1.0;
                k2.hip_flex = [1.3, 1.2];
                k2.knee = [1.5, 1.4];
                k2.arm_raise = [0.8, 0.8];
            } else {
                k2.pitch = 0.8;
                k2.knee = [1.9, 1.9];
                k2.hip_flex = [0.6, 0.6];
                // Arms on their way to reach past the head, to soften the landing.
                k2.arm_fwd = [0.6, 0.6];
                k2.arm_raise = [end.arm_raise[0].min(1.4), end.arm_raise[1].min(1.4)];
                k2.ankle = [0.7, 0.7];
            }
            keys.push((0.32, k1));
            keys.push((0.62, k2));
            // Nothing holds the body up: it drops as things fall, faster and faster (the start
            // of the curve is quadratic in time), and meets the floor.
            (r.range(0.95, 1.15), smoothstep)
        }
        "hinge" => {
            let mut k1 = base;
            let mut k2 = base;
            if back {
                // The body stays one straight plank from knees to head, lowering backwards.
                k1.pitch = -0.85;
                k1.hip_flex = [-0.1, -0.1];
                k1.knee = [1.45, 1.45];
                k1.ankle = [0.55, 0.55];
                k1.arm_raise = [0.9, 0.9];
                k1.arm_fwd = [1.3, 1.3];
                k1.neck_flex = 0.25;
                k2.pitch = -1.35;
                k2.hip_flex = [-0.1, -0.1];
                k2.knee = [2.0, 2.0];
                k2.ankle = [0.85, 0.85];
                k2.arm_raise = [1.2, 1.2];
                k2.arm_fwd = [0.9, 0.9];
                k2.neck_flex = 0.3;
            } else {
                // Down to the knees upright, then the plank lowers forward from the knees.
                k1.knee = [1.75, 1.75];
                k1.pitch = -0.05;
                k1.ankle = [0.7, 0.7];
                k1.arm_raise = [0.3, 0.3];
                k2.knee = [1.55, 1.55];
                k2.pitch = 1.05;
                k2.ankle = [0.9, 0.9];
                k2.arm_raise = [0.9, 0.9];
                k2.arm_fwd = [1.4, 1.4];
            }
            // The body first sets itself straight, a plank, then hinges.
            let mut k0 = *from;
            k0.spine_flex = 0.0;
            k0.spine_side = 0.0;
            k0.spine_twist = 0.0;
            k0.hip_flex = [0.0, 0.0];
            k0.hip_twist = [0.0, 0.0];
            k0.knee = [0.1, 0.1];
            k0.pitch = 0.0;
            k0.roll = 0.0;
            keys.push((0.15, k0));
            keys.push((0.55, k1));
            keys.push((0.8, k2));
            if back && !score.end_extended {
                // Flat on the back first, then curl up.
                let mut k3 = k2;
                k3.pitch = -FRAC_PI_2;
                k3.arm_raise = end.arm_raise;
                keys.push((0.9, k3));
            }
            (r.range(2.4, 3.1), |t| smoothstep(t) * 0.5 + t * 0.5)
        }
        "surrender" => {
            let kneel = r.below(2);
            let other = 1 - kneel;
            let mut k1 = base;
            k1.knee[kneel] = 1.7;
            k1.hip_flex[kneel] = 0.15;
            k1.knee[other] = 1.0;
            k1.hip_flex[other] = 1.2;
            k1.ankle = [0.3, -0.3];
            k1.arm_raise = [1.8, 1.8];
            k1.arm_fwd = [0.6, 0.6];
            k1.neck_flex = -0.45;
            let mut k2 = base;
            k2.knee = [1.85, 1.85];
            k2.hip_flex = [0.15, 0.15];
            k2.ankle = [0.7, 0.7];
            k2.arm_raise = [1.4, 1.4];
            k2.arm_fwd = [0.9, 0.9];
            k2.elbow = [0.4, 0.4];
            k2.neck_flex = -0.3;
            let mut k3 = base;
            k3.knee = [2.4, 2.4];
            k3.hip_flex = [1.5, 1.5];
            k3.ankle = [0.9, 0.9];
            k3.spine_flex = 0.55;
            k3.neck_flex = 0.6;
            k3.arm_raise = [0.2, 0.2];
            k3.arm_fwd = [0.5, 0.5];
            k3.pitch = if back { -0.2 } else { 0.4 };
            keys.push((0.28, k1));
            keys.push((0.5, k2));
            keys.push((0.74, k3));
            (r.range(2.8, 3.5), |t| t)
        }
        _ => {
            // suspend: floats down, the arms rising against the descent.
            let sink = r.below(2);
            let other = 1 - sink;
            let side = if sink == 0 { -1.0 } else { 1.0 };
            let mut k1 = base;
            k1.knee[sink] = 1.7;
            k1.hip_flex[sink] = 1.1;
            k1.knee[other] = 0.5;
            k1.hip_flex[other] = 0.2;
            k1.hip_abd[other] = 0.3;
            k1.ankle[sink] = -0.3;
            k1.arm_raise = [2.5, 2.5];
            k1.arm_fwd = [0.35, 0.35];
            k1.spine_flex = -0.2;
            k1.neck_flex = -0.35;
            k1.roll = 0.2 * side;
            let mut k2 = base;
            k2.knee = [1.6, 1.2];
            k2.hip_flex = [1.2, 0.9];
            k2.pitch = if back { -0.55 } else { 0.55 };
            k2.roll = 0.35 * side;
            k2.arm_raise = [2.6, 2.6];
            k2.arm_fwd = [0.2, 0.2];
            k2.spine_flex = -0.15;
            k2.neck_flex = -0.3;
            keys.push((0.45, k1));
            keys.push((0.75, k2));
            (r.range(3.0, 3.8), |t| 0.5 - 0.5 * (PI * t).cos())
        }
    };
    keys.push((1.0, *end));
    (dur, keys, warp)
}

/// Catmull-Rom through the keys (C1, so no velocity jumps at the keys).
fn spline(from: &Spec, keys: &[(f32, Spec)], t: f32) -> Spec {
    let mut pts = vec![(0.0, *from)];
    pts.extend_from_slice(keys);
    let i = pts.iter().rposition(|(k, _)| *k <= t).unwrap_or(0).min(pts.len() - 2);
    let (t0, p1) = pts[i];
    let (t1, p2) = pts[i + 1];
    let p0 = if i == 0 { p1 } else { pts[i - 1].1 };
    let p3 = if i + 2 < pts.len() { pts[i + 2].1 } else { p2 };
    let u = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
    let (u2, u3) = (u * u, u * u * u);
    // Standard Catmull-Rom basis.
    let w0 = -0.5 * u3 + u2 - 0.5 * u;
    let w1 = 1.5 * u3 - 2.5 * u2 + 1.0;
    let w2 = -1.5 * u3 + 2.0 * u2 + 0.5 * u;
    let w3 = 0.5 * u3 - 0.5 * u2;
    Spec::default().add_scaled(&p0, w0).add_scaled(&p1, w1).add_scaled(&p2, w2).add_scaled(&p3, w3)
}

/// The fall: from the glitch's last pose to lying still.
fn fall(score: &Score, from: &Spec, r: &mut Rng) -> Vec<Spec> {
    let end = end_pose(score, from, &mut r.fork("end"));
    let (dur, keys, warp) = fall_keys(score, from, &end, r);
    let n = secs(dur);
    let still = secs(r.range(0.5, 0.8));
    let mut out: Vec<Spec> = (1..=n).map(|i| spline(from, &keys, warp(i as f32 / n as f32))).collect();
    out.extend(std::iter::repeat_n(end, still));
    out
}
