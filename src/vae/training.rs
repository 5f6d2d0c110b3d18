//! Training: batches of phase samples (padded, masked), teacher forcing with the ground-truth
//! initial pose, masked L2 on the parameters + KL + initial-pose continuity, Adam, on-the-fly
//! augmentation, a log row per epoch.

use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use serde::{Deserialize, Serialize};

use super::data::{Frame, PhaseSample};
use super::model::{Combine, FEATURES, FallVae, VaeConfig, reparameterise};
use crate::rng::Rng;

/// The `[model]` table of a training config file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelSettings {
    pub combine: Combine,
    pub d_model: usize,
    pub d_ff: usize,
    pub heads: usize,
    pub layers: usize,
    pub dropout: f64,
    pub max_frames: usize,
}

/// The `[train]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainSettings {
    pub epochs: usize,
    pub batch: usize,
    pub learning_rate: f64,
    pub kl_weight: f32,
    pub initial_weight: f32,
    /// Weight of the L2 on world joint positions (forward kinematics of both sequences).
    #[serde(default)]
    pub joint_weight: f32,
    /// Weight of the L2 on skinned vertices (a sample of the body's skin, linear blend skinning).
    #[serde(default)]
    pub vertex_weight: f32,
    /// Every how many-th vertex the skin sample takes.
    #[serde(default = "default_vertex_stride")]
    pub vertex_stride: usize,
    pub seed: u64,
    /// Replace each sample by an augmented copy each epoch (the original when rejected).
    pub augment: bool,
}

fn default_vertex_stride() -> usize {
    50
}

/// A training config file (TOML).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainFile {
    pub model: ModelSettings,
    pub train: TrainSettings,
}

impl TrainFile {
    pub fn from_toml(file: &str, text: &str) -> Result<TrainFile, String> {
        toml::from_str(text).map_err(|e| format!("{file}: {e}"))
    }

    pub fn vae_config(&self, groups: Vec<Vec<usize>>) -> VaeConfig {
        let m = &self.model;
        VaeConfig::new(groups, m.combine)
            .with_d_model(m.d_model)
            .with_d_ff(m.d_ff)
            .with_heads(m.heads)
            .with_layers(m.layers)
            .with_dropout(m.dropout)
            .with_max_frames(m.max_frames)
    }
}

/// A batch of one phase's samples on a device.
pub struct Batch {
    pub frames: Tensor<3>,
    pub pad: Tensor<2, Bool>,
    pub labels: Tensor<2, Int>,
    pub initial: Tensor<2>,
}

fn flat(f: &Frame) -> impl Iterator<Item = f32> + '_ {
    f.iter().flat_map(|r| r.iter().copied())
}

/// Pads samples to the longest and stacks them.
pub fn batch(samples: &[&PhaseSample], device: &Device) -> Batch {
    let b = samples.len();
    let t = samples.iter().map(|s| s.frames.len()).max().unwrap_or(1);
    let mut frames = Vec::with_capacity(b * t * FEATURES);
    let mut pad = Vec::with_capacity(b * t);
    for s in samples {
        for i in 0..t {
            match s.frames.get(i) {
                Some(f) => frames.extend(flat(f)),
                None => frames.extend(std::iter::repeat_n(0.0, FEATURES)),
            }
            pad.push(i >= s.frames.len());
        }
    }
    let g = samples[0].labels.len();
    let labels: Vec<i64> = samples.iter().flat_map(|s| s.labels.iter().map(|&v| v as i64)).collect();
    let initial: Vec<f32> = samples.iter().flat_map(|s| flat(&s.initial).collect::<Vec<_>>()).collect();
    Batch {
        frames: Tensor::from_data(TensorData::new(frames, [b, t, FEATURES]), device),
        pad: Tensor::from_data(TensorData::new(pad, [b, t]), device),
        labels: Tensor::from_data(TensorData::new(labels, [b, g]), device),
        initial: Tensor::from_data(TensorData::new(initial, [b, FEATURES]), device),
    }
}

/// The loss terms of one batch.
pub struct Losses {
    pub total: Tensor<1>,
    pub params: f32,
    pub kl: f32,
    pub initial: f32,
    pub joints: f32,
    pub vertices: f32,
}

