//! What the paper had people judge by eye, as numbers: how far the body goes through the floor
//! and through itself, how much a weight-bearing foot slides, joint-limit violations, jerk,
//! the jump at each phase boundary against the typical frame-to-frame motion, and whether the
//! fall ends lying still.

use serde::{Deserialize, Serialize};

use crate::motion::body::Body;
use crate::motion::clip::Clip;
use crate::motion::contact::Capsules;
use crate::motion::skeleton::{JOINT_COUNT, joint, within_limits};

/// The measures of one clip.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Plausibility {
    /// Deepest point of the skin below the floor over the clip, metres (0: never below).
    pub floor_depth: f32,
    /// Deepest capsule overlap (the body through itself), metres.
    pub self_depth: f32,
    /// Mean horizontal speed of a foot while it bears weight (within 3 cm of the floor and
    /// the lower foot), m/s.
    pub foot_slide: f32,
    /// Share of frames with a joint beyond its limits.
    pub limit_frames: f32,
    /// Mean magnitude of the joints' third derivative, m/s^3.
    pub jerk: f32,
    /// Largest joint step into a phase's first frame over the mean of the two steps before and
    /// the two after it (about 1: the boundary is as smooth as its neighbourhood; 0 when the
    /// clip has no phases).
    pub boundary_jump: f32,
    /// The last half second has the pelvis low (below 40% of its rest height) and the joints
    /// near still (mean speed under 0.15 m/s).
    pub ends_lying_still: bool,
}

/// Measures a clip played by `body`.
pub fn measure(clip: &Clip, body: &Body, capsules: &Capsules) -> Plausibility {
    let fk = body.poses(clip);
    let n = fk.len();
    let dt = 1.0 / clip.fps;
    let floor_depth = fk.iter().map(|p| (-body.lowest_point(p, 3)).max(0.0)).fold(0.0, f32::max);
    let self_depth = capsules.deepest_in(&fk);
    let (slide, contacts) =
        bearing_steps(&fk, body, dt).into_iter().fold((0.0f32, 0usize), |(s, c), (ds, dc)| (s + ds, c + dc));
    let limit_frames =
        (0..n).filter(|&f| (0..JOINT_COUNT).any(|j| !within_limits(j, clip.rotations[f][j]))).count() as f32
            / n.max(1) as f32;
    let mut jerk = 0.0f32;
    for f in 3..n {
        for j in 0..JOINT_COUNT {
            let p = |i: usize| fk[i].positions[j];
            let third = p(f) - 3.0 * p(f - 1) + 3.0 * p(f - 2) - p(f - 3);
            jerk += third.length() / (dt * dt * dt);
        }
    }
    let jerk = jerk / ((n.saturating_sub(3)).max(1) * JOINT_COUNT) as f32;
    let step = |f: usize| -> f32 {
        (0..JOINT_COUNT).map(|j| (fk[f + 1].positions[j] - fk[f].positions[j]).length()).fold(0.0, f32::max)
    };
    let boundaries: Vec<usize> =
        clip.phases.iter().skip(1).map(|p| p.start).filter(|&b| b >= 3 && b + 3 < n).collect();
    // The step into a phase's first frame against the steps just around it: a seam shows as
    // a spike, a fast movement that runs through the boundary does not.
    let boundary_jump = boundaries
        .iter()
        .map(|&b| {
            let around = (step(b - 3) + step(b - 2) + step(b) + step(b + 1)) / 4.0;
            step(b - 1) / around.max(1e-3)
        })
        .fold(0.0, f32::max);
    let tail = ((crate::motion::clip::ENDING_SECONDS * clip.fps) as usize).clamp(1, n.saturating_sub(1).max(1));
    let pelvis_low = fk[n - 1].positions[0].y < crate::motion::clip::LYING_PELVIS_SHARE * body.rest.pelvis_height();
    let mut speed = 0.0f32;
    for f in n.saturating_sub(tail)..n.saturating_sub(1) {
        for j in 0..JOINT_COUNT {
            speed += (fk[f + 1].positions[j] - fk[f].positions[j]).length() / dt;
        }
    }
    let speed = speed / (tail.max(1) * JOINT_COUNT) as f32;
    Plausibility {
        floor_depth,
        self_depth,
        foot_slide: if contacts > 0 { slide / contacts as f32 } else { 0.0 },
        limit_frames,
        jerk,
        boundary_jump,
        ends_lying_still: pelvis_low && speed < 0.15,
    }
}

/// Each frame's weight-bearing feet (within 3 cm of the floor and the lower foot): the sum of
/// their horizontal speeds since the frame before, and how many there are (none on the first).
fn bearing_steps(fk: &[crate::motion::kinematics::JointTransforms], body: &Body, dt: f32) -> Vec<(f32, usize)> {
    // Feet: the foot joints' heights stand for the soles (the joint is about 5 cm above).
    let feet = [joint::LEFT_FOOT, joint::RIGHT_FOOT];
    let rest_foot = feet.map(|f| body.rest.joints[f].y);
    let mut out = vec![(0.0, 0); fk.len()];
    for f in 1..fk.len() {
        let h = feet.map(|j| fk[f].positions[j].y);
        for (s, &j) in feet.iter().enumerate() {
            let bearing = h[s] - rest_foot[s] < 0.03 && h[s] <= h[1 - s] + 0.01;
            if bearing {
                let d = fk[f].positions[j] - fk[f - 1].positions[j];
                out[f].0 += (d.x * d.x + d.z * d.z).sqrt() / dt;
                out[f].1 += 1;
            }
        }
    }
    out
}

