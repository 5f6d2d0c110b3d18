//! Generation, phase by phase: each phase's decoder starts from the last frame the previous
//! phase generated. The same inputs give the same frames.

use burn::prelude::*;

use super::data::Frame;
use super::model::{FEATURES, FallDecoder};
use crate::motion::skeleton::JOINT_COUNT;

/// What to generate for one phase.
pub struct PhaseRequest {
    pub labels: Vec<usize>,
    pub frames: usize,
    pub seed: u64,
}

fn to_frames(v: &[f32]) -> Vec<Frame> {
    v.chunks_exact(FEATURES).map(|f| std::array::from_fn(|r| std::array::from_fn(|c| f[r * 6 + c]))).collect()
}

/// The latent for a seed: standard normal numbers from fallgen's own generator, so a seed
/// means the same fall natively and in the browser, whatever Burn's backend draws.
pub fn latent(seed: u64, d: usize) -> Vec<f32> {
    let mut r = crate::rng::Rng::new(seed).fork("latent");
    (0..d).map(|_| r.gauss()).collect()
}

/// Generates phase `p` from `initial` (the last frame before it, where it is on the floor):
/// the decoder works around the origin, as it learnt, and the frames are moved back to where
/// `initial` stands. `temperature` scales the latent noise (0: the typical motion for the
/// labels).
pub fn generate_phase(
    model: &FallDecoder,
    p: usize,
    req: &PhaseRequest,
    initial: &Frame,
    temperature: f32,
    uses_initial: bool,
    device: &Device,
) -> Vec<Frame> {
    let recon = decode_phase(model, p, req, initial, temperature, uses_initial, device);
    place_phase(&recon.into_data().try_to_vec::<f32>().unwrap_or_default(), initial)
}

/// The decoder's output for a phase, [1, frames, FEATURES], still on `device` (a GPU's output
/// is read back with `place_phase` once it is there: the web cannot wait for it).
pub fn decode_phase(
    model: &FallDecoder,
    p: usize,
    req: &PhaseRequest,
    initial: &Frame,
    temperature: f32,
    uses_initial: bool,
    device: &Device,
) -> Tensor<3> {
    decode_phase_batch(
        model,
        p,
        &req.labels,
        req.frames,
        &[(req.seed, *initial)],
        temperature,
        uses_initial,
        device,
    )
}

/// Phase `p` of several falls in one batch through its decoder: the same labels and length,
/// a seed and an initial frame each; [falls, frames, FEATURES].
#[allow(clippy::too_many_arguments)]
pub fn decode_phase_batch(
    model: &FallDecoder,
    p: usize,
    labels: &[usize],
    frames: usize,
    falls: &[(u64, Frame)],
    temperature: f32,
    uses_initial: bool,
    device: &Device,
) -> Tensor<3> {
    let (b, d) = (falls.len().max(1), model.phases[p].d_model());
    let z: Vec<f32> = falls.iter().flat_map(|(seed, _)| latent(*seed, d)).map(|x| x * temperature).collect();
    let z = Tensor::<2>::from_data(TensorData::new(z, [b, d]), device);
    let groups = labels.len();
    let labels: Vec<i64> = (0..b).flat_map(|_| labels.iter().map(|&v| v as i64)).collect();
    let labels = Tensor::<2, Int>::from_data(TensorData::new(labels, [b, groups]), device);
    let init: Vec<f32> = falls
        .iter()
        .flat_map(|(_, initial)| {
            let centred = super::data::relative_to(&[*initial], initial)[0];
            centred.into_iter().flatten()
        })
        .collect();
    let init = Tensor::<2>::from_data(TensorData::new(init, [b, FEATURES]), device);
    let frames = frames.max(1);
    let pad = Tensor::<2, Bool>::from_data(TensorData::new(vec![false; b * frames], [b, frames]), device);
    model.phases[p].decode(z, &labels, uses_initial.then_some(init), pad)
}

