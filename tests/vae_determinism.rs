//! Training does not depend on the order its threads run in, and goes on from a checkpoint. A
//! file of its own: Burn's random generator is one per process, and the other tests, run beside
//! these on other threads, seed it and draw from it; these two take turns ([`ALONE`]).

use burn::prelude::*;
use fallgen::rng::fnv1a;
use fallgen::score::ontology::Ontology;
use fallgen::vae::inference::{PhaseRequest, generate};
use fallgen::vae::model::FallVae;
use fallgen::vae::model::{Combine, VaeConfig};
use fallgen::vae::training::run::{Run, Sink};
use fallgen::vae::training::{Extras, Hooks, TrainSettings, optimizer, train};
use fallgen::vae::weights::{
    load_into, model_bytes, optimizer_states_bytes, read_optimizer_states, with_ext,
};
use std::path::Path;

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
        // Above 0, so that the decoder also runs on the prior's latents (its own turn).
        limit_weight: 0.1,
        limit_phases: Vec::new(),
        ending_weight: 0.0,
        ending_low_weight: 0.0,
        ending_side_weight: 0.0,
        feet_weight: 0.0,
        feet_phases: Vec::new(),
        floor_prior_weight: 0.0,
        floor_prior_phases: Vec::new(),
        floor_prior_every: 0,
        broadcast_kinematics: false,
        spectrum_prior_weight: 0.0,
        band_prior_weight: 0.0,
        band_prior_floor: false,
        band_prior_per_joint: false,
        band_prior_windows: 0,
        speed_prior_weight: 0.0,
        speed_prior_windows: 0,
        speed_prior_still_below: 0.0,
        speed_prior_still_body: false,
        spectrum_prior_phases: Vec::new(),
        exposure_epochs: Vec::new(),
        checkpoint_every,
        seed: 5,
        augment: false,
        augment_keeps_still: false,
    }
}

