//! Forward kinematics in tensors, so a loss can see the body and not only its parameters:
//! ACTOR's feature rows to world joint positions, differentiably (6D to matrices by
//! Gram-Schmidt, then the SMPL tree parent by parent).

use burn::prelude::*;

use super::model::FEATURES;
use crate::motion::kinematics::RestSkeleton;
use crate::motion::skeleton::{JOINT_COUNT, PARENTS};

/// Unit vectors along the last axis. The epsilon inside the root keeps the gradient finite for
/// zero vectors (padded frames are all zeros).
fn normalize(v: Tensor<4>) -> Tensor<4> {
    let n = v.clone().powi_scalar(2).sum_dim(3).add_scalar(1e-8).sqrt();
    v / n
}

fn dot(a: Tensor<4>, b: Tensor<4>) -> Tensor<4> {
    (a * b).sum_dim(3)
}

fn cross(a: Tensor<4>, b: Tensor<4>) -> Tensor<4> {
    let c = |t: &Tensor<4>, i: usize| t.clone().slice(s![.., .., .., i..i + 1]);
    Tensor::cat(
        vec![
            c(&a, 1) * c(&b, 2) - c(&a, 2) * c(&b, 1),
            c(&a, 2) * c(&b, 0) - c(&a, 0) * c(&b, 2),
            c(&a, 0) * c(&b, 1) - c(&a, 1) * c(&b, 0),
        ],
        3,
    )
}

/// Feature rows [B, T, 150] to world joint positions [B, T, 24, 3] on `rest`.
pub fn joint_positions(frames: Tensor<3>, rest: &RestSkeleton) -> Tensor<4> {
    Tensor::stack(Chain::of(frames).positions(rest), 2)
}

/// Feature rows [B, T, 150] to local rotation matrices [B, T, 24, 3, 3] (rows b1, b2, b3).
pub fn local_rotations(frames: Tensor<3>) -> Tensor<5> {
    let [b, t, f] = frames.dims();
    assert_eq!(f, FEATURES);
    let six = frames.reshape([b, t, JOINT_COUNT + 1, 6]).slice(s![.., .., 0..JOINT_COUNT, ..]);
    let a1 = six.clone().slice(s![.., .., .., 0..3]);
    let a2 = six.slice(s![.., .., .., 3..6]);
    let b1 = normalize(a1);
    let b2 = normalize(a2.clone() - b1.clone() * dot(b1.clone(), a2));
    let b3 = cross(b1.clone(), b2.clone());
    // The 6D holds the first two rows: R = [b1; b2; b3], so R v = (b1.v, b2.v, b3.v).
    Tensor::stack::<5>(vec![b1, b2, b3], 3)
}

/// How far each frame's joints go past their human range (`skeleton::within_limits`), as a
/// smooth penalty [B, T]: the squared excess of each rotation's angle over its limit, and of
/// the knees' and elbows' axis-angle components past the hinge's bounds. The axis-angle is
/// taken whole (angle times axis, from the matrix's skew part and trace), not as sin(angle) * axis:
/// at a knee bent 1.9 rad the sine halves a sideways component, and a model trained with that
/// penalty bent its knees sideways where the penalty could not see. Zero within the range, so
/// a loss on it leaves the data (which is within it) alone.
/// `local` is [`local_rotations`]' (or a [`Chain`]'s, which holds them).
pub fn limit_excess(local: &Tensor<5>) -> Tensor<2> {
    use crate::motion::skeleton::{HINGE_SLACK, JOINT_LIMIT, joint};
    let [b, t, j, _, _] = local.dims();
    let device = local.device();
    let at = |r: usize, c: usize| local.clone().slice(s![.., .., .., r..r + 1, c..c + 1]).reshape([b, t, j]);
    let cos = (at(0, 0) + at(1, 1) + at(2, 2)).sub_scalar(1.0).mul_scalar(0.5);
    // sin(angle) * axis = (R21 - R12, R02 - R20, R10 - R01) / 2.
    let v = [(2, 1, 1, 2), (0, 2, 2, 0), (1, 0, 0, 1)].map(|(r, c, r2, c2)| (at(r, c) - at(r2, c2)).mul_scalar(0.5));
    let sin = (v[0].clone().powi_scalar(2) + v[1].clone().powi_scalar(2) + v[2].clone().powi_scalar(2))
        .add_scalar(1e-12)
        .sqrt();
    let angle = sin.clone().atan2(cos);
    // angle / sin(angle), which tends to 1 as angle does to 0.
    let scale = angle.clone() / sin.clamp_min(1e-6);
    let limit: Vec<f32> = JOINT_LIMIT.to_vec();
    let limit = Tensor::<1>::from_floats(limit.as_slice(), &device).reshape([1, 1, j]);
    let over_angle = (angle - limit).clamp_min(0.0).powi_scalar(2).sum_dim(2).reshape([b, t]);
    let aa = |i: usize, k: usize| -> Tensor<2> {
        (v[i].clone() * scale.clone()).slice(s![.., .., k..k + 1]).reshape([b, t])
    };
    let over = |x: Tensor<2>, by: f32| x.sub_scalar(by).clamp_min(0.0).powi_scalar(2);
    let mut hinge =
        over(aa(1, joint::LEFT_ELBOW), HINGE_SLACK) + over(aa(1, joint::RIGHT_ELBOW).neg(), HINGE_SLACK);
    for knee in [joint::LEFT_KNEE, joint::RIGHT_KNEE] {
        hinge = hinge
            + over(aa(0, knee).neg(), HINGE_SLACK)
            + over(aa(1, knee).abs(), 0.5)
            + over(aa(2, knee).abs(), 0.5);
    }
    over_angle + hinge
}