/// Several whole falls of one score at once, each phase one batch through its decoder: a
/// seed list per fall (as [`generate_fall`] takes one). The same falls as one at a time, up
/// to the rounding of a batched matrix product.
pub fn generate_falls(
    w: &super::weights::Weights,
    l: &crate::score::ontology::LabelSet,
    seed_lists: &[Vec<u64>],
    frames: &[Option<usize>],
    temperature: f32,
    device: &Device,
) -> Vec<crate::motion::clip::Clip> {
    let per_fall: Vec<(Vec<PhaseRequest>, Vec<usize>)> =
        seed_lists.iter().map(|s| requests(&w.meta, l, s, frames)).collect();
    let Some((first, lengths)) = per_fall.first() else { return Vec::new() };
    let mut initial = vec![w.meta.start_frame; seed_lists.len()];
    let mut phases: Vec<Vec<Vec<Frame>>> = vec![Vec::new(); seed_lists.len()];
    for (p, req) in first.iter().enumerate() {
        let falls: Vec<(u64, Frame)> =
            per_fall.iter().zip(&initial).map(|((r, _), i)| (r[p].seed, *i)).collect();
        let out = decode_phase_batch(
            &w.model,
            p,
            &req.labels,
            req.frames,
            &falls,
            temperature,
            !w.meta.baseline,
            device,
        );
        let values = out.into_data().try_to_vec::<f32>().unwrap_or_default();
        let per = values.len() / falls.len().max(1);
        for (k, chunk) in values.chunks(per.max(1)).enumerate().take(falls.len()) {
            let made = place_phase(chunk, &initial[k]);
            initial[k] = *made.last().unwrap_or(&initial[k]);
            phases[k].push(made);
        }
    }
    phases.iter().map(|ph| assemble(&w.meta, l, ph, lengths)).collect()
}

/// A phase's frames from the decoder's values, moved to where `initial` stands.
pub fn place_phase(values: &[f32], initial: &Frame) -> Vec<Frame> {
    let mut out = to_frames(values);
    let (x, z) = (initial[JOINT_COUNT][0], initial[JOINT_COUNT][2]);
    for f in &mut out {
        f[JOINT_COUNT][0] += x;
        f[JOINT_COUNT][2] += z;
    }
    out
}

/// Generates the phases in order from `start` (the standing pose a fall begins from).
pub fn generate(
    model: &FallDecoder,
    phases: &[PhaseRequest],
    start: Frame,
    temperature: f32,
    uses_initial: bool,
    device: &Device,
) -> Vec<Vec<Frame>> {
    let mut out: Vec<Vec<Frame>> = Vec::with_capacity(phases.len());
    let mut initial = start;
    for (p, req) in phases.iter().enumerate() {
        let frames = generate_phase(model, p, req, &initial, temperature, uses_initial, device);
        initial = *frames.last().unwrap_or(&initial);
        out.push(frames);
    }
    out
}

/// What these weights cannot make as asked, named (what was asked, what is used): a phase,
/// or for the baseline the whole fall, longer than the longest sequence the model makes
/// ([`requests`] cuts it to that).
pub fn limit_notices(
    meta: &super::weights::WeightsMeta,
    l: &crate::score::ontology::LabelSet,
    seeds: &[u64],
    frames: &[Option<usize>],
) -> Vec<String> {
    let (max, fps) = (meta.settings.model.max_frames, meta.fps);
    let seconds = |f: usize| format!("{:.2} s", f as f32 / fps);
    let mut out: Vec<String> = frames
        .iter()
        .enumerate()
        .filter_map(|(p, f)| f.filter(|&f| f > max).map(|f| (p, f)))
        .map(|(p, f)| {
            format!(
                "dur for the {} phase: {} is longer than this model makes, so {} is used",
                meta.ontology.phases.get(p).map_or("?", |ph| ph.name.as_str()),
                seconds(f),
                seconds(max)
            )
        })
        .collect();
    let (_, lengths) = requests(meta, l, seeds, frames);
    let total: usize = lengths.iter().sum();
    if meta.baseline && total > max {
        out.push(format!(
            "the whole fall, {}, is longer than this model makes in one sequence, so it ends at {}",
            seconds(total),
            seconds(max)
        ));
    }
    out
}

