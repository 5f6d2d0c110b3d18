//! Rotation representations and their conversions: matrix, quaternion, axis-angle, Euler angles
//! in any order, and ACTOR's continuous 6D representation.

use glam::{EulerRot, Mat3, Quat, Vec3};

/// ACTOR's 6D rotation: the first two rows of the rotation matrix, row after row.
pub type Rot6 = [f32; 6];

/// The first two rows of `m` (the layout of ACTOR's `matrix_to_rotation_6d`).
pub fn matrix_to_6d(m: Mat3) -> Rot6 {
    let (r0, r1) = (m.row(0), m.row(1));
    [r0.x, r0.y, r0.z, r1.x, r1.y, r1.z]
}

/// Back from 6D by Gram-Schmidt: any six numbers (not degenerate) give a proper rotation, which
/// is why a network can regress them freely.
pub fn matrix_from_6d(d: Rot6) -> Mat3 {
    let a1 = Vec3::new(d[0], d[1], d[2]);
    let a2 = Vec3::new(d[3], d[4], d[5]);
    let b1 = a1.normalize_or(Vec3::X);
    let b2 = (a2 - b1.dot(a2) * b1).try_normalize().unwrap_or_else(|| b1.any_orthonormal_vector());
    let b3 = b1.cross(b2);
    // b1, b2, b3 are the rows of the matrix; glam stores columns.
    Mat3::from_cols(b1, b2, b3).transpose()
}

pub fn quat_to_6d(q: Quat) -> Rot6 {
    matrix_to_6d(Mat3::from_quat(q))
}

pub fn quat_from_6d(d: Rot6) -> Quat {
    Quat::from_mat3(&matrix_from_6d(d)).normalize()
}

/// Axis-angle as a rotation vector (axis times angle in radians), SMPL's pose format.
pub fn quat_from_axis_angle(v: Vec3) -> Quat {
    let angle = v.length();
    if angle < 1e-8 {
        // First-order term keeps tiny rotations exact instead of snapping to identity.
        return Quat::from_xyzw(v.x * 0.5, v.y * 0.5, v.z * 0.5, 1.0).normalize();
    }
    Quat::from_axis_angle(v / angle, angle)
}

/// The rotation vector of `q`, with angle in [0, pi].
pub fn quat_to_axis_angle(q: Quat) -> Vec3 {
    let q = if q.w < 0.0 { -q } else { q };
    let s = Vec3::new(q.x, q.y, q.z);
    let sin_half = s.length();
    if sin_half < 1e-8 {
        return s * 2.0;
    }
    let angle = 2.0 * sin_half.atan2(q.w);
    s / sin_half * angle
}

/// Which axes an Euler triple turns about, in which order, and whether each turn is about the
/// already-turned (intrinsic, as BVH channels are) or the fixed (extrinsic) axes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EulerOrder {
    pub axes: [Axis; 3],
    pub intrinsic: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    pub fn unit(self) -> Vec3 {
        match self {
            Axis::X => Vec3::X,
            Axis::Y => Vec3::Y,
            Axis::Z => Vec3::Z,
        }
    }

    pub fn from_char(c: char) -> Option<Axis> {
        match c.to_ascii_uppercase() {
            'X' => Some(Axis::X),
            'Y' => Some(Axis::Y),
            'Z' => Some(Axis::Z),
            _ => None,
        }
    }
}

impl EulerOrder {
    /// Intrinsic order from a string such as "ZXY" (BVH's `Zrotation Xrotation Yrotation`).
    pub fn intrinsic(s: &str) -> Option<EulerOrder> {
        let axes: Vec<Axis> = s.chars().map(Axis::from_char).collect::<Option<_>>()?;
        let axes: [Axis; 3] = axes.try_into().ok()?;
        // Two equal neighbours (XXY) do not span three degrees of freedom.
        if axes[0] == axes[1] || axes[1] == axes[2] {
            return None;
        }
        Some(EulerOrder { axes, intrinsic: true })
    }

    pub fn extrinsic(s: &str) -> Option<EulerOrder> {
        EulerOrder::intrinsic(s).map(|o| EulerOrder { intrinsic: false, ..o })
    }

    /// An extrinsic rotation about a,b,c equals the intrinsic one about c,b,a with the angles
    /// reversed. glam has both kinds (`EulerRot::XYZ` and `EulerRot::XYZEx`); mapping every
    /// order onto the intrinsic ones keeps a single table of twelve.
    fn as_intrinsic(self) -> ([Axis; 3], bool) {
        if self.intrinsic { (self.axes, false) } else { ([self.axes[2], self.axes[1], self.axes[0]], true) }
    }

    fn glam(axes: [Axis; 3]) -> EulerRot {
        use Axis::*;
        match axes {
            [X, Y, Z] => EulerRot::XYZ,
            [X, Z, Y] => EulerRot::XZY,
            [Y, X, Z] => EulerRot::YXZ,
            [Y, Z, X] => EulerRot::YZX,
            [Z, X, Y] => EulerRot::ZXY,
            [Z, Y, X] => EulerRot::ZYX,
            [X, Y, X] => EulerRot::XYX,
            [X, Z, X] => EulerRot::XZX,
            [Y, X, Y] => EulerRot::YXY,
            [Y, Z, Y] => EulerRot::YZY,
            [Z, X, Z] => EulerRot::ZXZ,
            [Z, Y, Z] => EulerRot::ZYZ,
            _ => unreachable!("EulerOrder rejects repeated neighbouring axes"),
        }
    }
}

