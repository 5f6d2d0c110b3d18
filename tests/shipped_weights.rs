//! The shipped weights: they load, they describe themselves, every variant generates a
//! sample of all label combinations cleanly (finite, on the floor, continuous), the same
//! inputs give the same fall, and broken or mismatched files are errors that say what is wrong.

use std::path::Path;

use burn::prelude::*;
use fallgen::score::ontology::Ontology;
use fallgen::vae::VaeError;
use fallgen::vae::inference::{generate_fall, problems, settle};
use fallgen::vae::weights::{Weights, with_ext};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn read(name: &str) -> Weights {
    Weights::read(&root().join("weights").join(name), &Device::flex()).unwrap_or_else(|e| panic!("{e}"))
}

/// `name`'s decoders in f32 as they were trained (`weights/f32/NAME.bin`, its shipped metadata).
fn read_f32(name: &str, device: &Device) -> Weights {
    let meta = std::fs::read_to_string(with_ext(&root().join("weights").join(name), "json")).unwrap();
    let bin = std::fs::read(root().join("weights/f32").join(format!("{name}.bin"))).unwrap();
    Weights::from_bytes(name, &meta, "f32", bin, device).unwrap()
}

/// `count` label sets spread over all combinations: a stride through the odometer of
/// combinations that is prime to every group's size, so each value of each group comes up.
fn spread(o: &Ontology, count: usize) -> Vec<fallgen::score::ontology::LabelSet> {
    let groups: Vec<(usize, usize, usize)> = o.groups().map(|(p, g, gr)| (p, g, gr.values.len())).collect();
    let total: usize = groups.iter().map(|g| g.2).product();
    (0..total)
        .step_by(397)
        .take(count)
        .map(|n| {
            let mut l = o.default_labels();
            let mut k = n;
            for &(p, g, count) in &groups {
                l.choices[p][g] = k % count;
                k /= count;
            }
            l
        })
        .collect()
}

#[test]
fn every_variant_generates_a_spread_of_combinations_cleanly() {
    let o = Ontology::falls();
    let bodies = fallgen::dataset::load_bodies(&root().join("data/bodies")).unwrap();
    let device = Device::flex();
    for (name, baseline) in [
        ("concat", false),
        ("concat-critic", false),
        ("concat-switches", false),
        ("concat-switches-kl", false),
        ("concat-critic-band", false),
        ("concat-critic-alone", false),
        ("concat-critic-full-band", false),
        ("concat-critic-ensemble", false),
        ("concat-critic-ensemble-long", false),
        ("concat-critic-ensemble5-long-gate-onset", false),
        ("concat-critic-ensemble-longer-gate-band-limit", false),
        ("concat-critic-ensemble-longer-gate-band-limit-exposure", false),
        ("concat-critic-ensemble-longer-gate-band-limit-exposure-floor", false),
        ("concat-critic-ensemble-longer-gate-band-limit-exposure-floor-sparse-broadcast", false),
        ("add", false),
        ("baseline", true),
    ] {
        let w = read(name);
        assert_eq!(w.meta.baseline, baseline);
        assert!(w.meta.held_out_joint_error_mm.is_some_and(f32::is_finite));
        for (i, l) in spread(&o, if baseline { 8 } else { 16 }).into_iter().enumerate() {
            for seed in [1u64, 2] {
                let seeds = [seed * 1000, seed * 1000 + 1, seed * 1000 + 2];
                let raw = generate_fall(&w, &l, &seeds, &[], 1.0, &device);
                let body = bodies.values().nth(i % 2).unwrap();
                let clip = settle(&raw, body);
                let p = problems(&clip, body);
                assert!(p.is_empty(), "{name} {} seed {seed}: {p:?}", o.describe(&l));
                assert_eq!(clip.phases.len(), 3);
            }
        }
    }
}

#[test]
fn the_same_inputs_give_the_same_fall_and_other_seeds_another() {
    let o = Ontology::falls();
    let w = read("concat");
    let l = o
        .parse("impact=arms.explosion&glitch=flail.fast&fall=surrender.side.crumpled")
        .unwrap_or_else(|_| o.default_labels());
    let device = Device::flex();
    let a = generate_fall(&w, &l, &[4, 5, 6], &[], 1.0, &device);
    let b = generate_fall(&w, &l, &[4, 5, 6], &[], 1.0, &device);
    assert_eq!(a, b);
    let c = generate_fall(&w, &l, &[4, 5, 7], &[], 1.0, &device);
    assert_eq!(a.trans[..a.phases[2].start], c.trans[..c.phases[2].start], "earlier phases are kept");
    assert_ne!(a.trans, c.trans);
    // Requested lengths are kept.
    let d = generate_fall(&w, &l, &[4, 5, 6], &[Some(10), Some(20), Some(30)], 1.0, &device);
    assert_eq!(d.frame_count(), 60);
}

