//! Training: batches of phase samples (padded, masked), teacher forcing with the ground-truth
//! initial pose (the prior's draws, with exposure, from generation's), masked L2 on the
//! parameters + KL + initial-pose continuity, Adam, on-the-fly augmentation, a log row per epoch.

pub mod exposure;
pub mod run;

use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;

pub use super::config::{LogRow, ModelSettings, TrainFile, TrainSettings};
use super::data::{Frame, PhaseSample};
use super::model::{FEATURES, FallVae, reparameterise_with};
use crate::rng::Rng;

/// A batch of one phase's samples on a device.
pub struct Batch {
    pub frames: Tensor<3>,
    pub pad: Tensor<2, Bool>,
    pub labels: Tensor<2, Int>,
    pub initial: Tensor<2>,
    /// Where the prior's draws start: each sample's `drawn_initial`, else its `initial`.
    pub drawn_initial: Tensor<2>,
    /// Each sample's frames before the padding.
    pub lengths: Vec<usize>,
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
    let drawn: Vec<f32> =
        samples.iter().flat_map(|s| flat(s.drawn_initial.as_ref().unwrap_or(&s.initial)).collect::<Vec<_>>()).collect();
    Batch {
        frames: Tensor::from_data(TensorData::new(frames, [b, t, FEATURES]), device),
        pad: Tensor::from_data(TensorData::new(pad, [b, t]), device),
        labels: Tensor::from_data(TensorData::new(labels, [b, g]), device),
        initial: Tensor::from_data(TensorData::new(initial, [b, FEATURES]), device),
        drawn_initial: Tensor::from_data(TensorData::new(drawn, [b, FEATURES]), device),
        lengths: samples.iter().map(|s| s.frames.len()).collect(),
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
    pub spectrum: f32,
    pub critic: f32,
    pub limits: f32,
    pub ending: f32,
    pub ending_low: f32,
    pub ending_side: f32,
    pub feet: f32,
    pub floor_prior: f32,
    pub spectrum_prior: f32,
    pub band_prior: f32,
    pub speed_prior: f32,
}

/// What a phase's losses look at beyond the frames: the skin sample and the critic.
#[derive(Clone, Copy)]
pub struct Extras<'a> {
    pub skin: Option<&'a super::kinematics::SkinSample>,
    /// The critics the label loss reads (none: no label loss); its value is their mean.
    pub critics: &'a [super::critic::Critic],
    /// The model's frame rate (the ending term's stretch and speeds).
    pub fps: f32,
    /// Where the end position is among the labels (the side term; none: no such word).
    pub sides: Option<EndSides>,
    /// The phases' names in the model's order, for the terms limited to some phases
    /// (`feet_phases`, `limit_phases`); empty: the baseline's one pair, which every term trains.
    pub phase_names: &'a [String],
}

/// Where the fall's end position is among the labels, and its values that end face up and
/// face down.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EndSides {
    /// Its column among the last phase's labels (a cyclic model's last decoder).
    pub in_phase: usize,
    /// Its column among every label (the baseline's one decoder).
    pub in_all: usize,
    pub back: usize,
    pub front: usize,
}

impl EndSides {
    /// From the ontology's `fall.end_position` (`back`, `front`), where the fall is the last
    /// phase.
    pub fn of(o: &crate::score::ontology::Ontology) -> Option<EndSides> {
        let (p, g, back) = o.find("fall", "end_position", "back").ok()?;
        let (_, _, front) = o.find("fall", "end_position", "front").ok()?;
        let in_all = o.groups().position(|(pp, gg, _)| pp == p && gg == g)?;
        (p + 1 == o.phases.len()).then_some(EndSides { in_phase: g, in_all, back, front })
    }
}

/// The label column and values the side term reads in one decoder's labels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Side {
    pub column: usize,
    pub back: usize,
    pub front: usize,
}

impl<'a> Extras<'a> {
    /// What phase `p` of `count` reads: its part of each critic, the skin, and, for the phase
    /// that ends the fall, the stretch at its end that should be still.
    pub fn phase(&self, p: usize, count: usize) -> PhaseExtras<'a> {
        let frames = ((crate::motion::clip::ENDING_SECONDS * self.fps).round() as usize).max(2);
        PhaseExtras {
            critics: self.critics.iter().map(|c| &c.phases[p]).collect(),
            skin: self.skin,
            fps: self.fps,
            ending: (p + 1 == count).then_some(Ending {
                frames,
                fps: self.fps,
                side: self.sides.map(|s| Side {
                    column: if count == 1 { s.in_all } else { s.in_phase },
                    back: s.back,
                    front: s.front,
                }),
            }),
        }
    }
}

/// One phase's share of `Extras`.
pub struct PhaseExtras<'a> {
    pub critics: Vec<&'a super::critic::PhaseCritic>,
    pub skin: Option<&'a super::kinematics::SkinSample>,
    /// The model's frame rate (speeds).
    pub fps: f32,
    /// Set for the phase that ends the fall.
    pub ending: Option<Ending>,
}

/// The last `frames` of the fall's last phase, at `fps`: where a fall ends lying still.
#[derive(Clone, Copy)]
pub struct Ending {
    pub frames: usize,
    pub fps: f32,
    /// Where this decoder's labels say which side the fall ends on.
    pub side: Option<Side>,
}

/// Mean squared joint speed (m/s) over the last `e.frames` of each sample (`lengths`):
/// positions [B, T, 24, 3].
fn ending_speed(pos: Tensor<4>, lengths: &[usize], e: Ending) -> Tensor<1> {
    let [b, t, j, _] = pos.dims();
    let vel = (pos.clone().slice(s![.., 1..t, .., ..]) - pos.slice(s![.., 0..t - 1, .., ..])).mul_scalar(e.fps);
    let speed2 = vel.powi_scalar(2).sum_dim(3).reshape([b, t - 1, j]);
    // The steps between the stretch's frames, as `plausibility::measure` takes them.
    let mask: Vec<f32> = lengths
        .iter()
        .flat_map(|&n| (0..t - 1).map(move |f| if f + e.frames >= n && f + 1 < n { 1.0 } else { 0.0 }))
        .collect();
    let mask = Tensor::<2>::from_data(TensorData::new(mask, [b, t - 1]), &speed2.device());
    let count = mask.clone().sum().mul_scalar(j as f32).clamp_min(1.0);
    (speed2 * mask.unsqueeze_dim::<3>(2)).sum() / count
}

/// 1 at each sample's last frame (`lengths`, at least one frame), 0 elsewhere: [B, T].
fn last_frames(lengths: &[usize], t: usize, device: &Device) -> Tensor<2> {
    let last: Vec<f32> =
        lengths.iter().flat_map(|&n| (0..t).map(move |f| if f + 1 == n.clamp(1, t) { 1.0 } else { 0.0 })).collect();
    Tensor::<2>::from_data(TensorData::new(last, [lengths.len(), t]), device)
}

/// Mean squared height of the pelvis above lying (`clip::LYING_PELVIS_SHARE` of
/// `pelvis_height`) at each sample's last frame (`lengths`), as the settling step would leave
/// it: the pelvis's height [B, T] less the lowest vertex's [B, T] where that is below the floor
/// (settling raises the body by that much, `inference::settle`).
fn ending_height(pelvis: Tensor<2>, lowest: Tensor<2>, lengths: &[usize], pelvis_height: f32) -> Tensor<1> {
    let [_, t] = pelvis.dims();
    let last = last_frames(lengths, t, &pelvis.device());
    let settled = pelvis - lowest.clamp_max(0.0);
    let top = crate::motion::clip::LYING_PELVIS_SHARE * pelvis_height;
    (settled * last).sum_dim(1).sub_scalar(top).clamp_min(0.0).powi_scalar(2).mean()
}

/// Mean squared shortfall of each sample's last frame (`lengths`) from the side its end
/// position asks for: the pelvis's forward axis (the root's rotation [B, T, 3, 3] times +z) at
/// least half up for `back` (`dataset::check`'s face up), at least half down for `front`; zero
/// for any other value. labels [B, G].
fn ending_side(root: Tensor<4>, labels: &Tensor<2, Int>, lengths: &[usize], side: Side) -> Tensor<1> {
    let [b, t, _, _] = root.dims();
    let last = last_frames(lengths, t, &root.device());
    let up = (root.slice(s![.., .., 1..2, 2..3]).reshape([b, t]) * last).sum_dim(1);
    let asked = labels.clone().slice(s![.., side.column..side.column + 1]);
    // +1 asks face up, -1 face down, 0 nothing.
    let sign = asked.clone().equal_elem(side.back as i64).float() - asked.equal_elem(side.front as i64).float();
    let short = (sign.clone() * up).neg().add_scalar(0.5).clamp_min(0.0) * sign.abs();
    short.powi_scalar(2).mean()
}

/// The mean over valid frames of how far `lowest` (each frame's lowest vertex height, [B, T])
/// is more than 1 cm below the floor: linear, so that a body a few centimetres down is pushed
/// as hard as one far down (`generate-check` counts a fall more than 2 cm down).
pub fn below_floor(lowest: Tensor<2>, valid: Tensor<2>) -> Tensor<1> {
    let depth = lowest.neg().sub_scalar(0.01).clamp_min(0.0) * valid.clone();
    depth.sum() / valid.sum().clamp_min(1.0)
}

