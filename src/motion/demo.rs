//! The viewer's built-in demo clip: one fall keyed by hand in code (head shot, shake, release),
//! shown until the dataset exists. It is not capture and not a model's output.

use glam::{Quat, Vec3};

use crate::motion::clip::{Clip, ClipSource, Label, PhaseSpan};
use crate::motion::kinematics::{Pose, RestSkeleton, forward};
use crate::motion::rotation::{rx, ry, rz};
use crate::motion::skeleton::{JOINT_COUNT, joint::*};

pub const DEMO_FPS: f32 = 30.0;

/// Radius of flesh around each joint (metres): no joint comes closer than this to the floor.
/// Rough adult values; enough to keep a keyed pose from sinking.
pub const JOINT_FLOOR_RADIUS: [f32; JOINT_COUNT] = [
    0.10, 0.08, 0.08, 0.10, 0.05, 0.05, 0.10, 0.05, 0.05, 0.10, 0.03, 0.03, 0.06, 0.08, 0.08, 0.10, 0.05,
    0.05, 0.04, 0.04, 0.03, 0.03, 0.02, 0.02,
];

/// Sets `pose.trans.y` so that the lowest joint, allowing for its flesh, touches the floor.
pub fn rest_on_floor(rest: &RestSkeleton, pose: &mut Pose) {
    pose.trans.y = 0.0;
    let fk = forward(rest, pose);
    let lift = (0..JOINT_COUNT).map(|j| JOINT_FLOOR_RADIUS[j] - fk.positions[j].y).fold(f32::MIN, f32::max);
    pose.trans.y = lift;
}

/// A keyed pose: the frame it is reached at, the root's horizontal travel, joint rotations.
struct Key {
    frame: usize,
    travel_z: f32,
    joints: Vec<(usize, Quat)>,
}

/// Arms hanging at the sides, the rest a neutral stance.
fn standing() -> Vec<(usize, Quat)> {
    vec![
        (LEFT_SHOULDER, rz(-1.25)),
        (RIGHT_SHOULDER, rz(1.25)),
        (LEFT_ELBOW, ry(-0.15)),
        (RIGHT_ELBOW, ry(0.15)),
    ]
}

/// Lying on the back, limbs loose.
fn lying() -> Vec<(usize, Quat)> {
    vec![
        (PELVIS, rx(-1.57)),
        (LEFT_HIP, rx(-0.12) * rz(0.1)),
        (RIGHT_HIP, rx(-0.08) * rz(-0.1)),
        (LEFT_KNEE, rx(0.15)),
        (RIGHT_KNEE, rx(0.1)),
        (HEAD, rx(0.05) * ry(0.3)),
        (LEFT_SHOULDER, rz(-0.45)),
        (RIGHT_SHOULDER, rz(0.45)),
        (LEFT_ELBOW, ry(-0.2)),
        (RIGHT_ELBOW, ry(0.2)),
    ]
}