#[test]
fn broken_and_mismatched_weights_say_what_is_wrong() {
    let base = root().join("weights/concat");
    let meta = std::fs::read_to_string(with_ext(&base, "json")).unwrap();
    let bin = std::fs::read(with_ext(&base, "bin")).unwrap();
    let device = Device::flex();
    let load =
        |m: &str, b: Vec<u8>| Weights::from_bytes("concat.json", m, "concat.bin", b, &device).err().unwrap();
    // Each failure is its own variant, and its message (with its causes) names the file.
    let says = |e: &VaeError, file: &str, what: &str| {
        let line = fallgen::error::report(e);
        assert!(line.contains(file) && line.contains(what), "{line}");
    };

    let e = load(&meta, b"not weights".to_vec());
    assert!(matches!(&e, VaeError::Record { file, .. } if file == "concat.bin"), "{e:?}");
    says(&e, "concat.bin", "not a weights file");
    let e = load(&meta, bin[..bin.len() / 2].to_vec());
    assert!(matches!(&e, VaeError::Record { .. } | VaeError::Fit { .. }), "{e:?}");
    says(&e, "concat.bin", "");
    let e = load("{ not json", bin.clone());
    assert!(matches!(&e, VaeError::Meta { file, .. } if file == "concat.json"), "{e:?}");
    says(&e, "concat.json", "not fallgen weights metadata");

    let mut v: serde_json::Value = serde_json::from_str(&meta).unwrap();
    v["format"] = serde_json::json!(99);
    let e = load(&v.to_string(), bin.clone());
    assert!(matches!(e, VaeError::Version { found: 99, .. }), "{e:?}");
    says(&e, "concat.json", "format 99");

    let mut v: serde_json::Value = serde_json::from_str(&meta).unwrap();
    v["ontology"]["phases"][0]["groups"][0]["values"][0]["name"] = serde_json::json!("elbow");
    let e = load(&v.to_string(), bin.clone());
    assert!(matches!(e, VaeError::Ontology { .. }), "{e:?}");
    says(&e, "concat.json", "another ontology");

    // A model config that does not fit the weights (another width).
    let mut v: serde_json::Value = serde_json::from_str(&meta).unwrap();
    v["settings"]["model"]["d_model"] = serde_json::json!(32);
    let e = load(&v.to_string(), bin.clone());
    assert!(matches!(e, VaeError::Fit { .. }), "{e:?}");
    says(&e, "concat.bin", "do not fit the model");

    // The baseline's weights with the cyclic model's metadata: too few bytes for its weights,
    // refused before the model is built.
    let baseline = std::fs::read(with_ext(&root().join("weights/baseline"), "bin")).unwrap();
    let len = baseline.len();
    let e = load(&meta, baseline);
    assert!(matches!(e, VaeError::Record { .. }), "{e:?}");
    says(&e, "concat.bin", &format!("{len} bytes cannot hold the 294912 or more weights"));

    // Sizes past the stated limits, or that the layers cannot be built with, are refused by
    // name before anything is allocated.
    for (field, value, want) in [
        ("d_model", serde_json::json!(1_000_000_000u64), "d_model = 1000000000: it must be 1 to 1024"),
        ("layers", serde_json::json!(0), "layers = 0: it must be 1 to 32"),
        ("heads", serde_json::json!(3), "d_model = 64 is not a multiple of heads = 3"),
        ("max_frames", serde_json::json!(4_000_000_000u64), "max_frames = 4000000000"),
    ] {
        let mut v: serde_json::Value = serde_json::from_str(&meta).unwrap();
        v["settings"]["model"][field] = value;
        let e = load(&v.to_string(), bin.clone());
        assert!(matches!(e, VaeError::Settings { .. }), "{field}: {e:?}");
        says(&e, "concat.json", want);
    }
    // A model far larger than the record: refused before it is built.
    let mut v: serde_json::Value = serde_json::from_str(&meta).unwrap();
    v["settings"]["model"]["d_model"] = serde_json::json!(1024);
    v["settings"]["model"]["d_ff"] = serde_json::json!(8192);
    v["settings"]["model"]["layers"] = serde_json::json!(32);
    let e = load(&v.to_string(), bin.clone());
    says(&e, "concat.bin", "cannot hold");

    // A missing file keeps its path and the system's error as the cause.
    let e = Weights::read(&root().join("weights/no-such-model"), &device).err().unwrap();
    match &e {
        VaeError::Io(io) => {
            assert!(io.path.ends_with("no-such-model.json"), "{io:?}");
            assert_eq!(io.source.kind(), std::io::ErrorKind::NotFound);
        }
        other => panic!("{other:?}"),
    }
}

