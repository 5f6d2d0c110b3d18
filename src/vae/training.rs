//! Training: batches of phase samples (padded, masked), teacher forcing with the ground-truth
//! initial pose, masked L2 on the parameters + KL + initial-pose continuity, Adam, on-the-fly
//! augmentation, a log row per epoch.

use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;

pub use super::config::{LogRow, ModelSettings, TrainFile, TrainSettings};
use super::data::{Frame, PhaseSample};
use super::model::{FEATURES, FallVae, reparameterise};
use crate::rng::Rng;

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
    pub initial_vertices: f32,
    pub joints: f32,
    pub vertices: f32,
    pub floor: f32,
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
    let latent = phase.encoder.encode(b.frames.clone(), b.pad.clone(), &b.labels);
    let z = reparameterise(&latent);
    let initial = uses_initial.then(|| b.initial.clone());
    let recon = phase.decoder.decode(z, &b.labels, initial, b.pad.clone());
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
    let mut initial_vertices = 0.0;
    if let (Some(skin), true) = (skin, uses_initial && cfg.initial_vertex_weight > 0.0) {
        // And on the body: the first frame's skin against the initial pose's.
        let [bb, _, f] = recon.dims();
        let first = recon.clone().slice(s![.., 0..1, ..]);
        let got = skin.skin(first);
        let want = skin.skin(b.initial.clone().reshape([bb, 1, f]));
        let v = (got - want).powi_scalar(2).mean();
        initial_vertices = v.clone().into_scalar();
        total = total + v.mul_scalar(cfg.initial_vertex_weight);
    }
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
    let (mut vertices, mut floor) = (0.0, 0.0);
    if let (Some(skin), true) = (skin, cfg.vertex_weight > 0.0 || cfg.floor_weight > 0.0) {
        // And the skin: a sample of vertices, skinned from both sequences.
        let got = skin.skin(recon);
        let valid4 = valid.unsqueeze_dim::<4>(3);
        if cfg.vertex_weight > 0.0 {
            let want = skin.skin(b.frames.clone());
            let v = ((got.clone() - want).powi_scalar(2) * valid4.clone()).sum()
                / valid4.clone().sum().mul_scalar((skin.vertices * 3) as f32);
            vertices = v.clone().into_scalar();
            total = total + v.mul_scalar(cfg.vertex_weight);
        }
        if cfg.floor_weight > 0.0 {
            // Nothing below the floor: the data never is, and a sampled latent should not be.
            let [bb, tt, vv, _] = got.dims();
            let y = got.slice(s![.., .., .., 1..2]).reshape([bb, tt, vv, 1]);
            let below = y.neg().clamp_min(0.0).powi_scalar(2) * valid4.clone();
            let f = below.sum() / valid4.sum().mul_scalar(skin.vertices as f32);
            floor = f.clone().into_scalar();
            total = total + f.mul_scalar(cfg.floor_weight);
        }
    }
    Losses {
        params: params.into_scalar(),
        kl: kl.into_scalar(),
        initial: initial_loss.into_scalar(),
        initial_vertices,
        joints,
        vertices,
        floor,
        total,
    }
}

/// Where a run starts and what it does between epochs.
pub struct Hooks<'a> {
    /// The first epoch to run (0 for a fresh run; a checkpoint's epoch when resuming).
    pub first_epoch: usize,
    /// Sees each epoch's row.
    pub progress: &'a mut dyn FnMut(&LogRow),
    /// Called every `checkpoint_every` epochs with the model and the epochs done.
    pub checkpoint: &'a mut dyn FnMut(&FallVae, usize),
}

