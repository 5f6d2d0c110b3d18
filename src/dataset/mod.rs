//! The labelled falls dataset: which trials to perform (balanced over every label value), the
//! files it is written as (AMASS-style npz per trial, a JSON and a CSV manifest), and reading it
//! back. Every trial is synthetic: performed by the virtual performer, not captured.

native! {
    pub mod check;
    mod make;
    pub use make::{
        encode_trial, generate, load_bodies, load_body, manifest_csv, perform_trial, plan, take_trial,
    };
}

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{self, IoError};
use crate::motion::body::{BodyError, BodyKind};
use crate::motion::clip::ClipError;
use crate::motion::clip::{Clip, ClipSource, PhaseSpan};
use crate::motion::formats::{FormatError, amass};
use crate::performer::PerformError;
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
    #[error("{trial}: needs {what}")]
    Needs { trial: String, what: String },
    #[error("{trial}: no label for {phase}.{group}")]
    NoLabel { trial: String, phase: String, group: String },
    #[error("{trial}")]
    Label {
        trial: String,
        #[source]
        source: OntologyError,
    },
    #[error(
        "{dir}: no training trials for some phase (30% of the trials, chosen by name, are held out: add more trials)"
    )]
    NoTrials { dir: String },
}

/// Takes a performer may do of one trial before the dataset gives up on it.
pub const MAX_TAKES: u64 = 8;

/// What `dataset generate` makes by default.
pub const DEFAULT_TRIALS: usize = 320;
pub const DEFAULT_SEED: u64 = 2024;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub name: String,
    /// True while every trial is the virtual performer's (not capture); false once a person's
    /// own trials are added (`dataset add`).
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
    /// Where the trial's motion came from when it is not the virtual performer (a person's
    /// own, added by `dataset add`: `imported`, as its file does not say).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<ClipSource>,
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

pub mod mine;

pub fn trial_name(i: usize) -> String {
    format!("trial_{i:03}")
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
    clip.source = t.source.clone().unwrap_or(ClipSource::Synthetic);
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