/// Mean squared difference (m/s)^2 between the decoded (`got`) and the trial's (`want`)
/// horizontal foot velocities, over the frames where the trial's foot bears weight as
/// `plausibility::measure` has it (within 3 cm of its height on `rest` and the lower foot, both
/// frames of the step `valid`). Positions [B, T, 24, 3] on `rest`, valid [B, T] as floats.
pub fn planted_feet(got: Tensor<4>, want: Tensor<4>, valid: &Tensor<2>, rest: &crate::motion::kinematics::RestSkeleton, fps: f32) -> Tensor<1> {
    use crate::motion::skeleton::joint::{LEFT_FOOT, RIGHT_FOOT};
    let [b, t, _, _] = got.dims();
    let device = got.device();
    if t < 2 {
        return Tensor::<1>::zeros([1], &device);
    }
    let feet = |p: Tensor<4>| {
        Tensor::cat(vec![p.clone().slice(s![.., .., LEFT_FOOT..LEFT_FOOT + 1, ..]), p.slice(s![.., .., RIGHT_FOOT..RIGHT_FOOT + 1, ..])], 2)
    };
    let (g, w) = (feet(got), feet(want));
    let step = |p: Tensor<4>| (p.clone().slice(s![.., 1..t, .., ..]) - p.slice(s![.., 0..t - 1, .., ..])).mul_scalar(fps);
    let dv = step(g) - step(w.clone());
    let across = dv.clone().slice(s![.., .., .., 0..1]).powi_scalar(2) + dv.slice(s![.., .., .., 2..3]).powi_scalar(2);
    let across = across.reshape([b, t - 1, 2]);
    // Which feet bear weight is the trial's, read on the host: a mask, no gradient.
    let heights: Vec<f32> = w.slice(s![.., .., .., 1..2]).into_data().convert::<f32>().try_into_vec::<f32>().unwrap_or_default();
    let live: Vec<f32> = valid.clone().into_data().convert::<f32>().try_into_vec::<f32>().unwrap_or_default();
    let rest_h = [rest.joints[LEFT_FOOT].y, rest.joints[RIGHT_FOOT].y];
    let mut mask = vec![0.0f32; b * (t - 1) * 2];
    if heights.len() == b * t * 2 && live.len() == b * t {
        for i in 0..b {
            for f in 1..t {
                if live[i * t + f] < 0.5 || live[i * t + f - 1] < 0.5 {
                    continue;
                }
                let h = |s: usize| heights[(i * t + f) * 2 + s];
                for s in 0..2 {
                    if h(s) - rest_h[s] < 0.03 && h(s) <= h(1 - s) + 0.01 {
                        mask[(i * (t - 1) + f - 1) * 2 + s] = 1.0;
                    }
                }
            }
        }
    }
    let mask = Tensor::<3>::from_data(TensorData::new(mask, [b, t - 1, 2]), &device);
    (across * mask.clone()).sum() / mask.sum().clamp_min(1.0)
}

/// Orthonormal DFT bases [B, K, T] (cosine, sine) for K = T/2 + 1 bins.
fn dft_bases(b: usize, t: usize, device: &Device) -> (Tensor<3>, Tensor<3>) {
    let k = t / 2 + 1;
    let norm = 1.0 / (t as f32).sqrt();
    let (mut c, mut s) = (Vec::with_capacity(k * t), Vec::with_capacity(k * t));
    for f in 0..k {
        for i in 0..t {
            let a = std::f32::consts::TAU * (f * i) as f32 / t as f32;
            c.push(a.cos() * norm);
            s.push(a.sin() * norm);
        }
    }
    let c = Tensor::<2>::from_data(TensorData::new(c, [k, t]), device).unsqueeze_dim::<3>(0).repeat_dim(0, b);
    let s = Tensor::<2>::from_data(TensorData::new(s, [k, t]), device).unsqueeze_dim::<3>(0).repeat_dim(0, b);
    (c, s)
}

/// The magnitude spectrum over time of joint velocities: positions [B, T, 24, 3], valid
/// [B, T] as floats; [B, K, 72].
fn velocity_spectrum(pos: Tensor<4>, valid: Tensor<2>, bases: &(Tensor<3>, Tensor<3>)) -> Tensor<3> {
    magnitude_spectrum(velocities(pos, valid), bases)
}

/// Joint velocities a frame, zero where either frame is padding: positions [B, T, 24, 3],
/// valid [B, T]; [B, T - 1, 72].
fn velocities(pos: Tensor<4>, valid: Tensor<2>) -> Tensor<3> {
    let [b, t, j, c] = pos.dims();
    let flat = pos.reshape([b, t, j * c]);
    let both = valid.clone().slice(s![.., 1..t]) * valid.slice(s![.., 0..t - 1]);
    (flat.clone().slice(s![.., 1..t, ..]) - flat.slice(s![.., 0..t - 1, ..])) * both.unsqueeze_dim::<3>(2)
}

/// The magnitude over time of each channel's DFT: [B, T, C] on bases [B, K, T]; [B, K, C].
fn magnitude_spectrum(x: Tensor<3>, bases: &(Tensor<3>, Tensor<3>)) -> Tensor<3> {
    let re = bases.0.clone().matmul(x.clone());
    let im = bases.1.clone().matmul(x);
    (re.powi_scalar(2) + im.powi_scalar(2)).add_scalar(1e-10).sqrt()
}

/// The band's amplitude (`band_amplitude`) in each of `windows` equal stretches of the
/// velocities [B, T, C] (the last frames that do not fill one left out): [B, windows x G]. One
/// step meets the band's amplitude over the whole phase (a spike's spectrum is flat: session
/// 35's per-joint floor jumped into the glitch's first frame); in every window, only motion
/// that goes on does.
fn windowed_band_amplitude(vel: Tensor<3>, windows: usize, fps: f32, hz: f32, per_joint: bool) -> Tensor<2> {
    let [b, t, c] = vel.dims();
    let len = t / windows;
    let cut = vel.slice(s![.., 0..windows * len, ..]).reshape([b * windows, len, c]);
    let bases = dft_bases(b * windows, len, &cut.device());
    let amp = band_amplitude(magnitude_spectrum(cut, &bases), len, fps, hz, per_joint);
    let g = amp.dims()[1];
    amp.reshape([b, windows * g])
}

/// Each joint's mean speed (m/s at `fps`) in each of `windows` equal stretches of the
/// velocities [B, T, 3J] a frame (the last frames that do not fill one left out; padding,
/// zero in both a draw's velocities and its trial's, counts as still in both): [B, windows x J].
fn windowed_speed(vel: Tensor<3>, windows: usize, fps: f32) -> Tensor<2> {
    let [b, t, c] = vel.dims();
    let windows = windows.clamp(1, t.max(1));
    let len = t / windows;
    let j = c / 3;
    let cut = vel.slice(s![.., 0..windows * len, ..]).reshape([b * windows, len, j, 3]);
    let speed = cut.powi_scalar(2).sum_dim(3).add_scalar(1e-10).sqrt().mul_scalar(fps);
    speed.mean_dim(1).reshape([b, windows * j])
}

/// Whether the band term is taken window by window over velocities of `len` frames: a window
/// of at least 4 frames has a bin above the band's edge at 15 fps; shorter, the whole phase.
fn band_windowed(cfg: &TrainSettings, len: usize) -> bool {
    let windows = cfg.band_prior_windows;
    cfg.band_prior_weight > 0.0 && windows > 1 && len / windows >= 4
}

/// The speed term of drawn against wanted speeds [B, G]: the mean L1 over groups and sequences.
fn speed_gap(drawn: Tensor<2>, wanted: Tensor<2>) -> Tensor<1> {
    (drawn - wanted).abs().mean()
}

/// The speed term where the trial is still: the L1 of drawn against wanted speeds [B, G]
/// (`windowed_speed`'s window-major groups) over only the groups whose wanted speed is under
/// `below` (m/s), their mean (0 where none is); `body`: over the windows where the body's mean
/// speed over its joints is under it, every joint of them. Asked everywhere, the term let a
/// shake's tremor go for a drift at the same mean speed (session 39's speed candidate: shake
/// 0.00); asked joint by joint, the shake went too (session 40: its trials' still joints).
fn still_speed_gap(drawn: Tensor<2>, wanted: Tensor<2>, below: f32, body: bool) -> Tensor<1> {
    let still = if body {
        let [b, g] = wanted.dims();
        let j = crate::motion::skeleton::JOINT_COUNT;
        let w = g / j;
        let whole = wanted.clone().reshape([b, w, j]).mean_dim(2).lower_elem(below).float();
        whole.expand([b, w, j]).reshape([b, g])
    } else {
        wanted.clone().lower_elem(below).float()
    };
    let count = still.clone().sum().clamp_min(1.0);
    ((drawn - wanted).abs() * still).sum() / count
}

/// The mean L1 between a velocity spectrum and the trials'.
fn spectrum_distance(spectrum: Tensor<3>, trials: &Tensor<3>) -> Tensor<1> {
    (spectrum - trials.clone()).abs().mean()
}

/// Each sequence's velocity amplitude above `hz`: the root of the energy of a spectrum
/// [B, K, 3J] (taken over `len` frames at `fps`) in the bins above it, over all its channels
/// ([B, 1]) or, `per_joint`, over each joint's three ([B, J]). Not a share of the whole: a
/// share is met by any jitter large enough, and session 34's candidate with it shook every word
/// of the glitch (docs/choosing-the-model.md).
fn band_amplitude(spectrum: Tensor<3>, len: usize, fps: f32, hz: f32, per_joint: bool) -> Tensor<2> {
    let [b, k, c] = spectrum.dims();
    let hi: Vec<f32> = (0..k).map(|f| f32::from(u8::from(f as f32 * fps / len as f32 > hz))).collect();
    let hi = Tensor::<1>::from_floats(hi.as_slice(), &spectrum.device());
    if per_joint {
        let energy = spectrum.powi_scalar(2).reshape([b, k, c / 3, 3]).sum_dim(3).reshape([b, k, c / 3]);
        let hi = hi.unsqueeze_dim::<2>(0).unsqueeze_dim::<3>(2);
        (energy * hi).sum_dim(1).add_scalar(1e-8).sqrt().reshape([b, c / 3])
    } else {
        let energy = spectrum.powi_scalar(2).sum_dim(2).reshape([b, k]);
        (energy * hi.unsqueeze_dim::<2>(0)).sum_dim(1).add_scalar(1e-8).sqrt()
    }
}

/// The band term of drawn against wanted amplitudes [B, G]: per sequence the sum over its G
/// groups of their L1, or with `floor` of only what the drawn lack; the mean over sequences.
fn band_gap(drawn: Tensor<2>, wanted: Tensor<2>, floor: bool) -> Tensor<1> {
    let gap = wanted - drawn;
    let gap = if floor { gap.clamp_min(0.0) } else { gap.abs() };
    gap.sum_dim(1).mean()
}

/// Where a step's dropout masks come from: Burn's one generator, shared by every thread, so
/// each transformer call that draws holds [`DRAWS`] and first re-seeds it from the step's own
/// stream (see [`train`]).
pub struct Draws<'a> {
    device: &'a Device,
    stream: Rng,
}