/// The rotation half of forward kinematics, which does not depend on the skeleton's bone
/// lengths: world rotations ([B, T, 3, 3] a joint) and the root translation [B, T, 3]. Losses
/// that look at joints on one skeleton and skin on another share it.
#[derive(Clone)]
pub struct Chain {
    /// Local rotation matrices [B, T, 24, 3, 3] ([`local_rotations`]).
    pub local: Tensor<5>,
    world: Vec<Tensor<4>>,
    trans: Tensor<3>,
    /// Its little products (and its positions' and skin's) by broadcast and sum ([`Chain::with`]).
    broadcast: bool,
}

/// `a b` for R x 3 rows a frame ([B, T, R, 3]; R = 3 for a whole rotation) by 3 x 3 matrices
/// a frame, as a broadcast product and a sum over k of `a[i, k] b[k, j]`: Burn's batched
/// `matmul` calls gemm once a frame, forward and twice backward, which for 3 x 3 matrices is
/// mostly the call (docs/train-profile.md).
fn mat3_mul(a: Tensor<4>, b: Tensor<4>) -> Tensor<4> {
    let [bb, t, r, _] = a.dims();
    (a.unsqueeze_dim::<5>(4) * b.unsqueeze_dim::<5>(2)).sum_dim(3).reshape([bb, t, r, 3])
}

/// `a v` for R x 3 rows a frame ([B, T, R, 3]) and one vector: [B, T, R].
fn mat3_vec(a: Tensor<4>, v: glam::Vec3) -> Tensor<3> {
    let [bb, t, r, _] = a.dims();
    let v = Tensor::<1>::from_floats([v.x, v.y, v.z], &a.device()).reshape([1, 1, 1, 3]);
    (a * v).sum_dim(3).reshape([bb, t, r])
}

impl Chain {
    /// The chain through Burn's batched `matmul`, as every config before
    /// `broadcast_kinematics` trained with.
    pub fn of(frames: Tensor<3>) -> Chain {
        Chain::with(frames, false)
    }

    /// The chain, its products by broadcast and sum where `broadcast` (the same numbers to
    /// 1e-6, not to the bit: `TrainSettings::broadcast_kinematics`), else through `matmul`.
    pub fn with(frames: Tensor<3>, broadcast: bool) -> Chain {
        let [b, t, f] = frames.dims();
        assert_eq!(f, FEATURES);
        let trans = frames
            .clone()
            .reshape([b, t, JOINT_COUNT + 1, 6])
            .slice(s![.., .., JOINT_COUNT..JOINT_COUNT + 1, 0..3])
            .reshape([b, t, 3]);
        let local = local_rotations(frames);
        let mut world: Vec<Tensor<4>> = Vec::with_capacity(JOINT_COUNT);
        for j in 0..JOINT_COUNT {
            let r = local.clone().slice(s![.., .., j..j + 1, .., ..]).reshape([b, t, 3, 3]);
            let w = match PARENTS[j] {
                None => r,
                Some(p) if broadcast => mat3_mul(world[p].clone(), r),
                Some(p) => world[p].clone().matmul(r),
            };
            world.push(w);
        }
        Chain { local, world, trans, broadcast }
    }

