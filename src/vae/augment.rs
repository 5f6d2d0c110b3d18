//! Augmentation of training samples (native only: the page only generates): each sample
//! perturbed in the frequency domain and turned about the vertical, and rejected when the copy
//! puts the body through the floor or deeper through itself than the original.

use std::collections::BTreeMap;

use glam::{Quat, Vec3};
use rustfft::{FftPlanner, num_complex::Complex};
use serde::{Deserialize, Serialize};

use super::data::{Frame, PhaseSample, ROWS, decode, reference_pelvis_height};
use crate::motion::body::Body;
use crate::motion::contact::Capsules;
use crate::motion::kinematics::forward;
use crate::motion::rotation::{quat_from_6d, quat_to_6d};
use crate::motion::skeleton::JOINT_COUNT;
use crate::rng::Rng;

/// How strongly augmentation perturbs a sample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AugmentConfig {
    /// Standard deviation of the relative change of each frequency's magnitude.
    pub fft_magnitude: f32,
    /// Standard deviation of each frequency's phase shift (radians, at the highest frequency;
    /// lower frequencies move proportionally less, so the overall shape holds).
    pub fft_phase: f32,
    /// Turn about the vertical: uniform in +-this many radians. Every trial starts facing the
    /// same way and every generated fall starts from one pose, so a moderate turn teaches
    /// robustness without spending the model on headings nobody asks for.
    pub yaw: f32,
    /// Leave the frames where the trial holds still as they are (`keep_still`): a frequency's
    /// gain and phase act on the whole sample, so a move's energy rings through a freeze that
    /// follows it, and a model trained on the copies learns that a freeze trembles.
    #[serde(default)]
    pub keep_still: bool,
}

impl Default for AugmentConfig {
    fn default() -> Self {
        AugmentConfig { fft_magnitude: 0.1, fft_phase: 0.3, yaw: std::f32::consts::FRAC_PI_6, keep_still: false }
    }
}

/// Largest change of any feature between two frames (6D rotation entries, metres of root
/// travel) under which the body holds still: a still trial repeats its frame exactly.
const STILL_STEP: f32 = 1e-3;
/// Frames over which a perturbation fades in after the body has held still, and out before.
const STILL_FADE: usize = 4;

/// `perturbed` where `original` moves and `original` where it holds still, with a raised-cosine
/// fade over the moving frames next to a still one: still frames stay exactly still, and the
/// fade, inside motion, adds no step.
pub fn keep_still(original: &[Frame], perturbed: &[Frame]) -> Vec<Frame> {
    let n = original.len();
    let step = |a: &Frame, b: &Frame| {
        a.iter().zip(b).flat_map(|(x, y)| x.iter().zip(y).map(|(u, v)| (u - v).abs())).fold(0.0f32, f32::max)
    };
    // A frame is still when it does not move to or from a neighbour.
    let still: Vec<bool> = (0..n)
        .map(|t| {
            let before = t > 0 && step(&original[t - 1], &original[t]) < STILL_STEP;
            let after = t + 1 < n && step(&original[t], &original[t + 1]) < STILL_STEP;
            before || after
        })
        .collect();
    // Distance in frames to the nearest still frame (n where there is none).
    let mut near = vec![n; n];
    let mut last = None;
    for t in 0..n {
        if still[t] {
            last = Some(t);
        }
        if let Some(s) = last {
            near[t] = t - s;
        }
    }
    last = None;
    for t in (0..n).rev() {
        if still[t] {
            last = Some(t);
        }
        if let Some(s) = last {
            near[t] = near[t].min(s - t);
        }
    }
    original
        .iter()
        .zip(perturbed)
        .zip(&near)
        .map(|((o, p), &d)| {
            let x = d.min(STILL_FADE) as f32 / STILL_FADE as f32;
            let w = 0.5 - 0.5 * (std::f32::consts::PI * x).cos();
            std::array::from_fn(|r| std::array::from_fn(|c| o[r][c] + w * (p[r][c] - o[r][c])))
        })
        .collect()
}