impl<'a> Draws<'a> {
    pub fn new(device: &'a Device, stream: Rng) -> Self {
        Self { device, stream }
    }

    /// Runs `f` (a call that draws) alone among the threads, from the stream's next seed.
    fn hold<T>(&mut self, f: impl FnOnce() -> T) -> T {
        // A poisoned lock only says another worker panicked; that panic ends the run where
        // the workers are joined.
        let _turn = DRAWS.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        self.device.seed(self.stream.next_u64());
        f()
    }
}

/// `f` under `draws`' turn where there is one (dropout above 0), else as it is.
fn drawing<T>(draws: &mut Option<&mut Draws>, f: impl FnOnce() -> T) -> T {
    match draws {
        Some(d) => d.hold(f),
        None => f(),
    }
}

/// Reconstructs a batch through one phase's pair and scores it. `rng` draws the latent noise;
/// `draws`, where the model has dropout, orders its masks.
#[allow(clippy::too_many_arguments)]
pub fn batch_loss(
    phase: &super::model::PhaseVae,
    extras: &PhaseExtras,
    b: &Batch,
    cfg: &TrainSettings,
    uses_initial: bool,
    rng: &mut Rng,
    mut draws: Option<&mut Draws>,
) -> Losses {
    let (critics, skin) = (&extras.critics, extras.skin);
    let latent = drawing(&mut draws, || phase.encoder.encode(b.frames.clone(), b.pad.clone(), &b.labels));
    let z = reparameterise_with(&latent, rng);
    let initial = uses_initial.then(|| b.initial.clone());
    let recon = drawing(&mut draws, || phase.decoder.decode(z, &b.labels, initial, b.pad.clone()));
    let valid2 = b.pad.clone().bool_not().float();
    let valid = valid2.clone().unsqueeze_dim::<3>(2);
    let params = ((recon.clone() - b.frames.clone()).powi_scalar(2) * valid.clone()).sum()
        / valid.clone().sum().mul_scalar(FEATURES as f32);
    let terms =
        latent.logvar.clone().add_scalar(1.0) - latent.mu.clone().powi_scalar(2) - latent.logvar.exp();
    let kl = if cfg.kl_sum { terms.sum() } else { terms.mean() }.mul_scalar(-0.5);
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
    // Forward kinematics once per sequence: the joints (on the reference skeleton) and the
    // skin (on the body) share the rotation chain.
    // The terms on the prior's draws that compare their joints' motion with the trials'.
    let prior_spectra = cfg.spectrum_prior_weight > 0.0 || cfg.band_prior_weight > 0.0 || cfg.speed_prior_weight > 0.0;
    let needs_positions =
        cfg.joint_weight > 0.0 || cfg.spectrum_weight > 0.0 || cfg.feet_weight > 0.0 || prior_spectra;
    let needs_chain = needs_positions || skin.is_some();
    let chains = needs_chain.then(|| {
        (
            super::kinematics::Chain::with(recon.clone(), cfg.broadcast_kinematics),
            super::kinematics::Chain::with(b.frames.clone(), cfg.broadcast_kinematics),
        )
    });
    let (mut joints, mut spectrum, mut feet) = (0.0, 0.0, 0.0);
    // The trials' velocities and, where a term reads it, their spectrum (with its bases), for
    // the prior's spectrum, band and speed terms below.
    let mut trial_motion = None;
    if let Some((got_chain, want_chain)) = chains.as_ref().filter(|_| needs_positions) {
        // The body, not just its parameters: world joint positions of both sequences.
        let rest = crate::motion::kinematics::RestSkeleton::reference();
        let got = Tensor::stack::<4>(got_chain.positions(&rest), 2);
        let want = Tensor::stack::<4>(want_chain.positions(&rest), 2);
        if cfg.joint_weight > 0.0 {
            let valid4 = valid.clone().unsqueeze_dim::<4>(3);
            let j = ((got.clone() - want.clone()).powi_scalar(2) * valid4.clone()).sum()
                / valid4.sum().mul_scalar((crate::motion::skeleton::JOINT_COUNT * 3) as f32);
            joints = j.clone().into_scalar();
            total = total + j.mul_scalar(cfg.joint_weight);
        }
        if cfg.feet_weight > 0.0 {
            let f = planted_feet(got.clone(), want.clone(), &valid2, &rest, extras.fps);
            feet = f.clone().into_scalar();
            total = total + f.mul_scalar(cfg.feet_weight);
        }
        let [bb, tt, _, _] = got.dims();
        // Once for every term that reads them; the spectrum only where one reads it (the
        // windowed band and the speed terms read the velocities alone).
        let trials = ((cfg.spectrum_weight > 0.0 || prior_spectra) && tt > 2).then(|| {
            let vel = velocities(want, valid2.clone());
            let spectra = cfg.spectrum_weight > 0.0
                || cfg.spectrum_prior_weight > 0.0
                || (cfg.band_prior_weight > 0.0 && !band_windowed(cfg, tt - 1));
            let spectrum = spectra.then(|| {
                let bases = dft_bases(bb, tt - 1, &got.device());
                let of_trials = magnitude_spectrum(vel.clone(), &bases);
                (bases, of_trials)
            });
            (spectrum, vel)
        });
        if let Some((bases, of_trials)) = trials.as_ref().and_then(|t| t.0.as_ref()).filter(|_| cfg.spectrum_weight > 0.0) {
            // How much each joint moves at each frequency, whatever the timing: L2 alone is
            // best served by the mean of takes whose tremors and stings fall at different
            // times, which is no tremor and no sting.
            let sp = spectrum_distance(velocity_spectrum(got, valid2.clone(), bases), of_trials);
            spectrum = sp.clone().into_scalar();
            total = total + sp.mul_scalar(cfg.spectrum_weight);
        }
        trial_motion = trials.filter(|_| prior_spectra);
    }
    let (mut vertices, mut floor) = (0.0, 0.0);
    if let (Some(skin), Some((got_chain, want_chain)), true) =
        (skin, chains.as_ref(), cfg.vertex_weight > 0.0 || cfg.floor_weight > 0.0)
    {
        // And the skin: a sample of vertices, skinned from both sequences.
        let got = skin.skin_chain(got_chain);
        let valid4 = valid.clone().unsqueeze_dim::<4>(3);
        if cfg.vertex_weight > 0.0 {
            let want = skin.skin_chain(want_chain);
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
    let mut critic_loss = 0.0;
    let reads = !critics.is_empty() && cfg.critic_weight > 0.0;
    let ending = extras
        .ending
        .filter(|_| cfg.ending_weight > 0.0 || cfg.ending_low_weight > 0.0 || cfg.ending_side_weight > 0.0);
    // Falls drawn from the prior, as generation draws them: what the label, limit and ending
    // terms look at.
    let [bb, d] = latent.mu.dims();
    let sampled = (reads || cfg.limit_weight > 0.0 || ending.is_some() || cfg.floor_prior_weight > 0.0 || prior_spectra)
        .then(|| {
        let eps: Vec<f32> = (0..bb * d).map(|_| rng.gauss()).collect();
        let z = Tensor::<2>::from_data(TensorData::new(eps, [bb, d]), &b.frames.device());
        // From where generation starts the phase, once the run has drawn it (exposure).
        let start = uses_initial.then(|| b.drawn_initial.clone());
        drawing(&mut draws, || phase.decoder.decode(z, &b.labels, start, b.pad.clone()))
    });
    let (mut limits, mut ending_loss, mut ending_low, mut ending_side_loss) = (0.0, 0.0, 0.0, 0.0);
    let mut floor_prior = 0.0;
    // One rotation chain for all these terms (the floor's, with `floor_prior_every` set,
    // reads heights its own way).
    let whole_floor = cfg.floor_prior_weight > 0.0 && cfg.floor_prior_every == 0;
    let chain = sampled
        .as_ref()
        .filter(|_| cfg.limit_weight > 0.0 || ending.is_some() || whole_floor || prior_spectra)
        .map(|s| super::kinematics::Chain::with(s.clone(), cfg.broadcast_kinematics));
    // Their joints on the reference skeleton, once, for the ending's speed and the spectrum.
    let speed_ending = ending.is_some() && cfg.ending_weight > 0.0;
    let prior_joints = chain
        .as_ref()
        .filter(|c| (speed_ending && c.local.dims()[1] > 1) || prior_spectra)
        .map(|c| Tensor::stack::<4>(c.positions(&crate::motion::kinematics::RestSkeleton::reference()), 2));
    let (mut spectrum_prior_loss, mut band_prior, mut speed_prior) = (0.0, 0.0, 0.0);
    if let (Some(got), Some((trial_spectrum, trial_vel))) =
        (prior_joints.as_ref().filter(|_| prior_spectra), trial_motion.as_ref())
    {
        let len = got.dims()[1] - 1;
        let windows = cfg.band_prior_windows;
        let windowed = band_windowed(cfg, len);
        // The draws' velocities and, where a term reads it, their spectrum (taken where the
        // trials' is): once for every term.
        let drawn_vel = velocities(got.clone(), valid2.clone());
        let needs_spectrum = cfg.spectrum_prior_weight > 0.0 || (cfg.band_prior_weight > 0.0 && !windowed);
        let drawn = trial_spectrum
            .as_ref()
            .filter(|_| needs_spectrum)
            .map(|(bases, of_trials)| (magnitude_spectrum(drawn_vel.clone(), bases), of_trials));
        if let Some((drawn, of_trials)) = drawn.as_ref().filter(|_| cfg.spectrum_prior_weight > 0.0) {
            // A fall drawn for a shake should tremble as the trial did, whenever it does.
            let sp = spectrum_distance(drawn.clone(), of_trials);
            spectrum_prior_loss = sp.clone().into_scalar();
            total = total + sp.mul_scalar(cfg.spectrum_prior_weight);
        }
        if cfg.speed_prior_weight > 0.0 {
            // As fast as the trial, joint by joint and stretch by stretch, whatever the
            // frequency: a freeze still where the trial is, a fast glitch fast; with a still
            // bound, as still as the trial where it is still, and nothing asked elsewhere.
            let drawn_speed = windowed_speed(drawn_vel.clone(), cfg.speed_prior_windows, extras.fps);
            let trial_speed = windowed_speed(trial_vel.clone(), cfg.speed_prior_windows, extras.fps);
            let sp = match cfg.speed_prior_still_below {
                below if below > 0.0 => {
                    still_speed_gap(drawn_speed, trial_speed, below, cfg.speed_prior_still_body)
                }
                _ => speed_gap(drawn_speed, trial_speed),
            };
            speed_prior = sp.clone().into_scalar();
            total = total + sp.mul_scalar(cfg.speed_prior_weight);
        }
        if cfg.band_prior_weight > 0.0 {
            // As much motion in the tremor's band as the trial had, at whichever frequencies
            // of the band, and no more.
            let hz = crate::dataset::check::SHAKE_BAND_HZ;
            let per_joint = cfg.band_prior_per_joint;
            let (drawn, wanted) = match drawn {
                Some((drawn, of_trials)) if !windowed => (
                    band_amplitude(drawn, len, extras.fps, hz, per_joint),
                    band_amplitude(of_trials.clone(), len, extras.fps, hz, per_joint),
                ),
                _ => (
                    windowed_band_amplitude(drawn_vel, windows, extras.fps, hz, per_joint),
                    windowed_band_amplitude(trial_vel.clone(), windows, extras.fps, hz, per_joint),
                ),
            };
            let bp = band_gap(drawn, wanted, cfg.band_prior_floor);
            band_prior = bp.clone().into_scalar();
            total = total + bp.mul_scalar(cfg.band_prior_weight);
        }
    }
    // And one skinning of them, for the terms that look at the body's height: each frame's
    // pelvis and lowest vertex [B, T], on the skin's body.
    let lying = ending.is_some() && cfg.ending_low_weight > 0.0;
    let heights = chain.as_ref().zip(skin).filter(|_| lying || whole_floor).map(|(chain, skin)| {
        let joints = chain.positions(skin.rest());
        let skinned = skin.skin_posed(chain, &joints);
        let [bb, tt, _] = joints[0].dims();
        let pelvis = joints[0].clone().slice(s![.., .., 1..2]).reshape([bb, tt]);
        let lowest = skinned.slice(s![.., .., .., 1..2]).min_dim(2).reshape([bb, tt]);
        (pelvis, lowest)
    });
    if let (Some(sampled), Some(skin), true) = (sampled.as_ref(), skin, cfg.floor_prior_weight > 0.0) {
        // Nor do the prior's falls go through the floor: what generation draws, unlike the
        // posterior path's floor term. Without `floor_prior_every`, through the whole skin, as
        // the configs before it were trained (their weights stay reproducible).
        let (lowest, valid) = match (cfg.floor_prior_every, heights.as_ref()) {
            (0, Some((_, lowest))) => (lowest.clone(), valid2.clone()),
            (1, _) => (skin.lowest(sampled.clone()), valid2.clone()),
            (every, _) => {
                let frames: Vec<i64> = (0..sampled.dims()[1] as i64).step_by(every.max(1)).collect();
                let n = frames.len();
                let frames = Tensor::<1, Int>::from_data(TensorData::new(frames, [n]), &sampled.device());
                (skin.lowest(sampled.clone().select(1, frames.clone())), valid2.clone().select(1, frames))
            }
        };
        let f = below_floor(lowest, valid);
        floor_prior = f.clone().into_scalar();
        total = total + f.mul_scalar(cfg.floor_prior_weight);
    }
    if let Some(chain) = chain.as_ref().filter(|_| cfg.limit_weight > 0.0) {
        // Within the body's range: the data always is, and the label loss alone pushes some
        // joints past it to make a word read.
        let l = (super::kinematics::limit_excess(&chain.local) * valid2.clone()).sum()
            / valid2.clone().sum().clamp_min(1.0);
        limits = l.clone().into_scalar();
        total = total + l.mul_scalar(cfg.limit_weight);
    }
    if let (Some(chain), Some(e)) = (chain.as_ref(), ending) {
        // Every trial ends lying still; the prior's falls should too, whatever their words.
        if let (true, Some((pelvis, lowest)), Some(skin)) = (lying, heights, skin) {
            // And down: a fall that stops before it is down is still too. The pelvis is taken
            // on the skin's body, above its lowest vertex where that is below the floor: the
            // settling step raises such a body, so sinking would not make it lie.
            let h = ending_height(pelvis, lowest, &b.lengths, skin.rest().pelvis_height());
            ending_low = h.clone().into_scalar();
            total = total + h.mul_scalar(cfg.ending_low_weight);
        }
        if let (true, Some(side)) = (cfg.ending_side_weight > 0.0, e.side) {
            // And on the side the words ask: the lying term alone laid every fall on one side.
            let [bb, tt, _, _, _] = chain.local.dims();
            let root = chain.local.clone().slice(s![.., .., 0..1, .., ..]).reshape([bb, tt, 3, 3]);
            let h = ending_side(root, &b.labels, &b.lengths, side);
            ending_side_loss = h.clone().into_scalar();
            total = total + h.mul_scalar(cfg.ending_side_weight);
        }
        if let Some(pos) = prior_joints.filter(|_| cfg.ending_weight > 0.0 && chain.local.dims()[1] > 1) {
            let s = ending_speed(pos, &b.lengths, e);
            ending_loss = s.clone().into_scalar();
            total = total + s.mul_scalar(cfg.ending_weight);
        }
    }
    if let Some(sampled) = sampled.filter(|_| reads) {
        // They should read as their labels to the critics (frozen: only the decoder learns
        // from this term). Several critics of other seeds leave less to exploit in any one of
        // them (`generate-check --critic` reads a model's falls with a critic it never
        // trained against).
        let ce = nn::loss::CrossEntropyLossConfig::new().init(&b.frames.device());
        let mut acc: Option<Tensor<1>> = None;
        for critic in critics {
            for (g, l) in critic.logits(sampled.clone(), b.pad.clone()).into_iter().enumerate() {
                let target = b.labels.clone().slice(s![.., g..g + 1]).reshape([bb]);
                let term = ce.forward(l, target);
                acc = Some(match acc {
                    Some(a) => a + term,
                    None => term,
                });
            }
        }
        if let Some(c) = acc {
            let c = c.div_scalar(critics.len() as f32);
            critic_loss = c.clone().into_scalar();
            total = total + c.mul_scalar(cfg.critic_weight);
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
        spectrum,
        critic: critic_loss,
        limits,
        ending: ending_loss,
        ending_low,
        ending_side: ending_side_loss,
        feet,
        floor_prior,
        spectrum_prior: spectrum_prior_loss,
        band_prior,
        speed_prior,
        total,
    }
}

/// Held by a transformer call of a training step while it draws from Burn's shared generator
/// (see [`train`]).
static DRAWS: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The phases' optimiser states at a checkpoint: Burn's burn-pack record of each, in phase
/// order (`weights::optimizer_states_bytes` keeps them in a file).
pub type OptimizerStates = Vec<Vec<u8>>;

/// The optimiser every phase trains with.
pub fn optimizer() -> burn::optim::ModuleOptimizer {
    AdamConfig::new().with_epsilon(1e-8).init()
}

/// Where a run starts and what it does between epochs.
pub struct Hooks<'a> {
    /// The first epoch to run (0 for a fresh run; a checkpoint's epoch when resuming).
    pub first_epoch: usize,
    /// The phases' optimisers to go on with, one a phase (a checkpoint's states, loaded into
    /// [`optimizer`]s); empty: fresh ones.
    pub optimizers: Vec<burn::optim::ModuleOptimizer>,
    /// Whether the model draws random numbers in its forward pass (dropout above 0): then each
    /// step's transformer calls re-seed Burn's generator under a lock, so that a run does not
    /// depend on the order its phases' threads ran in.
    pub dropout: bool,
    /// How many worker threads share the phases (at most one a phase); None: as many as cores.
    pub workers: Option<usize>,
    /// The epoch to stop before (None: the run's last). The learning rate follows the whole
    /// run's schedule, so a run stopped and given back its model and optimisers (the returned
    /// ones) from there goes on as if it had not stopped.
    pub until: Option<usize>,
    /// Sees each epoch's row.
    pub progress: &'a mut dyn FnMut(&LogRow),
    /// Called every `checkpoint_every` epochs with the model (off the autodiff device), the
    /// epochs done and the phases' optimiser states (burn-pack records, one a phase; empty
    /// where one could not be saved: a run resumed from it restarts Adam's moments).
    pub checkpoint: &'a mut dyn FnMut(&FallVae, usize, OptimizerStates),
}

/// Sums of one phase's loss terms over an epoch.
#[derive(Clone, Copy, Default)]
struct Sums {
    params: f32,
    kl: f32,
    initial: f32,
    joints: f32,
    vertices: f32,
    floor: f32,
    initial_vertices: f32,
    spectrum: f32,
    critic: f32,
    limits: f32,
    ending: f32,
    ending_low: f32,
    ending_side: f32,
    feet: f32,
    floor_prior: f32,
    spectrum_prior: f32,
    band_prior: f32,
    speed_prior: f32,
    steps: usize,
}

impl Sums {
    fn add(&mut self, l: &Losses) {
        self.merge(&Sums {
            params: l.params,
            kl: l.kl,
            initial: l.initial,
            joints: l.joints,
            vertices: l.vertices,
            floor: l.floor,
            initial_vertices: l.initial_vertices,
            spectrum: l.spectrum,
            critic: l.critic,
            limits: l.limits,
            ending: l.ending,
            ending_low: l.ending_low,
            ending_side: l.ending_side,
            feet: l.feet,
            floor_prior: l.floor_prior,
            spectrum_prior: l.spectrum_prior,
            band_prior: l.band_prior,
            speed_prior: l.speed_prior,
            steps: 1,
        });
    }

    fn merge(&mut self, o: &Sums) {
        self.params += o.params;
        self.kl += o.kl;
        self.initial += o.initial;
        self.joints += o.joints;
        self.vertices += o.vertices;
        self.floor += o.floor;
        self.initial_vertices += o.initial_vertices;
        self.spectrum += o.spectrum;
        self.critic += o.critic;
        self.limits += o.limits;
        self.ending += o.ending;
        self.ending_low += o.ending_low;
        self.ending_side += o.ending_side;
        self.feet += o.feet;
        self.floor_prior += o.floor_prior;
        self.spectrum_prior += o.spectrum_prior;
        self.band_prior += o.band_prior;
        self.speed_prior += o.speed_prior;
        self.steps += o.steps;
    }
}

/// What a phase's thread reports after each epoch: its sums and, at checkpoints, its pair and
/// its optimiser's state (None if it could not be saved).
struct EpochReport {
    epoch: usize,
    phase: usize,
    sums: Sums,
    snapshot: Option<(super::model::PhaseVae, Option<Vec<u8>>)>,
}

/// One phase's training, a step at a time: whichever worker thread is free runs its next step.
struct PhaseRun<'a> {
    p: usize,
    pair: Option<super::model::PhaseVae>,
    optim: burn::optim::ModuleOptimizer,
    samples: &'a [PhaseSample],
    /// The run's settings as this phase trains with them (`TrainSettings::in_phase`).
    settings: TrainSettings,
    extras: PhaseExtras<'a>,
    /// The epoch under way (`cfg.epochs`: done) and, within it, the batches' order, the next
    /// batch, the epoch's streams and sums.
    epoch: usize,
    order: Vec<usize>,
    step: usize,
    rng: Rng,
    draws: Rng,
    sums: Sums,
    /// Whether a step has run: Burn makes a parameter's first values when it is first used,
    /// from its one generator, so the first step takes its turns even without dropout.
    stepped: bool,
}

impl<'a> PhaseRun<'a> {
    fn start_epoch(&mut self, cfg: &TrainSettings, epoch: usize) {
        self.epoch = epoch;
        self.step = 0;
        self.sums = Sums::default();
        if epoch < cfg.epochs {
            let p = self.p;
            self.rng = Rng::new(cfg.seed).fork(&format!("epoch {epoch} phase {p}"));
            self.draws = Rng::new(cfg.seed).fork(&format!("draws epoch {epoch} phase {p}"));
            self.order = self.rng.permutation(self.samples.len());
        }
    }

    fn finished(&self, until: usize) -> bool {
        self.epoch >= until
    }

    /// How far along the run is, in epochs (every phase runs the same ones): who runs next.
    fn progress(&self, cfg: &TrainSettings) -> f64 {
        self.epoch as f64 + (self.step * cfg.batch.max(1)) as f64 / self.order.len().max(1) as f64
    }

    /// Runs the epoch's next batch; at the epoch's end, the report to send.
    fn step(&mut self, ctx: &StepContext) -> Option<EpochReport> {
        let cfg = ctx.cfg;
        let batch_size = cfg.batch.max(1);
        let chunk = &self.order[self.step * batch_size..((self.step + 1) * batch_size).min(self.order.len())];
        let owned: Vec<PhaseSample> = chunk
            .iter()
            .map(|&i| {
                let s = &self.samples[i];
                if cfg.augment { (ctx.augment)(s, &mut self.rng).unwrap_or_else(|| s.clone()) } else { s.clone() }
            })
            .collect();
        let refs: Vec<&PhaseSample> = owned.iter().collect();
        let b = batch(&refs, ctx.device);
        let pair = self.pair.take().expect("a phase's model is there between its steps");
        let mut draws = (ctx.dropout || !self.stepped)
            .then(|| Draws::new(ctx.device, self.draws.fork(&format!("step {}", self.step))));
        self.stepped = true;
        let losses =
            batch_loss(&pair, &self.extras, &b, &self.settings, ctx.uses_initial, &mut self.rng, draws.as_mut());
        let grads = GradientsParams::from_grads(losses.total.backward(), &pair);
        let pair = self.optim.step(learning_rate(cfg, self.epoch), pair, grads);
        self.sums.add(&losses);
        self.step += 1;
        if self.step * batch_size < self.order.len() {
            self.pair = Some(pair);
            return None;
        }
        let epoch = self.epoch;
        let due = cfg.checkpoint_every > 0 && (epoch + 1).is_multiple_of(cfg.checkpoint_every) && epoch + 1 < cfg.epochs;
        let report = EpochReport { epoch, phase: self.p, sums: self.sums, snapshot: due.then(|| (pair.valid(), self.optim.into_bytes().ok().map(|b| b.to_vec()))) };
        self.pair = Some(pair);
        self.start_epoch(cfg, epoch + 1);
        Some(report)
    }
}

/// What every phase's step reads.
struct StepContext<'a> {
    cfg: &'a TrainSettings,
    device: &'a Device,
    augment: &'a (dyn Fn(&PhaseSample, &mut Rng) -> Option<PhaseSample> + Sync),
    uses_initial: bool,
    dropout: bool,
    /// The epoch the workers stop before (`Hooks::until`).
    until: usize,
}

