//! The critic: a small per-phase network that reads a phase's labels from its feature rows, so
//! that training can score falls drawn from the prior on whether they read as their words.
//! It is deliberately not the evaluation's recognizer (an ST-GCN over world joint positions and
//! velocities of the whole fall, `eval::recognizer`): the critic is a dilated temporal CNN over
//! one phase's 6D rotation rows and root path (and their frame-to-frame change), trained on its
//! own seed, so the table's instrument stays independent of what the model was pushed towards.
//! The same network may read world joint positions instead of rotation rows (`positions`): a
//! reader of another family than the critics a model trains against, for judging models.

use burn::module::Module;
use burn::nn::conv::{Conv1d, Conv1dConfig};
use burn::nn::{Linear, LinearConfig, PaddingConfig1d};
use burn::prelude::*;
use burn::tensor::activation::gelu;
use serde::{Deserialize, Serialize};

use super::model::FEATURES;

/// The largest critic a file may describe (the shipped one has 32 channels, kernel 5).
pub const MAX_CHANNELS: usize = 1024;
pub const MAX_KERNEL: usize = 31;

/// Numbers a frame for a positions reader: the 24 joints' world positions.
pub const POSITION_FEATURES: usize = crate::motion::skeleton::JOINT_COUNT * 3;

#[derive(Config, Debug)]
pub struct CriticConfig {
    /// Value counts of each attribute group, per phase.
    pub groups: Vec<Vec<usize>>,
    #[config(default = 32)]
    pub channels: usize,
    #[config(default = 5)]
    pub kernel: usize,
    /// Read world joint positions (forward kinematics on the reference skeleton) instead of the
    /// rotation rows.
    #[config(default = false)]
    pub positions: bool,
}

/// One phase's critic: three dilated temporal convolutions, masked mean and max over time, a
/// head per attribute group.
#[derive(Module, Debug)]
pub struct PhaseCritic {
    convs: Vec<Conv1d>,
    heads: Vec<Linear>,
}

#[derive(Module, Debug)]
pub struct Critic {
    pub phases: Vec<PhaseCritic>,
}

impl CriticConfig {
    /// Numbers a frame that the first convolution reads (twice: the frame and its change).
    pub fn features(&self) -> usize {
        if self.positions { POSITION_FEATURES } else { FEATURES }
    }

    pub fn init(&self, device: &Device) -> Critic {
        let c = self.channels;
        let k = self.kernel;
        let features = self.features();
        Critic {
            phases: self
                .groups
                .iter()
                .map(|groups| PhaseCritic {
                    convs: [(2 * features, 1), (c, 2), (c, 4)]
                        .into_iter()
                        .map(|(input, dilation)| {
                            let pad = dilation * (k / 2);
                            Conv1dConfig::new(input, c, k)
                                .with_dilation(dilation)
                                .with_padding(PaddingConfig1d::Explicit(pad, pad))
                                .init(device)
                        })
                        .collect(),
                    heads: groups.iter().map(|&n| LinearConfig::new(2 * c, n).init(device)).collect(),
                })
                .collect(),
        }
    }
}

impl Critic {
    /// A positions reader (`CriticConfig::positions`), not a critic over rotation rows.
    pub fn reads_positions(&self) -> bool {
        self.phases.first().is_some_and(PhaseCritic::reads_positions)
    }
}

impl PhaseCritic {
    /// The first convolution's input says which inputs this network reads.
    fn reads_positions(&self) -> bool {
        self.convs.first().is_some_and(|c| c.weight.val().dims()[1] == 2 * POSITION_FEATURES)
    }

