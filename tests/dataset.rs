//! The committed dataset: it covers every label value, regenerates byte for byte, reads back,
//! and every trial passes the dataset check.

use std::path::Path;

use fallgen::dataset::{self, check};
use fallgen::score::ontology::Ontology;

fn dir() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/dataset"))
}

fn bodies() -> std::collections::BTreeMap<fallgen::motion::body::BodyKind, fallgen::motion::body::Body> {
    dataset::load_bodies(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/bodies"))).unwrap()
}

#[test]
fn every_value_of_every_group_appears_at_least_ten_times() {
    let o = Ontology::falls();
    let m = dataset::read_manifest(dir()).unwrap();
    assert!(m.synthetic, "the manifest says the trials are synthetic");
    assert!(m.trials.len() >= 150);
    for (p, _, g) in o.groups() {
        for v in &g.values {
            let n = m.trials.iter().filter(|t| t.labels[&o.phases[p].name][&g.name] == v.name).count();
            assert!(n >= 10, "{}.{} = {} appears {n} times", o.phases[p].name, g.name, v.name);
        }
    }
}

#[test]
fn trials_regenerate_byte_for_byte() {
    let o = Ontology::falls();
    let m = dataset::read_manifest(dir()).unwrap();
    let bodies = bodies();
    let plans = dataset::plan(&o, m.trials.len(), m.seed);
    // A spread of trials (all of them: `fallgen dataset generate` and `git diff`).
    for i in (0..m.trials.len()).step_by(23) {
        let (plan, clip) = dataset::take_trial(&o, &plans[i], &bodies).unwrap();
        let (entry, bytes) = dataset::encode_trial(&o, i, &plan, &clip);
        assert_eq!(entry, m.trials[i], "manifest entry of trial {i}");
        let committed = std::fs::read(dir().join(&entry.file)).unwrap();
        assert!(committed == bytes, "{} differs from a fresh performance", entry.file);
    }
    let csv = std::fs::read_to_string(dir().join("manifest.csv")).unwrap();
    assert_eq!(csv, dataset::manifest_csv(&o, &m));
}

#[test]
fn every_committed_trial_passes_the_dataset_check() {
    let o = Ontology::falls();
    let m = dataset::read_manifest(dir()).unwrap();
    let bodies = bodies();
    let mut failures = Vec::new();
    for t in &m.trials {
        let clip = dataset::load_trial(&o, dir(), t).unwrap();
        assert_eq!(clip.source, fallgen::motion::clip::ClipSource::Synthetic);
        let measures = check::check_trial(&bodies[&t.body], &clip);
        let report = check::TrialReport { trial: t.trial.clone(), labels: String::new(), measures };
        if !report.pass() {
            failures.push(format!("{}: {}", t.trial, report.failures().join("; ")));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn the_check_catches_a_broken_trial() {
    // The thresholds can fail: a trial that never leaves the standing pose, one that sinks
    // into the floor, and one whose knee bends backwards are all caught.
    let o = Ontology::falls();
    let m = dataset::read_manifest(dir()).unwrap();
    let bodies = bodies();
    let t = &m.trials[0];
    let body = &bodies[&t.body];
    let good = dataset::load_trial(&o, dir(), t).unwrap();
    let fails = |clip: &fallgen::motion::clip::Clip, name: &str| {
        check::check_trial(body, clip).iter().any(|x| x.name == name && !x.pass)
    };
    let mut standing = good.clone();
    for f in 0..standing.frame_count() {
        standing.trans[f] = good.trans[0];
        standing.rotations[f] = good.rotations[0];
    }
    assert!(fails(&standing, "end_pelvis"));
    let mut sunk = good.clone();
    for tr in &mut sunk.trans {
        tr.y -= 0.1;
    }
    assert!(fails(&sunk, "lowest_vertex"));
    let mut bent = good.clone();
    bent.rotations[5][fallgen::motion::skeleton::joint::LEFT_KNEE] = glam::Quat::from_rotation_x(-1.0);
    assert!(fails(&bent, "limit_violations"));
}

#[test]
fn trials_round_trip_through_bvh_and_npz_within_a_millimetre() {
    use fallgen::motion::formats::{amass, bvh};
    use fallgen::motion::kinematics::forward;
    let o = Ontology::falls();
    let m = dataset::read_manifest(dir()).unwrap();
    let bodies = bodies();
    for t in m.trials.iter().step_by(40) {
        let clip = dataset::load_trial(&o, dir(), t).unwrap();
        let rest = &bodies[&t.body].rest;
        let via_bvh = bvh::read("t.bvh", &bvh::write(&clip, rest), None).unwrap();
        let via_npz = amass::read("t.npz", &amass::write(&clip, t.body.name())).unwrap();
        for back in [via_bvh, via_npz] {
            assert_eq!(back.frame_count(), clip.frame_count());
            for f in 0..clip.frame_count() {
                let a = forward(rest, &clip.frame(f));
                let b = forward(rest, &back.frame(f));
                for j in 0..24 {
                    assert!(
                        (a.positions[j] - b.positions[j]).length() < 1e-3,
                        "{} frame {f} joint {j}",
                        t.trial
                    );
                }
            }
        }
    }
}

#[test]
fn the_shipped_joint_maps_name_only_smpl_joints() {
    for map in ["cmu", "mixamo"] {
        let path = format!("{}/data/bvh-maps/{map}.json", env!("CARGO_MANIFEST_DIR"));
        let m = fallgen::motion::formats::bvh::JointMap::from_json(
            &path,
            &std::fs::read_to_string(&path).unwrap(),
        )
        .unwrap();
        let targets: std::collections::HashSet<&str> = m.joints.values().map(String::as_str).collect();
        assert_eq!(targets.len(), 24, "{map} maps onto every SMPL joint");
    }
}

/// `good` corrupted one random way: cut short, a few bytes changed within its first `span`, or
/// junk from `alphabet` put in there.
fn corrupt(rng: &mut fallgen::rng::Rng, good: &[u8], span: usize, alphabet: &[u8]) -> Vec<u8> {
    let mut bytes = good.to_vec();
    match rng.below(3) {
        0 => bytes.truncate(rng.below(bytes.len())),
        1 => {
            for _ in 0..1 + rng.below(8) {
                let i = rng.below(span);
                bytes[i] = rng.below(256) as u8;
            }
        }
        _ => {
            let i = rng.below(span);
            let junk: Vec<u8> = (0..rng.below(64)).map(|_| alphabet[rng.below(alphabet.len())]).collect();
            bytes.splice(i..i, junk);
        }
    }
    bytes
}

#[test]
fn corrupted_motion_files_give_errors_and_never_panic() {
    // Random corruptions of a real BVH, a real npz and an exported glb: each either reads or fails
    // with a message that names the file; none panics.
    let bvh = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/trial_003.bvh")).unwrap();
    let npz = std::fs::read(dir().join("trial_000.npz")).unwrap();
    // A fall as the page exports it; corrupted within its JSON chunk, where the structure is.
    let body =
        dataset::load_body(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/bodies/male.glb"))).unwrap();
    let glb = fallgen::motion::formats::glb::write(
        "x.glb",
        &fallgen::motion::demo::demo_clip(),
        &body,
        15.0,
        serde_json::json!({}),
    )
    .unwrap();
    let json_end = 20 + u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    // Other rigs, through the map found and the rest corrections: CMU's 3dsMax conversion
    // (mixed line endings, mixed rotation orders, arms down) and bones along +X, Z up.
    let capture = |f: &str| {
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/capture").join(f)).unwrap()
    };
    let (cmu, lafan, zup) = (
        capture("cmu-131_03-3dsmax.bvh"),
        capture("lafan1-bones-along-x.bvh"),
        capture("humanik-apose-zup-inches.bvh"),
    );
    let mut rng = fallgen::rng::Rng::new(99);
    for (name, good, span) in [
        ("x.bvh", &bvh, bvh.len()),
        ("cmu.bvh", &cmu, cmu.len()),
        ("lafan.bvh", &lafan, lafan.len()),
        ("zup.bvh", &zup, zup.len()),
        ("x.npz", &npz, npz.len()),
        ("x.glb", &glb, json_end),
    ] {
        for _ in 0..300 {
            let bytes = corrupt(&mut rng, good, span, b" 0123456789.-e{}\nabc");
            let result =
                std::panic::catch_unwind(|| fallgen::motion::formats::open_motion(name, &bytes, None));
            match result {
                Ok(Ok(opened)) => opened.clip.validate().unwrap(),
                Ok(Err(e)) => assert!(e.to_string().starts_with(name), "{e}"),
                Err(_) => panic!("{name}: a corrupted file made the reader panic"),
            }
        }
    }
}

/// A person's own fall, labelled by hand (as the app will save it: an npz in the AMASS layout
/// and its manifest row), joins a dataset through `fallgen dataset add`: renumbered after the
/// trials there, at the dataset's rate, said to be imported, never synthetic.
/// CMU 90_16 (a real fall) labelled by hand, as a person would in the app.
fn labelled_cmu_fall() -> fallgen::motion::clip::Clip {
    use fallgen::motion::clip::{Label, PhaseSpan};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/capture/cmu-90_16-fall-mb.bvh");
    let mut clip = fallgen::motion::formats::bvh::read(
        "cmu-90_16-fall-mb.bvh",
        &std::fs::read_to_string(path).unwrap(),
        None,
    )
    .unwrap();
    let words = |pairs: &[(&str, &str)]| -> Vec<Label> {
        pairs.iter().map(|(g, v)| Label { group: g.to_string(), value: v.to_string() }).collect()
    };
    clip.phases = vec![
        PhaseSpan {
            phase: "impact".into(),
            start: 2,
            end: 14,
            labels: words(&[("location", "torso"), ("quality", "push")]),
        },
        PhaseSpan {
            phase: "glitch".into(),
            start: 14,
            end: 24,
            labels: words(&[("glitch", "stumble"), ("glitch_speed", "fast")]),
        },
        PhaseSpan {
            phase: "fall".into(),
            start: 24,
            end: 70,
            labels: words(&[("fall", "release"), ("end_position", "front"), ("end_shape", "extended")]),
        },
    ];
    clip
}

#[test]
fn a_persons_labelled_fall_joins_a_dataset() {
    use fallgen::motion::body::BodyKind;
    use fallgen::motion::clip::ClipSource;
    let o = Ontology::falls();
    let mut clip = labelled_cmu_fall();
    let scratch = std::env::temp_dir().join(format!("fallgen-mine-{}", std::process::id()));
    let (src, mine) = (scratch.join("my-falls"), scratch.join("mine"));
    std::fs::create_dir_all(&src).unwrap();
    let (entry, npz) =
        dataset::mine::own_trial(&o, 0, &clip, BodyKind::Male, 30.0, ClipSource::Imported).unwrap();
    // Frames 2-69 at 20 fps are 3.35 s: 101 frames at 30.
    assert_eq!(entry.frames, 101, "cut to its phases, at 30 fps");
    std::fs::write(src.join(&entry.file), &npz).unwrap();
    let bundled = dataset::mine::bundle(30.0, &[(entry.clone(), npz.clone())], "a test");
    std::fs::write(scratch.join("my-falls.zip"), bundled).unwrap();
    let manifest = dataset::Manifest {
        name: "my falls".into(),
        synthetic: false,
        generator: "a test".into(),
        seed: 0,
        fps: 30.0,
        trials: vec![entry],
    };
    std::fs::write(src.join("manifest.json"), serde_json::to_string(&manifest).unwrap()).unwrap();
    // The folder twice, then the same trial as the app's zip download.
    for from in [&src, &src, &scratch.join("my-falls.zip")] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_fallgen"))
            .args(["dataset", "add"])
            .arg(from)
            .arg("--to")
            .arg(&mine)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let m = dataset::read_manifest(&mine).unwrap();
    assert!(!m.synthetic);
    assert_eq!(
        m.trials.iter().map(|t| t.trial.as_str()).collect::<Vec<_>>(),
        ["trial_000", "trial_001", "trial_002"]
    );
    for t in &m.trials {
        let back = dataset::load_trial(&o, &mine, t).unwrap();
        assert_eq!(back.source, ClipSource::Imported);
        assert_eq!(back.fps, 30.0);
        assert_eq!(back.phases[2].labels[0].value, "release");
        // It starts as the performer's trials do: over the origin, facing +Z.
        let (t0, forward) = (back.trans[0], back.rotations[0][0] * glam::Vec3::Z);
        assert!(t0.x.hypot(t0.z) < 1e-4, "starts at {t0}");
        assert!(forward.x.abs() < 1e-3 && forward.z > 0.0, "faces {forward}");
    }
    // A zip that lacks a trial's file, or is no zip, is refused with the file named.
    let mut lacking = manifest.clone();
    lacking.trials[0].file = "trial_009.npz".into();
    let zip = fallgen::motion::formats::zip::write(&[(
        "manifest.json".into(),
        serde_json::to_vec(&lacking).unwrap(),
    )]);
    let e = dataset::mine::unbundle("x.zip", &zip).unwrap_err().to_string();
    assert!(e.contains("x.zip") && e.contains("trial_009.npz"), "{e}");
    assert!(dataset::mine::unbundle("y.zip", b"not a zip").unwrap_err().to_string().starts_with("y.zip"));
    // A frame rate a hostile manifest could give is refused, not resampled to.
    for fps in [0.0, -30.0, f32::NAN, 1e30] {
        let e =
            dataset::mine::own_trial(&o, 4, &clip, BodyKind::Male, fps, ClipSource::Imported).unwrap_err();
        assert!(format!("{e}").contains("trial_004: needs a frame rate"), "{e}");
    }
    // A word the score does not have is refused, naming the trial.
    clip.phases[1].labels[0].value = "wobble".into();
    let e = dataset::mine::own_trial(&o, 3, &clip, BodyKind::Male, 30.0, ClipSource::Imported).unwrap_err();
    assert!(format!("{e}").contains("trial_003"), "{e}");
    std::fs::remove_dir_all(&scratch).ok();
}

/// A *my falls* download corrupted at random: `dataset add`'s reading of it (the zip, the
/// manifest, each trial's npz) either reads or fails naming the zip; none panics.
#[test]
fn corrupted_my_falls_zips_give_errors_and_never_panic() {
    use fallgen::motion::body::BodyKind;
    use fallgen::motion::clip::ClipSource;
    let o = Ontology::falls();
    let (entry, npz) =
        dataset::mine::own_trial(&o, 0, &labelled_cmu_fall(), BodyKind::Female, 30.0, ClipSource::Imported)
            .unwrap();
    let good = dataset::mine::bundle(30.0, &[(entry, npz)], "a test");
    // The manifest (the first entry) is where the structure is; the rest is the npz.
    let mut rng = fallgen::rng::Rng::new(7);
    for _ in 0..400 {
        let span = if rng.below(2) == 0 { 2000 } else { good.len() };
        let bytes = corrupt(&mut rng, &good, span, b" 0123456789.-e{}\n\"abc");
        let read = std::panic::catch_unwind(|| -> Result<usize, String> {
            let (_, trials) = dataset::mine::unbundle("my-falls.zip", &bytes).map_err(|e| e.to_string())?;
            for (t, b) in &trials {
                dataset::trial_clip(&o, t, &format!("my-falls.zip/{}", t.file), b)
                    .map_err(|e| e.to_string())?;
            }
            Ok(trials.len())
        });
        match read {
            Ok(Ok(n)) => assert_eq!(n, 1),
            Ok(Err(e)) => assert!(e.starts_with("my-falls.zip"), "{e}"),
            Err(_) => panic!("a corrupted my-falls.zip made the reader panic"),
        }
    }
}