/// Trains `model` on per-phase sample lists (`phases[p]` holds phase p's samples).
/// `augment(sample, rng)` may give an augmented copy. Under teacher forcing the phases do not
/// depend on each other, so they train side by side, each with its own optimiser and its own
/// random streams per epoch, and a resumed run given its checkpoint's optimisers
/// (`hooks.optimizers`) goes on exactly as an uninterrupted one would. As many worker threads as there are cores (Burn's CPU
/// backend keeps one core busy a thread at these sizes), at most one a phase, each taking the
/// step of whichever free phase is least far along: a thread a phase left a core idle once
/// the shorter phases had finished (the last 13 minutes of the page's run,
/// docs/train-weights-cpu-before.svg), where no phase is left to run alone. Dropout draws its masks
/// from Burn's one generator, shared by every thread: with `hooks.dropout`, each transformer
/// call of a step (the encoder, the decoder on the posterior's latent and on the prior's) holds
/// [`DRAWS`] and first re-seeds the generator from the seed, the phase, the epoch, the step and
/// the call, so the masks, like the batches, do not depend on which thread ran what when. Only
/// those calls take turns: a lock over the whole forward pass (kinematics and skinning too)
/// kept the workers queueing, about 80% of both cores (the page's run of 2026-12-18, 3,139 s).
/// A phase's first step takes them turns even without dropout: Burn makes each parameter's
/// first values from that generator when the parameter is first used, inside those calls.
/// (Checked on Burn's CPU backend, burn-flex, where a random tensor is drawn when asked for.)
#[allow(clippy::too_many_arguments)]
pub fn train(
    model: FallVae,
    phases: &[Vec<PhaseSample>],
    cfg: &TrainSettings,
    uses_initial: bool,
    device: &Device,
    augment: &(dyn Fn(&PhaseSample, &mut Rng) -> Option<PhaseSample> + Sync),
    extras: Extras,
    hooks: Hooks,
) -> (FallVae, Vec<LogRow>, Vec<burn::optim::ModuleOptimizer>) {
    let mut log = Vec::new();
    let until = hooks.until.unwrap_or(cfg.epochs).min(cfg.epochs);
    let epochs = hooks.first_epoch..until;
    device.seed(Rng::new(cfg.seed).fork("device").next_u64());
    let (tx, rx) = std::sync::mpsc::channel::<EpochReport>();
    let phase_count = model.phases.len();
    let ctx = StepContext { cfg, device, augment, uses_initial, dropout: hooks.dropout, until };
    let mut optimizers = hooks.optimizers.into_iter();
    let runs: Vec<PhaseRun> = model
        .phases
        .into_iter()
        .enumerate()
        .map(|(p, pair)| {
            let samples = &phases[p];
            let mut run = PhaseRun {
                p,
                pair: Some(pair),
                optim: optimizers.next().unwrap_or_else(optimizer),
                samples,
                extras: extras.phase(p, phase_count),
                settings: cfg.in_phase(extras.phase_names.get(p).map(String::as_str)),
                epoch: 0,
                order: Vec::new(),
                step: 0,
                rng: Rng::new(0),
                draws: Rng::new(0),
                sums: Sums::default(),
                stepped: false,
            };
            // A phase without samples has nothing to train.
            run.start_epoch(cfg, if samples.is_empty() { cfg.epochs } else { epochs.start });
            run
        })
        .collect();
    // Each phase's run sits in its slot while no worker has it (None while one does).
    let slots = std::sync::Mutex::new(runs.into_iter().map(Some).collect::<Vec<_>>());
    let returned = std::sync::Condvar::new();
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    let workers = hooks.workers.unwrap_or(cores).min(phase_count).max(1);
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                let tx = tx.clone();
                let (slots, returned, ctx) = (&slots, &returned, &ctx);
                scope.spawn(move || {
                    let lock = || slots.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                    loop {
                        let mut run = {
                            let mut held = lock();
                            loop {
                                let next = held
                                    .iter()
                                    .enumerate()
                                    .filter_map(|(i, r)| r.as_ref().filter(|r| !r.finished(ctx.until)).map(|r| (i, r.progress(ctx.cfg))))
                                    .min_by(|a, b| a.1.total_cmp(&b.1));
                                if let Some((i, _)) = next {
                                    break held[i].take().expect("a free slot holds its run");
                                }
                                // Nothing free: done when no phase is left to run anywhere.
                                let busy = held.iter().any(Option::is_none);
                                if !busy {
                                    return;
                                }
                                held = returned.wait(held).unwrap_or_else(std::sync::PoisonError::into_inner);
                            }
                        };
                        let report = run.step(ctx);
                        let p = run.p;
                        lock()[p] = Some(run);
                        returned.notify_all();
                        if let Some(r) = report
                            && tx.send(r).is_err()
                        {
                            return;
                        }
                    }
                })
            })
            .collect();
        drop(tx);
        let count = phase_count;
        // A short phase's thread runs ahead: its reports for later epochs wait here.
        let mut early: Vec<EpochReport> = Vec::new();
        let mut start = std::time::Instant::now();
        for epoch in epochs.clone() {
            let mut sums = vec![Sums::default(); count];
            let mut snapshots: Vec<Option<(super::model::PhaseVae, Option<Vec<u8>>)>> =
                (0..count).map(|_| None).collect();
            let mut heard = 0;
            while heard < count {
                let r = match early.iter().position(|r| r.epoch == epoch) {
                    Some(i) => early.swap_remove(i),
                    None => match rx.recv() {
                        Ok(r) if r.epoch == epoch => r,
                        Ok(r) => {
                            early.push(r);
                            continue;
                        }
                        Err(_) => break,
                    },
                };
                sums[r.phase] = r.sums;
                snapshots[r.phase] = r.snapshot;
                heard += 1;
            }
            // Summed in phase order, not in the order the reports came: floating-point sums
            // differ in their last bits with the order, and the log is compared bit for bit.
            let mut total = Sums::default();
            for s in &sums {
                total.merge(s);
            }
            let k = total.steps.max(1) as f32;
            let row = LogRow {
                epoch: epoch + 1,
                params: total.params / k,
                kl: total.kl / k,
                initial: total.initial / k,
                joints: total.joints / k,
                vertices: total.vertices / k,
                floor: total.floor / k,
                initial_vertices: total.initial_vertices / k,
                spectrum: total.spectrum / k,
                critic: total.critic / k,
                limits: total.limits / k,
                ending: total.ending / k,
                ending_low: total.ending_low / k,
                ending_side: total.ending_side / k,
                feet: total.feet / k,
                floor_prior: total.floor_prior / k,
                spectrum_prior: total.spectrum_prior / k,
                band_prior: total.band_prior / k,
                speed_prior: total.speed_prior / k,
                steps_per_s: total.steps as f32 / start.elapsed().as_secs_f32().max(1e-6),
            };
            start = std::time::Instant::now();
            (hooks.progress)(&row);
            log.push(row);
            if snapshots.iter().all(Option::is_some) {
                let (phases, states): (Vec<_>, Vec<_>) = snapshots.into_iter().flatten().unzip();
                let states = states.into_iter().collect::<Option<Vec<_>>>().unwrap_or_default();
                (hooks.checkpoint)(&FallVae { phases }, epoch + 1, states);
            }
        }
        for h in handles {
            h.join().expect("a training worker panicked");
        }
    });
    let (trained, optimizers) = slots
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .into_iter()
        .map(|r| {
            let r = r.expect("every phase's run is back when the workers are done");
            (r.pair.expect("and its model"), r.optim)
        })
        .unzip();
    (FallVae { phases: trained }, log, optimizers)
}

