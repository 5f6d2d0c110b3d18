//! Forward kinematics in tensors, so a loss can see the body and not only its parameters:
//! ACTOR's feature rows to world joint positions, differentiably (6D to matrices by
//! Gram-Schmidt, then the SMPL tree parent by parent).

use burn::prelude::*;

use super::model::FEATURES;
use crate::kinematics::RestSkeleton;
use crate::skeleton::{JOINT_COUNT, PARENTS};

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
    let [b, t, f] = frames.dims();
    assert_eq!(f, FEATURES);
    let device = frames.device();
    let rows = frames.reshape([b, t, JOINT_COUNT + 1, 6]);
    let six = rows.clone().slice(s![.., .., 0..JOINT_COUNT, ..]);
    let a1 = six.clone().slice(s![.., .., .., 0..3]);
    let a2 = six.slice(s![.., .., .., 3..6]);
    let b1 = normalize(a1);
    let b2 = normalize(a2.clone() - b1.clone() * dot(b1.clone(), a2));
    let b3 = cross(b1.clone(), b2.clone());
    // The 6D holds the first two rows: R = [b1; b2; b3], so R v = (b1.v, b2.v, b3.v).
    let trans = rows.slice(s![.., .., JOINT_COUNT..JOINT_COUNT + 1, 0..3]).reshape([b, t, 3]);
    let row = |m: &Tensor<4>, j: usize| m.clone().slice(s![.., .., j..j + 1, ..]).reshape([b, t, 3]);
    // World rotation of each joint as three rows [B, T, 3] each.
    let mut world: Vec<[Tensor<3>; 3]> = Vec::with_capacity(JOINT_COUNT);
    let mut pos: Vec<Tensor<3>> = Vec::with_capacity(JOINT_COUNT);
    let apply = |r: &[Tensor<3>; 3], v: Tensor<3>| -> Tensor<3> {
        Tensor::cat(r.iter().map(|ri| (ri.clone() * v.clone()).sum_dim(2)).collect(), 2)
    };
    for j in 0..JOINT_COUNT {
        let local = [row(&b1, j), row(&b2, j), row(&b3, j)];
        match PARENTS[j] {
            None => {
                let r0 = rest.joints[0];
                let base = Tensor::<1>::from_floats([r0.x, r0.y, r0.z], &device).reshape([1, 1, 3]);
                pos.push(trans.clone() + base);
                world.push(local);
            }
            Some(p) => {
                let off = rest.offset(j);
                let off = Tensor::<1>::from_floats([off.x, off.y, off.z], &device)
                    .reshape([1, 1, 3])
                    .expand([b, t, 3]);
                pos.push(pos[p].clone() + apply(&world[p], off));
                // Rows of G_p R_j: row i = sum_k G_p[i][k] * R_j[k].
                let g = &world[p];
                let rows: [Tensor<3>; 3] = std::array::from_fn(|i| {
                    let gi = &g[i];
                    let c = |k: usize| gi.clone().slice(s![.., .., k..k + 1]);
                    c(0) * local[0].clone() + c(1) * local[1].clone() + c(2) * local[2].clone()
                });
                world.push(rows);
            }
        }
    }
    Tensor::stack(pos, 2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::forward;

    #[test]
    fn tensor_kinematics_match_the_toolkit() {
        let clip = crate::demo::demo_clip();
        let rest = RestSkeleton::reference();
        let frames = crate::vae::data::encode(&clip);
        let device = Device::flex();
        let flat: Vec<f32> = frames.iter().flat_map(|f| f.iter().flat_map(|r| r.iter().copied())).collect();
        let x = Tensor::<3>::from_data(TensorData::new(flat, [1, frames.len(), FEATURES]), &device);
        let got: Vec<f32> = joint_positions(x, &rest).into_data().try_to_vec::<f32>().unwrap();
        let origin = glam::Vec3::new(clip.trans[0].x, 0.0, clip.trans[0].z);
        for f in [0, 40, 100, frames.len() - 1] {
            let mut pose = clip.frame(f);
            pose.trans -= origin;
            let want = forward(&rest, &pose).positions;
            for j in 0..JOINT_COUNT {
                let g = &got[(f * JOINT_COUNT + j) * 3..(f * JOINT_COUNT + j) * 3 + 3];
                assert!((glam::Vec3::new(g[0], g[1], g[2]) - want[j]).length() < 1e-4, "frame {f} joint {j}");
            }
        }
    }
}
