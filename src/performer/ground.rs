//! Puts a sequence of specs on the floor: the lowest point of the skinned body touches it, and
//! a foot that bears weight stays where it landed. One planted foot (the anchor) holds by
//! moving the root; a second planted foot holds by bending its leg (two-bone IK).

use glam::{Quat, Vec2, Vec3, Vec3Swizzles};

use crate::motion::body::Body;
use crate::motion::kinematics::{JointTransforms, Pose, RestSkeleton, forward};
use crate::motion::skeleton::{PARENTS, joint::*};

use super::spec::Spec;

/// A foot starts bearing weight when its sole comes this close to the floor (metres)...
pub const STANCE_ON: f32 = 0.012;
/// ... and stops bearing when its sole rises above this.
pub const STANCE_OFF: f32 = 0.025;
/// ... and only while the pelvis is at least this fraction of its standing height.
pub const UPRIGHT_PELVIS: f32 = 0.75;

/// Vertices used to find the lowest point of the body: every `STRIDE`-th one (the dataset check
/// measures with all of them).
const STRIDE: usize = 3;

const LEGS: [[usize; 3]; 2] = [[LEFT_HIP, LEFT_KNEE, LEFT_ANKLE], [RIGHT_HIP, RIGHT_KNEE, RIGHT_ANKLE]];

/// The lift that puts the lowest sampled vertex of a pose on y = 0.
pub fn lift(body: &Body, pose: &Pose) -> f32 {
    -body.lowest_point(&forward(&body.rest, pose), STRIDE)
}

/// Where a foot holds the floor: the ball of the foot, in the ground plane.
pub fn foot_point(positions: &[Vec3; 24], side: usize) -> Vec2 {
    positions[[LEFT_FOOT, RIGHT_FOOT][side]].xz()
}

/// Which feet bear weight, frame by frame: the one rule the performer and the check share. A
/// foot bears weight when the lowest point of its sole (heel, ball or toes) is on the floor and
/// the body is upright.
pub struct Stance {
    soles: [Vec<usize>; 2],
    pelvis_rest: f32,
    bearing: [bool; 2],
}

impl Stance {
    pub fn new(body: &Body) -> Stance {
        let sole = |ankle: usize, ball: usize| -> Vec<usize> {
            (0..body.positions.len())
                .filter(|&v| {
                    let (k, _) = body.weights[v]
                        .iter()
                        .enumerate()
                        .fold((0, 0.0), |m, (k, &w)| if w > m.1 { (k, w) } else { m });
                    let j = body.joints[v][k] as usize;
                    j == ankle || j == ball
                })
                .collect()
        };
        Stance {
            soles: [sole(LEFT_ANKLE, LEFT_FOOT), sole(RIGHT_ANKLE, RIGHT_FOOT)],
            pelvis_rest: body.rest.pelvis_height(),
            bearing: [false; 2],
        }
    }

    /// Height of the lowest point of a foot.
    pub fn sole(&self, body: &Body, fk: &JointTransforms, side: usize) -> f32 {
        let mats = fk.skinning_matrices(&body.rest);
        self.soles[side].iter().map(|&v| body.skinned_height(&mats, v)).fold(f32::MAX, f32::min)
    }

    pub fn upright(&self, fk: &JointTransforms) -> bool {
        fk.positions[PELVIS].y > UPRIGHT_PELVIS * self.pelvis_rest
    }

    /// Updates and returns which feet bear weight in a frame.
    pub fn step(&mut self, body: &Body, fk: &JointTransforms) -> [bool; 2] {
        let upright = self.upright(fk);
        for s in 0..2 {
            let h = self.sole(body, fk, s);
            self.bearing[s] = upright && if self.bearing[s] { h < STANCE_OFF } else { h < STANCE_ON };
        }
        self.bearing
    }
}

/// Bends one leg so that its ankle reaches `target`, keeping the knee's plane, and turns the
/// ankle so that the foot keeps the world orientation `foot`.
fn reach(rest: &RestSkeleton, pose: &mut Pose, leg: [usize; 3], target: Vec3, foot: Quat) {
    let fk = forward(rest, pose);
    let [hip, knee, ankle] = leg;
    let (h, k, a) = (fk.positions[hip], fk.positions[knee], fk.positions[ankle]);
    let (l1, l2) = ((k - h).length(), (a - k).length());
    let to = target - h;
    let d = to.length().clamp((l1 - l2).abs() + 1e-4, l1 + l2 - 1e-4);
    let u = to.normalize_or(Vec3::NEG_Y);
    // The knee stays in its current plane; a nearly straight leg has none of its own, so a
    // small pull towards the thigh's front decides it (and keeps the knee from flipping).
    let pole = fk.rotations[hip] * Vec3::Z;
    let own = (a - h).normalize_or(u);
    let bend = (k - h) - own * (k - h).dot(own);
    let dir = bend + 0.05 * l1 * pole;
    let v = (dir - u * dir.dot(u)).try_normalize().unwrap_or(pole);
    let cos_a = ((l1 * l1 + d * d - l2 * l2) / (2.0 * l1 * d)).clamp(-1.0, 1.0);
    let new_k = h + l1 * (cos_a * u + (1.0 - cos_a * cos_a).sqrt() * v);
    let new_a = h + u * d;
    let turn_hip = Quat::from_rotation_arc((k - h).normalize(), (new_k - h).normalize());
    let hip_world = turn_hip * fk.rotations[hip];
    let shank = turn_hip * (a - k);
    let turn_knee = Quat::from_rotation_arc(shank.normalize(), (new_a - new_k).normalize());
    let knee_world = turn_knee * turn_hip * fk.rotations[knee];
    let parent = fk.rotations[PARENTS[hip].unwrap()];
    pose.rotations[hip] = (parent.inverse() * hip_world).normalize();
    pose.rotations[knee] = (hip_world.inverse() * knee_world).normalize();
    pose.rotations[ankle] = (knee_world.inverse() * foot).normalize();
}