    /// World joint positions ([B, T, 3] a joint) on `rest`.
    pub fn positions(&self, rest: &RestSkeleton) -> Vec<Tensor<3>> {
        let [b, t, _] = self.trans.dims();
        let device = self.trans.device();
        let mut pos: Vec<Tensor<3>> = Vec::with_capacity(JOINT_COUNT);
        for j in 0..JOINT_COUNT {
            match PARENTS[j] {
                None => {
                    let r0 = rest.joints[0];
                    let base = Tensor::<1>::from_floats([r0.x, r0.y, r0.z], &device).reshape([1, 1, 3]);
                    pos.push(self.trans.clone() + base);
                }
                Some(p) if self.broadcast => {
                    pos.push(pos[p].clone() + mat3_vec(self.world[p].clone(), rest.offset(j)));
                }
                Some(p) => {
                    let off = rest.offset(j);
                    let off = Tensor::<1>::from_floats([off.x, off.y, off.z], &device)
                        .reshape([1, 1, 3, 1])
                        .expand([b, t, 3, 1]);
                    pos.push(pos[p].clone() + self.world[p].clone().matmul(off).reshape([b, t, 3]));
                }
            }
        }
        pos
    }
}

/// A few of a body's vertices, for a loss on the skin: rest positions and skinning weights, as
/// tensors.
pub struct SkinSample {
    /// Rest positions, homogeneous, [V, 4].
    rest_positions: Tensor<2>,
    /// Skinning weights [V, 24].
    weights: Tensor<2>,
    /// `w[v, j] x[v, c]` [24 x 4, V], joint-major: a vertex's place is its joints' transforms (their rows
    /// [24, 4]) against this, one matrix product over all frames and rows.
    blend: Tensor<2>,
    rest: RestSkeleton,
    pub vertices: usize,
}

impl SkinSample {
    /// The skeleton of the body the sample is of.
    pub fn rest(&self) -> &RestSkeleton {
        &self.rest
    }

    /// Every `stride`-th vertex of `body`.
    pub fn new(body: &crate::motion::body::Body, stride: usize, device: &Device) -> SkinSample {
        let picks: Vec<usize> = (0..body.positions.len()).step_by(stride.max(1)).collect();
        let v = picks.len();
        let rest_positions: Vec<f32> = picks
            .iter()
            .flat_map(|&p| {
                let x = body.positions[p];
                [x.x, x.y, x.z, 1.0]
            })
            .collect();
        let mut w = vec![0.0f32; v * JOINT_COUNT];
        for (i, &p) in picks.iter().enumerate() {
            for k in 0..4 {
                w[i * JOINT_COUNT + body.joints[p][k] as usize] += body.weights[p][k];
            }
        }
        let rest_positions = Tensor::<2>::from_data(TensorData::new(rest_positions, [v, 4]), device);
        let weights = Tensor::<2>::from_data(TensorData::new(w, [v, JOINT_COUNT]), device);
        let blend = (weights.clone().reshape([v, JOINT_COUNT, 1]) * rest_positions.clone().reshape([v, 1, 4]))
            .reshape([v, JOINT_COUNT * 4])
            .transpose();
        SkinSample { rest_positions, weights, blend, rest: body.rest.clone(), vertices: v }
    }