/// The requests a label set makes with these weights: per phase (one for the baseline,
/// over the whole fall), lengths from `frames` or the data's defaults.
pub fn requests(
    meta: &super::weights::WeightsMeta,
    l: &crate::score::ontology::LabelSet,
    seeds: &[u64],
    frames: &[Option<usize>],
) -> (Vec<PhaseRequest>, Vec<usize>) {
    let o = &meta.ontology;
    let seed = |p: usize| *seeds.get(p).or(seeds.last()).unwrap_or(&1);
    let max = meta.settings.model.max_frames;
    let lengths: Vec<usize> = (0..o.phases.len())
        .map(|p| {
            frames
                .get(p)
                .copied()
                .flatten()
                .unwrap_or_else(|| meta.durations.default_frames(o, p, &l.choices[p]))
        })
        .map(|n| n.clamp(1, max))
        .collect();
    let requests = if meta.baseline {
        let flat: Vec<usize> = l.choices.iter().flatten().copied().collect();
        vec![PhaseRequest { labels: flat, frames: lengths.iter().sum::<usize>().min(max), seed: seed(0) }]
    } else {
        (0..o.phases.len())
            .map(|p| PhaseRequest { labels: l.choices[p].clone(), frames: lengths[p], seed: seed(p) })
            .collect()
    };
    (requests, lengths)
}

/// A clip from generated phases, with the score's phases and labels on it (the baseline's one
/// sequence is cut at the requested lengths).
pub fn assemble(
    meta: &super::weights::WeightsMeta,
    l: &crate::score::ontology::LabelSet,
    phases: &[Vec<Frame>],
    lengths: &[usize],
) -> crate::motion::clip::Clip {
    let o = &meta.ontology;
    let all: Vec<Frame> = phases.iter().flatten().copied().collect();
    let mut clip = super::data::decode_clip(&o.describe(l), &all, meta.fps);
    let mut start = 0;
    for (p, &n) in lengths.iter().enumerate() {
        let n = if meta.baseline { n } else { phases[p].len() };
        let end = (start + n).min(all.len());
        clip.phases.push(crate::motion::clip::PhaseSpan {
            phase: o.phases[p].name.clone(),
            start: start.min(end),
            end,
            labels: o.phase_labels(l, p),
        });
        start = end;
    }
    clip
}

/// A whole fall from trained weights: labels, a seed per phase (the last one repeats when
/// fewer are given), a length per phase (`None`: the data's default for its labels), a
/// temperature. The clip carries its phases and labels.
pub fn generate_fall(
    w: &super::weights::Weights,
    l: &crate::score::ontology::LabelSet,
    seeds: &[u64],
    frames: &[Option<usize>],
    temperature: f32,
    device: &Device,
) -> crate::motion::clip::Clip {
    generate_fall_phases(w, l, seeds, frames, temperature, device).1
}

/// [`generate_fall`], with each phase's frames as the decoders made them (for the critic's
/// reading, [`read_fall`]).
pub fn generate_fall_phases(
    w: &super::weights::Weights,
    l: &crate::score::ontology::LabelSet,
    seeds: &[u64],
    frames: &[Option<usize>],
    temperature: f32,
    device: &Device,
) -> (Vec<Vec<Frame>>, crate::motion::clip::Clip) {
    let (requests, lengths) = requests(&w.meta, l, seeds, frames);
    let phases = generate(&w.model, &requests, w.meta.start_frame, temperature, !w.meta.baseline, device);
    let clip = assemble(&w.meta, l, &phases, &lengths);
    (phases, clip)
}

/// The seed of a phase's `i`-th candidate: the phase's own seed first, so one candidate is
/// plain sampling.
pub fn candidate_seed(seed: u64, i: usize) -> u64 {
    if i == 0 {
        seed
    } else {
        crate::rng::Rng::new(seed).fork(&format!("candidate {i}")).next_u64() % 1_000_000_007
    }
}

/// How well a phase's frames (the decoder's output, around the origin) read as `labels` to the
/// critic: the product of the probabilities it gives the asked values, and the value it reads
/// in each group.
pub fn critic_reading(
    critic: &super::critic::Critic,
    p: usize,
    decoded: Tensor<3>,
    labels: &[usize],
) -> (f32, Vec<usize>, Vec<f32>) {
    let [_, t, _] = decoded.dims();
    let device = decoded.device();
    let pad = Tensor::<2, Bool>::from_data(TensorData::new(vec![false; t], [1, t]), &device);
    let probs = critic.phases[p].probabilities(decoded, pad);
    let mut score = 1.0;
    let mut read = Vec::new();
    let mut asked = Vec::new();
    for (g, group) in probs.iter().enumerate() {
        let row = &group[0];
        let want = labels.get(g).copied().unwrap_or(0);
        let pw = row.get(want).copied().unwrap_or(0.0);
        score *= pw;
        asked.push(pw);
        read.push(row.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).map_or(0, |(i, _)| i));
    }
    (score, read, asked)
}