/// Where one training step's time goes, in milliseconds, over `steps` steps of phase `p`:
/// augmenting the batch, stacking it into tensors, the forward pass with every loss, the
/// backward pass, Adam's step; and the forward pass again without the critic's and without
/// the spectrum's terms, so their share shows.
#[allow(clippy::too_many_arguments)]
pub fn profile(
    model: FallVae,
    samples: &[PhaseSample],
    p: usize,
    cfg: &TrainSettings,
    uses_initial: bool,
    device: &Device,
    augment: &(dyn Fn(&PhaseSample, &mut Rng) -> Option<PhaseSample> + Sync),
    extras: Extras,
    steps: usize,
) -> Vec<(&'static str, f64)> {
    let phase_count = model.phases.len();
    let mut pair = model.phases.into_iter().nth(p).expect("the phase exists");
    let phase_extras = extras.phase(p, phase_count);
    let mut optim = optimizer();
    let mut rng = Rng::new(cfg.seed).fork("profile");
    let mut t = [0.0f64; 7];
    let ms = |s: std::time::Instant| s.elapsed().as_secs_f64() * 1000.0;
    let no_critic = TrainSettings { critic_weight: 0.0, ..cfg.clone() };
    let no_spectrum = TrainSettings { spectrum_weight: 0.0, ..cfg.clone() };
    for step in 0..steps {
        let order = rng.permutation(samples.len());
        let chunk = &order[..cfg.batch.min(order.len())];
        let s = std::time::Instant::now();
        let owned: Vec<PhaseSample> = chunk
            .iter()
            .map(|&i| augment(&samples[i], &mut rng).unwrap_or_else(|| samples[i].clone()))
            .collect();
        let a = ms(s);
        let s = std::time::Instant::now();
        let refs: Vec<&PhaseSample> = owned.iter().collect();
        let b = batch(&refs, device);
        let bt = ms(s);
        let s = std::time::Instant::now();
        let losses = batch_loss(&pair, &phase_extras, &b, cfg, uses_initial, &mut rng, None);
        let f = ms(s);
        let s = std::time::Instant::now();
        let grads = GradientsParams::from_grads(losses.total.backward(), &pair);
        let bw = ms(s);
        let s = std::time::Instant::now();
        pair = optim.step(cfg.learning_rate, pair, grads);
        let o = ms(s);
        let s = std::time::Instant::now();
        let _ = batch_loss(&pair, &phase_extras, &b, &no_critic, uses_initial, &mut rng, None);
        let fc = ms(s);
        let s = std::time::Instant::now();
        let _ = batch_loss(&pair, &phase_extras, &b, &no_spectrum, uses_initial, &mut rng, None);
        let fs = ms(s);
        // The first step warms caches and allocators: left out.
        if step > 0 {
            for (x, v) in t.iter_mut().zip([a, bt, f, bw, o, fc, fs]) {
                *x += v / (steps - 1) as f64;
            }
        }
    }
    vec![
        ("augmentation (FFT perturbation, turn, floor and self-contact rejection)", t[0]),
        ("stacking the batch into tensors", t[1]),
        ("forward pass with every loss term", t[2]),
        ("backward pass", t[3]),
        ("Adam's step", t[4]),
        ("forward pass without the critic's term", t[5]),
        ("forward pass without the spectrum term", t[6]),
    ]
}

