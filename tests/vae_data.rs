//! The model's view of the dataset: phase samples, the split, duration statistics, and
//! augmentation that keeps bodies above the floor and out of themselves.

use std::path::Path;

use fallgen::dataset;
use fallgen::motion::contact::Capsules;
use fallgen::rng::Rng;
use fallgen::score::ontology::Ontology;
use fallgen::vae::augment::{self, AugmentConfig};
use fallgen::vae::data::{self, DurationStats};

#[test]
fn every_trial_gives_one_sample_a_phase_and_the_stats_cover_every_value() {
    let o = Ontology::falls();
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/dataset"));
    let m = dataset::read_manifest(dir).unwrap();
    let mut samples = Vec::new();
    for t in &m.trials {
        let clip = dataset::load_trial(&o, dir, t).unwrap();
        let labels = dataset::entry_labels(&o, t).unwrap();
        let s = data::phase_samples(&o, &t.trial, &clip, &labels);
        assert_eq!(s.len(), o.phases.len());
        // Each phase starts from the last frame of the one before, moved above the origin.
        let j = fallgen::motion::skeleton::JOINT_COUNT;
        for w in s.windows(2) {
            let last = w[0].frames.last().unwrap();
            assert_eq!(w[1].initial[..j], last[..j]);
            assert_eq!(w[1].initial[j][1], last[j][1]);
            assert_eq!((w[1].initial[j][0], w[1].initial[j][2]), (0.0, 0.0));
        }
        samples.extend(s);
    }
    // The split by trial-name hash holds out about 30%.
    let held = m.trials.iter().filter(|t| data::held_out(&t.trial)).count();
    let share = held as f32 / m.trials.len() as f32;
    assert!((0.2..0.4).contains(&share), "{held} of {} trials held out", m.trials.len());
    let stats = DurationStats::from_samples(&o, &samples);
    for (p, _, g) in o.groups() {
        for v in &g.values {
            let key = format!("{}.{}.{}", o.phases[p].name, g.name, v.name);
            let (mean, _, n) = stats.value[&key];
            assert!(n >= 10 && mean > 10.0, "{key}: {n} samples, mean {mean}");
        }
    }
    // Slow glitches last longer than fast ones; a suspend longer than a let go.
    assert!(stats.value["glitch.glitch_speed.slow"].0 > stats.value["glitch.glitch_speed.fast"].0);
    assert!(stats.value["fall.fall.suspend"].0 > stats.value["fall.fall.let_go"].0);
}