/// The phases' threads draw from Burn's one generator (dropout's masks, and every parameter's
/// first values, made when it is first used): a run must not depend on which thread drew first
/// (each transformer call re-seeds it under a lock). One worker and three run the phases' steps
/// in other orders; with dropout and without, they give the same losses, epoch by epoch, and
/// the same weights.
#[test]
fn training_does_not_depend_on_the_thread_order() {
    let o = Ontology::falls();
    let phases = samples(&o, 4);
    let settings = settings(3, 0);
    let _alone = ALONE.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    for dropout in [0.1, 0.0] {
        let mut cfg = tiny(&o);
        cfg.model.dropout = dropout;
        let run = |workers| {
            let device = Device::flex().autodiff();
            device.seed(1);
            let model = cfg.init(&device);
            let hooks = Hooks {
                first_epoch: 0,
                optimizers: Vec::new(),
                workers: Some(workers),
                until: None,
                dropout: dropout > 0.0,
                progress: &mut |_| {},
                checkpoint: &mut |_, _, _| {},
            };
            let extras = Extras { skin: None, critics: &[], fps: 15.0, sides: None, phase_names: &[] };
            let (model, log, _) =
                train(model, &phases, &settings, true, &device, &|_, _| None, extras, hooks);
            // The weights, through what they generate (the saved bytes also hold Burn's random
            // parameter ids).
            let req: Vec<PhaseRequest> = phases
                .iter()
                .map(|p| PhaseRequest { labels: p[0].labels.clone(), frames: p[0].frames.len(), seed: 11 })
                .collect();
            let frames =
                generate(&model.valid().decoders(), &req, phases[0][0].initial, 1.0, true, &Device::flex());
            (log.iter().map(|r| (r.params, r.kl, r.initial, r.limits)).collect::<Vec<_>>(), frames)
        };
        let (log_a, frames_a) = run(1);
        let (log_b, frames_b) = run(3);
        assert_eq!(log_a, log_b, "dropout {dropout}: the same seed gives the same losses");
        assert_eq!(frames_a, frames_b, "dropout {dropout}: and weights that generate the same frames");
    }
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
    let extras = || Extras { skin: None, critics: &[], fps: 15.0, sides: None, phase_names: &[] };
    let params = |log: &[fallgen::vae::config::LogRow]| {
        log.iter().map(|r| (r.epoch, r.params, r.kl)).collect::<Vec<_>>()
    };
    let fresh = || {
        device.seed(1);
        cfg.init(&device)
    };
    let mut checkpoints: Vec<(usize, Vec<u8>, Vec<u8>)> = Vec::new();
    let (_, whole, _) = train(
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
            workers: None,
            until: None,
            dropout: true,
            progress: &mut |_| {},
            checkpoint: &mut |m: &FallVae, epoch, states| {
                let bytes = model_bytes(m).expect("a record in memory");
                let adam = optimizer_states_bytes(epoch, fnv1a(&bytes), &states);
                checkpoints.push((epoch, bytes, adam));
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
            workers: None,
            until: None,
            dropout: true,
            progress: &mut |_| {},
            checkpoint: &mut |_, _, _| {},
        };
        params(&train(model, &phases, &settings, true, &device, &|_, _| None, extras(), hooks).1)
    };
    let loaded = || {
        load_into(fresh(), "checkpoint.bin", "checkpoint.json", bytes.clone()).expect("the checkpoint loads")
    };
    let states = read_optimizer_states("checkpoint.adam", adam, *at, fnv1a(bytes), phases.len())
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

/// A run stopped before an epoch (`Hooks::until`, as exposure stops one to draw its poses) and
/// given back its model and optimisers goes on as the run that never stopped: the same losses.
#[test]
fn a_run_stopped_and_given_back_its_optimisers_goes_on_as_if_never_stopped() {
    let o = Ontology::falls();
    let phases = samples(&o, 4);
    let mut cfg = tiny(&o);
    cfg.model.dropout = 0.1;
    let settings = settings(6, 0);
    let _alone = ALONE.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let device = Device::flex().autodiff();
    let extras = || Extras { skin: None, critics: &[], fps: 15.0, sides: None, phase_names: &[] };
    let rows = |log: &[fallgen::vae::config::LogRow]| {
        log.iter().map(|r| (r.epoch, r.params, r.kl, r.limits)).collect::<Vec<_>>()
    };
    let run = |model, first_epoch, optimizers, until| {
        let hooks = Hooks {
            first_epoch,
            optimizers,
            workers: None,
            until,
            dropout: true,
            progress: &mut |_| {},
            checkpoint: &mut |_, _, _| {},
        };
        train(model, &phases, &settings, true, &device, &|_, _| None, extras(), hooks)
    };
    device.seed(1);
    let (_, whole, _) = run(cfg.init(&device), 0, Vec::new(), None);
    device.seed(1);
    let (model, first, optimizers) = run(cfg.init(&device), 0, Vec::new(), Some(3));
    assert_eq!(first.len(), 3, "stopped before epoch 3");
    let (_, rest, _) = run(model, 3, optimizers, None);
    assert_eq!(rows(&[first, rest].concat()), rows(&whole), "stopped and gone on: the same run");
}

/// The optimisers' file is checked before any length in it is trusted: cut short, changed, of
/// another epoch or another model, it is an error with the file's name, never a panic.
#[test]
fn a_damaged_optimisers_file_is_an_error() {
    let states = vec![vec![1u8, 2, 3], Vec::new(), vec![9; 40]];
    let good = optimizer_states_bytes(25, 77, &states);
    assert_eq!(read_optimizer_states("a.adam", &good, 25, 77, 3).expect("it reads back"), states);
    let refused = |bytes: &[u8], epoch, model, phases| {
        let e = read_optimizer_states("a.adam", bytes, epoch, model, phases).expect_err("refused");
        let text = e.to_string();
        assert!(text.starts_with("a.adam"), "{text}");
        text
    };
    assert!(refused(&good, 50, 77, 3).contains("epoch 25"));
    assert!(refused(&good, 25, 78, 3).contains("another model"));
    assert!(refused(&good, 25, 77, 2).contains("3 phases"));
    for cut in [0, 7, 20, 35, good.len() - 1] {
        refused(&good[..cut], 25, 77, 3);
    }
    let mut flipped = good.clone();
    flipped[40] ^= 1;
    assert!(refused(&flipped, 25, 77, 3).contains("hash"));
    // A length that points past the end, with a hash that fits it (as a forged file would).
    let mut long = good[..good.len() - 8].to_vec();
    long[28..36].copy_from_slice(&u64::MAX.to_le_bytes());
    let hash = fnv1a(&long);
    long.extend_from_slice(&hash.to_le_bytes());
    assert!(refused(&long, 25, 77, 3).contains("past the end"));
}

/// A checkpoint's files (the drawn poses only where the run draws them).
const CHECKPOINT_FILES: [&str; 5] = ["bin", "json", "csv", "adam", "exposure.json"];

/// What a run tells its caller, kept for the test; at `keep`, the checkpoint's files copied
/// aside, as a run killed just after it would have left them.
struct Watch {
    keep: usize,
    aside: std::path::PathBuf,
    resumed: Option<Result<(), String>>,
}

impl Sink for Watch {
    fn resumed(
        &mut self,
        _epoch: usize,
        _checkpoint: &Path,
        optimisers: Result<(), &fallgen::vae::VaeError>,
    ) {
        self.resumed = Some(optimisers.map_err(ToString::to_string));
    }

    fn checkpoint(&mut self, epoch: usize, path: &Path, written: Result<(), &fallgen::vae::VaeError>) {
        written.expect("the checkpoint is written");
        if epoch == self.keep {
            for ext in CHECKPOINT_FILES {
                let from = with_ext(path, ext);
                if ext != "exposure.json" || from.exists() {
                    std::fs::copy(from, self.aside.join(format!("ckpt.{ext}"))).expect("copied aside");
                }
            }
        }
    }
}

/// `fallgen train` killed after a checkpoint and run again with `--resume` (through
/// `training::run`, its files on disk: the model, the optimisers' file, the loss log) writes the
/// uninterrupted run's loss log, every epoch's losses to the last bit. With its optimisers'
/// file damaged, it says so and goes on from the weights with fresh moments.
#[test]
fn a_killed_run_resumed_from_its_files_writes_the_uninterrupted_log() {
    let dir = std::env::temp_dir().join(format!("fallgen-resume-{}", std::process::id()));
    let aside = dir.join("aside");
    std::fs::create_dir_all(&aside).unwrap();
    let _alone = ALONE.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let train_into = tiny_run(&dir, "");
    let mut watch = Watch { keep: 1, aside: aside.clone(), resumed: None };
    let whole = train_into(&dir.join("whole"), false, &mut watch).expect("the run trains");
    assert_eq!(whole.len(), 4, "a header and three epochs: {whole:?}");
    let put_back = |out: &Path| put_back(&aside, out);
    let out = dir.join("killed");
    put_back(&out);
    let mut watch = Watch { keep: 0, aside: aside.clone(), resumed: None };
    let resumed = train_into(&out, true, &mut watch).expect("the run resumes");
    assert_eq!(watch.resumed, Some(Ok(())), "resumed with its optimisers");
    assert_eq!(resumed, whole, "the resumed run's log is the uninterrupted one's");
    assert!(!with_ext(&out, "ckpt.adam").exists(), "a finished run leaves no checkpoint");

    // The optimisers' file cut short: said, and the run goes on from the weights.
    let out = dir.join("damaged");
    put_back(&out);
    let adam = with_ext(&out, "ckpt.adam");
    let bytes = std::fs::read(&adam).unwrap();
    std::fs::write(&adam, &bytes[..bytes.len() / 2]).unwrap();
    let mut watch = Watch { keep: 0, aside: aside.clone(), resumed: None };
    let fresh = train_into(&out, true, &mut watch).expect("the run resumes");
    let said = watch.resumed.expect("the run says how it resumed").expect_err("not exactly");
    assert!(said.contains("ckpt.adam") && said.contains("hash"), "{said}");
    assert_eq!(fresh[..2], whole[..2], "the log up to the checkpoint is kept");
    assert_ne!(fresh[2..], whole[2..], "fresh moments: another run from there");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Trains the tiny config (with `extra` lines in its `[train]`) through `training::run`, as
/// `fallgen train` does, into `out`; the loss log without its speed column.
fn tiny_run(dir: &Path, extra: &str) -> impl Fn(&Path, bool, &mut Watch) -> Result<Vec<String>, String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = dir.join(format!("tiny-{}.toml", fnv1a(extra.as_bytes())));
    std::fs::write(
        &config,
        format!(
            "[model]\ncombine = \"concat\"\nd_model = 16\nd_ff = 32\nheads = 2\nlayers = 1\ndropout = 0.1\n\
             max_frames = 200\nfps = 15.0\nresidual = true\n\n[train]\nepochs = 3\nbatch = 64\n\
             learning_rate = 0.003\nkl_weight = 0.01\ninitial_weight = 1.0\njoint_weight = 1.0\n\
             limit_weight = 0.1\ncheckpoint_every = 1\nseed = 7\naugment = false\n{extra}"
        ),
    )
    .unwrap();
    let bodies = fallgen::dataset::load_bodies(&root.join("data/bodies")).unwrap();
    move |out: &Path, resume: bool, watch: &mut Watch| {
        let run = Run::new(
            &config,
            out,
            false,
            &root.join("data/dataset"),
            &bodies,
            None,
            Device::flex().autodiff(),
        )
        .expect("the tiny config reads");
        run.train(resume, watch).map_err(|e| e.to_string())?;
        // Every column but the last (the speed).
        let log = std::fs::read_to_string(with_ext(out, "csv")).unwrap();
        Ok(log.lines().map(|l| l.rsplit_once(',').map_or(l, |(a, _)| a).to_string()).collect())
    }
}

/// The checkpoint's files copied aside by a [`Watch`], put back beside `out`.
fn put_back(aside: &Path, out: &Path) {
    for ext in CHECKPOINT_FILES {
        let from = aside.join(format!("ckpt.{ext}"));
        if from.exists() {
            std::fs::copy(from, with_ext(out, &format!("ckpt.{ext}"))).unwrap();
        }
    }
}

/// With exposure (the prior's draws from the poses generation starts each phase from, drawn
/// at epoch 1), the run is another run from then on (the limit term on the prior's draws sees
/// other falls). Killed after epoch 2 and resumed, it goes on with the poses drawn at epoch 1,
/// kept beside the checkpoint; killed after epoch 1, it draws them from the checkpoint's model:
/// either way the uninterrupted log to the last bit. With the kept poses damaged or of another
/// epoch, resuming stops with the file's name and nothing is written.
#[test]
fn an_exposed_run_resumed_from_its_files_writes_the_uninterrupted_log() {
    let dir = std::env::temp_dir().join(format!("fallgen-exposure-{}", std::process::id()));
    let aside = dir.join("aside");
    std::fs::create_dir_all(&aside).unwrap();
    let _alone = ALONE.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let plain = tiny_run(&dir, "")(
        &dir.join("plain"),
        false,
        &mut Watch { keep: 0, aside: aside.clone(), resumed: None },
    )
    .expect("the run trains");
    let exposed = tiny_run(&dir, "exposure_epochs = [1]\n");
    for keep in [1, 2] {
        let _ = std::fs::remove_file(aside.join("ckpt.exposure.json"));
        let mut watch = Watch { keep, aside: aside.clone(), resumed: None };
        let whole = exposed(&dir.join("whole"), false, &mut watch).expect("the run trains");
        assert_eq!(whole[..2], plain[..2], "the same run up to the epoch the poses are drawn at");
        assert_ne!(whole[2..], plain[2..], "then the prior's draws start elsewhere");
        assert_eq!(
            aside.join("ckpt.exposure.json").exists(),
            keep == 2,
            "the poses drawn before the checkpoint are kept with it"
        );
        let out = dir.join(format!("killed-{keep}"));
        put_back(&aside, &out);
        let mut watch = Watch { keep: 0, aside: aside.clone(), resumed: None };
        let resumed = exposed(&out, true, &mut watch).expect("the run resumes");
        assert_eq!(
            resumed, whole,
            "killed after epoch {keep}: the resumed run's log is the uninterrupted one's"
        );
        assert!(!with_ext(&out, "ckpt.exposure.json").exists(), "a finished run leaves no checkpoint");
    }

    let out = dir.join("damaged");
    put_back(&aside, &out);
    let poses = with_ext(&out, "ckpt.exposure.json");
    let text = std::fs::read_to_string(&poses).unwrap();
    let other_epoch = text.replacen("\"epoch\":1", "\"epoch\":2", 1);
    assert_ne!(other_epoch, text, "the file names its epoch");
    let few = text.replacen("[[", "[[null],[", 1);
    for damaged in [&text[..text.len() / 2], &few, &text.replacen("0.", "1e99", 1), &other_epoch] {
        std::fs::write(&poses, damaged).unwrap();
        let e = exposed(&out, true, &mut Watch { keep: 0, aside: aside.clone(), resumed: None })
            .expect_err("refused");
        assert!(e.contains("ckpt.exposure.json"), "{e}");
        assert!(!with_ext(&out, "csv").exists(), "nothing written: {e}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Exposure's poses are drawn trial by trial, each from its own seed, so sharing the trials
/// among threads (as a run does, one a core) gives the poses one thread gives.
#[test]
fn exposure_draws_the_same_poses_on_any_number_of_threads() {
    let o = Ontology::falls();
    let phases = samples(&o, 5);
    let _alone = ALONE.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let device = Device::flex();
    device.seed(3);
    let model = tiny(&o).init(&device).decoders();
    let start = phases[0][0].initial;
    let draw =
        |threads| fallgen::vae::training::exposure::draw(&model, &phases, &start, 7, 300, threads, &device);
    // One thread first: Burn makes a fresh model's parameters when they are first used.
    let one = draw(1);
    assert_eq!(
        one.poses.iter().flatten().filter(|p| p.is_some()).count(),
        phases.iter().map(Vec::len).sum::<usize>()
    );
    assert_eq!(draw(2), one, "two threads");
    assert_eq!(draw(4), one, "more threads than cores");
    assert_eq!(draw(9), one, "more threads than trials");
}
