//! Training does not depend on the order its threads run in. A file of its own: Burn's random
//! generator is one per process, and the other tests, run beside this one on other threads,
//! seed it and draw from it.

use burn::prelude::*;
use fallgen::score::ontology::Ontology;
use fallgen::vae::inference::{PhaseRequest, generate};
use fallgen::vae::model::{Combine, VaeConfig};
use fallgen::vae::training::{Extras, Hooks, TrainSettings, train};

mod common;
use common::samples;

/// A model 16 wide, one layer, two heads.
fn tiny(o: &Ontology) -> VaeConfig {
    let mut c = VaeConfig::cyclic(o, Combine::Concat);
    (c.model.d_model, c.model.d_ff, c.model.heads, c.model.layers) = (16, 32, 2, 1);
    c
}

/// With dropout, the phases' threads draw masks from Burn's one generator: a run must not
/// depend on which thread drew first (each step re-seeds it under a lock). Two runs of the same
/// seed give the same losses, epoch by epoch, and the same weights.
#[test]
fn training_with_dropout_does_not_depend_on_the_thread_order() {
    let o = Ontology::falls();
    let phases = samples(&o, 4);
    let mut cfg = tiny(&o);
    cfg.model.dropout = 0.1;
    let settings = TrainSettings {
        epochs: 3,
        batch: 2,
        learning_rate: 3e-3,
        final_learning_rate: None,
        kl_weight: 1e-3,
        kl_sum: false,
        initial_weight: 1.0,
        initial_vertex_weight: 0.0,
        joint_weight: 0.0,
        vertex_weight: 0.0,
        vertex_stride: 200,
        floor_weight: 0.0,
        spectrum_weight: 0.0,
        critic_weight: 0.0,
        critic: None,
        critic_ensemble: Vec::new(),
        limit_weight: 0.0,
        ending_weight: 0.0,
        ending_low_weight: 0.0,
        ending_side_weight: 0.0,
        feet_weight: 0.0,
        floor_prior_weight: 0.0,
        checkpoint_every: 0,
        seed: 5,
        augment: false,
    };
    let run = || {
        let device = Device::flex().autodiff();
        device.seed(1);
        let model = cfg.init(&device);
        let hooks =
            Hooks { first_epoch: 0, dropout: true, progress: &mut |_| {}, checkpoint: &mut |_, _| {} };
        let extras = Extras { skin: None, critics: &[], fps: 15.0, sides: None };
        let (model, log) = train(model, &phases, &settings, true, &device, &|_, _| None, extras, hooks);
        // The weights, through what they generate (the saved bytes also hold Burn's random
        // parameter ids).
        let req: Vec<PhaseRequest> = phases
            .iter()
            .map(|p| PhaseRequest { labels: p[0].labels.clone(), frames: p[0].frames.len(), seed: 11 })
            .collect();
        let frames =
            generate(&model.valid().decoders(), &req, phases[0][0].initial, 1.0, true, &Device::flex());
        (log.iter().map(|r| (r.params, r.kl, r.initial)).collect::<Vec<_>>(), frames)
    };
    let (log_a, frames_a) = run();
    // Another thread keeps a core busy, so the phases' threads run in another order.
    let busy = std::sync::atomic::AtomicBool::new(true);
    let (log_b, frames_b) = std::thread::scope(|s| {
        s.spawn(|| {
            let mut x = 0u64;
            while busy.load(std::sync::atomic::Ordering::Relaxed) {
                x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
            }
        });
        let r = run();
        busy.store(false, std::sync::atomic::Ordering::Relaxed);
        r
    });
    assert_eq!(log_a, log_b, "the same seed gives the same losses");
    assert_eq!(frames_a, frames_b, "and weights that generate the same frames");
}