    /// Each frame's lowest sampled vertex [B, T] (metres above the floor) for feature rows
    /// [B, T, 150]: the same linear blend skinning as [`SkinSample::skin_chain`], with only
    /// the heights carried. A height needs only the second row of each world rotation, so the
    /// chain carries that row ([B, T, 1, 3] a joint, by broadcast products where the whole
    /// chain makes a 3 x 3 matrix product per frame), and the blend of the 24 joints' rows
    /// over the vertices is one matrix product over all frames. The prior's floor term reads
    /// this: on every phase through the whole chain and skin, it took the page's run past its
    /// hour (session 38).
    pub fn lowest(&self, frames: Tensor<3>) -> Tensor<2> {
        let [b, t, f] = frames.dims();
        assert_eq!(f, FEATURES);
        let root_y = frames
            .clone()
            .reshape([b, t, JOINT_COUNT + 1, 6])
            .slice(s![.., .., JOINT_COUNT..JOINT_COUNT + 1, 1..2])
            .reshape([b, t]);
        let local = local_rotations(frames);
        let dot = |u: &Tensor<4>, x: glam::Vec3| mat3_vec(u.clone(), x).reshape([b, t]);
        // Per joint: the second row of its world rotation and its height.
        let mut up: Vec<Tensor<4>> = Vec::with_capacity(JOINT_COUNT);
        let mut height: Vec<Tensor<2>> = Vec::with_capacity(JOINT_COUNT);
        let mut rows: Vec<Tensor<3>> = Vec::with_capacity(JOINT_COUNT);
        for j in 0..JOINT_COUNT {
            let r = local.clone().slice(s![.., .., j..j + 1, .., ..]).reshape([b, t, 3, 3]);
            let (u, y) = match PARENTS[j] {
                None => (r.slice(s![.., .., 1..2, ..]), root_y.clone().add_scalar(self.rest.joints[0].y)),
                Some(p) => (
                    mat3_mul(up[p].clone(), r),
                    height[p].clone() + dot(&up[p], self.rest.offset(j)),
                ),
            };
            // The second row of A_j = [G_j | p_j - G_j J_j].
            let shift = (y.clone() - dot(&u, self.rest.joints[j])).reshape([b, t, 1]);
            rows.push(Tensor::cat(vec![u.clone().reshape([b, t, 3]), shift], 2));
            up.push(u);
            height.push(y);
        }
        // Vertex v's height is the sum over joint j and column c of w[v, j] x[v, c] a[j, c].
        let a = Tensor::stack::<4>(rows, 2).reshape([b * t, JOINT_COUNT * 4]);
        a.matmul(self.blend.clone()).min_dim(1).reshape([b, t])
    }

    /// Skinned positions [B, T, V, 3] of the sampled vertices (linear blend skinning). The
    /// joints' 3x4 transforms are blended per vertex in one matrix product, then applied:
    /// a handful of large operations instead of a few per joint.
    pub fn skin(&self, frames: Tensor<3>) -> Tensor<4> {
        self.skin_chain(&Chain::of(frames))
    }

    /// The same from a chain already computed.
    pub fn skin_chain(&self, chain: &Chain) -> Tensor<4> {
        self.skin_posed(chain, &chain.positions(&self.rest))
    }