/// The shipped critic, and the positions readers of another family, reproduce the held-out
/// accuracy their files record, read the phases far above chance, and are not the evaluation's
/// recognizer (another architecture and seed).
#[test]
fn the_critic_reads_held_out_phases_as_its_file_says() {
    for (name, positions) in [
        ("weights/critic", false),
        ("weights/reader-31", true),
        ("weights/reader-33", true),
        ("weights/reader-35", true),
    ] {
        reads_held_out_phases_as_its_file_says(name, positions);
    }
}

fn reads_held_out_phases_as_its_file_says(name: &str, positions: bool) {
    let o = Ontology::falls();
    let c = fallgen::vae::critic::CriticWeights::read(&root().join(name), &Device::flex())
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(c.meta.positions, positions, "{name}");
    let split = fallgen::vae::data::Split::load(&o, &root().join("data/dataset"), false, c.meta.fps).unwrap();
    let acc = fallgen::vae::critic::training::accuracy(&c.model, &split.test);
    assert_eq!(acc.len(), c.meta.heads.len());
    for ((h, got), want) in c.meta.heads.iter().zip(&acc).zip(&c.meta.held_out_accuracy) {
        assert!((got - want).abs() < 1e-6, "{name} {h}: {got} now, {want} recorded");
    }
    // Read one phase at a time, as the app and generate-check read, the same: a critic whose
    // reading rests on how a batch was padded reads a phase alone at chance.
    let mut alone = Vec::new();
    for (p, samples) in split.test.iter().enumerate() {
        let groups = samples.first().map_or(0, |s| s.labels.len());
        let mut right = vec![0usize; groups];
        for s in samples {
            let r = fallgen::vae::inference::read_phase(
                &c.model,
                p,
                &s.frames,
                &s.initial,
                &s.labels,
                &Device::flex(),
            );
            for g in 0..groups {
                right[g] += usize::from(r.read[g] == s.labels[g]);
            }
        }
        alone.extend(right.iter().map(|&r| r as f32 / samples.len().max(1) as f32));
    }
    for ((h, one), batched) in c.meta.heads.iter().zip(&alone).zip(&acc) {
        assert!((one - batched).abs() < 1e-6, "{name} {h}: {one} a phase at a time, {batched} in batches");
    }
    for ((h, a), (_, _, g)) in c.meta.heads.iter().zip(&acc).zip(o.groups()) {
        let chance = 1.0 / g.values.len() as f32;
        assert!(*a > chance + 0.25, "{name} {h}: {a} (chance {chance})");
    }
    let rec = fallgen::eval::RecognizerWeights::read(&root().join("weights/recognizer")).unwrap();
    assert_ne!(rec.meta.training.seed, c.meta.seed, "the critic and the recognizer share a seed");
}

/// A length the model cannot make is named with what is used; what it can make says nothing.
#[test]
fn lengths_past_the_model_are_named() {
    use fallgen::vae::inference::limit_notices;
    let (baseline, concat) = (read("baseline"), read("concat"));
    let l = baseline.meta.ontology.default_labels();
    let seeds = [1, 2, 3];
    let six = vec![Some(90); 3];
    assert_eq!(limit_notices(&concat.meta, &l, &seeds, &six), Vec::<String>::new());
    let whole = limit_notices(&baseline.meta, &l, &seeds, &six);
    assert_eq!(whole.len(), 1, "{whole:?}");
    assert!(whole[0].contains("18.00 s") && whole[0].contains("13.33 s"), "{whole:?}");
    let long = limit_notices(&concat.meta, &l, &seeds, &[None, Some(400), None]);
    assert_eq!(long.len(), 1, "{long:?}");
    assert!(long[0].contains("glitch") && long[0].contains("26.67 s") && long[0].contains("13.33 s is used"));
}