/// Reconstructs a batch through phase `p` and scores it.
pub fn batch_loss(
    model: &FallVae,
    p: usize,
    b: &Batch,
    cfg: &TrainSettings,
    uses_initial: bool,
    skin: Option<&super::kinematics::SkinSample>,
) -> Losses {
    let phase = &model.phases[p];
    let latent = phase.encode(b.frames.clone(), b.pad.clone(), &b.labels);
    let z = reparameterise(&latent);
    let initial = uses_initial.then(|| b.initial.clone());
    let recon = phase.decode(z, &b.labels, initial, b.pad.clone());
    let valid = b.pad.clone().bool_not().float().unsqueeze_dim::<3>(2);
    let params = ((recon.clone() - b.frames.clone()).powi_scalar(2) * valid.clone()).sum()
        / valid.clone().sum().mul_scalar(FEATURES as f32);
    let kl = (latent.logvar.clone().add_scalar(1.0) - latent.mu.clone().powi_scalar(2) - latent.logvar.exp())
        .mean()
        .mul_scalar(-0.5);
    // The first frame continues from the initial pose (one frame on).
    let first = recon.clone().slice(s![.., 0..1, ..]).squeeze_dim::<2>(1);
    let initial_loss = (first - b.initial.clone()).powi_scalar(2).mean();
    let w = if uses_initial { cfg.initial_weight } else { 0.0 };
    let mut total =
        params.clone() + kl.clone().mul_scalar(cfg.kl_weight) + initial_loss.clone().mul_scalar(w);
    let mut joints = 0.0;
    if cfg.joint_weight > 0.0 {
        // The body, not just its parameters: world joint positions of both sequences.
        let rest = crate::kinematics::RestSkeleton::reference();
        let got = super::kinematics::joint_positions(recon.clone(), &rest);
        let want = super::kinematics::joint_positions(b.frames.clone(), &rest);
        let valid4 = valid.clone().unsqueeze_dim::<4>(3);
        let j = ((got - want).powi_scalar(2) * valid4.clone()).sum()
            / valid4.sum().mul_scalar((crate::skeleton::JOINT_COUNT * 3) as f32);
        joints = j.clone().into_scalar();
        total = total + j.mul_scalar(cfg.joint_weight);
    }
    let mut vertices = 0.0;
    if let (Some(skin), true) = (skin, cfg.vertex_weight > 0.0) {
        // And the skin: a sample of vertices, skinned from both sequences.
        let got = skin.skin(recon);
        let want = skin.skin(b.frames.clone());
        let valid4 = valid.unsqueeze_dim::<4>(3);
        let v = ((got - want).powi_scalar(2) * valid4.clone()).sum()
            / valid4.sum().mul_scalar((skin.vertices * 3) as f32);
        vertices = v.clone().into_scalar();
        total = total + v.mul_scalar(cfg.vertex_weight);
    }
    Losses {
        params: params.into_scalar(),
        kl: kl.into_scalar(),
        initial: initial_loss.into_scalar(),
        joints,
        vertices,
        total,
    }
}

/// One epoch's averages, as the CSV log writes them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogRow {
    pub epoch: usize,
    pub params: f32,
    pub kl: f32,
    pub initial: f32,
    #[serde(default)]
    pub joints: f32,
    #[serde(default)]
    pub vertices: f32,
    pub steps_per_s: f32,
}

/// Trains `model` on per-phase sample lists (`phases[p]` holds phase p's samples).
/// `augment(sample, rng)` may give an augmented copy. `progress` sees each epoch's row.
pub fn train(
    mut model: FallVae,
    phases: &[Vec<PhaseSample>],
    cfg: &TrainSettings,
    uses_initial: bool,
    device: &Device,
    augment: &dyn Fn(&PhaseSample, &mut Rng) -> Option<PhaseSample>,
    skin: Option<&super::kinematics::SkinSample>,
    progress: &mut dyn FnMut(&LogRow),
) -> (FallVae, Vec<LogRow>) {
    let mut optim = AdamConfig::new().with_epsilon(1e-8).init();
    let mut rng = Rng::new(cfg.seed).fork("batches");
    let mut log = Vec::new();
    for epoch in 0..cfg.epochs {
        let start = std::time::Instant::now();
        let (mut sp, mut sk, mut si, mut sj, mut sv, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0, 0usize);
        for (p, samples) in phases.iter().enumerate() {
            let mut order: Vec<usize> = (0..samples.len()).collect();
            for i in (1..order.len()).rev() {
                order.swap(i, rng.below(i + 1));
            }
            for chunk in order.chunks(cfg.batch.max(1)) {
                let owned: Vec<PhaseSample> = chunk
                    .iter()
                    .map(|&i| {
                        if cfg.augment {
                            augment(&samples[i], &mut rng).unwrap_or_else(|| samples[i].clone())
                        } else {
                            samples[i].clone()
                        }
                    })
                    .collect();
                let refs: Vec<&PhaseSample> = owned.iter().collect();
                let b = batch(&refs, device);
                let losses = batch_loss(&model, p, &b, cfg, uses_initial, skin);
                let grads = GradientsParams::from_grads(losses.total.backward(), &model);
                model = optim.step(cfg.learning_rate, model, grads);
                sp += losses.params;
                sk += losses.kl;
                si += losses.initial;
                sj += losses.joints;
                sv += losses.vertices;
                n += 1;
            }
        }
        let row = LogRow {
            epoch: epoch + 1,
            params: sp / n.max(1) as f32,
            kl: sk / n.max(1) as f32,
            initial: si / n.max(1) as f32,
            joints: sj / n.max(1) as f32,
            vertices: sv / n.max(1) as f32,
            steps_per_s: n as f32 / start.elapsed().as_secs_f32().max(1e-6),
        };
        progress(&row);
        log.push(row);
    }
    (model, log)
}
