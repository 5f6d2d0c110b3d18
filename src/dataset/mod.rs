//! The labelled falls dataset: which trials to perform (balanced over every label value), the
//! files it is written as (AMASS-style npz per trial, a JSON and a CSV manifest), and reading it
//! back. Every trial is synthetic: performed by the virtual performer, not captured.

pub mod check;

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{self, IoError};
use crate::motion::body::{Body, BodyError, BodyKind};
use crate::motion::clip::ClipError;
use crate::motion::clip::{Clip, ClipSource, PhaseSpan};
use crate::motion::formats::{FormatError, amass};
use crate::performer::PerformError;
use crate::rng::Rng;
use crate::score::ontology::{LabelSet, Ontology, OntologyError};

/// What can go wrong making or reading the dataset.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error(transparent)]
    Io(#[from] IoError),
    #[error("{}: not a dataset manifest", path.display())]
    Manifest {
        path: std::path::PathBuf,
        #[source]
        source: serde_json::Error,
    },
    #[error(transparent)]
    Format(#[from] FormatError),
    #[error(transparent)]
    Body(#[from] BodyError),
    #[error(transparent)]
    Perform(#[from] PerformError),
    #[error("{labels}: no take out of {MAX_TAKES} passed the dataset check")]
    NoTake { labels: String },
    #[error("{file}")]
    Clip {
        file: String,
        #[source]
        source: ClipError,
    },
    #[error("{trial}: no label for {phase}.{group}")]
    NoLabel { trial: String, phase: String, group: String },
    #[error("{trial}")]
    Label {
        trial: String,
        #[source]
        source: OntologyError,
    },
    #[error("{dir}: no training trials for some phase")]
    NoTrials { dir: String },
}

/// What `dataset generate` makes by default.
pub const DEFAULT_TRIALS: usize = 320;
pub const DEFAULT_SEED: u64 = 2024;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub name: String,
    /// Always true here: these trials come from the virtual performer, not from capture.
    pub synthetic: bool,
    pub generator: String,
    pub seed: u64,
    pub fps: f32,
    pub trials: Vec<TrialEntry>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialEntry {
    pub trial: String,
    pub file: String,
    pub body: BodyKind,
    pub seed: u64,
    pub frames: usize,
    /// phase -> group -> value.
    pub labels: BTreeMap<String, BTreeMap<String, String>>,
    pub phases: Vec<PhaseFrames>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhaseFrames {
    pub phase: String,
    pub start: usize,
    pub end: usize,
}

/// One trial to perform.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    pub labels: LabelSet,
    pub body: BodyKind,
    pub seed: u64,
}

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

pub fn trial_name(i: usize) -> String {
    format!("trial_{i:03}")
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

/// Takes a performer may do of one trial before the dataset gives up on it.
pub const MAX_TAKES: u64 = 8;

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

pub fn read_manifest(dir: &Path) -> Result<Manifest, DatasetError> {
    let path = dir.join("manifest.json");
    let text = error::read_to_string(&path)?;
    serde_json::from_str(&text).map_err(|source| DatasetError::Manifest { path, source })
}

/// Reads one trial's clip, with its phases and labels from the manifest.
pub fn load_trial(o: &Ontology, dir: &Path, t: &TrialEntry) -> Result<Clip, DatasetError> {
    let path = dir.join(&t.file);
    let bytes = error::read(&path)?;
    trial_clip(o, t, &path.display().to_string(), &bytes)
}

/// A trial's clip from its npz bytes (`file` names it in errors), labelled from the manifest.
pub fn trial_clip(o: &Ontology, t: &TrialEntry, file: &str, bytes: &[u8]) -> Result<Clip, DatasetError> {
    let mut clip = amass::read(file, bytes)?;
    clip.name = t.trial.clone();
    clip.source = ClipSource::Synthetic;
    clip.phases = Vec::new();
    for p in &t.phases {
        let groups = t.labels.get(&p.phase).cloned().unwrap_or_default();
        // Labels in the ontology's group order.
        let phase = o.phases.iter().find(|x| x.name == p.phase);
        let mut labels: Vec<crate::motion::clip::Label> = Vec::new();
        if let Some(phase) = phase {
            for g in &phase.groups {
                if let Some(v) = groups.get(&g.name) {
                    labels.push(crate::motion::clip::Label { group: g.name.clone(), value: v.clone() });
                }
            }
        }
        clip.phases.push(PhaseSpan { phase: p.phase.clone(), start: p.start, end: p.end, labels });
    }
    clip.validate().map_err(|source| DatasetError::Clip { file: file.to_string(), source })?;
    Ok(clip)
}

/// The label set of a manifest entry.
pub fn entry_labels(o: &Ontology, t: &TrialEntry) -> Result<LabelSet, DatasetError> {
    let mut l = o.default_labels();
    for (p, g, group) in o.groups() {
        let phase = &o.phases[p].name;
        let v = t.labels.get(phase).and_then(|m| m.get(&group.name)).ok_or_else(|| {
            DatasetError::NoLabel { trial: t.trial.clone(), phase: phase.clone(), group: group.name.clone() }
        })?;
        l.choices[p][g] = o
            .find(phase, &group.name, v)
            .map_err(|source| DatasetError::Label { trial: t.trial.clone(), source })?
            .2;
    }
    Ok(l)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plans_are_balanced_and_reproducible() {
        let o = Ontology::falls();
        let a = plan(&o, 160, 7);
        assert_eq!(a, plan(&o, 160, 7));
        for (p, g, group) in o.groups() {
            for v in 0..group.values.len() {
                let count = a.iter().filter(|t| t.labels.choices[p][g] == v).count();
                assert!(count >= 160 / group.values.len(), "{} {count}", group.values[v].name);
            }
        }
        assert_eq!(a.iter().filter(|t| t.body == BodyKind::Female).count(), 80);
    }
}