/// The shipped decoders are stored in f16 (half the page's download); their falls stay within
/// the stated tolerance of the f32 decoders they were rounded from (kept in the model's
/// checkpoint `NAME.vae`, or as trained in `weights/f32/NAME.bin`), over a spread of scores
/// and seeds.
#[test]
fn half_precision_decoders_generate_within_tolerance_of_f32() {
    use fallgen::motion::kinematics::RestSkeleton;
    use fallgen::vae::weights::{HALF_TOLERANCE_M, read_checkpoint};
    let device = Device::flex();
    let o = Ontology::falls();
    let rest = RestSkeleton::reference();
    for name in [
        "concat",
        "add",
        "baseline",
        "concat-critic",
        "concat-critic-alone",
        "concat-critic-full-band",
        "concat-critic-ensemble",
        "concat-critic-ensemble-long",
        "concat-critic-ensemble5-long-gate-onset",
        "concat-critic-ensemble-longer-gate-band-limit",
        "concat-critic-ensemble-longer-gate-band-limit-exposure",
        "concat-critic-ensemble-longer-gate-band-limit-exposure-floor",
        "concat-critic-ensemble-longer-gate-band-limit-exposure-floor-sparse-broadcast",
    ] {
        let half = read(name);
        let bin = std::fs::read(with_ext(&root().join("weights").join(name), "bin")).unwrap();
        let floats: u64 = half.meta.settings.model.decoder_weights_at_least(half.meta.groups.len());
        assert!(
            (bin.len() as u64) < floats * 3,
            "{name}.bin is not f16: {} bytes for {floats}+ weights",
            bin.len()
        );
        let full = if root().join("weights/f32").join(format!("{name}.bin")).exists() {
            read_f32(name, &device)
        } else {
            let (meta, vae) =
                read_checkpoint(&with_ext(&root().join("weights").join(name), "vae"), &device).unwrap();
            Weights { meta, model: vae.decoders() }
        };
        let mut worst = 0.0f32;
        for (k, l) in spread(&o, 12).into_iter().enumerate() {
            let seeds = [k as u64 * 7 + 1, k as u64 * 7 + 2, k as u64 * 7 + 3];
            let a = generate_fall(&full, &l, &seeds, &[], 1.0, &device);
            let b = generate_fall(&half, &l, &seeds, &[], 1.0, &device);
            assert_eq!(a.frame_count(), b.frame_count());
            worst = worst.max(a.largest_joint_gap(&b, &rest));
        }
        assert!(worst <= HALF_TOLERANCE_M, "{name}: f16 moved a joint {:.2} mm", worst * 1000.0);
        // Not the same file twice: rounding does move the frames, a little.
        assert!(worst > 0.0, "{name}: the f16 and f32 falls are identical");
        eprintln!("{name}: f16 within {:.3} mm of f32", worst * 1000.0);
    }
}

/// Falls made together (each phase one batch through its decoder, as the studio's variations
/// are) are the falls made one at a time, up to the rounding of a batched product.
#[test]
fn falls_made_in_one_batch_are_the_falls_made_one_by_one() {
    use fallgen::motion::kinematics::RestSkeleton;
    use fallgen::vae::inference::generate_falls;
    let device = Device::flex();
    let o = Ontology::falls();
    let rest = RestSkeleton::reference();
    for name in ["concat", "add", "baseline"] {
        let w = read(name);
        for l in spread(&o, 3) {
            let lists: Vec<Vec<u64>> = (0..5u64).map(|k| vec![k * 10 + 1, k * 10 + 2, k * 10 + 3]).collect();
            let together = generate_falls(&w, &l, &lists, &[], 1.0, &device);
            assert_eq!(together.len(), lists.len());
            for (clip, seeds) in together.iter().zip(&lists) {
                let alone = generate_fall(&w, &l, seeds, &[], 1.0, &device);
                assert_eq!(clip.frame_count(), alone.frame_count(), "{name}");
                assert_eq!(clip.phases, alone.phases, "{name}");
                let gap = clip.largest_joint_gap(&alone, &rest);
                assert!(gap < 1e-4, "{name} {}: batched {gap} m from one by one", o.describe(&l));
            }
        }
    }
}

