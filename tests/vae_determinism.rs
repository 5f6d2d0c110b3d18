//! Training does not depend on the order its threads run in, and goes on from a checkpoint. A
//! file of its own: Burn's random generator is one per process, and the other tests, run beside
//! these on other threads, seed it and draw from it; these two take turns ([`ALONE`]).

use burn::prelude::*;
use fallgen::score::ontology::Ontology;
use fallgen::vae::inference::{PhaseRequest, generate};
use fallgen::vae::model::FallVae;
use fallgen::vae::model::{Combine, VaeConfig};
use fallgen::vae::training::{Extras, Hooks, TrainSettings, optimizer, train};
use fallgen::vae::weights::{load_into, model_bytes, optimizer_states_bytes, read_optimizer_states};

mod common;
use common::samples;

/// A model 16 wide, one layer, two heads.
fn tiny(o: &Ontology) -> VaeConfig {
    let mut c = VaeConfig::cyclic(o, Combine::Concat);
    (c.model.d_model, c.model.d_ff, c.model.heads, c.model.layers) = (16, 32, 2, 1);
    c
}

/// Both tests seed and draw from Burn's one generator.
static ALONE: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn settings(epochs: usize, checkpoint_every: usize) -> TrainSettings {
    TrainSettings {
        epochs,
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
        checkpoint_every,
        seed: 5,
        augment: false,
    }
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
    let settings = settings(3, 0);
    let _alone = ALONE.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let run = || {
        let device = Device::flex().autodiff();
        device.seed(1);
        let model = cfg.init(&device);
        let hooks = Hooks {
            first_epoch: 0,
            optimizers: Vec::new(),
            dropout: true,
            progress: &mut |_| {},
            checkpoint: &mut |_, _, _| {},
        };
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

/// A run resumed from its checkpoint (as `fallgen train --resume` does: the model's record and
/// the optimisers' states through the checkpoint's bytes, into a freshly made model) goes on
/// exactly as the uninterrupted run did: the same losses in the epochs after the checkpoint.
/// Without the optimisers' states (an older checkpoint) it goes on from the weights with fresh
/// moments: close to the uninterrupted run, nearer it than a fresh model.
#[test]
fn a_run_resumed_from_its_checkpoint_goes_on_as_if_never_stopped() {
    let o = Ontology::falls();
    let phases = samples(&o, 4);
    let mut cfg = tiny(&o);
    cfg.model.dropout = 0.1;
    let settings = settings(8, 4);
    let _alone = ALONE.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let device = Device::flex().autodiff();
    let extras = || Extras { skin: None, critics: &[], fps: 15.0, sides: None };
    let params = |log: &[fallgen::vae::config::LogRow]| {
        log.iter().map(|r| (r.epoch, r.params, r.kl)).collect::<Vec<_>>()
    };
    let fresh = || {
        device.seed(1);
        cfg.init(&device)
    };
    let mut checkpoints: Vec<(usize, Vec<u8>, Vec<u8>)> = Vec::new();
    let (_, whole) = train(
        fresh(),
        &phases,
        &settings,
        true,
        &device,
        &|_, _| None,
        extras(),
        Hooks {
            first_epoch: 0,
            optimizers: Vec::new(),
            dropout: true,
            progress: &mut |_| {},
            checkpoint: &mut |m: &FallVae, epoch, states| {
                let adam = optimizer_states_bytes(epoch, &states);
                checkpoints.push((epoch, model_bytes(m).expect("a record in memory"), adam));
            },
        },
    );
    let [(at, bytes, adam)] = &checkpoints[..] else {
        panic!("one checkpoint, at epoch 4: {:?}", checkpoints.iter().map(|c| c.0).collect::<Vec<_>>())
    };
    assert_eq!(*at, 4);
    let resume = |model: FallVae, optimizers| {
        let hooks = Hooks {
            first_epoch: *at,
            optimizers,
            dropout: true,
            progress: &mut |_| {},
            checkpoint: &mut |_, _, _| {},
        };
        params(&train(model, &phases, &settings, true, &device, &|_, _| None, extras(), hooks).1)
    };
    let loaded = || {
        load_into(fresh(), "checkpoint.bin", "checkpoint.json", bytes.clone()).expect("the checkpoint loads")
    };
    let states = read_optimizer_states("checkpoint.adam", adam, *at, phases.len())
        .expect("the optimisers' file reads");
    let optimizers = states
        .into_iter()
        .map(|s| optimizer().from_bytes(burn::tensor::Bytes::from_bytes_vec(s)).expect("a state loads"))
        .collect();
    let exact = resume(loaded(), optimizers);
    let whole = params(&whole);
    assert_eq!(exact, whole[4..], "resumed with its optimisers, the run is the uninterrupted one");
    let moments_lost = resume(loaded(), Vec::new());
    let restarted = resume(fresh(), Vec::new());
    assert_eq!(
        moments_lost.iter().map(|r| r.0).collect::<Vec<_>>(),
        vec![5, 6, 7, 8],
        "the epochs after the checkpoint"
    );
    let (w, r, f) = (whole[4].1, moments_lost[0].1, restarted[0].1);
    assert!(
        (r - w).abs() < (f - w).abs() / 2.0,
        "epoch 5: resumed {r}, uninterrupted {w}, from a fresh model {f}"
    );
}

/// The optimisers' file is checked before any length in it is trusted: cut short, changed, of
/// another epoch or another model, it is an error with the file's name, never a panic.
#[test]
fn a_damaged_optimisers_file_is_an_error() {
    let states = vec![vec![1u8, 2, 3], Vec::new(), vec![9; 40]];
    let good = optimizer_states_bytes(25, &states);
    assert_eq!(read_optimizer_states("a.adam", &good, 25, 3).expect("it reads back"), states);
    let refused = |bytes: &[u8], epoch, phases| {
        let e = read_optimizer_states("a.adam", bytes, epoch, phases).expect_err("refused");
        let text = e.to_string();
        assert!(text.starts_with("a.adam"), "{text}");
        text
    };
    assert!(refused(&good, 50, 3).contains("epoch 25"));
    assert!(refused(&good, 25, 2).contains("3 phases"));
    for cut in [0, 7, 20, good.len() - 1] {
        refused(&good[..cut], 25, 3);
    }
    let mut flipped = good.clone();
    flipped[30] ^= 1;
    assert!(refused(&flipped, 25, 3).contains("hash"));
    // A length that points past the end, with a hash that fits it (as a hostile file would).
    let mut long = good[..good.len() - 8].to_vec();
    long[20..28].copy_from_slice(&u64::MAX.to_le_bytes());
    let hash = fallgen::rng::fnv1a(&long);
    long.extend_from_slice(&hash.to_le_bytes());
    assert!(refused(&long, 25, 3).contains("past the end"));
}