    /// Logits per attribute group ([B, values] each) for frames [B, T, F] with padding [B, T]
    /// (true = padding). Frames are as the decoders make them (relative to the initial pose).
    pub fn logits(&self, frames: Tensor<3>, pad: Tensor<2, Bool>) -> Vec<Tensor<2>> {
        let frames = if self.reads_positions() { positions_of(frames) } else { frames };
        let [b, t, f] = frames.dims();
        let device = frames.device();
        let valid = pad.bool_not().float().unsqueeze_dim::<3>(2);
        let x = frames * valid.clone();
        // The change from frame to frame carries the stings and tremors; scaled to the size of
        // the rows themselves.
        let vel = if t > 1 {
            let d = x.clone().slice(s![.., 1..t, ..]) - x.clone().slice(s![.., 0..t - 1, ..]);
            Tensor::cat(vec![Tensor::zeros([b, 1, f], &device), d], 1) * valid.clone()
        } else {
            Tensor::zeros([b, t, f], &device)
        };
        let mut h = Tensor::cat(vec![x, vel.mul_scalar(4.0)], 2).swap_dims(1, 2);
        let m = valid.swap_dims(1, 2); // [B, 1, T]
        for conv in &self.convs {
            // Zero past the phase's end after every layer, as the convolution's own padding is:
            // otherwise a padded phase's last frames see what the layers make of the padding, and
            // the critic reads which phases a batch padded (the shorter: fast glitches) instead of
            // their motion, then reads a phase alone, as generation does, at chance.
            h = gelu(conv.forward(h)) * m.clone();
        }
        let count = m.clone().sum_dim(2).clamp_min(1.0);
        let mean = (h.clone() * m.clone()).sum_dim(2) / count;
        let max = (h + (m - 1.0).mul_scalar(1e4)).max_dim(2);
        let feat = Tensor::cat(vec![mean, max], 1).squeeze_dim::<2>(2);
        self.heads.iter().map(|head| head.forward(feat.clone())).collect()
    }

    /// Each group's predicted value, [B][groups].
    pub fn predict(&self, frames: Tensor<3>, pad: Tensor<2, Bool>) -> Vec<Vec<usize>> {
        let logits = self.logits(frames, pad);
        let preds: Vec<Vec<i64>> =
            logits.into_iter().map(|l| l.argmax(1).into_data().iter::<i64>().collect()).collect();
        let b = preds.first().map_or(0, Vec::len);
        (0..b).map(|i| preds.iter().map(|p| p[i] as usize).collect()).collect()
    }

    /// The probability of each value of each group, [groups][B][values].
    pub fn probabilities(&self, frames: Tensor<3>, pad: Tensor<2, Bool>) -> Vec<Vec<Vec<f32>>> {
        self.logits(frames, pad)
            .into_iter()
            .map(|l| {
                let [b, n] = l.dims();
                let p: Vec<f32> = burn::tensor::activation::softmax(l, 1)
                    .into_data()
                    .try_to_vec::<f32>()
                    .unwrap_or_default();
                (0..b).map(|i| p[i * n..(i + 1) * n].to_vec()).collect()
            })
            .collect()
    }
}

/// World joint positions [B, T, 72] of feature rows [B, T, 150] on the reference skeleton,
/// natively by the tensors' kinematics the readers were trained on. A padded (empty) row stays
/// finite through its normalisation, as the training's joint loss on padded batches relies on;
/// `logits` zeroes it after.
#[cfg(not(target_arch = "wasm32"))]
fn positions_of(frames: Tensor<3>) -> Tensor<3> {
    let [b, t, _] = frames.dims();
    let rest = crate::motion::kinematics::RestSkeleton::reference();
    super::kinematics::joint_positions(frames, &rest).reshape([b, t, POSITION_FEATURES])
}

/// In the page, [`positions_on_cpu`]: the tensors' chain of small products costs the page's
/// reading several milliseconds a fall, the CPU's a few microseconds.
#[cfg(target_arch = "wasm32")]
fn positions_of(frames: Tensor<3>) -> Tensor<3> {
    positions_on_cpu(frames)
}

