//! A BVH skeleton's motion onto SMPL's 24 joints, whatever the file's rest pose, units and up
//! axis: what was found is said in notes, what cannot be read is an error.
//!
//! SMPL's rest is a T-pose, Y up, facing +Z, with axis-aligned joint frames. A file's rest may
//! be anything (an A-pose, every bone along its local +X, Z up). For each mapped joint a rest
//! correction takes SMPL's bone direction (on ``target_rest`) to the file's, so
//! SMPL's joint turns as the file's bone does: `G = W · R`, with `W` the file joint's world
//! rotation and `R` the correction. A correction inherits its parent's and adds the least swing
//! that lines the bone up, so a bone's twist follows its parent's. A bone within
//! `SAME_REST_DEG` of SMPL's (`SAME_REST_SPINE_DEG` on the spine) is taken as in SMPL's rest already: that difference is a rig's
//! convention or the body's build (a rig's neck drawn straight up where SMPL's leans forward),
//! not a pose, and correcting it would tilt every frame by it. Each frame, a bone is then swung
//! onto where the file puts the next mapped joint, so the joints the map leaves out between two
//! mapped ones (CMU's `Neck1`, twist bones) bend the bone as they bend the file's.
//!
//! A file with SMPL's own joint names comes from an SMPL pipeline (fallgen's own BVH, AMASS
//! conversions) and is in SMPL's rest by construction, on its body's build: it is read as it
//! is. Two shipped bodies' short spine segments lean 15-25° apart, more than any threshold
//! could tell from a pose.

use glam::{Mat3, Quat, Vec3};

use super::super::FormatError;
use super::parse::Bvh;
use crate::motion::kinematics::RestSkeleton;
use crate::motion::skeleton::{JOINT_COUNT, JOINT_NAMES, PARENTS, children, joint};

/// The file's up axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Up(Vec3);

impl Up {
    pub fn parse(s: &str) -> Option<Up> {
        let (sign, axis) = match s.trim().to_ascii_lowercase().as_str() {
            "x" | "+x" => (1.0, Vec3::X),
            "y" | "+y" => (1.0, Vec3::Y),
            "z" | "+z" => (1.0, Vec3::Z),
            "-x" => (-1.0, Vec3::X),
            "-y" => (-1.0, Vec3::Y),
            "-z" => (-1.0, Vec3::Z),
            _ => return None,
        };
        Some(Up(axis * sign))
    }

    fn name(self) -> String {
        let v = self.0;
        let (s, a) = if v.x != 0.0 {
            (v.x, "X")
        } else if v.y != 0.0 {
            (v.y, "Y")
        } else {
            (v.z, "Z")
        };
        format!("{}{a}", if s < 0.0 { "-" } else { "" })
    }

    /// The rotation that takes this axis to +Y; from Z up, -Y (Blender's forward) becomes +Z
    /// (SMPL's).
    fn to_y_up(self) -> Quat {
        if self.0 == -Vec3::Y {
            Quat::from_rotation_x(std::f32::consts::PI)
        } else {
            Quat::from_rotation_arc(self.0, Vec3::Y)
        }
    }

    /// The axis closest to `v`, when `v` clearly points along one.
    fn of(v: Vec3) -> Option<Up> {
        let a = v.abs();
        let (axis, len) = if a.x >= a.y && a.x >= a.z {
            (Vec3::X * v.x.signum(), a.x)
        } else if a.y >= a.z {
            (Vec3::Y * v.y.signum(), a.y)
        } else {
            (Vec3::Z * v.z.signum(), a.z)
        };
        (len > 0.7 * v.length()).then_some(Up(axis))
    }
}

