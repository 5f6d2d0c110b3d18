//! The VAE learns, saves and loads exactly, and generates deterministically (a tiny model on a
//! few real samples, so the test stays fast).

use burn::prelude::*;
use burn::store::ModuleRecord;
use burn::tensor::Bytes;
use fallgen::score::ontology::Ontology;
use fallgen::vae::data::{self, PhaseSample};
use fallgen::vae::inference::{PhaseRequest, generate, generate_best_of, read_phase};
use fallgen::vae::model::{Combine, VaeConfig};
use fallgen::vae::training::{Extras, Hooks, TrainSettings, train};

mod common;
use common::samples;

/// A model of `width` (the feed-forward twice that), one layer, two heads.
fn small(o: &Ontology, combine: Combine, width: usize) -> VaeConfig {
    let mut c = VaeConfig::cyclic(o, combine);
    (c.model.d_model, c.model.d_ff, c.model.heads, c.model.layers, c.model.dropout) =
        (width, 2 * width, 2, 1, 0.0);
    c
}

fn tiny(o: &Ontology, combine: Combine) -> VaeConfig {
    small(o, combine, 16)
}

#[test]
fn a_tiny_model_learns_saves_loads_and_generates() {
    let o = Ontology::falls();
    let phases = samples(&o, 3);
    let device = Device::flex().autodiff();
    device.seed(1);
    // With the decoder's several memory tokens, conditioned queries and full-band time table.
    let mut cfg = tiny(&o, Combine::Concat);
    (cfg.model.memory_tokens, cfg.model.query_condition, cfg.model.full_band) = (true, true, true);
    let model = cfg.init(&device);
    let settings = TrainSettings {
        epochs: 12,
        batch: 3,
        learning_rate: 3e-3,
        final_learning_rate: None,
        kl_weight: 1e-5,
        kl_sum: false,
        initial_weight: 1.0,
        initial_vertex_weight: 1.0,
        joint_weight: 1.0,
        vertex_weight: 1.0,
        vertex_stride: 200,
        floor_weight: 1.0,
        spectrum_weight: 0.5,
        critic_weight: 0.0,
        critic: None,
        critic_ensemble: Vec::new(),
        limit_weight: 0.01,
        limit_phases: Vec::new(),
        ending_weight: 0.01,
        ending_low_weight: 0.01,
        ending_side_weight: 0.01,
        // Small: untrained, a planted foot is metres a second off, and the term would crowd out
        // the parameters this test watches fall.
        feet_weight: 1e-4,
        feet_phases: Vec::new(),
        floor_prior_weight: 0.01,
        floor_prior_phases: Vec::new(),
        floor_prior_every: 0,
        broadcast_kinematics: false,
        spectrum_prior_weight: 0.01,
        band_prior_weight: 0.01,
        band_prior_floor: false,
        band_prior_per_joint: true,
        band_prior_windows: 2,
        speed_prior_weight: 0.01,
        speed_prior_windows: 2,
        speed_prior_still_below: 0.0,
        speed_prior_still_body: false,
        spectrum_prior_phases: Vec::new(),
        exposure_epochs: Vec::new(),
        checkpoint_every: 0,
        seed: 3,
        augment: false,
        augment_keeps_still: false,
    };
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/data/bodies/male.glb");
    let body = fallgen::motion::body::Body::from_glb(path, &std::fs::read(path).unwrap()).unwrap();
    let skin = fallgen::vae::kinematics::SkinSample::new(&body, settings.vertex_stride, &device);
    let hooks = Hooks {
        first_epoch: 0,
        optimizers: Vec::new(),
        workers: None,
        until: None,
        dropout: false,
        progress: &mut |_| {},
        checkpoint: &mut |_, _, _| {},
    };
    let (model, log, _) = train(
        model,
        &phases,
        &settings,
        true,
        &device,
        &|_, _| None,
        Extras {
            skin: Some(&skin),
            critics: &[],
            fps: 15.0,
            sides: fallgen::vae::training::EndSides::of(&Ontology::falls()),
            phase_names: &[],
        },
        hooks,
    );
    assert!(
        log.last().unwrap().params < 0.7 * log[0].params,
        "loss {} -> {}",
        log[0].params,
        log.last().unwrap().params
    );

    let (first, last) = (&log[0], log.last().unwrap());
    assert!(last.joints < first.joints, "joint loss {} -> {}", first.joints, last.joints);
    // The prior-sample terms are computed (the ending's only on the last phase) and logged.
    assert!(first.ending > 0.0 && first.limits >= 0.0, "ending {} limits {}", first.ending, first.limits);
    // Untrained, the last frame continues the glitch's, the pelvis well above lying.
    assert!(first.ending_low > 0.0, "lying term {}", first.ending_low);
    assert!(first.ending_side > 0.0, "side term {}", first.ending_side);
    // The trials start standing, so some feet bear weight for the feet term.
    assert!(first.feet > 0.0 && first.feet.is_finite(), "feet term {}", first.feet);
    // Computed on the prior's falls (untrained, some go through the floor or none do).
    assert!(first.floor_prior >= 0.0 && first.floor_prior.is_finite(), "floor (prior) {}", first.floor_prior);
    // An untrained decoder's draws move at other frequencies than the trials.
    assert!(
        first.spectrum_prior > 0.0 && first.spectrum_prior.is_finite(),
        "spectrum (prior) {}",
        first.spectrum_prior
    );
    assert!(first.band_prior > 0.0 && first.band_prior.is_finite(), "band (prior) {}", first.band_prior);
    // And at other speeds.
    assert!(first.speed_prior > 0.0 && first.speed_prior.is_finite(), "speed (prior) {}", first.speed_prior);
    assert!(
        last.vertices < first.vertices && first.vertices > 0.0,
        "vertex loss {} -> {}",
        first.vertices,
        last.vertices
    );

    // Saved and loaded weights decode exactly as the trained ones.
    let plain = Device::flex();
    let bytes = model.valid().decoders().into_record().into_bytes().unwrap().to_vec();
    let loaded = cfg
        .init_decoders(&plain)
        .load_record(ModuleRecord::from_bytes(Bytes::from_bytes_vec(bytes)).unwrap());
    let trained = model.valid().decoders();
    let req = || {
        phases
            .iter()
            .map(|p| PhaseRequest { labels: p[0].labels.clone(), frames: p[0].frames.len(), seed: 11 })
            .collect::<Vec<_>>()
    };
    let start = phases[0][0].initial;
    let a = generate(&trained, &req(), start, 1.0, true, &plain);
    let b = generate(&loaded, &req(), start, 1.0, true, &plain);
    assert_eq!(a, b, "loaded weights generate the same frames");
    let c = generate(&loaded, &req(), start, 1.0, true, &plain);
    assert_eq!(b, c, "the same inputs give the same frames");
    for (p, frames) in a.iter().enumerate() {
        assert_eq!(frames.len(), phases[p][0].frames.len());
        assert!(frames.iter().all(|f| f.iter().all(|r| r.iter().all(|x| x.is_finite()))));
    }
    let other = generate(
        &loaded,
        &phases
            .iter()
            .map(|p| PhaseRequest { labels: p[0].labels.clone(), frames: p[0].frames.len(), seed: 12 })
            .collect::<Vec<_>>(),
        start,
        1.0,
        true,
        &plain,
    );
    assert_ne!(a, other, "another seed, another fall");

    // Best of k by a critic: one candidate is plain sampling; more never read worse.
    let critic = fallgen::vae::critic::CriticConfig::new(VaeConfig::groups_for(&o, false))
        .with_channels(8)
        .init(&plain);
    let one = generate_best_of(&loaded, &critic, &req(), start, 1.0, true, 1, &plain, 0);
    assert_eq!(one, a, "best of one is plain sampling");
    let four = generate_best_of(&loaded, &critic, &req(), start, 1.0, true, 4, &plain, 0);
    // An untrained critic may prefer the plain candidate in every phase for one seed (about 1
    // in 64, and the tiny model's training is not bit-reproducible under load): over several
    // seeds, four candidates change some fall.
    let changed = (11..19u64).any(|seed| {
        let req: Vec<PhaseRequest> = phases
            .iter()
            .map(|p| PhaseRequest { labels: p[0].labels.clone(), frames: p[0].frames.len(), seed })
            .collect();
        generate_best_of(&loaded, &critic, &req, start, 1.0, true, 4, &plain, 0)
            != generate(&loaded, &req, start, 1.0, true, &plain)
    });
    assert!(changed, "four candidates never changed a fall");
    let score = |frames: &[Vec<data::Frame>], p: usize, initial: &data::Frame| {
        let r = read_phase(&critic, p, &frames[p], initial, &req()[p].labels, &plain);
        r.confidence.iter().product::<f32>()
    };
    // The first phase starts from the same pose in both, so its pick reads at least as well.
    assert!(score(&four, 0, &start) >= score(&a, 0, &start) - 1e-6);
}

