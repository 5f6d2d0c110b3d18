//! The recognizer the evaluation measures with: a spatial-temporal graph convolution network
//! (ST-GCN, as in ACTOR's evaluation) over SMPL's 24-joint tree, with the spatial partition
//! (the joint itself, its parent, its children), temporal convolutions, and multiple branches
//! as in the paper: the features are pooled over each phase of the fall separately, and each
//! attribute group's head reads its own phase's branch. The feature vector (for FID and
//! diversity) is the phases' pooled features side by side.

use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, Linear, LinearConfig, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::activation::relu;

use crate::motion::skeleton::{JOINT_COUNT, PARENTS};
use crate::vae::data::Frame;

/// Frames a fall is padded (by holding its last pose) or cut to: longer than any fall in the
/// data at the model's 15 fps, and divisible by the temporal strides.
pub const FRAMES: usize = 144;
const PARTITIONS: usize = 3;
/// Input channels a joint a frame: position (x, y, z) and velocity (x, y, z).
pub const CHANNELS: usize = 6;

#[derive(Config, Debug)]
pub struct RecognizerConfig {
    /// Value counts of each attribute group (all phases' groups in order).
    pub heads: Vec<usize>,
    /// The phase each head belongs to.
    pub head_phases: Vec<usize>,
    pub phases: usize,
    /// Channels of each block; a block that changes width also halves the time axis.
    #[config(default = "vec![16, 32, 32, 64, 64]")]
    pub channels: Vec<usize>,
    #[config(default = 9)]
    pub temporal_kernel: usize,
    #[config(default = 0.3)]
    pub dropout: f64,
}

/// One ST-GCN block: graph convolution, batch norm, temporal convolution, batch norm, residual.
#[derive(Module, Debug)]
pub struct Block {
    gcn: Conv2d,
    bn1: BatchNorm,
    tcn: Conv2d,
    bn2: BatchNorm,
    residual: Option<Conv2d>,
    identity: bool,
    out: usize,
}

#[derive(Module, Debug)]
pub struct Recognizer {
    input_norm: BatchNorm,
    blocks: Vec<Block>,
    heads: Vec<Linear>,
    head_phases: Vec<usize>,
    phases: usize,
    width: usize,
    dropout: nn::Dropout,
}

/// One fall as the recognizer reads it: its feature rows and its phases' frame spans.
#[derive(Clone, Copy, Debug)]
pub struct Fall<'a> {
    pub frames: &'a [Frame],
    pub phases: &'a [(usize, usize)],
}

/// The spatial partition of SMPL's tree, normalised by the receiving joint's degree:
/// [3, 24, 24] as (self, from the parent, from the children); `A[k][j][i]` carries joint j's
/// features to joint i.
pub fn partitions() -> Vec<f32> {
    let v = JOINT_COUNT;
    let mut a = vec![0.0f32; PARTITIONS * v * v];
    let mut degree = [1.0f32; JOINT_COUNT];
    for j in 0..v {
        if let Some(p) = PARENTS[j] {
            degree[j] += 1.0;
            degree[p] += 1.0;
        }
    }
    for i in 0..v {
        a[i * v + i] = 1.0 / degree[i];
        if let Some(p) = PARENTS[i] {
            // The parent is nearer the root: centripetal for i; i is centrifugal for the parent.
            a[v * v + p * v + i] = 1.0 / degree[i];
            a[2 * v * v + i * v + p] = 1.0 / degree[p];
        }
    }
    a
}

impl RecognizerConfig {
    pub fn init(&self, device: &Device) -> Recognizer {
        let mut blocks = Vec::new();
        let mut cin = CHANNELS;
        for (i, &cout) in self.channels.iter().enumerate() {
            let stride = if i > 0 && cout != cin { 2 } else { 1 };
            let pad = self.temporal_kernel / 2;
            blocks.push(Block {
                gcn: Conv2dConfig::new([cin, cout * PARTITIONS], [1, 1]).init(device),
                bn1: BatchNormConfig::new(cout).init(device),
                tcn: Conv2dConfig::new([cout, cout], [self.temporal_kernel, 1])
                    .with_stride([stride, 1])
                    .with_padding(PaddingConfig2d::Explicit(pad, 0, pad, 0))
                    .init(device),
                bn2: BatchNormConfig::new(cout).init(device),
                residual: (i > 0 && (cin != cout || stride != 1))
                    .then(|| Conv2dConfig::new([cin, cout], [1, 1]).with_stride([stride, 1]).init(device)),
                identity: i > 0 && cin == cout && stride == 1,
                out: cout,
            });
            cin = cout;
        }
        Recognizer {
            input_norm: BatchNormConfig::new(CHANNELS).init(device),
            heads: self.heads.iter().map(|&n| LinearConfig::new(cin, n).init(device)).collect(),
            head_phases: self.head_phases.clone(),
            phases: self.phases,
            width: cin,
            blocks,
            dropout: nn::DropoutConfig::new(self.dropout).init(),
        }
    }
}