/// The learning rate of an epoch: a half cosine from the start rate to the final one.
pub fn learning_rate(cfg: &TrainSettings, epoch: usize) -> f64 {
    match cfg.final_learning_rate {
        Some(end) if cfg.epochs > 1 => cosine(cfg.learning_rate, end, cfg.epochs - 1, epoch),
        _ => cfg.learning_rate,
    }
}

/// Step `k` of Burn's cosine annealing from `start` to `end` over `steps` steps: the one
/// schedule that the model, the critic and the recognizer train with.
pub fn cosine(start: f64, end: f64, steps: usize, k: usize) -> f64 {
    use burn::lr_scheduler::cosine::CosineAnnealingLrSchedulerConfig;
    let mut s = CosineAnnealingLrSchedulerConfig::new(start, steps.max(1))
        .with_min_lr(end)
        .init()
        .unwrap_or_else(|e| panic!("a cosine from {start} to {end} over {steps} steps: {e}"));
    (0..=k).map(|_| s.step().base()).last().unwrap_or(start)
}

/// Held-out reconstruction: each sample through the encoder's mean and the decoder (with its
/// true initial pose), the mean distance of the 24 joints from where they should be, mm.
pub fn reconstruction_error_mm(model: &FallVae, phases: &[Vec<PhaseSample>], uses_initial: bool) -> f32 {
    let device = Device::flex();
    let rest = crate::motion::kinematics::RestSkeleton::reference();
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
            count += frames * crate::motion::skeleton::JOINT_COUNT;
        }
    }
    (sum / count.max(1) as f64 * 1000.0) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Burn's schedule gives the shipped models' half cosine to the last bit, so the weights
    /// trained before it reproduce.
    #[test]
    fn the_schedule_is_the_half_cosine_the_models_trained_with() {
        let (start, end, epochs) = (0.003f64, 0.0001f64, 300usize);
        for epoch in [0, 1, 37, 150, 298, 299] {
            let t = epoch as f64 / (epochs - 1) as f64;
            let closed = end + 0.5 * (start - end) * (1.0 + (std::f64::consts::PI * t).cos());
            assert_eq!(cosine(start, end, epochs - 1, epoch), closed, "epoch {epoch}");
        }
        assert_eq!(cosine(start, end, epochs - 1, epochs - 1), end);
    }

    /// The spectrum term ignores when a tremor happens but not whether it happens: a joint
    /// swinging at a bin's frequency reads the same whatever its phase, and nothing like
    /// standing still.
    #[test]
    fn the_velocity_spectrum_ignores_timing_but_not_motion() {
        let device = Device::flex();
        let (t, period) = (33usize, 8.0f32);
        let wave = |phase: f32| {
            let mut v = vec![0.0f32; t * 72];
            for i in 0..t {
                v[i * 72 + 3 * 20] = (std::f32::consts::TAU * i as f32 / period + phase).sin() * 0.05;
            }
            Tensor::<4>::from_data(TensorData::new(v, [1, t, 24, 3]), &device)
        };
        let valid = Tensor::<2>::ones([1, t], &device);
        let bases = dft_bases(1, t - 1, &device);
        let spec = |x: Tensor<4>| velocity_spectrum(x, valid.clone(), &bases);
        let a = spec(wave(0.0));
        let b = spec(wave(1.3));
        let still = spec(Tensor::<4>::zeros([1, t, 24, 3], &device));
        let shift: f32 = (a.clone() - b).abs().mean().into_scalar();
        let gone: f32 = (a - still).abs().mean().into_scalar();
        assert!(shift < 0.2 * gone, "timing moved the spectrum by {shift}, stillness by {gone}");
    }

    /// The band term's amplitude: a tremor reads the same at 5 Hz as at 6 Hz with the same
    /// velocity, twice as large reads twice as much (a share of the whole would not), and a
    /// slow sway adds next to nothing.
    #[test]
    fn the_band_amplitude_reads_a_tremor_whatever_its_frequency_in_the_band() {
        let device = Device::flex();
        let (t, fps) = (61usize, 15.0f32);
        let wave = |parts: &[(f32, f32)]| {
            let mut v = vec![0.0f32; t * 72];
            for i in 0..t {
                let s = i as f32 / fps;
                v[i * 72 + 3 * 20] =
                    parts.iter().map(|&(hz, a)| (std::f32::consts::TAU * hz * s).sin() * a).sum::<f32>();
            }
            Tensor::<4>::from_data(TensorData::new(v, [1, t, 24, 3]), &device)
        };
        let valid = Tensor::<2>::ones([1, t], &device);
        let bases = dft_bases(1, t - 1, &device);
        let amp = |parts: &[(f32, f32)]| -> f32 {
            band_amplitude(velocity_spectrum(wave(parts), valid.clone(), &bases), t - 1, fps, 4.0, false).into_scalar()
        };
        let (six, five) = (amp(&[(6.0, 0.02)]), amp(&[(5.0, 0.024)]));
        assert!((six - five).abs() < 0.15 * six, "a tremor at 6 Hz: {six}, at 5 Hz: {five}");
        let twice = amp(&[(6.0, 0.04)]);
        assert!((twice / six - 2.0).abs() < 0.2, "twice the tremor: {twice} against {six}");
        let sway = amp(&[(1.0, 0.1)]);
        assert!(sway < 0.1 * six, "a sway at 1 Hz: {sway}, the tremor {six}");
        let both = amp(&[(1.0, 0.1), (6.0, 0.02)]);
        assert!((both - six).abs() < 0.15 * six, "a sway with a tremor: {both}, the tremor alone {six}");
    }

    /// Per joint, the band's amplitude is each joint's own: a tremor of one joint reads at
    /// that joint alone, as over the whole body, and another joint's jitter does not meet a
    /// floor that asks for it.
    #[test]
    fn the_band_amplitude_per_joint_keeps_each_joint_apart() {
        let device = Device::flex();
        let (t, fps) = (61usize, 15.0f32);
        let tremor = |joint: usize, axis: usize| {
            let mut v = vec![0.0f32; t * 72];
            for i in 0..t {
                v[i * 72 + 3 * joint + axis] = (std::f32::consts::TAU * 6.0 * i as f32 / fps).sin() * 0.02;
            }
            Tensor::<4>::from_data(TensorData::new(v, [1, t, 24, 3]), &device)
        };
        let valid = Tensor::<2>::ones([1, t], &device);
        let bases = dft_bases(1, t - 1, &device);
        let amp = |pos, per_joint| band_amplitude(velocity_spectrum(pos, valid.clone(), &bases), t - 1, fps, 4.0, per_joint);
        let (wrist, whole) = (amp(tremor(20, 1), true), amp(tremor(20, 1), false));
        assert_eq!(wrist.dims(), [1, 24]);
        let per: Vec<f32> = wrist.clone().into_data().try_to_vec::<f32>().unwrap();
        let whole: f32 = whole.into_scalar();
        assert!((per[20] - whole).abs() < 1e-3 * whole, "the wrist alone {} against the whole {whole}", per[20]);
        assert!(per.iter().enumerate().all(|(j, &a)| j == 20 || a < 1e-3 * whole), "{per:?}");
        let knee = amp(tremor(4, 1), true);
        let asked: f32 = band_gap(knee.clone(), wrist.clone(), true).into_scalar();
        assert!((asked - whole).abs() < 1e-2 * whole, "a knee's jitter for a wrist's tremor: {asked} asked, {whole} lacked");
        let over_all: f32 = band_gap(amp(tremor(4, 1), false), amp(tremor(20, 1), false), true).into_scalar();
        assert!(over_all < 1e-2 * whole, "over the whole body the knee meets it: {over_all}");
    }

    /// One sequence of `t` frames [1, t, 24, 3] where only `joint`'s coordinate `axis` moves,
    /// to `f(frame)`.
    fn one_joint(t: usize, joint: usize, axis: usize, f: &dyn Fn(usize) -> f32, device: &Device) -> Tensor<4> {
        let mut v = vec![0.0f32; t * 72];
        for i in 0..t {
            v[i * 72 + 3 * joint + axis] = f(i);
        }
        Tensor::<4>::from_data(TensorData::new(v, [1, t, 24, 3]), device)
    }

    /// Window by window, one step does not stand for a tremor: a step at the phase's start
    /// scaled to the tremor's band amplitude over the whole phase meets the whole-phase floor,
    /// and leaves the windows after the first lacking all of theirs.
    #[test]
    fn the_band_floor_by_windows_asks_for_the_tremor_all_through() {
        let device = Device::flex();
        let (t, fps, joint) = (61usize, 15.0f32, 20usize);
        let series = |f: &dyn Fn(usize) -> f32| one_joint(t, joint, 0, f, &device);
        let valid = Tensor::<2>::ones([1, t], &device);
        let bases = dft_bases(1, t - 1, &device);
        let whole = |pos: Tensor<4>| band_amplitude(velocity_spectrum(pos, valid.clone(), &bases), t - 1, fps, 4.0, true);
        let by_windows = |pos: Tensor<4>| windowed_band_amplitude(velocities(pos, valid.clone()), 3, fps, 4.0, true);
        let tremor = series(&|i| (std::f32::consts::TAU * 6.0 * i as f32 / fps).sin() * 0.02);
        let unit: f32 = whole(series(&|i| f32::from(u8::from(i > 0)))).slice(s![.., joint..joint + 1]).into_scalar();
        let wanted: f32 = whole(tremor.clone()).slice(s![.., joint..joint + 1]).into_scalar();
        let step = series(&|i| if i > 0 { wanted / unit } else { 0.0 });
        let over_phase: f32 = band_gap(whole(step.clone()), whole(tremor.clone()), true).into_scalar();
        assert!(over_phase < 0.01 * wanted, "over the whole phase the step meets it: {over_phase} of {wanted}");
        let asked: Vec<f32> = by_windows(tremor.clone()).into_data().try_to_vec::<f32>().unwrap();
        assert_eq!(asked.len(), 3 * 24);
        let later: f32 = asked[24 + joint] + asked[48 + joint];
        let lacking: f32 = band_gap(by_windows(step), by_windows(tremor), true).into_scalar();
        assert!(lacking > 0.9 * later && later > 0.0, "by windows the step lacks {lacking}, the later windows' tremor {later}");
    }

    /// The speed term reads each joint's pace stretch by stretch: a joint moving 0.3 m a
    /// frame at 15 fps runs at 4.5 m/s in the windows it moves in and 0 where it is still, a
    /// still draw lacks the moving trial's speed in full, and the gap is the mean over joints,
    /// windows and sequences.
    #[test]
    fn the_speed_term_asks_for_the_trials_pace_stretch_by_stretch() {
        let device = Device::flex();
        let (t, fps, joint) = (31usize, 15.0f32, 7usize);
        let series = |f: &dyn Fn(usize) -> f32| one_joint(t, joint, 1, f, &device);
        let valid = Tensor::<2>::ones([1, t], &device);
        // Moving for the first 20 frames' velocities, then still: 10 frames a window of three.
        let moving = series(&|i| 0.3 * i.min(20) as f32);
        let still = series(&|_| 0.0);
        let speeds: Vec<f32> = windowed_speed(velocities(moving.clone(), valid.clone()), 3, fps)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        assert_eq!(speeds.len(), 3 * 24);
        let at = |w: usize| speeds[w * 24 + joint];
        // (Still reads as 1.5e-4 m/s: the square root's epsilon, the same in a draw and its trial.)
        assert!((at(0) - 4.5).abs() < 1e-3 && (at(1) - 4.5).abs() < 1e-3 && at(2).abs() < 1e-3, "{speeds:?}");
        assert!(speeds.iter().enumerate().all(|(k, &v)| k % 24 == joint || v.abs() < 1e-3), "{speeds:?}");
        let whole: f32 = windowed_speed(velocities(moving.clone(), valid.clone()), 0, fps).slice(s![.., joint..joint + 1]).into_scalar();
        assert!((whole - 3.0).abs() < 1e-3, "over the whole phase: 20 of 30 frames at 4.5 m/s: {whole}");
        let gap: f32 = speed_gap(
            windowed_speed(velocities(still, valid.clone()), 3, fps),
            windowed_speed(velocities(moving.clone(), valid.clone()), 3, fps),
        )
        .into_scalar();
        assert!((gap - 9.0 / 72.0).abs() < 1e-4, "two windows of 4.5 m/s lacked, over 72 groups: {gap}");
        let same: f32 = speed_gap(
            windowed_speed(velocities(moving.clone(), valid.clone()), 3, fps),
            windowed_speed(velocities(moving.clone(), valid.clone()), 3, fps),
        )
        .into_scalar();
        assert!(same.abs() < 1e-6, "{same}");
        // Where the trial is still only: 70 of its 72 groups (the other joints, and this one's
        // last window); a draw that wobbles this joint there at 0.15 m/s lacks that in one.
        let trial = windowed_speed(velocities(moving, valid.clone()), 3, fps);
        let fidget = series(&|i| 0.01 * (i % 2) as f32);
        let still_gap: f32 =
            still_speed_gap(windowed_speed(velocities(fidget.clone(), valid.clone()), 3, fps), trial.clone(), 0.02, false)
                .into_scalar();
        let wobble = 0.01 * fps;
        assert!((still_gap - wobble / 70.0).abs() < 1e-4, "a 0.15 m/s wobble in 1 of 70 still groups: {still_gap}");
        // Read on the body: its first two windows move (one joint of 24 at 4.5 m/s, 0.19 m/s
        // over the body), so only the last window's 24 groups are asked.
        let body_gap: f32 =
            still_speed_gap(windowed_speed(velocities(fidget, valid.clone()), 3, fps), trial.clone(), 0.02, true)
                .into_scalar();
        assert!((body_gap - wobble / 24.0).abs() < 1e-4, "a 0.15 m/s wobble in 1 of 24 still groups: {body_gap}");
        let still_draw: f32 = still_speed_gap(
            windowed_speed(velocities(series(&|_| 0.0), valid), 3, fps),
            trial,
            0.02,
            false,
        )
        .into_scalar();
        assert!(still_draw.abs() < 1e-4, "a still draw lacks the moving windows' pace, which it does not ask: {still_draw}");
    }

    /// The band term's floor asks nothing of a draw with more motion in the band than its
    /// trial, and as much as the two-sided L1 of one with less; per sequence it sums its groups.
    #[test]
    fn the_band_floor_asks_only_for_what_a_draw_lacks() {
        let device = Device::flex();
        let t = |v: &[f32]| Tensor::<1>::from_floats(v, &device).unsqueeze_dim::<2>(1);
        let gap = |drawn: &[f32], wanted: &[f32], floor: bool| -> f32 { band_gap(t(drawn), t(wanted), floor).into_scalar() };
        assert_eq!(gap(&[0.9, 0.5], &[0.3, 0.2], true), 0.0);
        assert!((gap(&[0.9, 0.5], &[0.3, 0.2], false) - 0.45).abs() < 1e-6);
        assert!((gap(&[0.1, 0.5], &[0.3, 0.2], true) - 0.1).abs() < 1e-6);
        assert!((gap(&[0.1, 0.0], &[0.3, 0.2], true) - gap(&[0.1, 0.0], &[0.3, 0.2], false)).abs() < 1e-6);
        let groups = |v: &[f32]| Tensor::<1>::from_floats(v, &device).reshape([2, 2]);
        let summed: f32 = band_gap(groups(&[0.0, 0.1, 0.5, 0.5]), groups(&[0.2, 0.3, 0.2, 0.2]), true).into_scalar();
        assert!((summed - 0.2).abs() < 1e-6, "two groups a sequence, (0.2 + 0.2 + 0 + 0) / 2: {summed}");
    }

    /// The prior's floor term: the centimetre under the floor is free, deeper is linear, and
    /// padded frames do not count.
    #[test]
    fn the_prior_floor_term_is_linear_past_a_centimetre() {
        let device = Device::flex();
        let lowest = Tensor::<2>::from_data(TensorData::new(vec![-0.005f32, -0.03, 0.1, -0.5], [1, 4]), &device);
        let valid = Tensor::<2>::from_data(TensorData::new(vec![1.0f32, 1.0, 1.0, 0.0], [1, 4]), &device);
        let f: f32 = below_floor(lowest, valid).into_scalar();
        assert!((f - 0.02 / 3.0).abs() < 1e-6, "{f}");
    }

    /// The feet term weighs only a foot the trial plants: a planted foot that the decoder
    /// slides costs, the same slide of a raised foot, or in the padding, costs nothing.
    #[test]
    fn the_feet_term_weighs_only_planted_feet() {
        use crate::motion::skeleton::joint::{LEFT_FOOT, RIGHT_FOOT};
        let device = Device::flex();
        let rest = crate::motion::kinematics::RestSkeleton::reference();
        let t = 6usize;
        // The trial: both feet at their rest height, the left raised 10 cm when `raised`.
        let trial = |raised: bool| {
            let mut v = vec![0.0f32; t * 72];
            for f in 0..t {
                for (foot, lift) in [(LEFT_FOOT, if raised { 0.1 } else { 0.0 }), (RIGHT_FOOT, 0.0)] {
                    let p = rest.joints[foot];
                    v[(f * 24 + foot) * 3..(f * 24 + foot) * 3 + 3].copy_from_slice(&[p.x, p.y + lift, p.z]);
                }
            }
            v
        };
        // The decoder's: the trial, its left foot sliding 1 cm a frame along x.
        let slid = |mut v: Vec<f32>| {
            for f in 0..t {
                v[(f * 24 + LEFT_FOOT) * 3] += 0.01 * f as f32;
            }
            v
        };
        let pos = |v: Vec<f32>| Tensor::<4>::from_data(TensorData::new(v, [1, t, 24, 3]), &device);
        let all = Tensor::<2>::ones([1, t], &device);
        let term = |got: Vec<f32>, want: Vec<f32>, valid: &Tensor<2>| -> f32 {
            planted_feet(pos(got), pos(want), valid, &rest, 10.0).into_scalar()
        };
        assert_eq!(term(trial(false), trial(false), &all), 0.0);
        // 0.1 m/s on the left foot's steps, none on the right's: half of the planted feet's mean.
        let planted = term(slid(trial(false)), trial(false), &all);
        assert!((planted - 0.01 / 2.0).abs() < 1e-6, "{planted}");
        assert_eq!(term(slid(trial(true)), trial(true), &all), 0.0, "a raised foot may move");
        let none = Tensor::<2>::zeros([1, t], &device);
        assert_eq!(term(slid(trial(false)), trial(false), &none), 0.0, "padding");
    }

    /// The ending term reads only each sample's own last stretch: motion before it, or in
    /// the padding after it, costs nothing.
    #[test]
    fn the_ending_term_reads_each_samples_last_stretch() {
        let device = Device::flex();
        let (t, e) = (12usize, Ending { frames: 4, fps: 10.0, side: None });
        // Sample 0 is 12 frames long, sample 1 is 8; joint 3 moves 1 cm a frame in `moving`.
        let at = |moving: &[(usize, std::ops::Range<usize>)]| -> f32 {
            let mut v = vec![0.0f32; 2 * t * 72];
            for (b, frames) in moving {
                for f in frames.clone() {
                    v[(b * t + f) * 72 + 9] = 0.01 * f as f32;
                }
            }
            ending_speed(Tensor::<4>::from_data(TensorData::new(v, [2, t, 24, 3]), &device), &[12, 8], e)
                .into_scalar()
        };
        assert_eq!(at(&[]), 0.0);
        assert_eq!(at(&[(0, 0..7), (1, 0..4)]), 0.0, "motion before the stretch");
        assert_eq!(at(&[(1, 8..12)]), 0.0, "motion in the padding");
        let late = at(&[(1, 4..8)]);
        assert!(late > 0.0, "motion in sample 1's last stretch: {late}");
        assert!(at(&[(0, 8..12)]) > 0.0, "motion in sample 0's last stretch");
    }

    /// The lying term reads only each sample's last frame, and the pelvis above lying as the
    /// settling step would leave it.
    #[test]
    fn the_lying_term_reads_the_settled_pelvis_at_each_samples_last_frame() {
        let device = Device::flex();
        // Two samples, 6 and 4 frames long: pelvis heights and the lowest vertex's.
        let at = |pelvis: [[f32; 6]; 2], lowest: [[f32; 6]; 2]| -> f32 {
            let t = |v: [[f32; 6]; 2]| {
                Tensor::<2>::from_data(TensorData::new(v.concat(), [2, 6]), &device)
            };
            ending_height(t(pelvis), t(lowest), &[6, 4], 1.0).into_scalar()
        };
        let lie = crate::motion::clip::LYING_PELVIS_SHARE;
        let low = lie - 0.1;
        let floor = [[0.0; 6]; 2];
        assert_eq!(at([[1.0, 1.0, 1.0, 1.0, 1.0, low], [1.0, 1.0, 1.0, low, 1.0, 1.0]], floor), 0.0, "down at the end");
        let up = at([[1.0, 1.0, 1.0, 1.0, 1.0, 0.6], [low; 6]], floor);
        let want = (0.6 - lie).powi(2) / 2.0;
        assert!((up - want).abs() < 1e-6, "sample 0 ends 0.2 above lying: {up}, not {want}");
        assert!(at([[low; 6], [low, low, low, 0.9, low, low]], floor) > 0.0, "sample 1's last frame is its fourth");
        // Low only because it sank 0.3 through the floor: settled, it stands 0.2 above lying.
        let sunk = at([[low, low, low, low, low, low], [low; 6]], [[0.0, 0.0, 0.0, 0.0, 0.0, -0.3], [0.0; 6]]);
        assert!((sunk - 0.2f32.powi(2) / 2.0).abs() < 1e-6, "sunk: {sunk}");
        // A body above the floor is not lowered by settling.
        assert_eq!(at([[low; 6], [low; 6]], [[0.2; 6], [0.2; 6]]), 0.0, "above the floor");
    }

    /// The side term asks, at each sample's last frame, the side its end position names (face
    /// up for back, down for front, as `dataset::check` reads the pelvis's forward axis), and
    /// nothing of any other value.
    #[test]
    fn the_side_term_asks_the_side_the_end_position_names() {
        use crate::motion::rotation::quat_to_6d;
        use crate::motion::skeleton::JOINT_COUNT;
        use glam::{Quat, Vec3};
        let device = Device::flex();
        let up = Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2);
        let down = Quat::from_rotation_x(std::f32::consts::FRAC_PI_2);
        let standing = Quat::IDENTITY;
        assert!((up * Vec3::Z).y > 0.99 && (down * Vec3::Z).y < -0.99, "the test's own poses");
        let side = Side { column: 1, back: 0, front: 1 };
        let f = FEATURES;
        // Two samples, 3 frames and 2 long: the root's rotation at each frame, and the labels.
        let at = |roots: [[Quat; 3]; 2], ends: [i64; 2]| -> f32 {
            let t = 3;
            let mut v = vec![0.0f32; 2 * t * f];
            for (b, frames) in roots.iter().enumerate() {
                for (i, q) in frames.iter().enumerate() {
                    for j in 0..JOINT_COUNT {
                        let d = quat_to_6d(if j == 0 { *q } else { Quat::IDENTITY });
                        v[(b * t + i) * f + j * 6..(b * t + i) * f + j * 6 + 6].copy_from_slice(&d);
                    }
                }
            }
            let chain = super::super::kinematics::Chain::of(Tensor::from_data(TensorData::new(v, [2, t, f]), &device));
            let root = chain.local.slice(s![.., .., 0..1, .., ..]).reshape([2, t, 3, 3]);
            let labels = Tensor::<2, Int>::from_data(TensorData::new(vec![3, ends[0], 3, ends[1]], [2, 2]), &device);
            ending_side(root, &labels, &[3, 2], side).into_scalar()
        };
        let s = standing;
        assert!(at([[s, s, up], [s, down, s]], [0, 1]) < 1e-10, "each on the side asked, at its last frame");
        let wrong = at([[s, s, down], [s, down, s]], [0, 1]);
        assert!((wrong - 1.5f32.powi(2) / 2.0).abs() < 1e-5, "sample 0 face down where back was asked: {wrong}");
        let side_on = at([[s, s, standing], [s, down, s]], [0, 1]);
        assert!((side_on - 0.25 / 2.0).abs() < 1e-5, "upright, half short of face up: {side_on}");
        assert!(at([[s, s, down], [s, up, up]], [2, 2]) < 1e-10, "another value asks nothing");
        assert!(at([[s, s, up], [s, down, up]], [0, 1]) < 1e-10, "sample 1's third frame is padding");
        assert!(at([[s, s, up], [s, up, s]], [0, 1]) > 2.0 / 2.0, "sample 1 face up where front was asked");
    }

    /// The end position's column among a cyclic decoder's labels and among the baseline's.
    #[test]
    fn end_sides_are_where_the_ontology_keeps_the_end_position() {
        let o = crate::score::ontology::Ontology::falls();
        let e = EndSides::of(&o).expect("the falls' ontology has an end position");
        let (p, g, back) = o.find("fall", "end_position", "back").unwrap();
        assert_eq!((p + 1, e.in_phase, e.back), (o.phases.len(), g, back));
        let all: Vec<_> = o.groups().collect();
        assert_eq!(all[e.in_all].2.name, "end_position");
        assert_eq!(o.phases[p].groups[g].values[e.front].name, "front");
    }
}
