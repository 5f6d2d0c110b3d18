//! A pose described the way a performer thinks of it (lean, hip and knee bend, arm raise...)
//! rather than as 24 quaternions. Specs add, scale and interpolate linearly, which keeps the
//! performer's layering simple and its motion smooth.

use glam::{Quat, Vec3};

use crate::motion::kinematics::Pose;
use crate::motion::rotation::{rx, ry, rz};
use crate::motion::skeleton::{JOINT_COUNT, joint::*};

/// Left is index 0, right index 1; right-side angles are written as for the left and mirrored.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Spec {
    /// Whole-body lean forward (+, face towards the floor) and to the side; turn about the vertical.
    pub pitch: f32,
    pub roll: f32,
    pub yaw: f32,
    /// Horizontal travel of the root, world x and z, metres.
    pub shift: [f32; 2],
    pub hip_flex: [f32; 2],
    pub hip_abd: [f32; 2],
    pub hip_twist: [f32; 2],
    pub knee: [f32; 2],
    /// Plantar flexion (+, toes down).
    pub ankle: [f32; 2],
    /// Forward curl of the spine, spread over its three joints.
    pub spine_flex: f32,
    pub spine_side: f32,
    pub spine_twist: f32,
    pub neck_flex: f32,
    pub head_turn: f32,
    pub head_tilt: f32,
    /// Arm angle from hanging down: 0 down, pi/2 out to the side, pi overhead.
    pub arm_raise: [f32; 2],
    /// Arm swing forward (+) or back (-), about the vertical for a raised arm.
    pub arm_fwd: [f32; 2],
    pub arm_twist: [f32; 2],
    pub elbow: [f32; 2],
    pub wrist: [f32; 2],
    /// Shoulder girdle raised (+) or dropped.
    pub collar: [f32; 2],
}

fn mirror(q: Quat) -> Quat {
    Quat::from_xyzw(q.x, -q.y, -q.z, q.w)
}

macro_rules! each_field {
    ($mac:ident) => {
        $mac!(scalar: pitch, roll, yaw, spine_flex, spine_side, spine_twist, neck_flex, head_turn, head_tilt);
        $mac!(pair: shift, hip_flex, hip_abd, hip_twist, knee, ankle, arm_raise, arm_fwd, arm_twist, elbow, wrist, collar);
    };
}

impl Spec {
    /// `self + (other - base) * k`: adds a change, scaled.
    pub fn add_scaled(&self, delta: &Spec, k: f32) -> Spec {
        let mut out = *self;
        macro_rules! go {
            (scalar: $($f:ident),*) => { $( out.$f += delta.$f * k; )* };
            (pair: $($f:ident),*) => { $( out.$f[0] += delta.$f[0] * k; out.$f[1] += delta.$f[1] * k; )* };
        }
        each_field!(go);
        out
    }

    pub fn lerp(&self, other: &Spec, t: f32) -> Spec {
        self.add_scaled(&other.sub(self), t)
    }

    pub fn sub(&self, other: &Spec) -> Spec {
        let mut out = *self;
        macro_rules! go {
            (scalar: $($f:ident),*) => { $( out.$f -= other.$f; )* };
            (pair: $($f:ident),*) => { $( out.$f[0] -= other.$f[0]; out.$f[1] -= other.$f[1]; )* };
        }
        each_field!(go);
        out
    }

    /// The same pose with left and right exchanged (and sideways motion reversed).
    pub fn mirrored(&self) -> Spec {
        let mut out = *self;
        macro_rules! go {
            (scalar: $($f:ident),*) => {};
            (pair: $($f:ident),*) => { $( out.$f = [self.$f[1], self.$f[0]]; )* };
        }
        each_field!(go);
        out.shift = [-self.shift[0], self.shift[1]];
        out.roll = -self.roll;
        out.yaw = -self.yaw;
        out.spine_side = -self.spine_side;
        out.spine_twist = -self.spine_twist;
        out.head_turn = -self.head_turn;
        out.head_tilt = -self.head_tilt;
        out
    }

    /// The joint rotations this spec stands for (root translation: `shift` only; the floor
    /// decides the height).
    pub fn to_pose(&self) -> Pose {
        let mut r = [Quat::IDENTITY; JOINT_COUNT];
        r[PELVIS] = ry(self.yaw) * rx(self.pitch) * rz(-self.roll);
        for s in 0..2 {
            let side = |q: Quat| if s == 0 { q } else { mirror(q) };
            let (hip, knee, ankle) =
                [(LEFT_HIP, LEFT_KNEE, LEFT_ANKLE), (RIGHT_HIP, RIGHT_KNEE, RIGHT_ANKLE)][s];
            r[hip] = side(rx(-self.hip_flex[s]) * rz(self.hip_abd[s]) * ry(self.hip_twist[s]));
            // Knees and elbows only bend one way.
            r[knee] = side(rx(self.knee[s].clamp(0.0, 2.5)));
            r[ankle] = side(rx(self.ankle[s]));
            let (collar, shoulder, elbow, wrist) = [
                (LEFT_COLLAR, LEFT_SHOULDER, LEFT_ELBOW, LEFT_WRIST),
                (RIGHT_COLLAR, RIGHT_SHOULDER, RIGHT_ELBOW, RIGHT_WRIST),
            ][s];
            r[collar] = side(rz(self.collar[s]));
            r[shoulder] = side(arm_rotation(self.arm_raise[s], self.arm_fwd[s], self.arm_twist[s]));
            r[elbow] = side(ry(-self.elbow[s].clamp(0.0, 2.6)));
            r[wrist] = side(rz(-self.wrist[s]));
        }
        for j in [SPINE1, SPINE2, SPINE3] {
            r[j] = rx(self.spine_flex / 3.0) * rz(-self.spine_side / 3.0) * ry(self.spine_twist / 3.0);
        }
        // The neck takes part of every head movement.
        r[NECK] = rx(self.neck_flex * 0.5) * ry(self.head_turn * 0.4) * rz(-self.head_tilt * 0.4);
        r[HEAD] = rx(self.neck_flex * 0.5) * ry(self.head_turn * 0.6) * rz(-self.head_tilt * 0.6);
        Pose { trans: Vec3::new(self.shift[0], 0.0, self.shift[1]), rotations: r }
    }
}

