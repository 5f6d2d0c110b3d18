//! The model's view of the dataset: phase samples, the split, duration statistics, and
//! augmentation that keeps bodies above the floor and out of themselves.

use std::path::Path;

use fallgen::contact::Capsules;
use fallgen::dataset;
use fallgen::ontology::Ontology;
use fallgen::rng::Rng;
use fallgen::vae::data::{self, AugmentConfig, DurationStats};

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
        let j = fallgen::skeleton::JOINT_COUNT;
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
            let depth = data::contact(body, &caps, &s.frames, 1).1;
            if let Some(a) = data::augment(&s, &AugmentConfig::default(), body, &caps, depth, &mut r) {
                kept += 1;
                assert_eq!(a.frames.len(), s.frames.len());
                assert_ne!(a.frames, s.frames);
            }
            let mut sunk = s.clone();
            for f in &mut sunk.frames {
                f[fallgen::skeleton::JOINT_COUNT][1] -= 0.2;
            }
            assert!(data::plausible(body, &caps, &s.frames, depth));
            assert!(!data::plausible(body, &caps, &sunk.frames, depth));
            // The left leg swung through the right one.
            let mut crossed = s.clone();
            for f in &mut crossed.frames {
                f[1] = fallgen::rotation::quat_to_6d(glam::Quat::from_rotation_z(-1.0));
            }
            assert!(!data::plausible(body, &caps, &crossed.frames, depth), "{}", t.trial);
        }
    }
    eprintln!("{kept} of {tried} augmented samples kept");
    assert!(kept * 2 > tried, "{kept} of {tried} augmented samples kept");
}
