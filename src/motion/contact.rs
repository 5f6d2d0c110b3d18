//! The body as capsules, one per long bone and one for the torso, fitted to a body's skin: how
//! deep a pose pushes the body through itself (what the augmentation rejects and the
//! evaluation reports).

use glam::Vec3;

use crate::motion::body::Body;
use crate::motion::kinematics::JointTransforms;

/// One capsule: the segment between two joints and a radius.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capsule {
    pub name: &'static str,
    pub from: usize,
    pub to: usize,
    pub radius: f32,
}

/// Capsule segments (name, joint, joint) in SMPL order: the torso from pelvis to neck, upper
/// and lower arms, thighs and shins. Hands, feet and head are left out: their shapes are far
/// from capsules, and contact there (hands on the head, feet together) is part of many falls.
const SEGMENTS: [(&str, usize, usize); 9] = [
    ("torso", 0, 12),
    ("left upper arm", 16, 18),
    ("left forearm", 18, 20),
    ("right upper arm", 17, 19),
    ("right forearm", 19, 21),
    ("left thigh", 1, 4),
    ("left shin", 4, 7),
    ("right thigh", 2, 5),
    ("right shin", 5, 8),
];

/// Pairs of capsules that may not overlap: those that share no joint and are not the same limb.
/// Thighs and upper arms meet the torso at a joint, so only the lower limbs are tested against
/// it.
fn pairs() -> Vec<(usize, usize)> {
    let limb = |i: usize| (i - 1) / 2; // 0 left arm, 1 right arm, 2 left leg, 3 right leg
    let mut out = Vec::new();
    for a in 0..SEGMENTS.len() {
        for b in a + 1..SEGMENTS.len() {
            let ok = if a == 0 { b % 2 == 0 } else { limb(a) != limb(b) };
            if ok {
                out.push((a, b));
            }
        }
    }
    out
}

/// The capsules of a body and the pairs that are tested.
#[derive(Clone, Debug)]
pub struct Capsules {
    pub capsules: Vec<Capsule>,
    pairs: Vec<(usize, usize)>,
}

/// Closest distance between segments p0-p1 and q0-q1.
pub fn segment_distance(p0: Vec3, p1: Vec3, q0: Vec3, q1: Vec3) -> f32 {
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let (a, e, f) = (d1.dot(d1), d2.dot(d2), d2.dot(r));
    let (s, t) = if a < 1e-12 && e < 1e-12 {
        (0.0, 0.0)
    } else if a < 1e-12 {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(r);
        if e < 1e-12 {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let mut s = if denom > 1e-12 { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    ((p0 + d1 * s) - (q0 + d2 * t)).length()
}

impl Capsules {
    /// [`Capsules::fit`] for each body.
    pub fn fit_all<K: Ord + Copy>(
        bodies: &std::collections::BTreeMap<K, Body>,
    ) -> std::collections::BTreeMap<K, Capsules> {
        bodies.iter().map(|(k, b)| (*k, Capsules::fit(b))).collect()
    }

    /// Fits each capsule's radius to the body: a low quantile of the distances from the
    /// segment to the rest vertices that the segment's joints carry (low, so that the
    /// capsules stay inside the skin and touching is not counted as going through).
    pub fn fit(body: &Body) -> Capsules {
        let capsules = SEGMENTS
            .iter()
            .map(|&(name, from, to)| {
                let owners: Vec<usize> = if name == "torso" { vec![0, 3, 6, 9] } else { vec![from] };
                let (a, b) = (body.rest.joints[from], body.rest.joints[to]);
                let mut d: Vec<f32> = (0..body.positions.len())
                    .filter(|&v| {
                        (0..4).any(|k| {
                            owners.contains(&(body.joints[v][k] as usize)) && body.weights[v][k] > 0.8
                        })
                    })
                    .map(|v| segment_distance(a, b, body.positions[v], body.positions[v]))
                    .collect();
                d.sort_by(f32::total_cmp);
                let radius = d.get(d.len() / 5).copied().unwrap_or(0.03);
                Capsule { name, from, to, radius }
            })
            .collect();
        Capsules { capsules, pairs: pairs() }
    }

    /// The deepest overlap of two tested capsules in a pose, metres (0 when none overlap), and
    /// which two.
    pub fn deepest(&self, pose: &JointTransforms) -> (f32, Option<(&'static str, &'static str)>) {
        let p = &pose.positions;
        let mut best = (0.0, None);
        for &(i, j) in &self.pairs {
            let (a, b) = (&self.capsules[i], &self.capsules[j]);
            let d = segment_distance(p[a.from], p[a.to], p[b.from], p[b.to]);
            let depth = a.radius + b.radius - d;
            if depth > best.0 {
                best = (depth, Some((a.name, b.name)));
            }
        }
        best
    }

    /// The deepest overlap over a sequence of poses.
    pub fn deepest_in(&self, poses: &[JointTransforms]) -> f32 {
        poses.iter().map(|p| self.deepest(p).0).fold(0.0, f32::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::kinematics::{Pose, forward};
    use glam::Quat;

    fn male() -> Body {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/data/bodies/male.glb");
        Body::from_glb(path, &std::fs::read(path).unwrap()).unwrap()
    }

    #[test]
    fn segment_distances() {
        let d = segment_distance(Vec3::ZERO, Vec3::X, Vec3::new(0.5, 1.0, -1.0), Vec3::new(0.5, 1.0, 1.0));
        assert!((d - 1.0).abs() < 1e-6);
        let d = segment_distance(Vec3::ZERO, Vec3::X, Vec3::new(2.0, 0.0, 0.0), Vec3::new(3.0, 0.0, 0.0));
        assert!((d - 1.0).abs() < 1e-6);
        let d = segment_distance(Vec3::ZERO, Vec3::X, Vec3::new(0.5, -1.0, 0.0), Vec3::new(0.5, 1.0, 0.0));
        assert!(d.abs() < 1e-6);
    }

    #[test]
    fn radii_are_body_sized_the_rest_pose_is_clear_and_a_leg_through_the_other_is_not() {
        let body = male();
        let caps = Capsules::fit(&body);
        for c in &caps.capsules {
            let range = if c.name == "torso" { 0.06..0.16 } else { 0.02..0.08 };
            assert!(range.contains(&c.radius), "{} radius {}", c.name, c.radius);
        }
        assert_eq!(caps.deepest(&forward(&body.rest, &Pose::rest())).0, 0.0);
        // The left leg swung across the right one.
        let mut pose = Pose::rest();
        pose.rotations[1] = Quat::from_rotation_z(-0.7);
        let fk = forward(&body.rest, &pose);
        let (depth, which) = caps.deepest(&fk);
        assert!(depth > 0.04, "{depth} {which:?}");
        let (a, b) = which.unwrap();
        assert!(a.starts_with("left") && b.starts_with("right") && !a.contains("arm"), "{a} {b}");
    }
}