/// The rest that bone directions are taken from: the shipped male body's rest joints
/// (`fallgen body-info data/bodies/male.glb`; `tests/bvh_capture.rs` checks they agree), the
/// body the page opens with. `RestSkeleton::reference` is older and rounder (its collars lean
/// back 24°), which would read as a rest pose of its own.
pub fn target_rest() -> RestSkeleton {
    let j = [
        [0.000, 0.924, 0.000],
        [0.108, 0.919, -0.011],
        [-0.108, 0.919, -0.011],
        [0.000, 1.011, -0.032],
        [0.151, 0.505, 0.024],
        [-0.151, 0.505, 0.024],
        [0.000, 1.081, -0.023],
        [0.198, 0.072, 0.012],
        [-0.198, 0.072, 0.012],
        [0.000, 1.141, -0.032],
        [0.202, 0.008, 0.138],
        [-0.202, 0.008, 0.138],
        [0.000, 1.484, 0.008],
        [0.023, 1.410, 0.019],
        [-0.023, 1.410, 0.019],
        [0.000, 1.581, 0.045],
        [0.186, 1.379, 0.015],
        [-0.186, 1.379, 0.015],
        [0.438, 1.379, 0.015],
        [-0.438, 1.379, 0.015],
        [0.706, 1.379, 0.015],
        [-0.706, 1.379, 0.015],
        [0.813, 1.379, 0.015],
        [-0.813, 1.379, 0.015],
    ];
    RestSkeleton { joints: j.map(Vec3::from_array) }
}

/// Units a BVH's lengths come in, in metres.
const UNITS: [(&str, f32); 5] = [
    ("metres", 1.0),
    ("centimetres", 0.01),
    ("millimetres", 0.001),
    ("inches", 0.0254),
    // CMU's ASF skeletons measure in 1/0.45 inch; their BVH conversions keep it.
    ("CMU's units of 5.64 cm", 0.0254 / 0.45),
];

/// A bone whose rest is within this angle of SMPL's is in SMPL's rest already.
pub const SAME_REST_DEG: f32 = 15.0;

/// The same for the spine and neck, which rigs draw straight where SMPL's curve (the male
/// body's neck leans 21° forward of a rig's upright one).
pub const SAME_REST_SPINE_DEG: f32 = 35.0;

fn same_rest_deg(s: usize) -> f32 {
    match s {
        // The pelvis's frame is taken up its spine.
        joint::PELVIS | joint::SPINE1 | joint::SPINE2 | joint::SPINE3 | joint::NECK => SAME_REST_SPINE_DEG,
        _ => SAME_REST_DEG,
    }
}

/// The first child of each SMPL joint: the bone a joint's rest direction is measured along.
fn first_child(s: usize) -> Option<usize> {
    children(s).next()
}

/// The rotation taking `u` to `v` by the least swing.
fn swing(u: Vec3, v: Vec3) -> Quat {
    Quat::from_rotation_arc(u.normalize(), v.normalize())
}

/// Joint `s`'s rest correction: none for a bone already close to SMPL's.
fn settled(s: usize, q: Quat) -> Quat {
    if degrees(q) < same_rest_deg(s) { Quat::IDENTITY } else { q }
}

fn degrees(q: Quat) -> f32 {
    q.angle_between(Quat::IDENTITY).to_degrees()
}

/// An orthonormal frame with `up` as its Y and `side` as near its X as that allows.
fn frame(up: Vec3, side: Vec3) -> Option<Mat3> {
    let y = up.try_normalize()?;
    let x = (side - y * side.dot(y)).try_normalize()?;
    Some(Mat3::from_cols(x, y, x.cross(y)))
}

/// The lowest rest point (joints and end sites) in Y, with `rest` already turned by `turn`.
fn bvh_lowest(bvh: &Bvh, rest: &[Vec3], turn: Quat) -> f32 {
    let mut lowest = rest.iter().map(|p| p.y).fold(f32::MAX, f32::min);
    for (parent, off) in &bvh.ends {
        lowest = lowest.min(rest[*parent].y + (turn * *off).y);
    }
    lowest
}

/// What a BVH's motion is on SMPL's joints, and what reading it found.
pub struct Retargeted {
    pub rotations: Vec<[Quat; JOINT_COUNT]>,
    pub trans: Vec<Vec3>,
    pub pelvis_height: f32,
    pub notes: Vec<String>,
    pub placement: Placement,
}

/// How a file's own coordinates land in fallgen's: `to_y * p * unit` lifted by `lift`.
#[derive(Clone, Copy, Debug)]
pub struct Placement {
    pub unit: f32,
    pub to_y: Quat,
    pub lift: f32,
}

impl Placement {
    pub fn place(&self, p: Vec3) -> Vec3 {
        self.to_y * p * self.unit + Vec3::Y * self.lift
    }
}