    /// The same with the joints' positions on this body (`chain.positions(self.rest())`)
    /// already computed, for a loss that also reads them.
    pub fn skin_posed(&self, chain: &Chain, pos: &[Tensor<3>]) -> Tensor<4> {
        let [b, t, _] = chain.trans.dims();
        let device = chain.trans.device();
        let rot = &chain.world;
        let v = self.vertices;
        if chain.broadcast {
            // Each joint's A_j rows [B, T, 3, 4], stacked to [B, T, 3, 24, 4]: coordinate c
            // of vertex v is the sum over j and k of A_j[c, k] w[v, j] x[v, k], one product.
            let transforms: Vec<Tensor<4>> = (0..JOINT_COUNT)
                .map(|j| {
                    let offset = pos[j].clone() - mat3_vec(rot[j].clone(), self.rest.joints[j]);
                    Tensor::cat(vec![rot[j].clone(), offset.unsqueeze_dim::<4>(3)], 3)
                })
                .collect();
            let a = Tensor::stack::<5>(transforms, 3).reshape([b * t * 3, JOINT_COUNT * 4]);
            return a.matmul(self.blend.clone()).reshape([b, t, 3, v]).swap_dims(2, 3);
        }
        // A_j = [G_j | p_j - G_j J_j]: carries a rest vertex to its place as joint j moves.
        let transforms: Vec<Tensor<4>> = (0..JOINT_COUNT)
            .map(|j| {
                let r = self.rest.joints[j];
                let rest_joint = Tensor::<1>::from_floats([r.x, r.y, r.z], &device).reshape([1, 1, 3, 1]);
                let moved = rot[j].clone().matmul(rest_joint.expand([b, t, 3, 1]));
                let offset = pos[j].clone().unsqueeze_dim::<4>(3) - moved;
                Tensor::cat(vec![rot[j].clone(), offset], 3).reshape([b, t, 1, 12])
            })
            .collect();
        let a = Tensor::cat(transforms, 2); // [B, T, 24, 12]
        let w = self.weights.clone().reshape([1, 1, v, JOINT_COUNT]).expand([b, t, v, JOINT_COUNT]);
        let blended = w.matmul(a).reshape([b, t, v, 3, 4]);
        let x = self.rest_positions.clone().reshape([1, 1, v, 1, 4]);
        (blended * x).sum_dim(4).reshape([b, t, v, 3])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::kinematics::forward;

    #[test]
    fn tensor_skinning_matches_the_cpu_skin() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/data/bodies/female.glb");
        let body = crate::motion::body::Body::from_glb(path, &std::fs::read(path).unwrap()).unwrap();
        let mut clip = crate::motion::demo::demo_clip();
        for t in &mut clip.trans {
            *t *= body.rest.pelvis_height() / clip.pelvis_height;
        }
        clip.pelvis_height = body.rest.pelvis_height();
        // Features carry reference-scale translations; this body's skin wants its own scale.
        let mut frames = crate::vae::data::encode(&clip);
        let k = body.rest.pelvis_height() / crate::vae::data::reference_pelvis_height();
        for f in &mut frames {
            for c in 0..3 {
                f[JOINT_COUNT][c] *= k;
            }
        }
        let device = Device::flex();
        let flat: Vec<f32> = frames.iter().flat_map(|f| f.iter().flat_map(|r| r.iter().copied())).collect();
        let x = Tensor::<3>::from_data(TensorData::new(flat, [1, frames.len(), FEATURES]), &device);
        let sample = SkinSample::new(&body, 97, &device);
        // Through `matmul` and by broadcast (`broadcast_kinematics`).
        for broadcast in [false, true] {
            let chain = Chain::with(x.clone(), broadcast);
            let got: Vec<f32> = sample.skin_chain(&chain).into_data().try_to_vec::<f32>().unwrap();
            let v = sample.vertices;
            for f in [0, 60, frames.len() - 1] {
                let (cpu, _) = body.skin(&forward(&body.rest, &clip.frame(f)));
                for (i, p) in (0..body.positions.len()).step_by(97).enumerate() {
                    let g = &got[(f * v + i) * 3..(f * v + i) * 3 + 3];
                    let off = (glam::Vec3::new(g[0], g[1], g[2]) - cpu[p]).length();
                    assert!(off < 1e-4, "broadcast {broadcast}: frame {f} vertex {p} {off} m off");
                }
            }
        }
    }

    #[test]
    fn tensor_kinematics_match_the_toolkit() {
        let clip = crate::motion::demo::demo_clip();
        let rest = RestSkeleton::reference();
        let frames = crate::vae::data::encode(&clip);
        let device = Device::flex();
        let flat: Vec<f32> = frames.iter().flat_map(|f| f.iter().flat_map(|r| r.iter().copied())).collect();
        let x = Tensor::<3>::from_data(TensorData::new(flat, [1, frames.len(), FEATURES]), &device);
        let origin = glam::Vec3::new(clip.trans[0].x, 0.0, clip.trans[0].z);
        for broadcast in [false, true] {
            let chain = Chain::with(x.clone(), broadcast);
            let got: Vec<f32> = Tensor::stack::<4>(chain.positions(&rest), 2).into_data().try_to_vec::<f32>().unwrap();
            for f in [0, 40, 100, frames.len() - 1] {
                let mut pose = clip.frame(f);
                pose.trans -= origin;
                let want = forward(&rest, &pose).positions;
                for j in 0..JOINT_COUNT {
                    let g = &got[(f * JOINT_COUNT + j) * 3..(f * JOINT_COUNT + j) * 3 + 3];
                    let off = (glam::Vec3::new(g[0], g[1], g[2]) - want[j]).length();
                    assert!(off < 1e-4, "broadcast {broadcast}: frame {f} joint {j} {off} m off");
                }
            }
        }
    }