/// `measure`'s foot slide split by phase: per phase name, (the sum of the weight-bearing feet's
/// speeds, m/s, how many foot-frames bear weight), so that sums over clips give each phase's mean.
pub fn foot_slide_by_phase(clip: &Clip, body: &Body) -> Vec<(String, f32, usize)> {
    let steps = bearing_steps(&body.poses(clip), body, 1.0 / clip.fps);
    clip.phases
        .iter()
        .map(|p| {
            let (s, c) = steps[p.start.min(steps.len())..p.end.min(steps.len())]
                .iter()
                .fold((0.0f32, 0usize), |(s, c), &(ds, dc)| (s + ds, c + dc));
            (p.phase.clone(), s, c)
        })
        .collect()
}

/// The mean of each measure over clips (the share of clips for `ends_lying_still`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlausibilitySummary {
    pub floor_depth: f32,
    pub self_depth: f32,
    pub foot_slide: f32,
    pub limit_frames: f32,
    pub jerk: f32,
    pub boundary_jump: f32,
    pub ends_lying_still: f32,
}

pub fn summarise(all: &[Plausibility]) -> PlausibilitySummary {
    let n = all.len().max(1) as f32;
    let mean = |f: &dyn Fn(&Plausibility) -> f32| all.iter().map(f).sum::<f32>() / n;
    PlausibilitySummary {
        floor_depth: mean(&|p| p.floor_depth),
        self_depth: mean(&|p| p.self_depth),
        foot_slide: mean(&|p| p.foot_slide),
        limit_frames: mean(&|p| p.limit_frames),
        jerk: mean(&|p| p.jerk),
        boundary_jump: mean(&|p| p.boundary_jump),
        ends_lying_still: mean(&|p| if p.ends_lying_still { 1.0 } else { 0.0 }),
    }
}

/// The mean of several summaries (a model's training seeds).
pub fn mean_of(all: &[PlausibilitySummary]) -> PlausibilitySummary {
    let n = all.len().max(1) as f32;
    let mut acc = [0.0f32; 7];
    for p in all {
        for (a, x) in acc.iter_mut().zip(p.fields()) {
            *a += x / n;
        }
    }
    let [floor_depth, self_depth, foot_slide, limit_frames, jerk, boundary_jump, ends_lying_still] = acc;
    PlausibilitySummary {
        floor_depth,
        self_depth,
        foot_slide,
        limit_frames,
        jerk,
        boundary_jump,
        ends_lying_still,
    }
}

impl PlausibilitySummary {
    fn fields(&self) -> [f32; 7] {
        [
            self.floor_depth,
            self.self_depth,
            self.foot_slide,
            self.limit_frames,
            self.jerk,
            self.boundary_jump,
            self.ends_lying_still,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clean_fall_measures_clean_and_a_broken_one_does_not() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/data/bodies/male.glb");
        let body = Body::from_glb(path, &std::fs::read(path).unwrap()).unwrap();
        let caps = Capsules::fit(&body);
        let clip = crate::motion::demo::demo_clip();
        let good = measure(&clip, &body, &caps);
        assert!(good.floor_depth < 0.02, "{good:?}");
        assert!(good.boundary_jump < 3.0, "{good:?}");
        let mut bad = clip.clone();
        for t in &mut bad.trans {
            t.y -= 0.1;
        }
        let b = bad.phases[1].start;
        for f in b..bad.frame_count() {
            bad.trans[f].x += 0.4;
        }
        // Shaking the trailing frames makes the end neither still nor smooth.
        let n = bad.frame_count();
        for f in n - 10..n {
            bad.trans[f].z += if f % 2 == 0 { 0.05 } else { -0.05 };
        }
        let m = measure(&bad, &body, &caps);
        assert!(m.floor_depth > 0.08, "{m:?}");
        assert!(m.boundary_jump > 3.0 * good.boundary_jump.max(1.0), "{m:?} vs {good:?}");
        assert!(m.jerk > good.jerk, "{m:?}");
        assert!(!m.ends_lying_still);
    }

    #[test]
    fn the_foot_slide_by_phase_adds_up_to_the_clips_and_shows_where_feet_slide() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/data/bodies/male.glb");
        let body = Body::from_glb(path, &std::fs::read(path).unwrap()).unwrap();
        let caps = Capsules::fit(&body);
        let mut clip = crate::motion::demo::demo_clip();
        // The whole body drifts sideways through the first phase, feet on the floor.
        let first = clip.phases[0].clone();
        for f in first.start..first.end {
            clip.trans[f].x += 0.02 * f as f32;
        }
        let whole = measure(&clip, &body, &caps);
        let by_phase = foot_slide_by_phase(&clip, &body);
        assert_eq!(by_phase.len(), clip.phases.len());
        let (sum, n) = by_phase.iter().fold((0.0, 0), |(s, c), (_, ds, dc)| (s + ds, c + dc));
        assert!(n > 0 && (sum / n as f32 - whole.foot_slide).abs() < 1e-4, "{by_phase:?} vs {whole:?}");
        let mean = |i: usize| by_phase[i].1 / by_phase[i].2.max(1) as f32;
        assert!(mean(0) > 0.2, "the drifting phase slides: {by_phase:?}");
    }
}
