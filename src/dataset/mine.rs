//! A person's own falls as trials: the phases and words they mark on a clip, the trial it
//! makes (an npz in the AMASS layout, started over the origin, and its manifest row), the
//! *my falls* zip, and adding such trials to a dataset (`fallgen dataset add`).

use std::collections::BTreeMap;

use glam::{Quat, Vec3};

use super::{DatasetError, Manifest, PhaseFrames, TrialEntry, trial_name};
use crate::motion::body::BodyKind;
use crate::motion::clip::{Clip, ClipSource, Label, PhaseSpan};
use crate::motion::formats::{FormatError, MAX_FPS, MIN_FPS, amass, zip};
use crate::score::ontology::Ontology;

/// The shortest a labelled phase may be, in seconds: a prick lasts about a tenth of one.
pub const MIN_PHASE_S: f32 = 0.1;

/// What each labelling mark says: "the impact begins", ..., "the fall ends".
pub fn mark_names(o: &Ontology) -> Vec<String> {
    let mut names: Vec<String> = o.phases.iter().map(|p| format!("the {} begins", p.name)).collect();
    names.push(format!("the {} ends", o.phases.last().map_or("fall", |p| p.name.as_str())));
    names
}

/// The phases a person marked on a clip of `frames` frames at `fps` (`marks`: the frame where
/// each phase begins and where the last one ends, `None` while not marked) with the words they
/// picked (`words[phase][group]`: an index into the group's values); what is missing or wrong,
/// in words, otherwise.
pub fn marked_phases(
    o: &Ontology,
    frames: usize,
    fps: f32,
    marks: &[Option<usize>],
    words: &[Vec<usize>],
) -> Result<Vec<PhaseSpan>, String> {
    let names = mark_names(o);
    if marks.len() != names.len() || words.len() != o.phases.len() {
        return Err(format!("{} marks and words for {} phases are needed", names.len(), o.phases.len()));
    }
    let mut at = Vec::with_capacity(marks.len());
    for (k, m) in marks.iter().enumerate() {
        at.push(m.ok_or_else(|| format!("mark where {}", names[k]))?);
    }
    // Two frames at least, whatever the rate: a phase needs a start and an end pose.
    let min = ((MIN_PHASE_S * fps).ceil() as usize).max(2);
    for (i, phase) in o.phases.iter().enumerate() {
        if at[i + 1] < at[i].saturating_add(min) {
            return Err(format!(
                "the {} must last at least {MIN_PHASE_S} s ({min} frames): mark where {} after where {}",
                phase.name,
                names[i + 1],
                names[i]
            ));
        }
    }
    if at[at.len() - 1] > frames {
        return Err(format!("the last mark is past the clip's {frames} frames"));
    }
    let mut phases = Vec::with_capacity(o.phases.len());
    for (i, phase) in o.phases.iter().enumerate() {
        let mut labels = Vec::with_capacity(phase.groups.len());
        for (g, group) in phase.groups.iter().enumerate() {
            let value = words[i]
                .get(g)
                .and_then(|&v| group.values.get(v))
                .ok_or_else(|| format!("pick a word for the {}'s {}", phase.name, group.name))?;
            labels.push(Label { group: group.name.clone(), value: value.name.clone() });
        }
        phases.push(PhaseSpan { phase: phase.name.clone(), start: at[i], end: at[i + 1], labels });
    }
    Ok(phases)
}

/// `clip` with the phases a person marked (see `marked_phases`).
pub fn label_clip(
    o: &Ontology,
    clip: &Clip,
    marks: &[Option<usize>],
    words: &[Vec<usize>],
) -> Result<Clip, String> {
    let phases = marked_phases(o, clip.frame_count(), clip.fps, marks, words)?;
    let mut out = clip.clone();
    out.phases = phases;
    Ok(out)
}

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
    let bad = |what: String| DatasetError::Needs { trial: name.clone(), what };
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
    if !(fps.is_finite() && (MIN_FPS..=MAX_FPS).contains(&fps)) {
        return Err(bad(format!("a frame rate within {MIN_FPS}-{MAX_FPS} fps (the dataset says {fps})")));
    }
    let mut cut = if (cut.fps - fps).abs() > 1e-3 { cut.resample(fps) } else { cut };
    to_origin(&mut cut);
    cut.validate().map_err(|source| DatasetError::Clip { file: format!("{name}.npz"), source })?;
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