/// With a memory of one token the cross-attention's query and key do nothing (a softmax over
/// one score is 1): the shipped files store them as zeros, and zeroing them changes no frame.
#[test]
fn cross_attention_scores_over_one_token_change_nothing() {
    use fallgen::vae::weights::without_cross_scores;
    let device = Device::flex();
    let o = Ontology::falls();
    for name in ["concat", "add"] {
        let full = read_f32(name, &device);
        assert!(!full.meta.settings.model.memory_tokens);
        let zeroed = Weights { meta: full.meta.clone(), model: without_cross_scores(&full.model) };
        // The zeroing does reach the weights.
        let bytes = |m: &fallgen::vae::model::FallDecoder| fallgen::vae::weights::model_bytes(m).unwrap();
        assert_ne!(bytes(&full.model), bytes(&zeroed.model), "{name}: nothing was zeroed");
        for (k, l) in spread(&o, 6).into_iter().enumerate() {
            let seeds = [k as u64 + 1, k as u64 + 2, k as u64 + 3];
            let a = generate_fall(&full, &l, &seeds, &[], 1.0, &device);
            let b = generate_fall(&zeroed, &l, &seeds, &[], 1.0, &device);
            assert_eq!(a.frames_json(), b.frames_json(), "{name} {}", o.describe(&l));
        }
    }
}

/// With a memory of one token a cross-attention adds `(m Wv + bv) Wo + bo` at every step:
/// folding the output projection into the value leaves an identity (what the shipped files
/// store) and moves no joint beyond the rounding of the product.
#[test]
fn folding_the_cross_attention_output_into_its_value_moves_no_joint() {
    use fallgen::motion::kinematics::RestSkeleton;
    let device = Device::flex();
    let o = Ontology::falls();
    let rest = RestSkeleton::reference();
    for name in ["concat", "add"] {
        let full = read_f32(name, &device);
        let folded = Weights { meta: full.meta.clone(), model: full.model.with_cross_output_folded() };
        let bytes = |m: &fallgen::vae::model::FallDecoder| fallgen::vae::weights::model_bytes(m).unwrap();
        assert_ne!(bytes(&full.model), bytes(&folded.model), "{name}: nothing was folded");
        let mut worst = 0.0f32;
        for (k, l) in spread(&o, 6).into_iter().enumerate() {
            let seeds = [k as u64 + 1, k as u64 + 2, k as u64 + 3];
            let a = generate_fall(&full, &l, &seeds, &[], 1.0, &device);
            let b = generate_fall(&folded, &l, &seeds, &[], 1.0, &device);
            assert_eq!(a.frame_count(), b.frame_count());
            worst = worst.max(a.largest_joint_gap(&b, &rest));
        }
        assert!(worst < 1e-4, "{name}: folding moved a joint {:.4} mm", worst * 1000.0);
        eprintln!("{name}: folded within {:.5} mm", worst * 1000.0);
    }
}

/// The page's index.html names its weights by hand (Trunk copies files by path), so a switch of
/// `APP_MODEL` must reach it: Trunk copies the model and the reader, the page preloads the model,
/// and no other weights file is copied or fetched there.
#[test]
fn the_page_copies_and_preloads_the_weights_the_app_reads() {
    use fallgen::vae::weights::{APP_MODEL, READER};
    let html = std::fs::read_to_string(root().join("www/index.html")).unwrap();
    for name in [APP_MODEL, READER] {
        for ext in ["json", "bin"] {
            let copy = format!(
                "<link data-trunk rel=\"copy-file\" href=\"../{name}.{ext}\" data-target-path=\"weights\" />"
            );
            assert!(html.contains(&copy), "www/index.html does not copy {name}.{ext}");
        }
    }
    for ext in ["json", "bin"] {
        let preload = format!("<link rel=\"preload\" href=\"{APP_MODEL}.{ext}\" as=\"fetch\" crossorigin>");
        assert!(html.contains(&preload), "www/index.html does not preload {APP_MODEL}.{ext}");
    }
    let named: Vec<&str> =
        html.match_indices("weights/").map(|(i, _)| html[i..].split(['"', '\'']).next().unwrap()).collect();
    for path in &named {
        let stem = path.trim_end_matches(".json").trim_end_matches(".bin");
        assert!(
            stem == APP_MODEL || stem == READER,
            "www/index.html names {path}, which the app does not read"
        );
    }
    assert_eq!(named.len(), 6, "{named:?}");
}
