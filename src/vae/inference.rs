//! Generation, phase by phase: each phase's decoder starts from the last frame the previous
//! phase generated. The same inputs give the same frames.

use burn::prelude::*;
use burn::tensor::Distribution;

use super::data::Frame;
use super::model::{FEATURES, FallVae};

/// What to generate for one phase.
pub struct PhaseRequest {
    pub labels: Vec<usize>,
    pub frames: usize,
    pub seed: u64,
}

fn to_frames(v: &[f32]) -> Vec<Frame> {
    v.chunks_exact(FEATURES).map(|f| std::array::from_fn(|r| std::array::from_fn(|c| f[r * 6 + c]))).collect()
}

/// Generates the phases in order from `start` (the standing pose a fall begins from).
/// `temperature` scales the latent noise (0: the mean motion for the labels).
pub fn generate(
    model: &FallVae,
    phases: &[PhaseRequest],
    start: Frame,
    temperature: f32,
    uses_initial: bool,
    device: &Device,
) -> Vec<Vec<Frame>> {
    let mut out: Vec<Vec<Frame>> = Vec::with_capacity(phases.len());
    let mut initial = start;
    for (p, req) in phases.iter().enumerate() {
        let d = model.phases[p].d_model();
        device.seed(req.seed);
        let z = Tensor::<2>::random([1, d], Distribution::Normal(0.0, 1.0), device).mul_scalar(temperature);
        let labels = Tensor::<2, Int>::from_data(
            TensorData::new(req.labels.iter().map(|&v| v as i64).collect::<Vec<_>>(), [1, req.labels.len()]),
            device,
        );
        let init: Vec<f32> = initial.iter().flat_map(|r| r.iter().copied()).collect();
        let init = Tensor::<2>::from_data(TensorData::new(init, [1, FEATURES]), device);
        let pad =
            Tensor::<2, Bool>::from_data(TensorData::new(vec![false; req.frames], [1, req.frames]), device);
        let recon = model.phases[p].decode(z, &labels, uses_initial.then_some(init), pad);
        let v: Vec<f32> = recon.into_data().try_to_vec::<f32>().expect("float output");
        let frames = to_frames(&v);
        initial = *frames.last().unwrap_or(&initial);
        out.push(frames);
    }
    out
}