/// Frames over which a leg eases from its planted (IK) angles back to the spec's after lift-off.
const RELEASE_FRAMES: usize = 6;

/// A planted foot: where its ankle is held and how the foot is turned.
#[derive(Clone, Copy)]
struct Plant {
    point: Vec2,
    ball: Vec3,
    ankle: Vec3,
    foot: Quat,
    /// The body's heading when the foot was planted: a planted foot pivots on its ball as the
    /// body turns.
    heading: Quat,
    /// How far the spec's foot was from the plant after the last frame's root move.
    residual: Vec2,
    since: usize,
}

/// The body's turn about the vertical.
fn heading(pelvis: Quat) -> Quat {
    let f = pelvis * Vec3::Z;
    Quat::from_rotation_y(f.x.atan2(f.z))
}

/// A planted foot is let go when the spec drags it further than this from where it stands
/// (metres): past that the body is not standing on it any more.
const BREAK: f32 = 0.6;

/// A foot leaving the floor: where it was held, and how many frames it has been rising.
#[derive(Clone, Copy)]
struct Release {
    ankle: Vec3,
    frames: usize,
}

/// Turns specs into poses on the floor, with planted feet held in place. A foot plants when it
/// comes down (by the rule the dataset check applies to the finished pose) and lets go when
/// the spec lifts it, the body sinks, or the spec drags it away. The root follows the foot
/// planted first, so the spec's leg motion carries the body; every planted leg then bends
/// (two-bone IK) to put its foot back exactly.
pub fn realise(body: &Body, specs: &[Spec]) -> Vec<Pose> {
    let rest = &body.rest;
    let mut stance = Stance::new(body);
    let mut offset = Vec2::ZERO;
    let mut plants: [Option<Plant>; 2] = [None, None];
    let mut releases: [Option<Release>; 2] = [None, None];
    let mut out: Vec<Pose> = Vec::with_capacity(specs.len());
    for (f, spec) in specs.iter().enumerate() {
        let mut pose = spec.to_pose();
        pose.trans.x += offset.x;
        pose.trans.z += offset.y;
        pose.trans.y = lift(body, &pose);
        let fk = forward(rest, &pose);
        let upright = stance.upright(&fk);
        let spec_sole = [stance.sole(body, &fk, 0), stance.sole(body, &fk, 1)];
        // Let go of feet the spec lifts or drags away, or when the body goes down.
        for s in 0..2 {
            if let Some(p) = plants[s] {
                let here = foot_point(&fk.positions, s);
                let lifted = spec_sole[s] > STANCE_OFF;
                let dragged = (p.point - here).length() - p.residual.length() > BREAK;
                if lifted || dragged || !upright {
                    plants[s] = None;
                    let turn = heading(fk.rotations[PELVIS]) * p.heading.inverse();
                    releases[s] = Some(Release { ankle: p.ball + turn * (p.ankle - p.ball), frames: 0 });
                }
            }
        }
        // The root follows the foot planted last (the one the weight has just come onto): it
        // moves by however much that foot's spec position drifted from the plant since the last
        // frame, so a change of anchor never makes it jump.
        let errors: [Option<Vec2>; 2] =
            std::array::from_fn(|s| plants[s].map(|p| p.point - foot_point(&fk.positions, s)));
        let anchor =
            (0..2).filter(|&s| plants[s].is_some()).max_by_key(|&s| (plants[s].unwrap().since, 1 - s));
        let d = anchor.map_or(Vec2::ZERO, |a| errors[a].unwrap() - plants[a].unwrap().residual);
        offset += d;
        pose.trans.x += d.x;
        pose.trans.z += d.y;
        for s in 0..2 {
            if let (Some(p), Some(e)) = (plants[s].as_mut(), errors[s]) {
                p.residual = e - d;
            }
        }
        // A planted foot the leg can no longer reach is let go: the body has left it behind.
        let fk = forward(rest, &pose);
        let now = heading(pose.rotations[PELVIS]);
        for s in 0..2 {
            if let Some(p) = plants[s] {
                let [hip, knee, ankle] = LEGS[s];
                let leg = rest.offset(knee).length() + rest.offset(ankle).length();
                let target = p.ball + now * p.heading.inverse() * (p.ankle - p.ball);
                if (target - fk.positions[hip]).length() > 1.005 * leg {
                    plants[s] = None;
                    releases[s] = Some(Release { ankle: target, frames: 0 });
                }
            }
        }
        let apply = |pose: &mut Pose,
                     plants: &[Option<Plant>; 2],
                     releases: &mut [Option<Release>; 2],
                     advance: bool| {
            let spec_fk = forward(rest, pose);
            let now = heading(pose.rotations[PELVIS]);
            for s in 0..2 {
                if let Some(p) = plants[s] {
                    let turn = now * p.heading.inverse();
                    reach(rest, pose, LEGS[s], p.ball + turn * (p.ankle - p.ball), turn * p.foot);
                } else if let Some(r) = releases[s].as_mut() {
                    // A rising foot takes the spec's height at once and eases over to where the
                    // spec puts it, so it never slides along the floor.
                    if advance {
                        r.frames += 1;
                    }
                    let w = (r.frames as f32 / RELEASE_FRAMES as f32).min(1.0);
                    let ankle = LEGS[s][2];
                    let mut target = spec_fk.positions[ankle];
                    // Clear of the floor by the stance rule before it moves sideways at all.
                    target.y += (STANCE_OFF + 0.005 - spec_sole[s]).max(0.0);
                    let held = Vec3::new(r.ankle.x, target.y, r.ankle.z);
                    let spec_ankle = pose.rotations[ankle];
                    reach(rest, pose, LEGS[s], held.lerp(target, w), spec_fk.rotations[ankle]);
                    // Keep the ankle in range: as much of the held turn as it allows.
                    let held_turn = pose.rotations[ankle];
                    if !crate::motion::skeleton::within_limits(ankle, held_turn) {
                        let (mut lo, mut hi) = (0.0f32, 1.0f32);
                        for _ in 0..8 {
                            let mid = 0.5 * (lo + hi);
                            if crate::motion::skeleton::within_limits(ankle, spec_ankle.slerp(held_turn, mid))
                            {
                                lo = mid;
                            } else {
                                hi = mid;
                            }
                        }
                        pose.rotations[ankle] = spec_ankle.slerp(held_turn, lo);
                    }
                }
            }
        };
        let spec_pose = pose.clone();
        apply(&mut pose, &plants, &mut releases, true);
        // A planted foot that would need the ankle past its range is let go as well.
        let mut strained = false;
        for s in 0..2 {
            let ankle = LEGS[s][2];
            if plants[s].is_some() && !crate::motion::skeleton::within_limits(ankle, pose.rotations[ankle]) {
                let fk = forward(rest, &pose);
                plants[s] = None;
                releases[s] = Some(Release { ankle: fk.positions[ankle], frames: 0 });
                strained = true;
            }
        }
        if strained {
            pose = spec_pose.clone();
            apply(&mut pose, &plants, &mut releases, false);
        }
        // Bent legs may reach lower than the spec's did: nothing goes through the floor.
        let up = lift(body, &pose);
        if up > 0.0 {
            let mut again = spec_pose;
            again.trans.y += up;
            apply(&mut again, &plants, &mut releases, false);
            pose = again;
        }
        for r in &mut releases {
            if r.is_some_and(|r| r.frames >= RELEASE_FRAMES) {
                *r = None;
            }
        }
        // Feet that have come down plant where they are.
        let fk = forward(rest, &pose);
        let bearing = stance.step(body, &fk);
        for s in 0..2 {
            if bearing[s] && plants[s].is_none() {
                // A foot back on the floor holds there, even if it was just rising.
                releases[s] = None;
                let (ankle, ball) = (LEGS[s][2], [LEFT_FOOT, RIGHT_FOOT][s]);
                plants[s] = Some(Plant {
                    point: foot_point(&fk.positions, s),
                    ball: fk.positions[ball],
                    ankle: fk.positions[ankle],
                    foot: fk.rotations[ankle],
                    heading: heading(fk.rotations[PELVIS]),
                    residual: Vec2::ZERO,
                    since: f,
                });
            }
        }
        out.push(pose);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reach_puts_the_ankle_on_target_and_keeps_the_foot_turned() {
        let rest = RestSkeleton::reference();
        let mut pose = Pose::rest();
        pose.rotations[LEFT_HIP] = Quat::from_rotation_x(-0.3);
        pose.rotations[LEFT_KNEE] = Quat::from_rotation_x(0.6);
        let fk = forward(&rest, &pose);
        let target = fk.positions[LEFT_ANKLE] + Vec3::new(0.05, 0.08, -0.06);
        let foot = Quat::from_rotation_y(0.2);
        reach(&rest, &mut pose, LEGS[0], target, foot);
        let after = forward(&rest, &pose);
        assert!((after.positions[LEFT_ANKLE] - target).length() < 1e-3);
        assert!(after.rotations[LEFT_ANKLE].angle_between(foot) < 1e-3);
        // Bone lengths do not change, the knee still bends forward.
        assert!(after.positions[LEFT_KNEE].z > after.positions[LEFT_HIP].z - 0.05);
    }
}
