//! SMPL's 24-joint kinematic tree: joint names, parents and order, defined once for the whole project.

/// Number of joints in SMPL's body tree (no hand articulation).
pub const JOINT_COUNT: usize = 24;

/// Joint names in SMPL's order.
pub const JOINT_NAMES: [&str; JOINT_COUNT] = [
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hand",
    "right_hand",
];

/// Parent of each joint (`None` for the root). Every parent precedes its children, so one
/// forward pass over the joints visits parents first.
pub const PARENTS: [Option<usize>; JOINT_COUNT] = [
    None,
    Some(0),
    Some(0),
    Some(0),
    Some(1),
    Some(2),
    Some(3),
    Some(4),
    Some(5),
    Some(6),
    Some(7),
    Some(8),
    Some(9),
    Some(9),
    Some(9),
    Some(12),
    Some(13),
    Some(14),
    Some(16),
    Some(17),
    Some(18),
    Some(19),
    Some(20),
    Some(21),
];

/// Joint indices used by name elsewhere in the code.
pub mod joint {
    pub const PELVIS: usize = 0;
    pub const LEFT_HIP: usize = 1;
    pub const RIGHT_HIP: usize = 2;
    pub const SPINE1: usize = 3;
    pub const LEFT_KNEE: usize = 4;
    pub const RIGHT_KNEE: usize = 5;
    pub const SPINE2: usize = 6;
    pub const LEFT_ANKLE: usize = 7;
    pub const RIGHT_ANKLE: usize = 8;
    pub const SPINE3: usize = 9;
    pub const LEFT_FOOT: usize = 10;
    pub const RIGHT_FOOT: usize = 11;
    pub const NECK: usize = 12;
    pub const LEFT_COLLAR: usize = 13;
    pub const RIGHT_COLLAR: usize = 14;
    pub const HEAD: usize = 15;
    pub const LEFT_SHOULDER: usize = 16;
    pub const RIGHT_SHOULDER: usize = 17;
    pub const LEFT_ELBOW: usize = 18;
    pub const RIGHT_ELBOW: usize = 19;
    pub const LEFT_WRIST: usize = 20;
    pub const RIGHT_WRIST: usize = 21;
    pub const LEFT_HAND: usize = 22;
    pub const RIGHT_HAND: usize = 23;
}

/// The body's areas, in the order of the impact's locations (the ontology's `location`).
pub const AREAS: [&str; 4] = ["head", "torso", "arms", "legs"];

/// Each joint's area (an index into [`AREAS`]): the neck with the head, the collars with the
/// arms, the hips with the legs.
pub const AREA_OF_JOINT: [usize; JOINT_COUNT] = {
    use joint::*;
    let mut a = [1; JOINT_COUNT];
    let mut j = 0;
    while j < JOINT_COUNT {
        a[j] = match j {
            NECK | HEAD => 0,
            PELVIS | SPINE1 | SPINE2 | SPINE3 => 1,
            LEFT_COLLAR | RIGHT_COLLAR | LEFT_SHOULDER | RIGHT_SHOULDER | LEFT_ELBOW | RIGHT_ELBOW
            | LEFT_WRIST | RIGHT_WRIST | LEFT_HAND | RIGHT_HAND => 2,
            _ => 3,
        };
        j += 1;
    }
    a
};

/// Index of a joint by its SMPL name.
pub fn joint_index(name: &str) -> Option<usize> {
    JOINT_NAMES.iter().position(|n| *n == name)
}

/// The joint's mirror image across the body's sagittal plane (left <-> right).
pub fn mirror(j: usize) -> usize {
    let name = JOINT_NAMES[j];
    let other = if let Some(rest) = name.strip_prefix("left_") {
        format!("right_{rest}")
    } else if let Some(rest) = name.strip_prefix("right_") {
        format!("left_{rest}")
    } else {
        return j;
    };
    joint_index(&other).expect("every left joint has a right twin")
}

/// Children of a joint, in index order.
pub fn children(j: usize) -> impl Iterator<Item = usize> {
    (0..JOINT_COUNT).filter(move |&c| PARENTS[c] == Some(j))
}

/// Human range of each joint's local rotation from rest, as the largest angle (radians) a
/// joint turns through; the root is free. Generous adult values, used to flag impossible poses.
pub const JOINT_LIMIT: [f32; JOINT_COUNT] = [
    std::f32::consts::TAU, // pelvis (the root: any orientation)
    2.3,
    2.3,  // hips
    0.75, // spine1
    2.65,
    2.65, // knees
    0.75, // spine2
    1.2,
    1.2,  // ankles
    0.75, // spine3
    0.9,
    0.9, // feet (toes)
    1.1, // neck
    0.7,
    0.7, // collars
    1.1, // head
    2.9,
    2.9, // shoulders (from the T-pose)
    2.75,
    2.75, // elbows
    1.6,
    1.6, // wrists
    1.6,
    1.6, // hands
];

/// How far (radians) a knee or elbow may bend the wrong way or sideways.
pub const HINGE_SLACK: f32 = 0.2;

/// Whether a local rotation is within the joint's human range.
pub fn within_limits(j: usize, q: glam::Quat) -> bool {
    let aa = crate::motion::rotation::quat_to_axis_angle(q);
    if aa.length() > JOINT_LIMIT[j] {
        return false;
    }
    use joint::*;
    match j {
        // Knees flex about +X only.
        LEFT_KNEE | RIGHT_KNEE => aa.x > -HINGE_SLACK && aa.y.abs() < 0.5 && aa.z.abs() < 0.5,
        // Elbows flex forward: about -Y on the left, +Y on the right.
        LEFT_ELBOW => aa.y < HINGE_SLACK,
        RIGHT_ELBOW => aa.y > -HINGE_SLACK,
        _ => true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parents_precede_children_and_root_is_unique() {
        assert_eq!(PARENTS.iter().filter(|p| p.is_none()).count(), 1);
        for (j, p) in PARENTS.iter().enumerate() {
            if let Some(p) = p {
                assert!(*p < j, "joint {j} has parent {p} after it");
            }
        }
    }

    #[test]
    fn names_are_unique_and_mirrors_pair_up() {
        for (j, n) in JOINT_NAMES.iter().enumerate() {
            assert_eq!(joint_index(n), Some(j));
            assert_eq!(mirror(mirror(j)), j);
        }
        assert_eq!(mirror(joint::LEFT_WRIST), joint::RIGHT_WRIST);
        assert_eq!(mirror(joint::HEAD), joint::HEAD);
        assert_eq!(children(joint::SPINE3).collect::<Vec<_>>(), vec![12, 13, 14]);
    }

    #[test]
    fn mirrored_joints_have_mirrored_parents() {
        for j in 0..JOINT_COUNT {
            let m = mirror(j);
            assert_eq!(PARENTS[m].map(mirror), PARENTS[j]);
        }
    }
}