/// Moves and turns a clip so that it starts as the performer's trials do: the pelvis over the
/// origin, facing +Z (a turn about the vertical only; the height is the file's).
fn to_origin(clip: &mut Clip) {
    let (Some(&start), Some(root)) = (clip.trans.first(), clip.rotations.first().map(|r| r[0])) else {
        return;
    };
    let forward = root * Vec3::Z;
    let turn = if forward.x.hypot(forward.z) > 1e-3 {
        Quat::from_rotation_y(-forward.x.atan2(forward.z))
    } else {
        Quat::IDENTITY
    };
    for (t, r) in clip.trans.iter_mut().zip(&mut clip.rotations) {
        *t = turn * Vec3::new(t.x - start.x, t.y, t.z - start.z);
        r[0] = (turn * r[0]).normalize();
    }
}

/// A trial's manifest row and its npz's bytes.
pub type OwnTrial = (TrialEntry, Vec<u8>);

/// The folder a *my falls* download unpacks to.
pub const BUNDLE_FOLDER: &str = "my-falls";

/// The person's saved trials as one zip (`my-falls/manifest.json` and one npz a trial), as the
/// app downloads it and `fallgen dataset add` reads it: numbered from 0 in the order given, at
/// `fps` (the rate they were saved at).
pub fn bundle(fps: f32, trials: &[(TrialEntry, Vec<u8>)], generator: &str) -> Vec<u8> {
    let mut manifest = Manifest {
        name: "my falls".into(),
        synthetic: false,
        generator: generator.to_string(),
        seed: 0,
        fps,
        trials: Vec::new(),
    };
    let mut files = Vec::new();
    for (i, (entry, bytes)) in trials.iter().enumerate() {
        let mut e = entry.clone();
        e.trial = trial_name(i);
        e.file = format!("{}.npz", e.trial);
        files.push((format!("{BUNDLE_FOLDER}/{}", e.file), bytes.clone()));
        manifest.trials.push(e);
    }
    let json = serde_json::to_string_pretty(&manifest).unwrap_or_default() + "\n";
    files.insert(0, (format!("{BUNDLE_FOLDER}/manifest.json"), json.into_bytes()));
    zip::write(&files)
}

/// A dataset in one zip (`file` names it in errors): its manifest and each trial's npz bytes.
/// The manifest may sit at the top or in one folder (as `bundle` writes it); every trial's file
/// must be beside it.
pub fn unbundle(file: &str, bytes: &[u8]) -> Result<(Manifest, Vec<OwnTrial>), DatasetError> {
    let mut entries = zip::read(file, bytes, "not a zip (no zip end record)")?;
    let at = entries
        .iter()
        .filter(|(n, _)| {
            n == "manifest.json" || n.strip_suffix("/manifest.json").is_some_and(|d| !d.contains('/'))
        })
        .map(|(n, _)| n.clone())
        .min_by_key(String::len)
        .ok_or_else(|| {
            FormatError::new(
                file,
                "manifest.json",
                "the zip holds no manifest.json (at its top or in one folder)",
            )
        })?;
    let folder = at.strip_suffix("manifest.json").unwrap_or_default().to_string();
    let text = entries.iter().find(|(n, _)| *n == at).map(|(_, b)| b.clone()).unwrap_or_default();
    let path = std::path::PathBuf::from(format!("{file}/{at}"));
    let text = String::from_utf8(text)
        .map_err(|_| FormatError::new(file, at.clone(), "manifest.json is not UTF-8 text"))?;
    let manifest: Manifest =
        serde_json::from_str(&text).map_err(|source| DatasetError::Manifest { path, source })?;
    let mut trials = Vec::new();
    for t in &manifest.trials {
        let name = format!("{folder}{}", t.file);
        let k = entries.iter().position(|(n, _)| *n == name).ok_or_else(|| {
            FormatError::new(file, name.clone(), format!("{}'s file is not in the zip", t.trial))
        })?;
        trials.push((t.clone(), std::mem::take(&mut entries[k].1)));
    }
    Ok((manifest, trials))
}

