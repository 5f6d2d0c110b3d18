//! `fallgen generate-check`: every label combination generated with a few seeds and each fall
//! checked (finite, above the floor, continuous across phases), with how often each label's
//! signature shows.

use std::collections::BTreeMap;

use crate::motion::body::{Body, BodyKind};
use crate::vae::weights::Weights;

/// What the check found.
pub struct GeneratedCheck {
    pub checked: usize,
    /// "labels seed n (body): problems", one a failing fall.
    pub failed: Vec<String>,
    /// Falls that went more than 2 cm below the floor before settling, and the deepest.
    pub raw_below: usize,
    pub raw_worst: f32,
    /// Where the floor is missed before settling: per phase, (frames more than 2 cm below the
    /// floor, frames); per body and per word of the last phase, (falls with such a frame, falls).
    /// A steady offset and a dip at a phase's start call for different cures.
    pub below_by_phase: BTreeMap<String, (usize, usize)>,
    pub below_by_body: BTreeMap<String, (usize, usize)>,
    pub below_by_word: BTreeMap<String, (usize, usize)>,
    /// Per label signature: the falls asked for the value, how many pass and what each measured.
    pub signatures: BTreeMap<String, super::SignatureTally>,
    /// Per critic given, per head ("impact.location", ...): (phases it reads as asked, phases
    /// read). A diagnostic of what the label loss learnt: the critic a model trained against
    /// beside one it never saw (another seed) says whether the falls read as their words to
    /// such a network or only to the one they were pushed towards.
    pub critic_reads: Vec<Reads>,
    /// Per critic, per head and value asked ("impact.location torso"): how often it read each
    /// value. Where a head's share is lost: which words read as which.
    pub critic_confusion: Vec<Confusion>,
    /// The settled falls' plausibility (jerk, ending lying still, joint limits, foot slide):
    /// signatures alone would choose a model that shakes by jittering everywhere.
    pub plausibility: super::plausibility::PlausibilitySummary,
    /// Per word of the last phase ("fall.let go", "end position.face up", ...): (settled falls
    /// asked for it that end lying still, falls asked for it). Where the ending is lost.
    pub endings: BTreeMap<String, (usize, usize)>,
    /// Per phase ("impact", ...): (settled frames with a joint beyond its limits, frames); and
    /// per joint, the frames it is beyond them. Where a joint-limit term would have to act.
    pub limits_by_phase: BTreeMap<String, (usize, usize)>,
    pub limits_by_joint: BTreeMap<&'static str, usize>,
    /// Per phase: (the sum of weight-bearing feet's speeds, foot-frames): where the feet slide.
    pub foot_slide_by_phase: Slides,
    /// Per word of the last phase, as `endings`: (falls with a frame beyond a joint limit, falls).
    pub limits_by_word: BTreeMap<String, (usize, usize)>,
    /// Per location asked: which area moved first and when each area began to move (settled
    /// falls). Where `impact_region_ok` is lost: the asked area late, or another early.
    pub impact_onsets: Onsets,
    /// The stride through the combinations used (`every`, raised until it shares no factor
    /// with any group's size: a stride of 4 would ask every fall for the first of 4 locations).
    pub every: usize,
}