    /// The heights-only skin (what the prior's floor term reads) finds each frame's lowest
    /// vertex where the whole skin does.
    #[test]
    fn the_lowest_vertex_is_the_whole_skins_lowest() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/data/bodies/female.glb");
        let body = crate::motion::body::Body::from_glb(path, &std::fs::read(path).unwrap()).unwrap();
        let clip = crate::motion::demo::demo_clip();
        let frames = crate::vae::data::encode(&clip);
        let device = Device::flex();
        let flat: Vec<f32> = frames.iter().flat_map(|f| f.iter().flat_map(|r| r.iter().copied())).collect();
        let x = Tensor::<3>::from_data(TensorData::new(flat, [1, frames.len(), FEATURES]), &device);
        let sample = SkinSample::new(&body, 50, &device);
        let [b, t] = [1, frames.len()];
        let whole = sample.skin(x.clone()).slice(s![.., .., .., 1..2]).min_dim(2).reshape([b, t]);
        let whole: Vec<f32> = whole.into_data().try_to_vec::<f32>().unwrap();
        let got: Vec<f32> = sample.lowest(x).into_data().try_to_vec::<f32>().unwrap();
        assert_eq!(got.len(), whole.len());
        for (f, (g, w)) in got.iter().zip(&whole).enumerate() {
            assert!((g - w).abs() < 1e-5, "frame {f}: {g} against the whole skin's {w}");
        }
        let (low, high) = whole.iter().fold((f32::MAX, f32::MIN), |(l, h), &y| (l.min(y), h.max(y)));
        assert!(high - low > 0.05, "the clip's lowest point moves ({low} to {high})");
    }

    /// The smooth limit penalty agrees with the measure it stands for: zero for joints
    /// within `within_limits`, above zero for each way past it.
    #[test]
    fn the_limit_penalty_is_zero_within_range_and_not_past_it() {
        use crate::motion::skeleton::{joint, within_limits};
        use glam::{Quat, Vec3};
        let device = Device::flex();
        let penalty = |j: usize, q: Quat| -> f32 {
            let mut flat: Vec<f32> = (0..FEATURES / 6)
                .flat_map(|_| crate::motion::rotation::quat_to_6d(Quat::IDENTITY))
                .collect();
            flat[j * 6..j * 6 + 6].copy_from_slice(&crate::motion::rotation::quat_to_6d(q));
            let x = Tensor::<3>::from_data(TensorData::new(flat, [1, 1, FEATURES]), &device);
            limit_excess(&local_rotations(x)).into_scalar()
        };
        let within = [
            (joint::LEFT_KNEE, Quat::from_rotation_x(1.8)),
            (joint::LEFT_ELBOW, Quat::from_rotation_y(-1.5)),
            (joint::RIGHT_ELBOW, Quat::from_rotation_y(1.5)),
            (joint::LEFT_HIP, Quat::from_axis_angle(Vec3::new(1.0, 0.3, 0.2).normalize(), 1.5)),
            (joint::PELVIS, Quat::from_rotation_z(3.0)),
        ];
        for (j, q) in within {
            assert!(within_limits(j, q), "joint {j}: the case should be within range");
            assert!(penalty(j, q) < 1e-6, "joint {j}: {} within range", penalty(j, q));
        }
        let past = [
            (joint::LEFT_KNEE, Quat::from_rotation_x(-0.6)),
            (joint::RIGHT_KNEE, Quat::from_rotation_z(1.0)),
            (joint::LEFT_ELBOW, Quat::from_rotation_y(0.8)),
            (joint::RIGHT_ELBOW, Quat::from_rotation_y(-0.8)),
            (joint::LEFT_HIP, Quat::from_rotation_x(2.8)),
            // A knee bent far with a sideways part: what a model trained with a sine-scaled
            // penalty did.
            (joint::LEFT_KNEE, crate::motion::rotation::quat_from_axis_angle(Vec3::new(1.81, -0.52, 0.23))),
        ];
        for (j, q) in past {
            assert!(!within_limits(j, q), "joint {j}: the case should be past range");
            assert!(penalty(j, q) > 1e-4, "joint {j}: {} past range", penalty(j, q));
        }
        // And over many rotations of the hinged joints: zero exactly where the measure passes.
        let mut rng = crate::rng::Rng::new(11);
        for j in [joint::LEFT_KNEE, joint::RIGHT_KNEE, joint::LEFT_ELBOW, joint::RIGHT_ELBOW, joint::NECK] {
            for _ in 0..300 {
                let v = Vec3::new(rng.gauss(), rng.gauss(), rng.gauss()) * 1.2;
                let q = crate::motion::rotation::quat_from_axis_angle(v);
                let p = penalty(j, q);
                if within_limits(j, q) {
                    assert!(p < 1e-6, "joint {j} at {v:?}: {p} within range");
                } else {
                    assert!(p > 0.0, "joint {j} at {v:?}: no penalty past range");
                }
            }
        }
    }
}