/// Retargets `bvh`, whose joint `i` is SMPL joint `smpl_of[i]`, with the map's `scale` and
/// `up` where it gives them; `smpl_rest`: the file is in SMPL's rest (it names SMPL's joints).
pub fn retarget(
    file: &str,
    bvh: &Bvh,
    smpl_of: &[Option<usize>],
    scale: Option<f32>,
    up: Option<Up>,
    smpl_rest: bool,
) -> Result<Retargeted, FormatError> {
    let mut notes = Vec::new();
    let mut bvh_of = [None; JOINT_COUNT];
    for (i, s) in smpl_of.iter().enumerate() {
        if let Some(s) = *s {
            if bvh_of[s].is_some() {
                return Err(FormatError::new(
                    file,
                    format!("joint '{}'", bvh.joints[i].name),
                    format!("is the second joint mapped to '{}'", JOINT_NAMES[s]),
                ));
            }
            bvh_of[s] = Some(i);
        }
    }
    let Some(pelvis) = bvh_of[0] else {
        return Err(FormatError::new(file, "HIERARCHY", "no joint is the pelvis: the joint map names none"));
    };
    let rest = bvh.rest_positions();
    let reference = target_rest();
    let at = |s: usize| bvh_of[s].map(|b| rest[b]);

    // Up, from the body standing at the start (a fall starts upright), else from the rest;
    // said when the two disagree.
    let top = [joint::HEAD, joint::NECK, joint::SPINE3, joint::SPINE2].into_iter().find_map(|s| bvh_of[s]);
    let bottom: Vec<usize> =
        [joint::LEFT_ANKLE, joint::RIGHT_ANKLE].into_iter().filter_map(|s| bvh_of[s]).collect();
    let up = match up {
        Some(u) => {
            notes.push(format!("{} up, as the joint map says", u.name()));
            u
        }
        None if bottom.is_empty() || top.is_none() => {
            notes.push(
                "no ankle or no head is mapped, so the up axis cannot be told: Y up assumed (set \"up\" in a joint map)"
                    .into(),
            );
            Up(Vec3::Y)
        }
        None => {
            let upright = |pos: &[Vec3]| -> Option<Vec3> {
                let feet = bottom.iter().map(|b| pos[*b]).sum::<Vec3>() / bottom.len() as f32;
                Some(pos[top?] - feet)
            };
            let first = ((0.5 / bvh.frame_time).ceil() as usize).clamp(1, bvh.frame_count());
            let moving = (0..first).map(|f| upright(&bvh.world(f).1)).sum::<Option<Vec3>>().and_then(Up::of);
            let standing = upright(&rest).and_then(Up::of);
            match (moving, standing) {
                (Some(m), Some(r)) if m != r => {
                    notes.push(format!(
                        "{} up (found from the body's first half second; its rest pose stands along {}: set \"up\" in a joint map if the clip does not start standing)",
                        m.name(),
                        r.name()
                    ));
                    m
                }
                (Some(m), _) => {
                    notes.push(format!("{} up (found from the body's first half second)", m.name()));
                    m
                }
                (None, Some(r)) => {
                    notes.push(format!(
                        "{} up (found from the rest pose; the clip does not start upright)",
                        r.name()
                    ));
                    r
                }
                (None, None) => {
                    notes.push(
                        "the up axis could not be told (the body is not upright at the start, nor at rest): Y up assumed".into(),
                    );
                    Up(Vec3::Y)
                }
            }
        }
    };
    let to_y = up.to_y_up();
    // Units, from the legs: their length does not depend on the rest pose.
    let leg = |hip: usize, knee: usize, ankle: usize| -> Option<f32> {
        Some((at(knee)? - at(hip)?).length() + (at(ankle)? - at(knee)?).length())
    };
    let ref_leg = (reference.joints[joint::LEFT_KNEE] - reference.joints[joint::LEFT_HIP]).length()
        + (reference.joints[joint::LEFT_ANKLE] - reference.joints[joint::LEFT_KNEE]).length();
    let legs: Vec<f32> = [
        leg(joint::LEFT_HIP, joint::LEFT_KNEE, joint::LEFT_ANKLE),
        leg(joint::RIGHT_HIP, joint::RIGHT_KNEE, joint::RIGHT_ANKLE),
    ]
    .into_iter()
    .flatten()
    .filter(|l| *l > 0.0)
    .collect();
    let leg_units = if legs.is_empty() {
        // No leg to measure: the rest pose's height in SMPL's proportions.
        let turned: Vec<Vec3> = rest.iter().map(|p| to_y * *p).collect();
        let h = turned[pelvis].y - bvh_lowest(bvh, &turned, to_y);
        notes.push(
            "no leg (hip, knee and ankle) is mapped: the body's size is from the rest pose's height".into(),
        );
        h * ref_leg / reference.pelvis_height()
    } else {
        legs.iter().sum::<f32>() / legs.len() as f32
    };
    if !(leg_units.is_finite() && leg_units > 0.0) {
        return Err(FormatError::new(
            file,
            "HIERARCHY",
            "the skeleton has no size: no leg is mapped and the rest pose has no height",
        ));
    }
    let unit = match scale {
        Some(s) => {
            notes.push(format!("lengths: {s} m a unit, as the joint map says"));
            s
        }
        None => {
            let d = |u: f32| (leg_units * u / ref_leg).ln().abs();
            let mut ranked = UNITS;
            ranked.sort_by(|a, b| d(a.1).total_cmp(&d(b.1)));
            let (name, u) = ranked[0];
            // Units a factor of 2.2-2.5 apart (centimetres and inches, inches and CMU's) are
            // told apart by the legs' length alone: near the middle, the other is named.
            let close = if d(ranked[1].1) - d(u) < 0.3 {
                format!(
                    "; or {}, for legs {:.2} m long: set 'scale' in a joint map if so",
                    ranked[1].0,
                    leg_units * ranked[1].1
                )
            } else {
                String::new()
            };
            notes.push(format!(
                "lengths in {name} (the legs are {leg_units:.1} units long, {:.2} m){close}",
                leg_units * u
            ));
            u
        }
    };
    let leg_m = leg_units * unit;
    if !(0.3..1.6).contains(&leg_m) {
        return Err(FormatError::new(
            file,
            "HIERARCHY",
            format!("the legs are {leg_m:.2} m long; expected a human skeleton (set 'scale' in a joint map)"),
        ));
    }
    let eps = 1e-3 * leg_units;
    // A bone far longer than a leg is not a body's (and would overflow the arithmetic).
    if let Some(j) = bvh
        .joints
        .iter()
        .find(|j| j.offset.length().partial_cmp(&(10.0 * leg_units)) != Some(std::cmp::Ordering::Less))
    {
        return Err(FormatError::new(
            file,
            format!("joint '{}'", j.name),
            format!(
                "its offset is {:.3e} units, more than ten times the legs: not a human skeleton",
                j.offset.length()
            ),
        ));
    }

    let rest: Vec<Vec3> = rest.iter().map(|p| to_y * *p).collect();
    let at = |s: usize| bvh_of[s].map(|b| rest[b]);

    // Rest corrections, parents first.
    let mut correction = [Quat::IDENTITY; JOINT_COUNT];
    // Each mapped joint's bone as far as the next mapped joint along it: (that file joint,
    // SMPL's rest direction).
    let mut chain: [Option<(usize, Vec3)>; JOINT_COUNT] = [None; JOINT_COUNT];
    let mut corrected: Vec<(usize, f32)> = Vec::new();
    if !smpl_rest {
        // The pelvis's frame from its own bones: the hips across, up to the nearest spine
        // joint not at the pelvis (a farther one would be placed by the spine's own rest,
        // which may be anything).
        let spine_joint = [joint::SPINE1, joint::SPINE2, joint::SPINE3, joint::NECK, joint::HEAD]
            .into_iter()
            .find(|s| at(*s).is_some_and(|q| (q - rest[pelvis]).length() > eps));
        let hips = |p: &dyn Fn(usize) -> Option<Vec3>| -> Option<(Vec3, Vec3)> {
            let (l, r) = (p(joint::LEFT_HIP)?, p(joint::RIGHT_HIP)?);
            Some((p(spine_joint?)? - p(0)?, l - r))
        };
        let ours = hips(&|s| at(s));
        let smpl = hips(&|s| Some(reference.joints[s]));
        if let (Some((fu, fs)), Some((su, ss))) = (ours, smpl)
            && let (Some(f), Some(s)) = (frame(fu, fs), frame(su, ss))
        {
            correction[0] = settled(0, Quat::from_mat3(&(f * s.transpose())).normalize());
        }
    }
    for s in 1..JOINT_COUNT {
        let p = PARENTS[s].unwrap_or(0);
        correction[s] = correction[p];
        let Some(b) = bvh_of[s] else { continue };
        if smpl_rest {
            continue;
        }
        // Along the SMPL bone to the first mapped joint that is not at the same place.
        let mut along = None;
        let mut c = first_child(s);
        while let Some(k) = c {
            if let Some(pk) = at(k)
                && (pk - rest[b]).length() > eps
            {
                along = Some((reference.joints[k] - reference.joints[s], pk - rest[b]));
                chain[s] = bvh_of[k].map(|bk| (bk, pk - rest[b]));
                break;
            }
            c = first_child(k);
        }
        // A joint whose SMPL child the file lacks (a wrist without a hand): its own child or
        // end site that goes on most nearly in the line of its parent's bone (a middle
        // finger), against SMPL's direction to that child. Markers, eyes and helper bones
        // (short, or off that line by more than 30°) say nothing of where the part points.
        // SMPL's leaves (head, toes, hands) turn as their parents do: writers draw their end
        // sites anywhere.
        if along.is_none()
            && let Some(k) = first_child(s)
        {
            let kids = bvh
                .joints
                .iter()
                .enumerate()
                .filter(|(_, j)| j.parent == Some(b))
                .map(|(i, _)| rest[i] - rest[b]);
            let sites = bvh.ends.iter().filter(|(j, _)| *j == b).map(|(_, o)| to_y * *o);
            // The line it goes on from: its parent's bone, or the first ancestor not at its
            // place (CMU's zero-length bones).
            let mut incoming = None;
            let mut q = bvh.joints[b].parent;
            while let Some(a) = q {
                if (rest[b] - rest[a]).length() > eps {
                    incoming = Some(rest[b] - rest[a]);
                    break;
                }
                q = bvh.joints[a].parent;
            }
            let line = incoming.map_or(Vec3::ZERO, Vec3::normalize);
            let e = kids
                .chain(sites)
                .filter(|v| v.length() > 0.02 * leg_units)
                .max_by(|a, c| a.normalize().dot(line).total_cmp(&c.normalize().dot(line)))
                .filter(|v| incoming.is_none() || v.normalize().dot(line) > 0.866);
            along = e.map(|e| (reference.joints[k] - reference.joints[s], e));
        }
        // A bone drawn within the threshold of SMPL's own direction is in SMPL's rest: it keeps
        // SMPL's direction even where its parent was corrected (a rig's straight-up spine
        // over a pelvis turned to the file's), else it goes the file's way.
        if let Some((u, e)) = along {
            let to = if degrees(swing(u, e)) < same_rest_deg(s) { u } else { e };
            correction[s] = (swing(correction[p] * u, to) * correction[p]).normalize();
        }
        // The bone as the file draws it at rest, in SMPL's frame: what each frame swings.
        if let Some((k, e)) = chain[s] {
            chain[s] = Some((k, correction[s].inverse() * e));
        }
    }
    for s in 0..JOINT_COUNT {
        let own = match PARENTS[s] {
            Some(p) => correction[p].inverse() * correction[s],
            None => correction[s],
        };
        if bvh_of[s].is_some() && degrees(own) >= same_rest_deg(s) {
            corrected.push((s, degrees(own)));
        }
    }
    if !corrected.is_empty() {
        corrected.sort_by(|a, b| b.1.total_cmp(&a.1));
        let list: Vec<String> =
            corrected.iter().take(4).map(|(s, a)| format!("{} {a:.0}°", JOINT_NAMES[*s])).collect();
        notes.push(format!(
            "the rest pose is not SMPL's T-pose at {} joints ({}{}): retargeted",
            corrected.len(),
            list.join(", "),
            if corrected.len() > 4 { ", …" } else { "" }
        ));
    }

    // The file's skeleton stood in SMPL's rest (each mapped bone turned back by its
    // correction): how high its pelvis and feet stand there.
    let mut smpl_joint = vec![None; bvh.joints.len()];
    for (i, j) in bvh.joints.iter().enumerate() {
        smpl_joint[i] = smpl_of[i].or_else(|| j.parent.and_then(|p| smpl_joint[p]));
    }
    let turn = |i: usize| smpl_joint[i].map_or(Quat::IDENTITY, |s: usize| correction[s].inverse());
    let mut standing = vec![Vec3::ZERO; bvh.joints.len()];
    for (i, j) in bvh.joints.iter().enumerate() {
        standing[i] = match j.parent {
            None => rest[i],
            Some(p) => standing[p] + turn(p) * (to_y * j.offset),
        };
    }
    let mut lowest = standing.iter().map(|p| p.y).fold(f32::MAX, f32::min);
    for (parent, off) in &bvh.ends {
        lowest = lowest.min(standing[*parent].y + (turn(*parent) * (to_y * *off)).y);
    }
    let pelvis_height = (standing[pelvis].y - lowest) * unit;
    if !(0.2..3.0).contains(&pelvis_height) {
        return Err(FormatError::new(
            file,
            "HIERARCHY",
            format!(
                "the pelvis stands {pelvis_height:.2} m above the lowest point at rest; expected a human skeleton (set 'scale' in a joint map)"
            ),
        ));
    }

    let n = bvh.frame_count();
    let mut rotations = Vec::with_capacity(n);
    let mut trans = Vec::with_capacity(n);
    // Each foot joint's height above the floor when standing.
    let feet: Vec<(usize, f32)> =
        [joint::LEFT_FOOT, joint::RIGHT_FOOT, joint::LEFT_ANKLE, joint::RIGHT_ANKLE]
            .into_iter()
            .filter_map(|s| bvh_of[s])
            .map(|b| (b, (standing[b].y - lowest) * unit))
            .collect();
    let mut floor = f32::INFINITY;
    let from_y = to_y.inverse();
    for f in 0..n {
        let (world, pos) = bvh.world(f);
        let mut g = [Quat::IDENTITY; JOINT_COUNT];
        for s in 0..JOINT_COUNT {
            g[s] = match (bvh_of[s], PARENTS[s]) {
                (Some(b), _) => {
                    let g = (to_y * world[b] * from_y * correction[s]).normalize();
                    match chain[s] {
                        Some((k, u)) => {
                            let to = to_y * (pos[k] - pos[b]);
                            if to.length() > eps { (swing(g * u, to) * g).normalize() } else { g }
                        }
                        None => g,
                    }
                }
                // SMPL joints the file lacks turn with their parent.
                (None, Some(p)) => g[p],
                (None, None) => Quat::IDENTITY,
            };
        }
        let mut r = [Quat::IDENTITY; JOINT_COUNT];
        for s in 0..JOINT_COUNT {
            r[s] = match PARENTS[s] {
                None => g[s],
                Some(p) => (g[p].inverse() * g[s]).normalize(),
            };
        }
        rotations.push(r);
        for (b, h) in &feet {
            floor = floor.min((to_y * pos[*b]).y * unit - h);
        }
        // The floor is y = 0; trans is the pelvis displacement from its rest placement.
        let p = to_y * pos[pelvis] * unit;
        if p.length().partial_cmp(&1e4) != Some(std::cmp::Ordering::Less) {
            return Err(FormatError::new(
                file,
                format!("frame {}", f + 1),
                format!("the pelvis is {:.3e} m from the origin: not a capture", p.length()),
            ));
        }
        trans.push(Vec3::new(p.x, p.y - pelvis_height, p.z));
    }
    // A file whose floor is not at height 0 (a root at the origin, a stage's level): the floor
    // goes where the feet are lowest.
    let mut lift = 0.0;
    if floor.is_finite() && floor.abs() > 0.1 {
        lift = -floor;
        for t in &mut trans {
            t.y += lift;
        }
        notes.push(format!(
            "the file's floor is not at height 0: set where the feet are lowest ({floor:+.2} m)"
        ));
    }
    Ok(Retargeted { rotations, trans, pelvis_height, notes, placement: Placement { unit, to_y, lift } })
}