/// Generates every `every`-th combination of labels (raised to a stride prime to every group's
/// size, so that each value of each group comes up) with latent seeds 1..=`seeds`,
/// alternating the bodies.
pub fn check(
    w: &Weights,
    bodies: &BTreeMap<BodyKind, Body>,
    seeds: u64,
    every: usize,
    temperature: f32,
    critics: &[&crate::vae::critic::Critic],
) -> GeneratedCheck {
    let o = &w.meta.ontology;
    let device = burn::prelude::Device::flex();
    // Every combination, in order: an odometer over the groups.
    let groups: Vec<(usize, usize, usize)> = o.groups().map(|(p, g, gr)| (p, g, gr.values.len())).collect();
    let gcd = |mut a: usize, mut b: usize| {
        while b != 0 {
            (a, b) = (b, a % b);
        }
        a
    };
    let mut every = every.max(1);
    while every > 1 && groups.iter().any(|g| gcd(every, g.2) > 1) {
        every += 1;
    }
    let total: usize = groups.iter().map(|g| g.2).product();
    let mut c = GeneratedCheck {
        checked: 0,
        failed: Vec::new(),
        raw_below: 0,
        raw_worst: 0.0,
        below_by_phase: BTreeMap::new(),
        below_by_body: BTreeMap::new(),
        below_by_word: BTreeMap::new(),
        signatures: BTreeMap::new(),
        critic_reads: vec![BTreeMap::new(); critics.len()],
        critic_confusion: vec![BTreeMap::new(); critics.len()],
        plausibility: Default::default(),
        endings: BTreeMap::new(),
        limits_by_phase: BTreeMap::new(),
        limits_by_joint: BTreeMap::new(),
        limits_by_word: BTreeMap::new(),
        foot_slide_by_phase: BTreeMap::new(),
        impact_onsets: BTreeMap::new(),
        every,
    };
    let capsules = crate::motion::contact::Capsules::fit_all(bodies);
    let mut measured = Vec::new();
    let bodies: Vec<(&BodyKind, &Body)> = bodies.iter().collect();
    for n in (0..total).step_by(every) {
        let mut l = o.default_labels();
        let mut k = n;
        for &(p, g, count) in &groups {
            l.choices[p][g] = k % count;
            k /= count;
        }
        for seed in 1..=seeds {
            let seeds: Vec<u64> = (0..o.phases.len() as u64).map(|p| seed * 1000 + p).collect();
            let (phases, raw) =
                crate::vae::inference::generate_fall_phases(w, &l, &seeds, &[], temperature, &device);
            for ((critic, reads), confusion) in
                critics.iter().zip(&mut c.critic_reads).zip(&mut c.critic_confusion)
            {
                for r in crate::vae::inference::read_fall(critic, &w.meta, &phases, &l.choices, &device) {
                    add_reads(reads, o, r.phase, &r.asked, &r.read);
                    for (g, (&asked, &read)) in r.asked.iter().zip(&r.read).enumerate() {
                        let group = &o.phases[r.phase].groups[g];
                        let (Some(a), Some(b)) = (group.values.get(asked), group.values.get(read)) else { continue };
                        let key = format!("{}.{} {}", o.phases[r.phase].name, group.name, a.name);
                        *confusion.entry(key).or_default().entry(b.name.clone()).or_default() += 1;
                    }
                }
            }
            // Alternate the bodies, so each sees half of the combinations.
            let (kind, body) = bodies[(n / every + seed as usize) % bodies.len()];
            let depths = crate::vae::inference::floor_depths(&raw, body);
            let deepest = depths.iter().copied().fold(0.0, f32::max);
            if deepest > 0.02 {
                c.raw_below += 1;
            }
            count_below(&raw, &depths, &mut c.below_by_phase);
            let e = c.below_by_body.entry(kind.name().to_string()).or_default();
            e.0 += usize::from(deepest > 0.02);
            e.1 += 1;
            c.raw_worst = c.raw_worst.max(deepest);
            let clip = crate::vae::inference::settle(&raw, body);
            let m = super::plausibility::measure(&clip, body, &capsules[kind]);
            let last = o.phases.len() - 1;
            for (g, group) in o.phases[last].groups.iter().enumerate() {
                let key = format!("{}.{}", group.name, group.values[l.choices[last][g]].name);
                let e = c.limits_by_word.entry(key.clone()).or_default();
                e.0 += usize::from(m.limit_frames > 0.0);
                e.1 += 1;
                let e = c.below_by_word.entry(key.clone()).or_default();
                e.0 += usize::from(deepest > 0.02);
                e.1 += 1;
                let e = c.endings.entry(key).or_default();
                e.0 += usize::from(m.ends_lying_still);
                e.1 += 1;
            }
            measured.push(m);
            count_limits(&clip, &mut c.limits_by_phase, &mut c.limits_by_joint);
            add_slides(&mut c.foot_slide_by_phase, &clip, body);
            add_onset(&mut c.impact_onsets, &clip);
            for (k, t) in super::signature_tally(std::iter::once((&clip, body))) {
                let e = c.signatures.entry(k).or_default();
                e.passed += t.passed;
                e.values.extend(t.values);
            }
            let problems = crate::vae::inference::problems(&clip, body);
            c.checked += 1;
            if !problems.is_empty() {
                c.failed.push(format!(
                    "{} seed {seed} ({}): {}",
                    o.describe(&l),
                    kind.name(),
                    problems.join("; ")
                ));
            }
        }
    }
    c.plausibility = super::plausibility::summarise(&measured);
    c
}