fn keys() -> Vec<Key> {
    let with = |extra: Vec<(usize, Quat)>| {
        let mut j = standing();
        j.extend(extra);
        j
    };
    vec![
        Key { frame: 0, travel_z: 0.0, joints: standing() },
        Key { frame: 10, travel_z: 0.0, joints: standing() },
        // The shot: the head snaps back, the chest follows, the arms flinch out.
        Key {
            frame: 14,
            travel_z: -0.03,
            joints: vec![
                (HEAD, rx(-0.55)),
                (NECK, rx(-0.35)),
                (SPINE3, rx(-0.18)),
                (SPINE2, rx(-0.08)),
                (LEFT_SHOULDER, rz(-0.8)),
                (RIGHT_SHOULDER, rz(0.8)),
                (LEFT_ELBOW, ry(-0.6)),
                (RIGHT_ELBOW, ry(0.6)),
            ],
        },
        Key { frame: 30, travel_z: -0.06, joints: with(vec![(HEAD, rx(-0.2)), (NECK, rx(-0.1))]) },
        // The shake runs on top of this slightly crouched stance.
        Key {
            frame: 75,
            travel_z: -0.08,
            joints: with(vec![
                (LEFT_HIP, rx(-0.25)),
                (RIGHT_HIP, rx(-0.25)),
                (LEFT_KNEE, rx(0.45)),
                (RIGHT_KNEE, rx(0.45)),
                (LEFT_ANKLE, rx(-0.2)),
                (RIGHT_ANKLE, rx(-0.2)),
            ]),
        },
        // Release: the knees let go, the body folds down and rolls back.
        Key {
            frame: 92,
            travel_z: -0.12,
            joints: with(vec![
                (LEFT_HIP, rx(-1.1)),
                (RIGHT_HIP, rx(-1.0)),
                (LEFT_KNEE, rx(1.9)),
                (RIGHT_KNEE, rx(1.8)),
                (LEFT_ANKLE, rx(-0.5)),
                (RIGHT_ANKLE, rx(-0.5)),
                (SPINE1, rx(0.25)),
                (SPINE2, rx(0.15)),
                (HEAD, rx(0.2)),
            ]),
        },
        Key {
            frame: 104,
            travel_z: -0.25,
            joints: vec![
                (PELVIS, rx(-0.5)),
                (LEFT_HIP, rx(-1.5)),
                (RIGHT_HIP, rx(-1.4)),
                (LEFT_KNEE, rx(1.5)),
                (RIGHT_KNEE, rx(1.4)),
                (SPINE1, rx(0.2)),
                (HEAD, rx(0.3)),
                (LEFT_SHOULDER, rz(-0.9)),
                (RIGHT_SHOULDER, rz(0.9)),
            ],
        },
        Key {
            frame: 116,
            travel_z: -0.45,
            joints: vec![
                (PELVIS, rx(-1.25)),
                (LEFT_HIP, rx(-1.0)),
                (RIGHT_HIP, rx(-0.9)),
                (LEFT_KNEE, rx(0.8)),
                (RIGHT_KNEE, rx(0.7)),
                (HEAD, rx(0.25)),
                (LEFT_SHOULDER, rz(-0.6) * ry(-0.3)),
                (RIGHT_SHOULDER, rz(0.6) * ry(0.3)),
            ],
        },
        // Lying on the back, then holding still.
        Key { frame: 132, travel_z: -0.6, joints: lying() },
        Key { frame: 149, travel_z: -0.6, joints: lying() },
    ]
}

fn key_pose(k: &Key) -> Pose {
    let mut p = Pose::rest();
    for &(j, q) in &k.joints {
        p.rotations[j] = q;
    }
    p.trans = Vec3::new(0.0, 0.0, k.travel_z);
    p
}

/// The glitch: a decaying tremor through spine, neck and arms, about 7 Hz.
fn shake(frame: usize, pose: &mut Pose) {
    let (start, end) = (30.0, 75.0);
    let f = frame as f32;
    if f < start || f >= end {
        return;
    }
    let t = (f - start) / DEMO_FPS;
    let envelope = ((f - start) / 4.0).min(1.0) * ((end - f) / 10.0).min(1.0);
    let w = std::f32::consts::TAU * 7.0 * t;
    let a = 0.12 * envelope;
    let joints = [
        (SPINE2, rz(a * w.sin())),
        (SPINE3, rx(a * 0.6 * (w * 1.3).cos())),
        (NECK, rz(-a * (w * 0.9).sin())),
        (HEAD, rx(a * 0.8 * (w * 1.1 + 1.0).sin())),
        (LEFT_SHOULDER, rx(a * 1.5 * (w + 0.5).sin())),
        (RIGHT_SHOULDER, rx(-a * 1.5 * (w * 1.2).sin())),
        (LEFT_ELBOW, ry(-a * (w * 1.4).cos().abs())),
        (RIGHT_ELBOW, ry(a * (w * 1.1).cos().abs())),
    ];
    for (j, q) in joints {
        pose.rotations[j] *= q;
    }
}

fn smoothstep(t: f32) -> f32 {
    t * t * (3.0 - 2.0 * t)
}

