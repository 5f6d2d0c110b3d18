//! Forward kinematics on SMPL's tree: local joint rotations and a root translation to world
//! joint transforms, and the pose type they act on.

use glam::{Mat4, Quat, Vec3};

use crate::motion::skeleton::{JOINT_COUNT, PARENTS};

/// One frame of motion: where the pelvis is displaced to and every joint's local rotation.
///
/// `trans` follows SMPL's `trans`: the displacement of the body from its rest placement (rest
/// pelvis above the origin, feet on the floor), in metres, Y up. Identity rotations are the
/// body's rest pose, a T-pose with axis-aligned joint frames, as in SMPL.
#[derive(Clone, Debug, PartialEq)]
pub struct Pose {
    pub trans: Vec3,
    pub rotations: [Quat; JOINT_COUNT],
}

impl Pose {
    pub fn rest() -> Pose {
        Pose { trans: Vec3::ZERO, rotations: [Quat::IDENTITY; JOINT_COUNT] }
    }

    /// Per-joint spherical interpolation; `t` in [0, 1].
    pub fn lerp(&self, other: &Pose, t: f32) -> Pose {
        let mut rotations = self.rotations;
        for (r, o) in rotations.iter_mut().zip(&other.rotations) {
            *r = r.slerp(*o, t);
        }
        Pose { trans: self.trans.lerp(other.trans, t), rotations }
    }
}

/// Rest joint positions of a skeleton, world space, the body standing at the origin.
#[derive(Clone, Debug, PartialEq)]
pub struct RestSkeleton {
    pub joints: [Vec3; JOINT_COUNT],
}

impl RestSkeleton {
    /// A 1.73 m adult's proportions (the male body's rest joints, rounded): the reference for
    /// anything measured without a body at hand.
    pub fn reference() -> RestSkeleton {
        let j = [
            [0.0, 0.924, 0.0],
            [0.09, 0.86, 0.0],
            [-0.09, 0.86, 0.0],
            [0.0, 1.03, -0.01],
            [0.1, 0.505, 0.01],
            [-0.1, 0.505, 0.01],
            [0.0, 1.14, -0.01],
            [0.11, 0.09, -0.03],
            [-0.11, 0.09, -0.03],
            [0.0, 1.25, -0.01],
            [0.12, 0.03, 0.11],
            [-0.12, 0.03, 0.11],
            [0.0, 1.484, -0.02],
            [0.03, 1.41, 0.05],
            [-0.03, 1.41, 0.05],
            [0.0, 1.581, 0.0],
            [0.186, 1.41, -0.02],
            [-0.186, 1.41, -0.02],
            [0.46, 1.41, -0.03],
            [-0.46, 1.41, -0.03],
            [0.71, 1.41, -0.03],
            [-0.71, 1.41, -0.03],
            [0.80, 1.41, -0.03],
            [-0.80, 1.41, -0.03],
        ];
        RestSkeleton { joints: j.map(Vec3::from_array) }
    }

    /// Joint offset from its parent (the root's offset is its rest position).
    pub fn offset(&self, j: usize) -> Vec3 {
        match PARENTS[j] {
            Some(p) => self.joints[j] - self.joints[p],
            None => self.joints[j],
        }
    }

    pub fn pelvis_height(&self) -> f32 {
        self.joints[0].y
    }
}

/// World transform of every joint: rotation and position.
#[derive(Clone, Debug)]
pub struct JointTransforms {
    pub rotations: [Quat; JOINT_COUNT],
    pub positions: [Vec3; JOINT_COUNT],
}

impl JointTransforms {
    /// The matrices that carry rest-pose vertices to posed ones (global transform times inverse
    /// bind), for linear blend skinning. Rest joint frames are axis-aligned, so the inverse bind
    /// is a translation by minus the rest position.
    pub fn skinning_matrices(&self, rest: &RestSkeleton) -> [Mat4; JOINT_COUNT] {
        std::array::from_fn(|j| {
            Mat4::from_rotation_translation(self.rotations[j], self.positions[j])
                * Mat4::from_translation(-rest.joints[j])
        })
    }
}

/// Forward kinematics: parents first, each joint's world rotation is its parent's times its
/// local one, and its position is the parent's plus the rotated rest offset.
pub fn forward(rest: &RestSkeleton, pose: &Pose) -> JointTransforms {
    let mut rotations = [Quat::IDENTITY; JOINT_COUNT];
    let mut positions = [Vec3::ZERO; JOINT_COUNT];
    for j in 0..JOINT_COUNT {
        match PARENTS[j] {
            None => {
                rotations[j] = pose.rotations[j];
                positions[j] = rest.joints[j] + pose.trans;
            }
            Some(p) => {
                rotations[j] = rotations[p] * pose.rotations[j];
                positions[j] = positions[p] + rotations[p] * rest.offset(j);
            }
        }
    }
    JointTransforms { rotations, positions }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::skeleton::joint;

    #[test]
    fn rest_pose_reproduces_rest_joints() {
        let rest = RestSkeleton::reference();
        let fk = forward(&rest, &Pose::rest());
        for j in 0..JOINT_COUNT {
            assert!((fk.positions[j] - rest.joints[j]).length() < 1e-6);
        }
    }

    #[test]
    fn bending_the_elbow_moves_only_the_forearm_chain() {
        let rest = RestSkeleton::reference();
        let mut pose = Pose::rest();
        pose.rotations[joint::LEFT_ELBOW] = Quat::from_rotation_y(-std::f32::consts::FRAC_PI_2);
        let fk = forward(&rest, &pose);
        for j in 0..JOINT_COUNT {
            let moved = (fk.positions[j] - rest.joints[j]).length() > 1e-5;
            let below_elbow = [joint::LEFT_WRIST, joint::LEFT_HAND].contains(&j);
            assert_eq!(moved, below_elbow, "joint {j}");
        }
        // Bones keep their lengths.
        let fore = rest.offset(joint::LEFT_WRIST).length();
        let got = (fk.positions[joint::LEFT_WRIST] - fk.positions[joint::LEFT_ELBOW]).length();
        assert!((fore - got).abs() < 1e-5);
        // Turning -90 degrees about Y takes the left forearm (+X) to +Z, in front of the body.
        let dir = (fk.positions[joint::LEFT_WRIST] - fk.positions[joint::LEFT_ELBOW]).normalize();
        assert!(dir.abs_diff_eq(Vec3::Z, 1e-5), "{dir:?}");
    }

    #[test]
    fn skinning_matrices_are_identity_at_rest() {
        let rest = RestSkeleton::reference();
        let m = forward(&rest, &Pose::rest()).skinning_matrices(&rest);
        for mj in m {
            assert!(mj.abs_diff_eq(Mat4::IDENTITY, 1e-6));
        }
    }

    #[test]
    fn root_translation_and_rotation_carry_the_whole_body() {
        let rest = RestSkeleton::reference();
        let mut pose = Pose::rest();
        pose.trans = Vec3::new(1.0, -0.5, 2.0);
        pose.rotations[0] = Quat::from_rotation_y(1.0);
        let fk = forward(&rest, &pose);
        for j in 0..JOINT_COUNT {
            let want = rest.joints[0] + pose.trans + pose.rotations[0] * (rest.joints[j] - rest.joints[0]);
            assert!((fk.positions[j] - want).length() < 1e-5, "joint {j}");
        }
    }
}