/// [`positions_of`] by the app's own forward kinematics (`motion::kinematics::forward`, what
/// poses the bodies), frame by frame: the same positions as the tensors' to float rounding
/// (a test holds them within 0.1 mm). A row Gram-Schmidt cannot orthonormalise (padding) gets
/// a rotation all the same, so it stays finite.
pub fn positions_on_cpu(frames: Tensor<3>) -> Tensor<3> {
    use crate::motion::skeleton::JOINT_COUNT;
    let [b, t, f] = frames.dims();
    let device = frames.device();
    let values = frames.into_data().try_to_vec::<f32>().unwrap_or_default();
    let rest = crate::motion::kinematics::RestSkeleton::reference();
    let mut out = vec![0.0f32; b * t * POSITION_FEATURES];
    if f == FEATURES && values.len() == b * t * f {
        for (row, o) in values.chunks_exact(FEATURES).zip(out.chunks_exact_mut(POSITION_FEATURES)) {
            let frame: super::data::Frame = std::array::from_fn(|r| std::array::from_fn(|c| row[r * 6 + c]));
            let Some(pose) = super::data::decode(&[frame]).pop() else { continue };
            let joints = crate::motion::kinematics::forward(&rest, &pose).positions;
            for (j, p) in joints.iter().enumerate().take(JOINT_COUNT) {
                o[j * 3..j * 3 + 3].copy_from_slice(&p.to_array());
            }
        }
    }
    Tensor::<3>::from_data(TensorData::new(out, [b, t, POSITION_FEATURES]), &device)
}

/// How the critic was trained, and how well it reads held-out trials.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CriticMeta {
    pub groups: Vec<Vec<usize>>,
    pub channels: usize,
    pub kernel: usize,
    pub fps: f32,
    pub epochs: usize,
    pub seed: u64,
    /// "phase.group" per head, phase by phase.
    pub heads: Vec<String>,
    /// Per-head accuracy on the held-out trials' phases.
    pub held_out_accuracy: Vec<f32>,
    pub data_hash: String,
    pub training_seconds: f32,
    /// A reader of world joint positions (`CriticConfig::positions`); absent in older files.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub positions: bool,
}

pub struct CriticWeights {
    pub meta: CriticMeta,
    pub model: Critic,
}

impl CriticWeights {
    pub fn config(meta: &CriticMeta) -> CriticConfig {
        CriticConfig::new(meta.groups.clone())
            .with_channels(meta.channels)
            .with_kernel(meta.kernel)
            .with_positions(meta.positions)
    }

    pub fn from_bytes(
        meta_name: &str,
        meta_text: &str,
        bin_name: &str,
        bin: Vec<u8>,
        device: &Device,
    ) -> Result<CriticWeights, super::VaeError> {
        let meta: CriticMeta = super::weights::parse_meta(meta_name, "critic", meta_text)?;
        let expected = super::model::VaeConfig::groups_for(&crate::score::ontology::Ontology::falls(), false);
        if meta.groups != expected {
            return Err(super::VaeError::Groups { file: meta_name.into(), found: meta.groups, expected });
        }
        if !(1..=MAX_CHANNELS).contains(&meta.channels) || !(1..=MAX_KERNEL).contains(&meta.kernel) {
            return Err(super::VaeError::Settings {
                file: meta_name.into(),
                what: format!(
                    "channels = {}, kernel = {}: they must be 1 to {MAX_CHANNELS} and 1 to {MAX_KERNEL}",
                    meta.channels, meta.kernel
                ),
            });
        }
        let (c, k) = (meta.channels as u64, meta.kernel as u64);
        let features = Self::config(&meta).features() as u64;
        let at_least = meta.groups.len() as u64 * (2 * features * c * k + 2 * c * c * k);
        super::weights::check_holds(bin_name, at_least, bin.len())?;
        let model = super::weights::load_into(Self::config(&meta).init(device), bin_name, meta_name, bin)?;
        Ok(CriticWeights { meta, model })
    }

    pub fn read(path: &std::path::Path, device: &Device) -> Result<CriticWeights, super::VaeError> {
        let f = super::weights::Pair::read(path)?;
        Self::from_bytes(&f.json_name, &f.json, &f.bin_name, f.bin, device)
    }

    pub fn write(&self, path: &std::path::Path) -> Result<(), super::VaeError> {
        super::weights::Pair::write(path, &self.meta, &self.model, super::weights::Precision::Half)
    }
}