/// Trains `model` on per-phase sample lists (`phases[p]` holds phase p's samples).
/// `augment(sample, rng)` may give an augmented copy. Each epoch draws its batches and noise
/// from its own seed, so a resumed run sees the same batches an uninterrupted one would (Adam's
/// moments restart, though).
#[allow(clippy::too_many_arguments)]
pub fn train(
    mut model: FallVae,
    phases: &[Vec<PhaseSample>],
    cfg: &TrainSettings,
    uses_initial: bool,
    device: &Device,
    augment: &dyn Fn(&PhaseSample, &mut Rng) -> Option<PhaseSample>,
    skin: Option<&super::kinematics::SkinSample>,
    hooks: Hooks,
) -> (FallVae, Vec<LogRow>) {
    let mut optim = AdamConfig::new().with_epsilon(1e-8).init();
    let mut log = Vec::new();
    for epoch in hooks.first_epoch..cfg.epochs {
        let start = std::time::Instant::now();
        let mut rng = Rng::new(cfg.seed).fork(&format!("epoch {epoch}"));
        device.seed(rng.next_u64());
        let (mut sp, mut sk, mut si, mut sj, mut sv, mut sf, mut siv, mut n) =
            (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0usize);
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
                model = optim.step(learning_rate(cfg, epoch), model, grads);
                sp += losses.params;
                sk += losses.kl;
                si += losses.initial;
                sj += losses.joints;
                sv += losses.vertices;
                sf += losses.floor;
                siv += losses.initial_vertices;
                n += 1;
            }
        }
        let k = n.max(1) as f32;
        let row = LogRow {
            epoch: epoch + 1,
            params: sp / k,
            kl: sk / k,
            initial: si / k,
            joints: sj / k,
            vertices: sv / k,
            floor: sf / k,
            initial_vertices: siv / k,
            steps_per_s: n as f32 / start.elapsed().as_secs_f32().max(1e-6),
        };
        (hooks.progress)(&row);
        log.push(row);
        if cfg.checkpoint_every > 0 && (epoch + 1) % cfg.checkpoint_every == 0 && epoch + 1 < cfg.epochs {
            (hooks.checkpoint)(&model, epoch + 1);
        }
    }
    (model, log)
}

/// The learning rate of an epoch: a half cosine from the start rate to the final one.
pub fn learning_rate(cfg: &TrainSettings, epoch: usize) -> f64 {
    match cfg.final_learning_rate {
        Some(end) if cfg.epochs > 1 => {
            let t = epoch as f64 / (cfg.epochs - 1) as f64;
            end + 0.5 * (cfg.learning_rate - end) * (1.0 + (std::f64::consts::PI * t).cos())
        }
        _ => cfg.learning_rate,
    }
}

/// Held-out reconstruction: each sample through the encoder's mean and the decoder (with its
/// true initial pose), the mean distance of the 24 joints from where they should be, mm.
pub fn reconstruction_error_mm(model: &FallVae, phases: &[Vec<PhaseSample>], uses_initial: bool) -> f32 {
    let device = Device::flex();
    let rest = crate::kinematics::RestSkeleton::reference();
    let (mut sum, mut count) = (0.0f64, 0usize);
    for (p, samples) in phases.iter().enumerate() {
        for chunk in samples.chunks(16) {
            let refs: Vec<&PhaseSample> = chunk.iter().collect();
            let b = batch(&refs, &device);
            let phase = &model.phases[p];
            let latent = phase.encoder.encode(b.frames.clone(), b.pad.clone(), &b.labels);
            let recon = phase.decoder.decode(
                latent.mu,
                &b.labels,
                uses_initial.then(|| b.initial.clone()),
                b.pad.clone(),
            );
            let got = super::kinematics::joint_positions(recon, &rest);
            let want = super::kinematics::joint_positions(b.frames.clone(), &rest);
            let dist = (got - want).powi_scalar(2).sum_dim(3).sqrt();
            let valid = b.pad.bool_not().float().unsqueeze_dim::<3>(2).unsqueeze_dim::<4>(3);
            let frames: usize = chunk.iter().map(|s| s.frames.len()).sum();
            sum += (dist * valid).sum().into_scalar::<f32>() as f64;
            count += frames * crate::skeleton::JOINT_COUNT;
        }
    }
    (sum / count.max(1) as f64 * 1000.0) as f32
}
