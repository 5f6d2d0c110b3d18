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

/// What is wrong with a generated fall, if anything: values that are not finite, a body more
/// than 2 cm through the floor, or a phase that does not continue from the one before (a jump
/// at the boundary above three times the clip's typical largest joint step).
pub fn problems(clip: &crate::clip::Clip, body: &crate::body::Body) -> Vec<String> {
    let mut out = Vec::new();
    if clip.validate().is_err() {
        out.push("not finite or not a valid clip".to_string());
        return out;
    }
    let ph = body.rest.pelvis_height();
    let fks: Vec<_> = (0..clip.frame_count())
        .map(|f| {
            let mut p = clip.frame(f);
            p.trans *= ph / clip.pelvis_height;
            crate::kinematics::forward(&body.rest, &p)
        })
        .collect();
    let low = fks.iter().map(|fk| body.lowest_point(fk, 3)).fold(f32::MAX, f32::min);
    if low < -0.02 {
        out.push(format!("the body goes {:.3} m below the floor", -low));
    }
    let step = |f: usize| -> f32 {
        (0..crate::skeleton::JOINT_COUNT)
            .map(|j| (fks[f + 1].positions[j] - fks[f].positions[j]).length())
            .fold(0.0, f32::max)
    };
    let boundaries: Vec<usize> = clip.phases.iter().skip(1).map(|p| p.start).collect();
    let mut steps: Vec<f32> =
        (0..fks.len().saturating_sub(1)).filter(|f| !boundaries.contains(&(f + 1))).map(step).collect();
    steps.sort_by(|a, b| a.total_cmp(b));
    let typical = steps.get(steps.len() * 95 / 100).copied().unwrap_or(0.0).max(0.005);
    for &b in &boundaries {
        if b > 0 && b < fks.len() {
            let jump = step(b - 1);
            if jump > 3.0 * typical {
                out.push(format!("a jump of {jump:.3} m into frame {b} (typical {typical:.3} m)"));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_checks_pass_real_falls_and_catch_broken_ones() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/data/bodies/male.glb");
        let body = crate::body::Body::from_glb(path, &std::fs::read(path).unwrap()).unwrap();
        let clip = crate::demo::demo_clip();
        assert!(problems(&clip, &body).is_empty(), "{:?}", problems(&clip, &body));
        let mut sunk = clip.clone();
        for t in &mut sunk.trans {
            t.y -= 0.1;
        }
        assert!(problems(&sunk, &body).iter().any(|p| p.contains("below the floor")));
        let mut torn = clip.clone();
        let b = torn.phases[1].start;
        for f in b..torn.frame_count() {
            torn.trans[f].x += 0.5;
        }
        assert!(problems(&torn, &body).iter().any(|p| p.contains("jump")));
        let mut nan = clip;
        nan.trans[3].y = f32::NAN;
        assert!(!problems(&nan, &body).is_empty());
    }
}