/// How impacts began, per location asked.
pub type Onsets = BTreeMap<String, OnsetTally>;

/// The impacts asked for one location: how often each area moved first, and each area's
/// first moving frame (summed over the impacts in which it moved, and how many those were).
#[derive(Default, Clone)]
pub struct OnsetTally {
    pub impacts: usize,
    pub firsts: BTreeMap<&'static str, usize>,
    pub starts: BTreeMap<&'static str, (usize, usize)>,
}

impl OnsetTally {
    /// The share of impacts whose first area was `area`.
    pub fn first_share(&self, area: &str) -> f32 {
        self.firsts.get(area).copied().unwrap_or(0) as f32 / self.impacts.max(1) as f32
    }

    /// The mean first moving frame of `area` (after the impact's start), over the impacts in
    /// which it moved; `None` if it never did.
    pub fn mean_start(&self, area: &str) -> Option<f32> {
        self.starts.get(area).filter(|s| s.1 > 0).map(|&(sum, n)| sum as f32 / n as f32)
    }
}

/// Adds a clip's impact onset to `to` (nothing for a clip without an impact or location).
pub fn add_onset(to: &mut Onsets, clip: &crate::motion::clip::Clip) {
    let Some(onset) = crate::dataset::check::impact_onset(clip) else { return };
    let t = to.entry(onset.asked).or_default();
    t.impacts += 1;
    *t.firsts.entry(onset.first).or_default() += 1;
    for (area, start) in onset.starts {
        let e = t.starts.entry(area).or_default();
        if let Some(f) = start {
            e.0 += f;
            e.1 += 1;
        }
    }
}

/// [`Onsets`] of every dataset trial at `fps`, as the real signatures beside a model's are
/// read ([`super::real_signature_tally`]).
pub fn real_impact_onsets(
    o: &crate::score::ontology::Ontology,
    dir: &std::path::Path,
    fps: f32,
) -> Result<Onsets, super::EvalError> {
    let m = crate::dataset::read_manifest(dir)?;
    let mut out = Onsets::new();
    for t in &m.trials {
        add_onset(&mut out, &crate::dataset::load_trial(o, dir, t)?.resample(fps));
    }
    Ok(out)
}

/// Per phase name: the sum of weight-bearing feet's speeds (m/s) and how many foot-frames.
pub type Slides = BTreeMap<String, (f32, usize)>;

fn add_slides(to: &mut Slides, clip: &crate::motion::clip::Clip, body: &Body) {
    for (phase, sum, n) in super::plausibility::foot_slide_by_phase(clip, body) {
        let e = to.entry(phase).or_default();
        e.0 += sum;
        e.1 += n;
    }
}

/// Adds the frames of each of `clip`'s phases whose depth below the floor is over 2 cm.
fn count_below(clip: &crate::motion::clip::Clip, depths: &[f32], by_phase: &mut BTreeMap<String, (usize, usize)>) {
    for span in &clip.phases {
        let frames = &depths[span.start.min(depths.len())..span.end.min(depths.len())];
        let e = by_phase.entry(span.phase.clone()).or_default();
        e.0 += frames.iter().filter(|&&d| d > 0.02).count();
        e.1 += frames.len();
    }
}