/// Rotation of the left upper arm from the T-pose (along +X) to the direction given by the
/// raise (from hanging down, in the frontal plane) and the forward swing, then twisted about
/// the arm.
fn arm_rotation(raise: f32, fwd: f32, twist: f32) -> Quat {
    // Direction first in the frontal plane, then swung forward about the shoulder's vertical
    // when out to the side or about its sideways axis when hanging: the spherical direction.
    let frontal = Vec3::new(raise.sin(), -raise.cos(), 0.0);
    let dir = Quat::from_axis_angle(frontal.cross(Vec3::Z).normalize_or(Vec3::X), fwd) * frontal;
    let swing = Quat::from_rotation_arc(Vec3::X, dir.normalize());
    swing * rx(twist)
}

/// A relaxed standing pose: arms hanging, knees soft.
pub fn standing() -> Spec {
    Spec {
        arm_raise: [0.2, 0.2],
        elbow: [0.15, 0.15],
        knee: [0.04, 0.04],
        hip_flex: [0.02, 0.02],
        ..Spec::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::kinematics::{RestSkeleton, forward};

    fn fk(s: &Spec) -> [Vec3; JOINT_COUNT] {
        forward(&RestSkeleton::reference(), &s.to_pose()).positions
    }

    #[test]
    fn directions_mean_what_their_names_say() {
        let rest = fk(&Spec::default());
        let lean = fk(&Spec { pitch: 0.5, ..Spec::default() });
        assert!(lean[HEAD].z > rest[HEAD].z + 0.2, "forward lean moves the head to +Z");
        let kick = fk(&Spec { hip_flex: [1.2, 0.0], ..Spec::default() });
        assert!(kick[LEFT_ANKLE].z > 0.5 && (kick[RIGHT_ANKLE] - rest[RIGHT_ANKLE]).length() < 1e-5);
        let kneel = fk(&Spec { knee: [1.5, 1.5], ..Spec::default() });
        assert!(kneel[LEFT_ANKLE].z < -0.3 && kneel[RIGHT_ANKLE].z < -0.3, "knees bend backwards");
        let down = fk(&Spec { arm_raise: [0.0, 0.0], ..Spec::default() });
        assert!(down[LEFT_WRIST].y < rest[LEFT_SHOULDER].y - 0.4 && down[LEFT_WRIST].x > 0.0);
        assert!(down[RIGHT_WRIST].x < 0.0);
        let up = fk(&Spec { arm_raise: [3.0, 3.0], ..Spec::default() });
        assert!(up[LEFT_WRIST].y > rest[HEAD].y);
        let reach = fk(&Spec { arm_raise: [1.57, 1.57], arm_fwd: [1.5, 1.5], ..Spec::default() });
        assert!(reach[LEFT_WRIST].z > 0.4 && reach[RIGHT_WRIST].z > 0.4, "both arms reach forward");
        let hang_fwd = fk(&Spec { arm_raise: [0.0, 0.0], arm_fwd: [1.5, 1.5], ..Spec::default() });
        assert!(hang_fwd[LEFT_WRIST].z > 0.4);
        let curl = fk(&Spec { spine_flex: 0.9, ..Spec::default() });
        assert!(curl[HEAD].z > rest[HEAD].z + 0.1);
        let elbow = fk(&Spec { elbow: [1.5, 1.5], ..Spec::default() });
        assert!(elbow[LEFT_WRIST].z > 0.2 && elbow[RIGHT_WRIST].z > 0.2, "elbows bend forward");
    }

    #[test]
    fn mirroring_swaps_sides() {
        let s = Spec { hip_flex: [1.0, 0.0], arm_raise: [2.0, 0.3], roll: 0.2, ..Spec::default() };
        let a = fk(&s);
        let b = fk(&s.mirrored());
        for j in 0..JOINT_COUNT {
            let m = crate::motion::skeleton::mirror(j);
            let p = a[j];
            assert!((b[m] - Vec3::new(-p.x, p.y, p.z)).length() < 0.03, "joint {j}");
        }
    }

    #[test]
    fn arithmetic() {
        let a = standing();
        let b = Spec { pitch: 1.0, knee: [1.0, 2.0], ..standing() };
        let mid = a.lerp(&b, 0.5);
        assert!((mid.pitch - 0.5).abs() < 1e-6 && (mid.knee[1] - (0.04 + 0.98)).abs() < 1e-6);
        assert_eq!(b.sub(&a).add_scaled(&Spec::default(), 1.0).pitch, 1.0);
    }
}