/// What the critic reads in a generated phase, beside what was asked.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PhaseReading {
    pub phase: usize,
    /// The value asked for in each of the phase's groups.
    pub asked: Vec<usize>,
    /// The value the critic reads in each group.
    pub read: Vec<usize>,
    /// The probability the critic gives each asked value.
    pub confidence: Vec<f32>,
}

impl PhaseReading {
    /// Every group reads as asked.
    pub fn as_asked(&self) -> bool {
        self.asked == self.read
    }
}

/// The critic's reading of a phase's frames as placed (`initial`: the frame before it).
pub fn read_phase(
    critic: &super::critic::Critic,
    p: usize,
    frames: &[Frame],
    initial: &Frame,
    labels: &[usize],
    device: &Device,
) -> PhaseReading {
    if frames.is_empty() {
        return PhaseReading { phase: p, asked: labels.to_vec(), read: Vec::new(), confidence: Vec::new() };
    }
    let rel = super::data::relative_to(frames, initial);
    let flat: Vec<f32> = rel.iter().flat_map(|f| f.iter().flat_map(|r| r.iter().copied())).collect();
    let x = Tensor::<3>::from_data(TensorData::new(flat, [1, rel.len(), FEATURES]), device);
    let (_, read, confidence) = critic_reading(critic, p, x, labels);
    PhaseReading { phase: p, asked: labels.to_vec(), read, confidence }
}

/// The critic's reading of each of a fall's phases (each placed after the one before, from
/// `start`), beside `labels` per phase; none for the baseline's one sequence.
pub fn read_fall(
    critic: &super::critic::Critic,
    meta: &super::weights::WeightsMeta,
    phases: &[Vec<Frame>],
    labels: &[Vec<usize>],
    device: &Device,
) -> Vec<PhaseReading> {
    if meta.baseline {
        return Vec::new();
    }
    let mut initial = meta.start_frame;
    phases
        .iter()
        .zip(labels)
        .enumerate()
        .map(|(p, (frames, l))| {
            let r = read_phase(critic, p, frames, &initial, l, device);
            initial = frames.last().copied().unwrap_or(initial);
            r
        })
        .collect()
}

/// Generates the phases in order (`phases[i]` is phase `first_phase + i`), drawing `k`
/// candidates for each and keeping the one the critic reads best as its labels (k = 1: plain
/// sampling, the same frames as [`generate`]).
#[allow(clippy::too_many_arguments)]
pub fn generate_best_of(
    model: &FallDecoder,
    critic: &super::critic::Critic,
    phases: &[PhaseRequest],
    start: Frame,
    temperature: f32,
    uses_initial: bool,
    k: usize,
    device: &Device,
    first_phase: usize,
) -> Vec<Vec<Frame>> {
    let mut out: Vec<Vec<Frame>> = Vec::with_capacity(phases.len());
    let mut initial = start;
    for (i, req) in phases.iter().enumerate() {
        let p = first_phase + i;
        let mut best: Option<(f32, Vec<f32>)> = None;
        for i in 0..k.max(1) {
            let r = PhaseRequest {
                labels: req.labels.clone(),
                frames: req.frames,
                seed: candidate_seed(req.seed, i),
            };
            let decoded = decode_phase(model, p, &r, &initial, temperature, uses_initial, device);
            let (score, _, _) = critic_reading(critic, p, decoded.clone(), &req.labels);
            if best.as_ref().is_none_or(|(b, _)| score > *b) {
                best = Some((score, decoded.into_data().try_to_vec::<f32>().unwrap_or_default()));
            }
        }
        let frames = place_phase(&best.map(|b| b.1).unwrap_or_default(), &initial);
        initial = *frames.last().unwrap_or(&initial);
        out.push(frames);
    }
    out
}

/// [`generate_fall`] drawing `pick` candidates per phase and keeping the one `critic` reads
/// best (the baseline, which has no phases of its own, and `pick` 1 sample plainly).
#[allow(clippy::too_many_arguments)]
pub fn generate_fall_picked(
    w: &super::weights::Weights,
    critic: Option<&super::critic::Critic>,
    l: &crate::score::ontology::LabelSet,
    seeds: &[u64],
    frames: &[Option<usize>],
    temperature: f32,
    pick: usize,
    device: &Device,
) -> crate::motion::clip::Clip {
    match critic {
        Some(c) if pick > 1 && !w.meta.baseline => {
            let (requests, lengths) = requests(&w.meta, l, seeds, frames);
            let phases = generate_best_of(
                &w.model,
                c,
                &requests,
                w.meta.start_frame,
                temperature,
                true,
                pick,
                device,
                0,
            );
            assemble(&w.meta, l, &phases, &lengths)
        }
        _ => generate_fall(w, l, seeds, frames, temperature, device),
    }
}