/// The demo fall, on the reference skeleton, 30 fps, five seconds, three labelled phases.
pub fn demo_clip() -> Clip {
    let rest = RestSkeleton::reference();
    let keys = keys();
    let poses: Vec<Pose> = keys.iter().map(key_pose).collect();
    let frames = keys.last().unwrap().frame + 1;
    let mut trans = Vec::with_capacity(frames);
    let mut rotations = Vec::with_capacity(frames);
    for f in 0..frames {
        let k = keys.iter().rposition(|k| k.frame <= f).unwrap();
        let mut pose = if k + 1 < keys.len() {
            let span = (keys[k + 1].frame - keys[k].frame) as f32;
            poses[k].lerp(&poses[k + 1], smoothstep((f - keys[k].frame) as f32 / span))
        } else {
            poses[k].clone()
        };
        shake(f, &mut pose);
        rest_on_floor(&rest, &mut pose);
        trans.push(pose.trans);
        rotations.push(pose.rotations);
    }
    let label = |group: &str, value: &str| Label { group: group.into(), value: value.into() };
    Clip {
        name: "demo: head shot, shake, release (keyframed)".into(),
        source: ClipSource::Keyframed,
        fps: DEMO_FPS,
        trans,
        rotations,
        pelvis_height: rest.pelvis_height(),
        phases: vec![
            PhaseSpan {
                phase: "impact".into(),
                start: 0,
                end: 30,
                labels: vec![label("location", "head"), label("quality", "shot")],
            },
            PhaseSpan { phase: "glitch".into(), start: 30, end: 75, labels: vec![label("glitch", "shake")] },
            PhaseSpan {
                phase: "fall".into(),
                start: 75,
                end: frames,
                labels: vec![label("fall", "release")],
            },
        ],
    }
}

/// A strong pose for checking the skin: a deep lunge, arms thrown up and back, a twist.
pub fn strong_pose() -> Pose {
    let mut p = Pose::rest();
    let set = |p: &mut Pose, j: usize, q: Quat| p.rotations[j] = q;
    set(&mut p, LEFT_HIP, rx(-1.4) * rz(0.15));
    set(&mut p, LEFT_KNEE, rx(1.5));
    set(&mut p, LEFT_ANKLE, rx(0.2));
    set(&mut p, RIGHT_HIP, rx(0.45));
    set(&mut p, RIGHT_KNEE, rx(0.6));
    set(&mut p, SPINE1, ry(0.25) * rx(0.1));
    set(&mut p, SPINE2, ry(0.2));
    set(&mut p, SPINE3, rx(-0.2));
    set(&mut p, HEAD, rx(-0.3) * ry(-0.3));
    set(&mut p, LEFT_SHOULDER, rz(1.1) * ry(0.4));
    set(&mut p, LEFT_ELBOW, ry(-0.9));
    set(&mut p, RIGHT_SHOULDER, rz(-0.6) * ry(-0.9));
    set(&mut p, RIGHT_ELBOW, ry(1.6));
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn demo_is_valid_starts_standing_and_ends_lying() {
        let c = demo_clip();
        c.validate().unwrap();
        let rest = RestSkeleton::reference();
        let first = forward(&rest, &c.frame(0));
        let last = forward(&rest, &c.frame(c.frame_count() - 1));
        assert!(first.positions[PELVIS].y > 0.8, "starts standing");
        assert!(last.positions[PELVIS].y < 0.2, "ends lying: {}", last.positions[PELVIS].y);
        assert!(c.trans[0].x == 0.0 && c.trans[0].z == 0.0, "starts at the origin");
    }

    #[test]
    fn no_joint_goes_below_the_floor() {
        let c = demo_clip();
        let rest = RestSkeleton::reference();
        for f in 0..c.frame_count() {
            let fk = forward(&rest, &c.frame(f));
            for (j, p) in fk.positions.iter().enumerate() {
                assert!(p.y >= JOINT_FLOOR_RADIUS[j] - 1e-4, "frame {f} joint {j} at {}", p.y);
            }
        }
    }
}