/// Perturbs every feature channel in the frequency domain: magnitudes scaled, phases shifted,
/// the mean (DC) kept, so the motion stays continuous and keeps its place.
pub fn fft_perturb(frames: &[Frame], magnitude: f32, phase: f32, r: &mut Rng) -> Vec<Frame> {
    let n = frames.len();
    if n < 4 || (magnitude == 0.0 && phase == 0.0) {
        return frames.to_vec();
    }
    let mut planner = FftPlanner::<f32>::new();
    let fwd = planner.plan_fft_forward(n);
    let inv = planner.plan_fft_inverse(n);
    // One set of perturbations for the whole sample: every channel moves alike, so joints
    // stay coordinated.
    let half = n / 2;
    let gains: Vec<f32> = (0..=half).map(|_| 1.0 + magnitude * r.gauss()).collect();
    let shifts: Vec<f32> = (0..=half).map(|k| phase * r.gauss() * k as f32 / half.max(1) as f32).collect();
    let mut out = frames.to_vec();
    for row in 0..ROWS {
        for c in 0..6 {
            let mut buf: Vec<Complex<f32>> = frames.iter().map(|f| Complex::new(f[row][c], 0.0)).collect();
            fwd.process(&mut buf);
            for k in 1..=half {
                let rot = Complex::from_polar(gains[k], shifts[k]);
                buf[k] *= rot;
                if k != n - k {
                    // Keep the signal real: the mirrored bin gets the conjugate change.
                    buf[n - k] *= rot.conj();
                }
            }
            inv.process(&mut buf);
            for (f, v) in out.iter_mut().zip(&buf) {
                f[row][c] = v.re / n as f32;
            }
        }
    }
    out
}

/// Turns a sample about the vertical through the origin: the root's rotation and the root's
/// path both turn.
pub fn yaw_rotate(frames: &[Frame], angle: f32) -> Vec<Frame> {
    let q = Quat::from_rotation_y(angle);
    frames
        .iter()
        .map(|f| {
            let mut g = *f;
            g[0] = quat_to_6d(q * quat_from_6d(f[0]));
            let t = q * Vec3::new(f[JOINT_COUNT][0], f[JOINT_COUNT][1], f[JOINT_COUNT][2]);
            g[JOINT_COUNT] = [t.x, t.y, t.z, 0.0, 0.0, 0.0];
            g
        })
        .collect()
}

/// How far a sequence of frames takes a body through the floor and through itself: the lowest
/// skin point's height (negative: below the floor; every `stride`-th vertex looked at) and the
/// deepest capsule overlap, metres.
pub fn contact(body: &Body, capsules: &Capsules, frames: &[Frame], stride: usize) -> (f32, f32) {
    let k = body.rest.pelvis_height() / reference_pelvis_height();
    let (mut low, mut deep) = (f32::MAX, 0.0f32);
    for pose in decode(frames) {
        let mut p = pose;
        p.trans *= k;
        let fk = forward(&body.rest, &p);
        low = low.min(body.lowest_point(&fk, stride));
        deep = deep.max(capsules.deepest(&fk).0);
    }
    (low, deep)
}

/// Whether augmented frames are still a plausible body: the skin stays above the floor (2 cm
/// of slack, as the generation test allows) and the body goes no deeper through itself than
/// the original did (`original_depth`, from [`contact`]), give or take a centimetre. Every
/// fourth vertex is enough for the floor: neighbours on the skin are a centimetre or so apart.
pub fn plausible(body: &Body, capsules: &Capsules, frames: &[Frame], original_depth: f32) -> bool {
    let (low, deep) = contact(body, capsules, frames, 4);
    low > -0.02 && deep <= (original_depth + 0.01).max(0.02)
}

/// One augmented copy of a phase sample (and its initial pose, turned alike), or `None` when
/// the perturbed body would go through the floor or through itself (the paper's stated
/// limitation of FFT augmentation).
pub fn augment(
    s: &PhaseSample,
    cfg: &AugmentConfig,
    body: &Body,
    capsules: &Capsules,
    original_depth: f32,
    r: &mut Rng,
) -> Option<PhaseSample> {
    let angle = r.range(-cfg.yaw, cfg.yaw);
    let mut with_initial = vec![s.initial];
    with_initial.extend_from_slice(&s.frames);
    let mut perturbed = fft_perturb(&with_initial, cfg.fft_magnitude, cfg.fft_phase, r);
    if cfg.keep_still {
        perturbed = keep_still(&with_initial, &perturbed);
    }
    let turned = yaw_rotate(&perturbed, angle);
    if !plausible(body, capsules, &turned[1..], original_depth) {
        return None;
    }
    let drawn_initial = s.drawn_initial.map(|d| yaw_rotate(&[d], angle)[0]);
    Some(PhaseSample { initial: turned[0], frames: turned[1..].to_vec(), drawn_initial, ..s.clone() })
}

