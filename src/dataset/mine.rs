//! A person's own falls as trials: a clip whose phases carry the words, as an npz in the AMASS
//! layout and its manifest row, and adding such trials to a dataset (`fallgen dataset add`).

use std::collections::BTreeMap;

use super::{DatasetError, PhaseFrames, TrialEntry, trial_name};
use crate::motion::body::BodyKind;
use crate::motion::clip::{Clip, ClipSource};
use crate::motion::formats::amass;
use crate::score::ontology::Ontology;

/// A labelled clip as trial `i` of a dataset at `fps`: cut to its phases (the first's start to
/// the last's end), at the dataset's rate, every phase labelled with a word the ontology has
/// for each of its groups. `source` says where the motion came from (a person's file:
/// imported).
pub fn own_trial(
    o: &Ontology,
    i: usize,
    clip: &Clip,
    body: BodyKind,
    fps: f32,
    source: ClipSource,
) -> Result<(TrialEntry, Vec<u8>), DatasetError> {
    let name = trial_name(i);
    let bad = |what: String| DatasetError::NoLabel { trial: name.clone(), phase: what, group: String::new() };
    if clip.phases.len() != o.phases.len()
        || clip.phases.iter().zip(&o.phases).any(|(p, q)| p.phase != q.name)
    {
        let names: Vec<&str> = o.phases.iter().map(|p| p.name.as_str()).collect();
        return Err(bad(format!("the phases, {} in that order", names.join(", "))));
    }
    let (first, last) = (clip.phases[0].start, clip.phases[clip.phases.len() - 1].end);
    if first >= last || last > clip.frame_count() || clip.phases.windows(2).any(|w| w[0].end != w[1].start) {
        return Err(bad("phases that follow one another inside the clip".into()));
    }
    let mut labels: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    for (span, phase) in clip.phases.iter().zip(&o.phases) {
        for g in &phase.groups {
            let v = span.labels.iter().find(|l| l.group == g.name).map(|l| l.value.clone());
            let v = v.ok_or_else(|| DatasetError::NoLabel {
                trial: name.clone(),
                phase: phase.name.clone(),
                group: g.name.clone(),
            })?;
            o.find(&phase.name, &g.name, &v)
                .map_err(|source| DatasetError::Label { trial: name.clone(), source })?;
            labels.entry(phase.name.clone()).or_default().insert(g.name.clone(), v);
        }
    }
    // Cut to the phases, then to the dataset's rate (phase boundaries move with it).
    let mut cut = clip.clone();
    cut.trans = clip.trans[first..last].to_vec();
    cut.rotations = clip.rotations[first..last].to_vec();
    for p in &mut cut.phases {
        p.start -= first;
        p.end -= first;
    }
    let cut = if (cut.fps - fps).abs() > 1e-3 { cut.resample(fps) } else { cut };
    let entry = TrialEntry {
        trial: name.clone(),
        file: format!("{name}.npz"),
        body,
        seed: 0,
        frames: cut.frame_count(),
        labels,
        phases: cut
            .phases
            .iter()
            .map(|s| PhaseFrames { phase: s.phase.clone(), start: s.start, end: s.end })
            .collect(),
        source: Some(source),
    };
    Ok((entry, amass::write(&cut, body.name())))
}

native! {
    use std::path::Path;

    use super::{Manifest, load_trial, manifest_csv, read_manifest};
    use crate::error;

    /// What `add` did.
    pub struct Added {
        pub added: usize,
        pub total: usize,
    }

    /// Adds the trials of the dataset in `src` (a folder with `manifest.json` and the npz files,
    /// as the app's *my falls* download is) to the one in `to`, made if it is not there yet: each
    /// read and checked whole first (its file, its frames, its words), renumbered after the
    /// trials already there, at `to`'s frame rate. Nothing is written unless every trial reads.
    pub fn add(o: &Ontology, src: &Path, to: &Path) -> Result<Added, DatasetError> {
        let from = read_manifest(src)?;
        let mut into = if to.join("manifest.json").exists() {
            read_manifest(to)?
        } else {
            Manifest {
                name: "my falls".into(),
                synthetic: false,
                generator: format!("fallgen {} dataset add", env!("CARGO_PKG_VERSION")),
                seed: 0,
                fps: from.fps,
                trials: Vec::new(),
            }
        };
        let mut written = Vec::new();
        for (k, t) in from.trials.iter().enumerate() {
            let clip = load_trial(o, src, t)?;
            let source = t.source.clone().unwrap_or(ClipSource::Synthetic);
            let (entry, bytes) = own_trial(o, into.trials.len() + k, &clip, t.body, into.fps, source)?;
            written.push((entry, bytes));
        }
        error::create_dir_all(to)?;
        let added = written.len();
        for (entry, bytes) in written {
            if entry.source != Some(ClipSource::Synthetic) {
                into.synthetic = false;
            }
            error::write(&to.join(&entry.file), bytes)?;
            into.trials.push(entry);
        }
        let json = serde_json::to_string_pretty(&into).unwrap_or_default() + "\n";
        error::write(&to.join("manifest.json"), json)?;
        error::write(&to.join("manifest.csv"), manifest_csv(o, &into))?;
        Ok(Added { added, total: into.trials.len() })
    }
}