impl Block {
    fn forward(&self, x: Tensor<4>, a: &Tensor<3>) -> Tensor<4> {
        let [b, _, t, v] = x.dims();
        let y = self.gcn.forward(x.clone()).reshape([b, PARTITIONS, self.out * t, v]);
        let mut agg: Option<Tensor<3>> = None;
        for k in 0..PARTITIONS {
            let yk = y.clone().slice(s![.., k..k + 1, .., ..]).reshape([b, self.out * t, v]);
            let ak = a.clone().slice(s![k..k + 1, .., ..]).reshape([1, v, v]).expand([b, v, v]);
            let m = yk.matmul(ak);
            agg = Some(match agg {
                Some(s) => s + m,
                None => m,
            });
        }
        let g = relu(self.bn1.forward(agg.expect("partitions").reshape([b, self.out, t, v])));
        let z = self.bn2.forward(self.tcn.forward(g));
        let res = match (&self.residual, self.identity) {
            (Some(r), _) => Some(r.forward(x)),
            (None, true) => Some(x),
            _ => None,
        };
        relu(match res {
            Some(r) => z + r,
            None => z,
        })
    }
}

impl Recognizer {
    /// Joint positions and velocities [B, 6, T, 24] and phase masks [B, P, T] to the per-phase pooled
    /// features, side by side: [B, P * C].
    pub fn features(&self, x: Tensor<4>, masks: Tensor<3>) -> Tensor<2> {
        let device = x.device();
        let a = Tensor::<1>::from_floats(partitions().as_slice(), &device).reshape([
            PARTITIONS,
            JOINT_COUNT,
            JOINT_COUNT,
        ]);
        let mut h = self.input_norm.forward(x);
        for block in &self.blocks {
            h = block.forward(h, &a);
        }
        let [b, c, t, _] = h.dims();
        let over_joints = h.mean_dim(3).reshape([b, c, t]);
        // Masks at the network's time resolution (the strides shorten time), each row summing
        // to one over its phase's frames.
        let [_, p, t0] = masks.dims();
        let k = t0 / t;
        let m = masks.reshape([b, p, t, k]).sum_dim(3).reshape([b, p, t]);
        let m = m.clone() / m.sum_dim(2).add_scalar(1e-6);
        over_joints.matmul(m.swap_dims(1, 2)).swap_dims(1, 2).reshape([b, p * c])
    }

    /// Logits of every head from features: each head reads its phase's branch.
    pub fn heads(&self, features: Tensor<2>) -> Vec<Tensor<2>> {
        let f = self.dropout.forward(features);
        let c = self.width;
        self.heads
            .iter()
            .zip(&self.head_phases)
            .map(|(h, &p)| h.forward(f.clone().slice(s![.., p * c..(p + 1) * c])))
            .collect()
    }

    pub fn phases(&self) -> usize {
        self.phases
    }
}

/// A fall's feature rows to the recognizer's input: joint positions on the reference skeleton
/// and their velocities (per frame: speed and tempo are what several attributes are about),
/// [6, FRAMES, 24] flattened, the last pose held to fill.
pub fn input(frames: &[Frame]) -> Vec<f32> {
    let rest = crate::motion::kinematics::RestSkeleton::reference();
    let poses = crate::vae::data::decode(frames);
    let mut out = vec![0.0f32; CHANNELS * FRAMES * JOINT_COUNT];
    let mut last: Option<[glam::Vec3; JOINT_COUNT]> = None;
    for t in 0..FRAMES {
        let pose = &poses[t.min(poses.len().saturating_sub(1))];
        let fk = crate::motion::kinematics::forward(&rest, pose);
        for (j, p) in fk.positions.iter().enumerate() {
            let v = last.map_or(glam::Vec3::ZERO, |l| *p - l[j]);
            for (c, x) in [p.x, p.y, p.z, v.x, v.y, v.z].into_iter().enumerate() {
                out[(c * FRAMES + t) * JOINT_COUNT + j] = x;
            }
        }
        last = Some(fk.positions);
    }
    out
}

/// A batch of falls: the input [B, 6, FRAMES, 24] and the phase masks [B, P, FRAMES].
pub fn batch(falls: &[Fall], phases: usize, device: &Device) -> (Tensor<4>, Tensor<3>) {
    let data: Vec<f32> = falls.iter().flat_map(|f| input(f.frames)).collect();
    let mut masks = vec![0.0f32; falls.len() * phases * FRAMES];
    for (i, f) in falls.iter().enumerate() {
        for (p, &(start, end)) in f.phases.iter().enumerate().take(phases) {
            for t in start.min(FRAMES)..end.min(FRAMES) {
                masks[(i * phases + p) * FRAMES + t] = 1.0;
            }
        }
    }
    (
        Tensor::from_data(TensorData::new(data, [falls.len(), CHANNELS, FRAMES, JOINT_COUNT]), device),
        Tensor::from_data(TensorData::new(masks, [falls.len(), phases, FRAMES]), device),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partitions_split_the_tree_and_shapes_hold() {
        let a = partitions();
        let v = JOINT_COUNT;
        // Pelvis (0) and its child left hip (1): 1 looks to 0 as centripetal, 0 to 1 as centrifugal.
        // a[k * v * v + row * v + column] for partition k.
        assert!(a[v * v + 1] > 0.0);
        assert!(a[2 * v * v + v] > 0.0);
        assert_eq!(a[v * v + v], 0.0);
        let device = Device::flex();
        let r = RecognizerConfig::new(vec![4, 5], vec![0, 1], 2).with_channels(vec![8, 16]).init(&device);
        let frames = crate::vae::data::encode(&crate::motion::demo::demo_clip());
        let spans = [(0, 40), (40, 100)];
        let falls = vec![Fall { frames: &frames, phases: &spans }; 2];
        let (x, m) = batch(&falls, 2, &device);
        let f = r.features(x, m);
        assert_eq!(f.dims(), [2, 32]);
        let heads = r.heads(f);
        assert_eq!(heads[0].dims(), [2, 4]);
        assert_eq!(heads[1].dims(), [2, 5]);
    }
}