/// Adds `clip`'s frames beyond a joint limit to the per-phase and per-joint counts.
fn count_limits(
    clip: &crate::motion::clip::Clip,
    by_phase: &mut BTreeMap<String, (usize, usize)>,
    by_joint: &mut BTreeMap<&'static str, usize>,
) {
    use crate::motion::skeleton::{JOINT_COUNT, JOINT_NAMES, within_limits};
    let beyond = |f: usize| (0..JOINT_COUNT).filter(move |&j| !within_limits(j, clip.rotations[f][j]));
    for span in &clip.phases {
        let frames = span.start..span.end.min(clip.rotations.len());
        let e = by_phase.entry(span.phase.clone()).or_default();
        e.0 += frames.clone().filter(|&f| beyond(f).next().is_some()).count();
        e.1 += frames.len();
    }
    for f in 0..clip.rotations.len() {
        for j in beyond(f) {
            *by_joint.entry(JOINT_NAMES[j]).or_default() += 1;
        }
    }
}

/// The same plausibility measures on the dataset's training trials at `fps` (the held-out
/// trials are the evaluation's, so a model is not chosen by them).
/// With it, the foot slide split by phase as [`GeneratedCheck::foot_slide_by_phase`].
pub fn training_plausibility(
    o: &crate::score::ontology::Ontology,
    dir: &std::path::Path,
    bodies: &BTreeMap<BodyKind, Body>,
    fps: f32,
) -> Result<(super::plausibility::PlausibilitySummary, Slides), super::EvalError> {
    let m = crate::dataset::read_manifest(dir)?;
    let capsules = crate::motion::contact::Capsules::fit_all(bodies);
    let mut measured = Vec::new();
    let mut slides = BTreeMap::new();
    for t in m.trials.iter().filter(|t| !crate::vae::data::held_out(&t.trial)) {
        let clip = crate::dataset::load_trial(o, dir, t)?.resample(fps);
        let (Some(body), Some(caps)) = (bodies.get(&t.body), capsules.get(&t.body)) else { continue };
        measured.push(super::plausibility::measure(&clip, body, caps));
        add_slides(&mut slides, &clip, body);
    }
    Ok((super::plausibility::summarise(&measured), slides))
}

/// Per head ("glitch.glitch_speed", ...): (phases read as asked, phases read) by one critic.
pub type Reads = BTreeMap<String, (usize, usize)>;

/// Per "phase.group value asked": how often each value was read.
pub type Confusion = BTreeMap<String, BTreeMap<String, usize>>;

/// Adds one phase's reading (`read` beside `asked`, a value per group) to `reads`.
fn add_reads(reads: &mut Reads, o: &crate::score::ontology::Ontology, phase: usize, asked: &[usize], read: &[usize]) {
    for (g, (asked, read)) in asked.iter().zip(read).enumerate() {
        let head = format!("{}.{}", o.phases[phase].name, o.phases[phase].groups[g].name);
        let e = reads.entry(head).or_default();
        e.0 += usize::from(asked == read);
        e.1 += 1;
    }
}