/// Rotation from Euler angles (radians) in the given order: intrinsic "ZXY" is Rz * Rx * Ry.
pub fn quat_from_euler(order: EulerOrder, angles: [f32; 3]) -> Quat {
    let (axes, reversed) = order.as_intrinsic();
    let a = if reversed { [angles[2], angles[1], angles[0]] } else { angles };
    Quat::from_euler(EulerOrder::glam(axes), a[0], a[1], a[2])
}

/// Euler angles (radians) of `q` in the given order; at gimbal lock one of the equivalent
/// triples is returned.
pub fn quat_to_euler(order: EulerOrder, q: Quat) -> [f32; 3] {
    let (axes, reversed) = order.as_intrinsic();
    let (a, b, c) = q.normalize().to_euler(EulerOrder::glam(axes));
    if reversed { [c, b, a] } else { [a, b, c] }
}

/// Turns about the x, y and z axes (radians): shorthand for poses written by hand.
pub fn rx(a: f32) -> Quat {
    Quat::from_rotation_x(a)
}
pub fn ry(a: f32) -> Quat {
    Quat::from_rotation_y(a)
}
pub fn rz(a: f32) -> Quat {
    Quat::from_rotation_z(a)
}

/// Angle (radians) between two rotations.
pub fn angle_between(a: Quat, b: Quat) -> f32 {
    let d = a.dot(b).abs().min(1.0);
    2.0 * d.acos()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic spread of rotations, including near-identity and near-pi ones.
    fn samples() -> Vec<Quat> {
        let mut out = vec![Quat::IDENTITY, Quat::from_rotation_x(std::f32::consts::PI - 1e-4)];
        let mut s = 0x2545F491u32;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            (s as f32 / u32::MAX as f32) * 2.0 - 1.0
        };
        for _ in 0..200 {
            let axis = Vec3::new(next(), next(), next()).normalize_or(Vec3::Y);
            out.push(Quat::from_axis_angle(axis, next().abs() * std::f32::consts::PI));
        }
        out.push(Quat::from_axis_angle(Vec3::Z, 1e-6));
        out
    }

    fn close(a: Quat, b: Quat) -> bool {
        angle_between(a, b) < 2e-3
    }

    #[test]
    fn six_d_round_trips_and_matches_actor_layout() {
        for q in samples() {
            assert!(close(q, quat_from_6d(quat_to_6d(q))), "{q:?}");
        }
        // Rotation of 90 degrees about Z maps X to Y: rows are (0,-1,0) and (1,0,0).
        let d = quat_to_6d(Quat::from_rotation_z(std::f32::consts::FRAC_PI_2));
        let want = [0.0, -1.0, 0.0, 1.0, 0.0, 0.0];
        for (a, b) in d.iter().zip(want) {
            assert!((a - b).abs() < 1e-6, "{d:?}");
        }
    }

    #[test]
    fn six_d_gram_schmidt_repairs_unnormalised_input() {
        let m = matrix_from_6d([2.0, 0.1, 0.0, 0.3, 3.0, 0.2]);
        assert!((m.determinant() - 1.0).abs() < 1e-5);
        assert!((m * m.transpose()).abs_diff_eq(Mat3::IDENTITY, 1e-5));
        // The first row keeps the first vector's direction.
        assert!(m.row(0).abs_diff_eq(Vec3::new(2.0, 0.1, 0.0).normalize(), 1e-6));
    }

    #[test]
    fn axis_angle_round_trips() {
        for q in samples() {
            let v = quat_to_axis_angle(q);
            assert!(v.length() <= std::f32::consts::PI + 1e-4);
            assert!(close(q, quat_from_axis_angle(v)), "{q:?}");
        }
        let v = Vec3::new(0.0, 0.0, 1.0);
        assert!((quat_to_axis_angle(quat_from_axis_angle(v)) - v).length() < 1e-6);
    }

    #[test]
    fn matrix_round_trips() {
        for q in samples() {
            assert!(close(q, Quat::from_mat3(&Mat3::from_quat(q))));
        }
    }

    #[test]
    fn euler_round_trips_in_every_order() {
        let orders = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX", "XYX", "ZXZ", "YZY"];
        for o in orders {
            for order in [EulerOrder::intrinsic(o).unwrap(), EulerOrder::extrinsic(o).unwrap()] {
                for q in samples() {
                    let e = quat_to_euler(order, q);
                    assert!(close(q, quat_from_euler(order, e)), "{o} {order:?} {q:?} {e:?}");
                }
            }
        }
    }

    #[test]
    fn euler_conventions_are_the_stated_products() {
        let (a, b, c) = (0.3, -0.7, 1.1);
        let rx = Quat::from_rotation_x(a);
        let ry = Quat::from_rotation_y(b);
        let rz = Quat::from_rotation_z(c);
        // Intrinsic XYZ = Rx * Ry * Rz (BVH's "Xrotation Yrotation Zrotation").
        let i = quat_from_euler(EulerOrder::intrinsic("XYZ").unwrap(), [a, b, c]);
        assert!(close(i, rx * ry * rz));
        // Extrinsic XYZ: about fixed X first, so Rz * Ry * Rx.
        let e = quat_from_euler(EulerOrder::extrinsic("XYZ").unwrap(), [a, b, c]);
        assert!(close(e, rz * ry * rx));
        let zxy = quat_from_euler(EulerOrder::intrinsic("ZXY").unwrap(), [c, a, b]);
        assert!(close(zxy, rz * rx * ry));
    }

    #[test]
    fn degenerate_orders_are_rejected() {
        assert!(EulerOrder::intrinsic("XXY").is_none());
        assert!(EulerOrder::intrinsic("XY").is_none());
        assert!(EulerOrder::intrinsic("XYW").is_none());
    }
}