native! {
    use std::path::Path;

    use super::{manifest_csv, read_manifest, trial_clip};
    use crate::error;

    /// What `add` did.
    pub struct Added {
        pub added: usize,
        pub total: usize,
    }

    /// Adds the trials of the dataset in `src` (a folder with `manifest.json` and the npz files,
    /// or a zip of one, as the app's *my falls* download is) to the one in `to`, made if it is not there yet: each
    /// read and checked whole first (its file, its frames, its words), renumbered after the
    /// trials already there, at `to`'s frame rate. Nothing is written unless every trial reads.
    pub fn add(o: &Ontology, src: &Path, to: &Path) -> Result<Added, DatasetError> {
        let (from, trials) = if src.is_file() {
            unbundle(&src.display().to_string(), &error::read(src)?)?
        } else {
            let from = read_manifest(src)?;
            let mut trials = Vec::new();
            for t in &from.trials {
                trials.push((t.clone(), error::read(&src.join(&t.file))?));
            }
            (from, trials)
        };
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
        for (k, (t, bytes)) in trials.iter().enumerate() {
            let clip = trial_clip(o, t, &src.join(&t.file).display().to_string(), bytes)?;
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

#[cfg(test)]
mod tests {
    use super::*;

    fn still(frames: usize) -> Clip {
        let mut c = crate::motion::demo::demo_clip();
        c.trans.truncate(frames);
        c.rotations.truncate(frames);
        c.phases.clear();
        c
    }

    #[test]
    fn marks_become_phases_and_what_is_missing_is_said() {
        let o = Ontology::falls();
        let clip = still(60);
        let words = o.default_labels().choices;
        let e = label_clip(&o, &clip, &[Some(0), None, Some(30), Some(60)], &words).unwrap_err();
        assert_eq!(e, "mark where the glitch begins");
        // Phases out of order, or shorter than a tenth of a second (3 frames at 30 fps).
        let e = label_clip(&o, &clip, &[Some(0), Some(20), Some(10), Some(60)], &words).unwrap_err();
        assert!(e.starts_with("the glitch must last at least 0.1 s (3 frames)"), "{e}");
        let e = label_clip(&o, &clip, &[Some(0), Some(20), Some(22), Some(60)], &words).unwrap_err();
        assert!(e.starts_with("the glitch must last"), "{e}");
        let e = label_clip(&o, &clip, &[Some(0), Some(20), Some(30), Some(61)], &words).unwrap_err();
        assert!(e.contains("past the clip's 60 frames"), "{e}");
        let mut bad = words.clone();
        bad[2][0] = 99;
        let e = label_clip(&o, &clip, &[Some(0), Some(20), Some(30), Some(60)], &bad).unwrap_err();
        assert!(e.starts_with("pick a word for the fall's"), "{e}");
        let l = label_clip(&o, &clip, &[Some(5), Some(20), Some(30), Some(60)], &words).unwrap();
        let spans: Vec<(&str, usize, usize)> =
            l.phases.iter().map(|p| (p.phase.as_str(), p.start, p.end)).collect();
        assert_eq!(spans, [("impact", 5, 20), ("glitch", 20, 30), ("fall", 30, 60)]);
        assert_eq!(l.phases[0].labels[0].value, o.phases[0].groups[0].values[0].name);
        l.validate().unwrap();
    }
}
