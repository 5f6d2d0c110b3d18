//! Making the dataset (native only): the plan of trials balanced over every label value, each
//! trial performed until a take passes the check, the files written (npz a trial, the JSON and
//! CSV manifests), and the bodies read from disk.

use std::collections::BTreeMap;
use std::path::Path;

use super::{DatasetError, MAX_TAKES, Manifest, PhaseFrames, Plan, TrialEntry, check, trial_name};
use crate::error;
use crate::motion::body::{Body, BodyKind};
use crate::motion::clip::Clip;
use crate::motion::formats::amass;
use crate::rng::Rng;
use crate::score::ontology::{LabelSet, Ontology};

/// `n` trials in which every value of every group appears equally often (to within one), the
/// combinations shuffled.
pub fn plan(o: &Ontology, n: usize, seed: u64) -> Vec<Plan> {
    let mut rng = Rng::new(seed).fork("plan");
    let balanced = |k: usize, rng: &mut Rng| -> Vec<usize> {
        let mut v: Vec<usize> = (0..n).map(|i| i % k).collect();
        rng.shuffle(&mut v);
        v
    };
    let columns: Vec<Vec<Vec<usize>>> = o
        .phases
        .iter()
        .map(|p| p.groups.iter().map(|g| balanced(g.values.len(), &mut rng)).collect())
        .collect();
    let bodies = balanced(BodyKind::ALL.len(), &mut rng);
    (0..n)
        .map(|i| Plan {
            labels: LabelSet { choices: columns.iter().map(|p| p.iter().map(|g| g[i]).collect()).collect() },
            body: BodyKind::ALL[bodies[i]],
            seed: rng.next_u64() >> 11,
        })
        .collect()
}

fn labels_map(o: &Ontology, l: &LabelSet) -> BTreeMap<String, BTreeMap<String, String>> {
    o.phases
        .iter()
        .enumerate()
        .map(|(p, ph)| {
            (ph.name.clone(), o.phase_labels(l, p).into_iter().map(|lab| (lab.group, lab.value)).collect())
        })
        .collect()
}

/// Performs one planned trial.
pub fn perform_trial(
    o: &Ontology,
    p: &Plan,
    bodies: &BTreeMap<BodyKind, Body>,
) -> Result<Clip, DatasetError> {
    Ok(crate::performer::perform(o, &p.labels, &bodies[&p.body], p.seed)?)
}


/// Performs a trial until a take passes the dataset check, as a performer does another take
/// when one goes wrong (a hand too fast, a knee past its range); each retake is seeded from the
/// last. Gives the plan of the take kept (its seed is the one the manifest records) and its
/// clip.
pub fn take_trial(
    o: &Ontology,
    p: &Plan,
    bodies: &BTreeMap<BodyKind, Body>,
) -> Result<(Plan, Clip), DatasetError> {
    let mut p = p.clone();
    for _ in 0..MAX_TAKES {
        let clip = perform_trial(o, &p, bodies)?;
        if check::check_trial(&bodies[&p.body], &clip).iter().all(|m| m.pass) {
            return Ok((p, clip));
        }
        p.seed = Rng::new(p.seed).fork("retake").next_u64();
    }
    Err(DatasetError::NoTake { labels: o.describe(&p.labels) })
}

/// The manifest entry and npz bytes of a performed trial.
pub fn encode_trial(o: &Ontology, i: usize, p: &Plan, clip: &Clip) -> (TrialEntry, Vec<u8>) {
    let entry = TrialEntry {
        trial: trial_name(i),
        file: format!("{}.npz", trial_name(i)),
        body: p.body,
        seed: p.seed,
        frames: clip.frame_count(),
        labels: labels_map(o, &p.labels),
        phases: clip
            .phases
            .iter()
            .map(|s| PhaseFrames { phase: s.phase.clone(), start: s.start, end: s.end })
            .collect(),
        source: None,
    };
    (entry, amass::write(clip, p.body.name()))
}

/// The CSV manifest: one row a trial, a column per phase group and per phase boundary.
pub fn manifest_csv(o: &Ontology, m: &Manifest) -> String {
    let mut cols =
        vec!["trial".to_string(), "file".into(), "body".into(), "seed".into(), "frames".into(), "fps".into()];
    for (p, _, g) in o.groups() {
        cols.push(format!("{}.{}", o.phases[p].name, g.name));
    }
    for ph in &o.phases {
        cols.push(format!("{}_start", ph.name));
        cols.push(format!("{}_end", ph.name));
    }
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut rows = vec![cols];
    for t in &m.trials {
        let mut row = vec![
            t.trial.clone(),
            t.file.clone(),
            t.body.name().into(),
            t.seed.to_string(),
            t.frames.to_string(),
            m.fps.to_string(),
        ];
        for (p, _, g) in o.groups() {
            row.push(t.labels[&o.phases[p].name][&g.name].clone());
        }
        for ph in &t.phases {
            row.push(ph.start.to_string());
            row.push(ph.end.to_string());
        }
        rows.push(row);
    }
    for row in rows {
        w.write_record(&row).expect("writing to memory cannot fail");
    }
    String::from_utf8(w.into_inner().expect("writing to memory cannot fail")).expect("the fields are text")
}

/// Both shipped bodies from a folder of `.glb` files.
pub fn load_bodies(dir: &Path) -> Result<BTreeMap<BodyKind, Body>, DatasetError> {
    BodyKind::ALL.into_iter().map(|k| Ok((k, load_body(&dir.join(k.file_name()))?))).collect()
}

/// One body from a `.glb` file.
pub fn load_body(path: &Path) -> Result<Body, DatasetError> {
    let bytes = error::read(path)?;
    Ok(Body::from_glb(&path.display().to_string(), &bytes)?)
}

/// Writes the whole dataset into `out`: the npz files, `manifest.json`, `manifest.csv`.
pub fn generate(
    o: &Ontology,
    bodies: &BTreeMap<BodyKind, Body>,
    out: &Path,
    n: usize,
    seed: u64,
) -> Result<Manifest, DatasetError> {
    error::create_dir_all(out)?;
    let mut manifest = Manifest {
        name: "fallgen synthetic falls".into(),
        synthetic: true,
        generator: format!("fallgen {} virtual performer (kinematic)", env!("CARGO_PKG_VERSION")),
        seed,
        fps: crate::performer::FPS,
        trials: Vec::new(),
    };
    for (i, p) in plan(o, n, seed).iter().enumerate() {
        let (p, clip) = take_trial(o, p, bodies)?;
        let (entry, bytes) = encode_trial(o, i, &p, &clip);
        error::write(&out.join(&entry.file), bytes)?;
        manifest.trials.push(entry);
    }
    let json = serde_json::to_string_pretty(&manifest).unwrap() + "\n";
    error::write(&out.join("manifest.json"), json)?;
    error::write(&out.join("manifest.csv"), manifest_csv(o, &manifest))?;
    Ok(manifest)
}