#[test]
fn augmentation_keeps_most_samples_and_rejects_bodies_through_the_floor() {
    let o = Ontology::falls();
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/dataset"));
    let m = dataset::read_manifest(dir).unwrap();
    let bodies =
        dataset::load_bodies(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/bodies"))).unwrap();
    let mut r = Rng::new(5);
    let (mut kept, mut tried) = (0, 0);
    for t in m.trials.iter().take(8) {
        let clip = dataset::load_trial(&o, dir, t).unwrap();
        let labels = dataset::entry_labels(&o, t).unwrap();
        let body = &bodies[&t.body];
        let caps = Capsules::fit(body);
        for s in data::phase_samples(&o, &t.trial, &clip, &labels) {
            tried += 1;
            let depth = augment::contact(body, &caps, &s.frames, 1).1;
            if let Some(a) = augment::augment(&s, &AugmentConfig::default(), body, &caps, depth, &mut r) {
                kept += 1;
                assert_eq!(a.frames.len(), s.frames.len());
                assert_ne!(a.frames, s.frames);
            }
            let mut sunk = s.clone();
            for f in &mut sunk.frames {
                f[fallgen::motion::skeleton::JOINT_COUNT][1] -= 0.2;
            }
            assert!(augment::plausible(body, &caps, &s.frames, depth));
            assert!(!augment::plausible(body, &caps, &sunk.frames, depth));
            // The left leg swung through the right one.
            let mut crossed = s.clone();
            for f in &mut crossed.frames {
                f[1] = fallgen::motion::rotation::quat_to_6d(glam::Quat::from_rotation_z(-1.0));
            }
            assert!(!augment::plausible(body, &caps, &crossed.frames, depth), "{}", t.trial);
        }
    }
    eprintln!("{kept} of {tried} augmented samples kept");
    assert!(kept * 2 > tried, "{kept} of {tried} augmented samples kept");
}

/// The lengths generation asks for by default fit the data: for held-out phases, the fitted
/// length (the phase mean plus each label value's departure from it, from the training
/// trials) is nearer the real one than the mean of the values' means that the first weights
/// used, and a let go, a suspend and a fast glitch are asked for at their own lengths.
#[test]
fn default_lengths_follow_the_labels_that_set_them() {
    let o = Ontology::falls();
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/dataset"));
    let split = data::Split::load(&o, dir, false, 15.0).unwrap();
    let stats = DurationStats::from_samples(&o, &split.train_phases);
    let old = |p: usize, labels: &[usize]| -> f32 {
        let ph = &o.phases[p];
        let means: Vec<f32> = labels
            .iter()
            .enumerate()
            .map(|(g, &v)| {
                stats.value[&format!("{}.{}.{}", ph.name, ph.groups[g].name, ph.groups[g].values[v].name)].0
            })
            .collect();
        means.iter().sum::<f32>() / means.len() as f32
    };
    for p in 0..o.phases.len() {
        let (mut err_new, mut err_old, mut n) = (0.0f32, 0.0f32, 0);
        for s in &split.test[p] {
            let real = s.frames.len() as f32;
            err_new += (stats.default_frames(&o, p, &s.labels) as f32 - real).abs();
            err_old += (old(p, &s.labels) - real).abs();
            n += 1;
        }
        let (err_new, err_old) = (err_new / n as f32, err_old / n as f32);
        assert!(
            err_new <= err_old + 0.05,
            "{}: fitted {err_new:.2} frames off, averaged {err_old:.2}",
            o.phases[p].name
        );
        eprintln!(
            "{}: held-out length error {err_new:.2} frames (averaged means: {err_old:.2})",
            o.phases[p].name
        );
    }
    // Single labels that set a phase's length are asked for at (near) their own mean.
    let mean_of = |p: usize, g: usize, v: usize| {
        let lens: Vec<f32> = split
            .train_phases
            .iter()
            .filter(|s| s.phase == p && s.labels[g] == v)
            .map(|s| s.frames.len() as f32)
            .collect();
        lens.iter().sum::<f32>() / lens.len() as f32
    };
    let fall = o.phases.iter().position(|p| p.name == "fall").unwrap();
    let group = o.phases[fall].groups.iter().position(|g| g.name == "fall").unwrap();
    for value in ["let_go", "suspend"] {
        let v = o.phases[fall].groups[group].values.iter().position(|x| x.name == value).unwrap();
        let mut labels = vec![0; o.phases[fall].groups.len()];
        labels[group] = v;
        let asked = stats.default_frames(&o, fall, &labels) as f32;
        let want = mean_of(fall, group, v);
        assert!((asked - want).abs() <= 0.15 * want, "{value}: asked {asked}, the data's mean {want}");
    }
}

/// The dataset, its bodies and its split at the models' 15 fps.
fn split_at_15_fps() -> (
    Ontology,
    std::collections::BTreeMap<fallgen::motion::body::BodyKind, fallgen::motion::body::Body>,
    data::Split,
) {
    let o = Ontology::falls();
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/dataset"));
    let bodies =
        dataset::load_bodies(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/bodies"))).unwrap();
    let split = data::Split::load(&o, dir, false, 15.0).unwrap();
    (o, bodies, split)
}

/// A phase sample's `frames` (its own or a copy's) as a one-phase clip with its labels, for the
/// dataset check's signatures.
fn phase_clip(o: &Ontology, s: &data::PhaseSample, frames: &[data::Frame]) -> fallgen::motion::clip::Clip {
    use fallgen::motion::clip::{Label, PhaseSpan};
    let mut clip = data::decode_clip(&s.trial, frames, 15.0);
    let ph = &o.phases[s.phase];
    let labels = ph
        .groups
        .iter()
        .zip(&s.labels)
        .map(|(g, &v)| Label { group: g.name.clone(), value: g.values[v].name.clone() })
        .collect();
    clip.phases = vec![PhaseSpan { phase: ph.name.clone(), start: 0, end: frames.len(), labels }];
    clip
}

/// A freeze stays frozen in its augmented copies when they keep the still frames: the plain
/// frequency-domain perturbation rings a move's energy through the held pose after it (the
/// mean joint speed mid-glitch, as `dataset check`'s freeze signature reads it, over 1 cm/s),
/// which a model trained on the copies learns as a trembling freeze.
#[test]
fn augmentation_can_keep_a_freeze_still() {
    let (o, bodies, split) = split_at_15_fps();
    let p = o.phases.iter().position(|p| p.name == "glitch").unwrap();
    let g = o.phases[p].groups.iter().position(|g| g.name == "glitch").unwrap();
    let freeze = o.phases[p].groups[g].values.iter().position(|v| v.name == "freeze").unwrap();
    // The freeze signature's measure on the sample's own frames at the rest skeleton's size:
    // read through `signature_measures` on a one-phase clip (the body's pelvis height applied),
    // one training trial's own freeze (trial_022) comes out over 0.01, not looked into.
    let mid_speed = |frames: &[data::Frame], body: &fallgen::motion::body::Body| {
        let fk: Vec<_> = data::decode(frames)
            .iter()
            .map(|q| fallgen::motion::kinematics::forward(&body.rest, q))
            .collect();
        let n = fk.len();
        let (s, e) = (n / 5, n - n / 5);
        let j = fallgen::motion::skeleton::JOINT_COUNT;
        let mut sum = 0.0;
        for f in s..e {
            for k in 0..j {
                sum += (fk[f + 1].positions[k] - fk[f].positions[k]).length() * 15.0;
            }
        }
        sum / ((e - s) * j) as f32
    };
    let plain = AugmentConfig::default();
    let keep = AugmentConfig { keep_still: true, ..plain };
    let mut r = Rng::new(11);
    let (mut plain_speeds, mut kept_speeds) = (Vec::new(), Vec::new());
    for s in split.train[p].iter().filter(|s| s.labels[g] == freeze).take(12) {
        let body = &bodies[&split.bodies[&s.trial]];
        let caps = Capsules::fit(body);
        let depth = augment::contact(body, &caps, &s.frames, 1).1;
        assert!(mid_speed(&s.frames, body) < 0.01, "{}: the trial's own freeze moves", s.trial);
        for (cfg, out) in [(&plain, &mut plain_speeds), (&keep, &mut kept_speeds)] {
            // The first copy the floor and contact checks keep.
            let a = (0..20).find_map(|_| augment::augment(s, cfg, body, &caps, depth, &mut r));
            if let Some(a) = a {
                assert_ne!(a.frames, s.frames);
                out.push(mid_speed(&a.frames, body));
            }
        }
    }
    let median = |v: &mut Vec<f32>| {
        v.sort_by(f32::total_cmp);
        v[v.len() / 2]
    };
    eprintln!(
        "mid-glitch joint speed of augmented freezes: plain {plain_speeds:?}, keeping still {kept_speeds:?}"
    );
    assert!(plain_speeds.len() >= 6 && kept_speeds.len() >= 6);
    assert!(median(&mut plain_speeds) > 0.01, "plain copies: {plain_speeds:?}");
    assert!(kept_speeds.iter().all(|&v| v < 0.01), "copies that keep still: {kept_speeds:?}");
}

/// What the model is trained on, read as the dataset check reads a trial: every training
/// impact and glitch sample, its plain augmented copy and its copy that keeps still frames still, each as a
/// one-phase clip, through the label signatures of its phase. The copies that keep still lose
/// no signature the plain ones keep, and their freezes freeze.
#[test]
fn augmented_copies_that_keep_still_read_as_their_words() {
    let (o, bodies, split) = split_at_15_fps();
    let plain = AugmentConfig::default();
    let keep = AugmentConfig { keep_still: true, ..plain };
    let mut r = Rng::new(13);
    let mut clips: [Vec<(fallgen::motion::clip::Clip, fallgen::motion::body::BodyKind)>; 3] =
        Default::default();
    // The impact and the glitch: the fall phase's copies are mostly refused by the floor check.
    let standing: Vec<usize> =
        ["impact", "glitch"].iter().map(|n| o.phases.iter().position(|p| p.name == *n).unwrap()).collect();
    for s in standing.iter().flat_map(|&p| &split.train[p]) {
        let kind = split.bodies[&s.trial];
        let body = &bodies[&kind];
        let caps = Capsules::fit(body);
        let depth = augment::contact(body, &caps, &s.frames, 4).1;
        let copies: Vec<_> = [&plain, &keep]
            .iter()
            .map(|cfg| (0..10).find_map(|_| augment::augment(s, cfg, body, &caps, depth, &mut r)))
            .collect();
        // Compare like with like: the samples both kinds of copy were found for.
        if let [Some(a), Some(b)] = &copies[..] {
            clips[0].push((phase_clip(&o, s, &s.frames), kind));
            clips[1].push((phase_clip(&o, s, &a.frames), kind));
            clips[2].push((phase_clip(&o, s, &b.frames), kind));
        }
    }
    let rates: Vec<_> = clips
        .iter()
        .map(|c| fallgen::eval::signature_tally(c.iter().map(|(clip, k)| (clip, &bodies[k]))))
        .collect();
    eprintln!("signature | samples | trials | plain copies | copies keeping still");
    for (k, t) in &rates[0] {
        eprintln!(
            "{k} | {} | {:.2} | {:.2} | {:.2}",
            t.count(),
            t.share(),
            rates[1][k].share(),
            rates[2][k].share()
        );
    }
    for (k, t) in &rates[2] {
        assert!(
            t.share() >= rates[1][k].share() - 0.05,
            "{k}: {} keeping still, {} plain",
            t.share(),
            rates[1][k].share()
        );
    }
    assert!(rates[2]["freeze_speed"].share() >= 0.9, "freezes kept: {}", rates[2]["freeze_speed"].share());
}