native! {
    /// Training the critic (native only: it needs autodiff).
    pub mod training {
        use std::collections::BTreeMap;

        use burn::optim::{AdamConfig, GradientsParams};
        use burn::prelude::*;

        use super::*;
        use crate::motion::body::{Body, BodyKind};
        use crate::rng::Rng;
        use crate::score::ontology::Ontology;
        use crate::vae::data::{PhaseSample, Split};
        use crate::vae::training::batch;

        /// Per-group accuracy of a critic on phase samples, phase by phase.
        pub fn accuracy(model: &Critic, phases: &[Vec<PhaseSample>]) -> Vec<f32> {
            let device = Device::flex();
            let mut out = Vec::new();
            for (p, samples) in phases.iter().enumerate() {
                let groups = samples.first().map_or(0, |s| s.labels.len());
                let mut right = vec![0usize; groups];
                for chunk in samples.chunks(32) {
                    let refs: Vec<&PhaseSample> = chunk.iter().collect();
                    let b = batch(&refs, &device);
                    let pred = model.phases[p].predict(b.frames, b.pad);
                    for (s, pr) in chunk.iter().zip(&pred) {
                        for g in 0..groups {
                            right[g] += usize::from(s.labels[g] == pr[g]);
                        }
                    }
                }
                out.extend(right.iter().map(|&r| r as f32 / samples.len().max(1) as f32));
            }
            out
        }

        /// Trains a critic on the training split's phases (with the models' augmentation) and
        /// measures it on the held-out ones. `progress` hears (epoch, mean loss).
        #[allow(clippy::too_many_arguments)]
        pub fn train(
            o: &Ontology,
            dir: &std::path::Path,
            bodies: &BTreeMap<BodyKind, Body>,
            fps: f32,
            epochs: usize,
            seed: u64,
            positions: bool,
            progress: &mut dyn FnMut(usize, f32),
        ) -> Result<CriticWeights, crate::vae::VaeError> {
            let started = std::time::Instant::now();
            let split = Split::load(o, dir, false, fps)?;
            let groups = crate::vae::model::VaeConfig::groups_for(o, false);
            let config = CriticConfig::new(groups.clone()).with_positions(positions);
            let device = Device::flex().autodiff();
            device.seed(seed);
            let mut model = config.init(&device);
            let mut optim = AdamConfig::new()
                .with_weight_decay(Some(burn::optim::decay::WeightDecayConfig::new(1e-4)))
                .init();
            let augmenter = crate::vae::augment::Augmenter::new(
                crate::vae::augment::AugmentConfig::default(),
                bodies,
                &split.bodies,
                split.train.iter().flatten(),
            );
            let ce = nn::loss::CrossEntropyLossConfig::new().init(&device);
            let batch_size = 16;
            for epoch in 0..epochs {
                let mut r = Rng::new(seed).fork(&format!("critic epoch {epoch}"));
                let lr = crate::vae::training::cosine(2e-3, 0.0, epochs, epoch);
                let (mut sum, mut n) = (0.0f32, 0usize);
                for (p, samples) in split.train.iter().enumerate() {
                    let order = r.permutation(samples.len());
                    for chunk in order.chunks(batch_size) {
                        let owned: Vec<PhaseSample> = chunk
                            .iter()
                            .map(|&i| {
                                augmenter.augment(&samples[i], &mut r).unwrap_or_else(|| samples[i].clone())
                            })
                            .collect();
                        let refs: Vec<&PhaseSample> = owned.iter().collect();
                        let b = batch(&refs, &device);
                        let logits = model.phases[p].logits(b.frames, b.pad);
                        let mut loss: Option<Tensor<1>> = None;
                        for (g, l) in logits.into_iter().enumerate() {
                            let target: Vec<i64> = owned.iter().map(|s| s.labels[g] as i64).collect();
                            let target =
                                Tensor::<1, Int>::from_data(TensorData::new(target, [owned.len()]), &device);
                            let term = ce.forward(l, target);
                            loss = Some(match loss {
                                Some(x) => x + term,
                                None => term,
                            });
                        }
                        let loss = loss.expect("a phase has groups");
                        sum += loss.clone().into_scalar::<f32>();
                        n += 1;
                        let grads = GradientsParams::from_grads(loss.backward(), &model);
                        model = optim.step(lr, model, grads);
                    }
                }
                progress(epoch + 1, sum / n.max(1) as f32);
            }
            let model = model.valid();
            let held_out_accuracy = accuracy(&model, &split.test);
            let manifest = crate::error::read(&dir.join("manifest.json"))?;
            let heads = o.groups().map(|(p, _, g)| format!("{}.{}", o.phases[p].name, g.name)).collect();
            Ok(CriticWeights {
                meta: CriticMeta {
                    groups,
                    channels: config.channels,
                    kernel: config.kernel,
                    fps,
                    epochs,
                    seed,
                    heads,
                    held_out_accuracy,
                    data_hash: crate::vae::weights::fnv(&manifest),
                    training_seconds: started.elapsed().as_secs_f32(),
                    positions,
                },
                model,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A phase reads the same in a padded batch as alone: what the label loss and the critic's
    /// training see (batches) is what the app and generate-check see (one phase at a time).
    #[test]
    fn a_phase_reads_the_same_padded_in_a_batch_as_alone() {
        for positions in [false, true] {
            reads_the_same_padded_as_alone(CriticConfig::new(vec![vec![3, 2]]).with_positions(positions));
        }
    }

    /// The page's positions (the CPU's kinematics) are the tensors' the readers trained on.
    #[test]
    fn the_pages_positions_are_the_tensors() {
        let device = Device::flex();
        let mut r = crate::rng::Rng::new(11);
        let (b, t) = (3, 17);
        let rows: Vec<f32> = (0..b * t * FEATURES).map(|_| r.gauss()).collect();
        let x = || Tensor::<3>::from_data(TensorData::new(rows.clone(), [b, t, FEATURES]), &device);
        let cpu: Vec<f32> = positions_on_cpu(x()).into_data().try_to_vec().unwrap();
        let rest = crate::motion::kinematics::RestSkeleton::reference();
        let tensors: Vec<f32> = super::super::kinematics::joint_positions(x(), &rest)
            .reshape([b, t, POSITION_FEATURES])
            .into_data()
            .try_to_vec()
            .unwrap();
        assert_eq!(cpu.len(), b * t * POSITION_FEATURES);
        let worst = cpu.iter().zip(&tensors).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
        assert!(worst < 1e-4, "the CPU's positions differ from the tensors' by {worst} m");
        // An empty (padded) row stays finite.
        let zero = Tensor::<3>::zeros([1, 2, FEATURES], &device);
        let z: Vec<f32> = positions_on_cpu(zero).into_data().try_to_vec().unwrap();
        assert!(z.iter().all(|v| v.is_finite()));
    }

    fn reads_the_same_padded_as_alone(config: CriticConfig) {
        let device = Device::flex();
        let critic = config.init(&device);
        let mut r = crate::rng::Rng::new(5);
        let (short, long) = (9, 40);
        let rows = |n: usize, r: &mut crate::rng::Rng| -> Vec<f32> {
            (0..n * FEATURES).map(|_| r.gauss()).collect()
        };
        let (a, b) = (rows(short, &mut r), rows(long, &mut r));
        let alone = |v: &[f32], n: usize| {
            let x = Tensor::<3>::from_data(TensorData::new(v.to_vec(), [1, n, FEATURES]), &device);
            let pad = Tensor::<2, Bool>::from_data(TensorData::new(vec![false; n], [1, n]), &device);
            critic.phases[0].logits(x, pad)
        };
        let mut both = a.clone();
        both.extend(std::iter::repeat_n(0.0, (long - short) * FEATURES));
        both.extend(&b);
        let x = Tensor::<3>::from_data(TensorData::new(both, [2, long, FEATURES]), &device);
        let pad: Vec<bool> = (0..long).map(|t| t >= short).chain(std::iter::repeat_n(false, long)).collect();
        let pad = Tensor::<2, Bool>::from_data(TensorData::new(pad, [2, long]), &device);
        let batched = critic.phases[0].logits(x, pad);
        for (g, l) in batched.into_iter().enumerate() {
            let l: Vec<f32> = l.into_data().try_to_vec().unwrap();
            let n = l.len() / 2;
            for (i, one) in [alone(&a, short), alone(&b, long)].into_iter().enumerate() {
                let one: Vec<f32> = one[g].clone().into_data().try_to_vec().unwrap();
                for (x, y) in l[i * n..(i + 1) * n].iter().zip(&one) {
                    assert!(
                        (x - y).abs() < 1e-4,
                        "positions {}, group {g}, phase {i}: {x} in the batch, {y} alone",
                        config.positions
                    );
                }
            }
        }
    }
}
