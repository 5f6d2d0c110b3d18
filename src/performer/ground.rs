//! Puts a sequence of specs on the floor: the lowest point of the skinned body touches it, and
//! a foot that bears weight stays where it landed (the root moves instead of the foot).

use glam::{Vec2, Vec3, Vec3Swizzles};

use crate::body::Body;
use crate::kinematics::{Pose, forward};
use crate::skeleton::joint::*;

use super::spec::Spec;

/// A foot bears weight when it is this close to its standing height (metres).
pub const STANCE_HEIGHT: f32 = 0.025;
/// ... and the pelvis is at least this fraction of its standing height (the body is upright).
pub const UPRIGHT_PELVIS: f32 = 0.6;

/// Vertices used to find the lowest point of the body: every `STRIDE`-th one (the dataset check
/// measures with all of them).
const STRIDE: usize = 3;

/// The floor contact of a pose: the lift that puts the lowest sampled vertex on y = 0.
pub fn lift(body: &Body, pose: &Pose) -> f32 {
    let fk = forward(&body.rest, pose);
    let mats = fk.skinning_matrices(&body.rest);
    let mut lowest = f32::MAX;
    for v in (0..body.positions.len()).step_by(STRIDE) {
        let mut y = 0.0;
        for k in 0..4 {
            let w = body.weights[v][k];
            if w > 0.0 {
                y += w * mats[body.joints[v][k] as usize].transform_point3(body.positions[v]).y;
            }
        }
        lowest = lowest.min(y);
    }
    -lowest
}

/// Where a foot meets the floor: between ankle and ball, in the ground plane.
pub fn foot_point(positions: &[Vec3; 24], side: usize) -> (Vec2, f32) {
    let (ankle, ball) = [(LEFT_ANKLE, LEFT_FOOT), (RIGHT_ANKLE, RIGHT_FOOT)][side];
    let p = (positions[ankle] + positions[ball]) * 0.5;
    (p.xz(), positions[ankle].y.min(positions[ball].y))
}

/// Turns specs into poses on the floor, with planted feet held in place.
pub fn realise(body: &Body, specs: &[Spec]) -> Vec<Pose> {
    let rest_fk = forward(&body.rest, &Pose::rest());
    let stand_height = [foot_point(&rest_fk.positions, 0).1, foot_point(&rest_fk.positions, 1).1];
    let pelvis_rest = body.rest.pelvis_height();
    let mut offset = Vec2::ZERO;
    let mut locks: [Option<Vec2>; 2] = [None, None];
    let mut out = Vec::with_capacity(specs.len());
    for spec in specs {
        let mut pose = spec.to_pose();
        pose.trans.x += offset.x;
        pose.trans.z += offset.y;
        pose.trans.y = lift(body, &pose);
        let fk = forward(&body.rest, &pose);
        let upright = fk.positions[PELVIS].y > UPRIGHT_PELVIS * pelvis_rest;
        let mut error = Vec2::ZERO;
        let mut bearing = 0;
        for s in 0..2 {
            let (xz, y) = foot_point(&fk.positions, s);
            if upright && y - stand_height[s] < STANCE_HEIGHT {
                let lock = *locks[s].get_or_insert(xz);
                error += lock - xz;
                bearing += 1;
            } else {
                locks[s] = None;
            }
        }
        if bearing > 0 {
            let e = error / bearing as f32;
            offset += e;
            pose.trans.x += e.x;
            pose.trans.z += e.y;
        }
        out.push(pose);
    }
    out
}
