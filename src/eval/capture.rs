//! How real the virtual performer is: measures of a fall that capture and the performer can
//! both be put to (time from standing to the floor, the pelvis's fastest drop, the fastest
//! joint, time lying still at the end), for the README's table beside real falls.

use crate::motion::clip::Clip;
use crate::motion::formats::bvh::target_rest;
use crate::motion::kinematics::{RestSkeleton, forward};
use crate::motion::skeleton::JOINT_COUNT;

/// One fall's measures.
#[derive(Clone, Debug, PartialEq)]
pub struct FallMeasures {
    /// From the last frame standing (pelvis at 80% of its standing height or more) to the first
    /// on the floor (35% or less), seconds; `None` when it never gets there.
    pub standing_to_floor_s: Option<f32>,
    /// The pelvis's fastest downward speed, m/s.
    pub pelvis_drop: f32,
    /// The fastest any joint moves, m/s.
    pub peak_joint_speed: f32,
    /// How long the fall ends still (mean joint speed under 0.15 m/s), seconds.
    pub still_at_end_s: f32,
}

/// Measures a clip on fallgen's male skeleton scaled to the clip's own pelvis height, so
/// capture and the performer are measured on the same bones.
pub fn measure(clip: &Clip) -> FallMeasures {
    let t = target_rest();
    let rest = RestSkeleton { joints: t.joints.map(|j| j * clip.pelvis_height / t.pelvis_height()) };
    let n = clip.frame_count();
    let joints: Vec<[glam::Vec3; JOINT_COUNT]> = (0..n).map(|f| forward(&rest, &clip.frame(f)).positions).collect();
    let h = clip.pelvis_height;
    let pelvis: Vec<f32> = joints.iter().map(|j| j[0].y).collect();
    let standing_to_floor_s = pelvis.iter().position(|y| *y <= 0.35 * h).and_then(|down| {
        let up = pelvis[..down].iter().rposition(|y| *y >= 0.8 * h)?;
        Some((down - up) as f32 / clip.fps)
    });
    let mut pelvis_drop = 0.0f32;
    let mut peak_joint_speed = 0.0f32;
    let mut mean_speed = Vec::with_capacity(n.saturating_sub(1));
    for f in 1..n {
        pelvis_drop = pelvis_drop.max((pelvis[f - 1] - pelvis[f]) * clip.fps);
        let speeds = (0..JOINT_COUNT).map(|j| (joints[f][j] - joints[f - 1][j]).length() * clip.fps);
        let (sum, max) = speeds.fold((0.0f32, 0.0f32), |(s, m), v| (s + v, m.max(v)));
        peak_joint_speed = peak_joint_speed.max(max);
        mean_speed.push(sum / JOINT_COUNT as f32);
    }
    let still = mean_speed.iter().rev().take_while(|v| **v < 0.15).count();
    FallMeasures { standing_to_floor_s, pelvis_drop, peak_joint_speed, still_at_end_s: still as f32 / clip.fps }
}

/// A row of the table: a name, how many falls, and each measure's mean and range.
pub fn row(name: &str, all: &[FallMeasures]) -> String {
    let stat = |v: Vec<f32>| -> String {
        if v.is_empty() {
            return "–".into();
        }
        let mean = v.iter().sum::<f32>() / v.len() as f32;
        let (lo, hi) = v.iter().fold((f32::MAX, f32::MIN), |(l, h), x| (l.min(*x), h.max(*x)));
        if v.len() == 1 { format!("{mean:.2}") } else { format!("{mean:.2} [{lo:.2}–{hi:.2}]") }
    };
    let reached: Vec<f32> = all.iter().filter_map(|m| m.standing_to_floor_s).collect();
    format!(
        "| {name} | {} | {} ({} of {}) | {} | {} | {} |",
        all.len(),
        stat(reached.clone()),
        reached.len(),
        all.len(),
        stat(all.iter().map(|m| m.pelvis_drop).collect()),
        stat(all.iter().map(|m| m.peak_joint_speed).collect()),
        stat(all.iter().map(|m| m.still_at_end_s).collect()),
    )
}

pub const HEADER: &str = "| | falls | standing to the floor (s) | pelvis's fastest drop (m/s) | fastest joint (m/s) | lying still at the end (s) |\n|---|---|---|---|---|---|";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clip_that_drops_and_stays_down_measures_so() {
        // The pelvis falls from standing to 0.2 m in 0.5 s at 30 fps, then lies still 1 s.
        let mut clip = crate::motion::demo::demo_clip();
        let h = clip.pelvis_height;
        let n = 46;
        clip.rotations = vec![[glam::Quat::IDENTITY; JOINT_COUNT]; n];
        clip.fps = 30.0;
        clip.trans = (0..n)
            .map(|f| {
                let t = (f as f32 / 15.0).min(1.0);
                glam::Vec3::new(0.0, (0.2 - h) * t, 0.0)
            })
            .collect();
        let m = measure(&clip);
        let s = m.standing_to_floor_s.unwrap();
        assert!(s > 0.2 && s < 0.5, "{m:?}");
        assert!((m.pelvis_drop - (h - 0.2) * 2.0).abs() < 0.05, "{m:?}");
        assert!((m.still_at_end_s - 1.0).abs() < 0.05, "{m:?}");
    }
}