/// Where a head's reading is lost between training and generation: each training trial's
/// phases drawn from the prior as the label loss draws them in training (from the trial's own
/// initial pose, at its own length), and again from its own initial pose at the length
/// generation asks for ([`crate::vae::data::DurationStats::default_frames`]). Beside
/// [`GeneratedCheck::critic_reads`], whose phases also start where the generated phase before
/// ended, the three say what the lengths and the chaining cost; the trials' own frames, read
/// the same way, are the ceiling. `(own frames, own length, asked length)` per critic; nothing
/// for the baseline (no phases).
pub fn reads_from_trials(
    w: &Weights,
    split: &crate::vae::data::Split,
    critics: &[&crate::vae::critic::Critic],
    temperature: f32,
) -> Vec<[Reads; 3]> {
    let mut out = vec![[Reads::new(), Reads::new(), Reads::new()]; critics.len()];
    if w.meta.baseline {
        return out;
    }
    let o = &w.meta.ontology;
    let device = burn::prelude::Device::flex();
    let max = w.meta.settings.model.max_frames;
    for s in split.train.iter().flatten() {
        let seed = crate::rng::fnv1a(format!("{} {}", s.trial, s.phase).as_bytes()) % 1_000_000_007;
        let own = s.frames.len().clamp(1, max);
        let asked = w.meta.durations.default_frames(o, s.phase, &s.labels).clamp(1, max);
        for (critic, reads) in critics.iter().zip(&mut out) {
            let r = crate::vae::inference::read_phase(critic, s.phase, &s.frames, &s.initial, &s.labels, &device);
            add_reads(&mut reads[0], o, s.phase, &s.labels, &r.read);
        }
        for (pick, frames) in [(1, own), (2, asked)] {
            let req = crate::vae::inference::PhaseRequest { labels: s.labels.clone(), frames, seed };
            let decoded =
                crate::vae::inference::decode_phase(&w.model, s.phase, &req, &s.initial, temperature, true, &device);
            for (critic, reads) in critics.iter().zip(&mut out) {
                let (_, read, _) = crate::vae::inference::critic_reading(critic, s.phase, decoded.clone(), &s.labels);
                add_reads(&mut reads[pick], o, s.phase, &s.labels, &read);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::clip::{Clip, ClipSource, PhaseSpan};
    use crate::motion::skeleton::{JOINT_COUNT, joint};
    use glam::{Quat, Vec3};

    #[test]
    fn limits_are_counted_where_they_happen() {
        let span = |phase: &str, start, end| PhaseSpan { phase: phase.into(), start, end, labels: Vec::new() };
        let mut rotations = vec![[Quat::IDENTITY; JOINT_COUNT]; 6];
        // The left elbow bent the wrong way (it flexes about -Y) in two of the last phase's frames.
        for r in &mut rotations[4..6] {
            r[joint::LEFT_ELBOW] = Quat::from_rotation_y(0.5);
        }
        let clip = Clip {
            name: "t".into(),
            source: ClipSource::Generated,
            fps: 15.0,
            trans: vec![Vec3::ZERO; 6],
            rotations,
            pelvis_height: 0.9,
            phases: vec![span("impact", 0, 2), span("glitch", 2, 4), span("fall", 4, 6)],
        };
        let (mut by_phase, mut by_joint) = (BTreeMap::new(), BTreeMap::new());
        count_limits(&clip, &mut by_phase, &mut by_joint);
        assert_eq!(by_phase["fall"], (2, 2));
        assert_eq!(by_phase["impact"], (0, 2));
        assert_eq!(by_phase["glitch"], (0, 2));
        assert_eq!(by_joint.into_iter().collect::<Vec<_>>(), vec![("left_elbow", 2)]);
    }

    #[test]
    fn frames_below_the_floor_are_counted_in_their_phase() {
        let span = |phase: &str, start, end| PhaseSpan { phase: phase.into(), start, end, labels: Vec::new() };
        let clip = Clip {
            name: "t".into(),
            source: ClipSource::Generated,
            fps: 15.0,
            trans: vec![Vec3::ZERO; 6],
            rotations: vec![[Quat::IDENTITY; JOINT_COUNT]; 6],
            pelvis_height: 0.9,
            phases: vec![span("impact", 0, 2), span("glitch", 2, 4), span("fall", 4, 6)],
        };
        // 2 cm is allowed; a frame 3 cm down in the glitch, two in the fall.
        let depths = [0.0, 0.02, 0.03, 0.0, 0.05, 0.1];
        let mut by_phase = BTreeMap::new();
        count_below(&clip, &depths, &mut by_phase);
        count_below(&clip, &depths, &mut by_phase);
        assert_eq!(by_phase["impact"], (0, 4));
        assert_eq!(by_phase["glitch"], (2, 4));
        assert_eq!(by_phase["fall"], (4, 4));
    }
}