/// How deep each frame of a clip takes `body` below the floor, metres (0 when clear): every
/// fourth skin vertex.
pub fn floor_depths(clip: &crate::motion::clip::Clip, body: &crate::motion::body::Body) -> Vec<f32> {
    body.poses(clip).iter().map(|fk| (-body.lowest_point(fk, 4)).max(0.0)).collect()
}

/// Settles a generated fall on the floor for the body that plays it: where the skin would go
/// through the floor, the root is raised by that depth (plus 5 mm, for the vertices between
/// the ones looked at), along a smooth envelope (0.2 s either side) so that the correction
/// itself does not jerk. The model is trained with a floor penalty but does not always keep
/// to it; this is the last step of generation, natively and in the browser alike.
pub fn settle(
    clip: &crate::motion::clip::Clip,
    body: &crate::motion::body::Body,
) -> crate::motion::clip::Clip {
    let depth: Vec<f32> =
        floor_depths(clip, body).into_iter().map(|d| if d > 0.0 { d + 0.005 } else { 0.0 }).collect();
    let n = depth.len();
    if depth.iter().all(|&d| d == 0.0) {
        return clip.clone();
    }
    let w = ((0.2 * clip.fps).round() as usize).max(1);
    let window = |f: usize| f.saturating_sub(w)..(f + w + 1).min(n);
    let envelope: Vec<f32> = (0..n).map(|f| depth[window(f)].iter().copied().fold(0.0, f32::max)).collect();
    let lift: Vec<f32> = (0..n)
        .map(|f| {
            let r = window(f);
            let mean = envelope[r.clone()].iter().sum::<f32>() / r.len() as f32;
            mean.max(depth[f])
        })
        .collect();
    let k = clip.pelvis_height / body.rest.pelvis_height();
    let mut out = clip.clone();
    for (t, l) in out.trans.iter_mut().zip(&lift) {
        t.y += l * k;
    }
    out
}

/// What is wrong with a generated fall, if anything: values that are not finite, a body more
/// than 2 cm through the floor, or a phase that does not continue from the one before (a jump
/// at the boundary above three times the clip's typical largest joint step).
pub fn problems(clip: &crate::motion::clip::Clip, body: &crate::motion::body::Body) -> Vec<String> {
    let mut out = Vec::new();
    if clip.validate().is_err() {
        out.push("not finite or not a valid clip".to_string());
        return out;
    }
    let fks = body.poses(clip);
    let low = fks.iter().map(|fk| body.lowest_point(fk, 3)).fold(f32::MAX, f32::min);
    if low < -0.02 {
        out.push(format!("the body goes {:.3} m below the floor", -low));
    }
    let step = |f: usize| -> f32 {
        (0..JOINT_COUNT).map(|j| (fks[f + 1].positions[j] - fks[f].positions[j]).length()).fold(0.0, f32::max)
    };
    let boundaries: Vec<usize> = clip.phases.iter().skip(1).map(|p| p.start).collect();
    let mut steps: Vec<f32> =
        (0..fks.len().saturating_sub(1)).filter(|f| !boundaries.contains(&(f + 1))).map(step).collect();
    steps.sort_by(f32::total_cmp);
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
        let body = crate::motion::body::Body::from_glb(path, &std::fs::read(path).unwrap()).unwrap();
        let clip = crate::motion::demo::demo_clip();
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
        // Settling lifts a sunken fall out of the floor, smoothly.
        let settled = settle(&sunk, &body);
        assert!(problems(&settled, &body).is_empty(), "{:?}", problems(&settled, &body));
        assert!(floor_depths(&settled, &body).iter().all(|&d| d == 0.0));
        let already = settle(&clip, &body);
        assert_eq!(already, clip, "a clip on the floor is left alone");
        let mut nan = clip;
        nan.trans[3].y = f32::NAN;
        assert!(!problems(&nan, &body).is_empty());
    }
}