/// Augmentation for a split's training samples: each trial's body, the bodies' capsules, and
/// how deep each original sample already goes through itself (its copies may not go deeper),
/// measured once.
pub struct Augmenter<'a> {
    config: AugmentConfig,
    bodies: &'a BTreeMap<crate::motion::body::BodyKind, Body>,
    trial_bodies: &'a BTreeMap<String, crate::motion::body::BodyKind>,
    capsules: BTreeMap<crate::motion::body::BodyKind, Capsules>,
    depths: BTreeMap<(String, usize), f32>,
}

impl<'a> Augmenter<'a> {
    pub fn new<'s>(
        config: AugmentConfig,
        bodies: &'a BTreeMap<crate::motion::body::BodyKind, Body>,
        trial_bodies: &'a BTreeMap<String, crate::motion::body::BodyKind>,
        samples: impl IntoIterator<Item = &'s PhaseSample>,
    ) -> Augmenter<'a> {
        let capsules = Capsules::fit_all(bodies);
        let depths = samples
            .into_iter()
            .map(|s| {
                let k = trial_bodies[&s.trial];
                ((s.trial.clone(), s.phase), contact(&bodies[&k], &capsules[&k], &s.frames, 16).1)
            })
            .collect();
        Augmenter { config, bodies, trial_bodies, capsules, depths }
    }

    /// An augmented copy of one of the samples given to [`Augmenter::new`], or `None` when
    /// the copy is rejected.
    pub fn augment(&self, s: &PhaseSample, r: &mut Rng) -> Option<PhaseSample> {
        let k = self.trial_bodies[&s.trial];
        let depth = *self.depths.get(&(s.trial.clone(), s.phase))?;
        augment(s, &self.config, &self.bodies[&k], &self.capsules[&k], depth, r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vae::data::encode;

    fn close(a: &[Frame], b: &[Frame], tol: f32) -> bool {
        a.iter()
            .zip(b)
            .all(|(x, y)| x.iter().zip(y).all(|(p, q)| p.iter().zip(q).all(|(u, v)| (u - v).abs() < tol)))
    }

    #[test]
    fn zero_perturbation_is_identity_and_perturbation_changes_but_keeps_the_mean() {
        let f = encode(&crate::motion::demo::demo_clip());
        let mut r = Rng::new(1);
        assert!(close(&fft_perturb(&f, 0.0, 0.0, &mut r), &f, 1e-6));
        let g = fft_perturb(&f, 0.2, 0.5, &mut r);
        assert!(!close(&g, &f, 1e-3));
        let mean =
            |x: &[Frame], row: usize, c: usize| x.iter().map(|f| f[row][c]).sum::<f32>() / x.len() as f32;
        assert!((mean(&g, 3, 1) - mean(&f, 3, 1)).abs() < 1e-4);
        // Continuity: no frame-to-frame step much larger than the original's largest.
        let step = |x: &[Frame]| {
            x.windows(2)
                .map(|w| {
                    (0..ROWS)
                        .map(|r| (0..6).map(|c| (w[1][r][c] - w[0][r][c]).abs()).fold(0.0, f32::max))
                        .fold(0.0, f32::max)
                })
                .fold(0.0, f32::max)
        };
        assert!(step(&g) < 3.0 * step(&f) + 1e-3);
    }

    #[test]
    fn turning_about_the_vertical_keeps_heights_and_turns_the_path() {
        let f = encode(&crate::motion::demo::demo_clip());
        let g = yaw_rotate(&f, std::f32::consts::FRAC_PI_2);
        for (a, b) in f.iter().zip(&g) {
            let (ta, tb) = (a[JOINT_COUNT], b[JOINT_COUNT]);
            assert!((ta[1] - tb[1]).abs() < 1e-6);
            // +90 degrees about Y takes +Z to +X.
            assert!((tb[0] - ta[2]).abs() < 1e-5 && (tb[2] + ta[0]).abs() < 1e-5);
            for j in 1..JOINT_COUNT {
                assert_eq!(a[j], b[j]);
            }
        }
    }

}