#[test]
fn corrupt_weights_are_an_error_not_a_panic() {
    let o = Ontology::falls();
    let plain = Device::flex();
    let cfg = tiny(&o, Combine::Add);
    assert!(ModuleRecord::from_bytes(Bytes::from_bytes_vec(b"not weights".to_vec())).is_err());
    // Weights of another shape do not load into this model.
    let other = small(&o, Combine::Add, 8).init_decoders(&plain);
    let bytes = other.into_record().into_bytes().unwrap().to_vec();
    let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(bytes)).unwrap();
    assert!(cfg.init_decoders(&plain).try_load_record(record).is_err());
}

/// The label loss with several critics is the mean of what each alone gives (the same batch,
/// the same latent draws), so a config's critic weight means the same with one or three.
#[test]
fn the_label_loss_is_the_mean_over_its_critics() {
    use fallgen::vae::critic::CriticConfig;
    use fallgen::vae::training::{batch, batch_loss};
    let o = Ontology::falls();
    let phases = samples(&o, 3);
    let device = Device::flex();
    device.seed(4);
    let model = tiny(&o, Combine::Concat).init(&device);
    let groups = VaeConfig::groups_for(&o, false);
    let critic = |seed: u64| {
        device.seed(seed);
        CriticConfig::new(groups.clone()).with_channels(8).init(&device)
    };
    let (a, b) = (critic(5), critic(6));
    let text = include_str!("../configs/concat-critic-alone.toml");
    let mut settings =
        fallgen::vae::config::TrainFile::from_toml("concat-critic-alone.toml", text).unwrap().train;
    settings.critic_weight = 1.0;
    let p = 1;
    let samples: Vec<&PhaseSample> = phases[p].iter().collect();
    let b_ = batch(&samples, &device);
    let loss = |critics: &[&fallgen::vae::critic::Critic]| {
        let extras = fallgen::vae::training::PhaseExtras {
            critics: critics.iter().map(|c| &c.phases[p]).collect(),
            skin: None,
            fps: 15.0,
            ending: None,
        };
        let mut rng = fallgen::rng::Rng::new(9);
        batch_loss(&model.phases[p], &extras, &b_, &settings, true, &mut rng, None).critic
    };
    let (la, lb, both) = (loss(&[&a]), loss(&[&b]), loss(&[&a, &b]));
    assert!(la > 0.0 && lb > 0.0 && (la - lb).abs() > 1e-4, "two critics that read alike: {la} {lb}");
    assert!((both - (la + lb) / 2.0).abs() < 1e-4 * la.max(lb), "{both} is not the mean of {la} and {lb}");
    assert_eq!(loss(&[]), 0.0);
}
