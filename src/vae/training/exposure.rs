//! Exposure: the poses generation starts each phase from, drawn for every training trial from
//! the model in training (`TrainSettings::exposure_epochs`), and kept with a checkpoint.

use std::collections::BTreeMap;
use std::path::Path;

use burn::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error;
use crate::vae::VaeError;
use crate::vae::data::{Frame, PhaseSample, relative_to};
use crate::vae::inference::{decode_phase_batch, place_phase};
use crate::vae::model::FallDecoder;

/// The poses drawn at one epoch: `poses[p][i]` for the run's sample `i` of phase `p`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Drawn {
    pub epoch: usize,
    pub poses: Vec<Vec<Option<Frame>>>,
}

/// Each training trial's fall drawn as the page draws one: from `start`, phase by phase, at
/// the trial's words and phase lengths, each phase's latent from the prior (seeded by `seed`,
/// the epoch, the trial and the phase), each phase from where the last one ended. What each
/// sample's prior draws then start from, in `phases`' order (`phases[p][i]`); a trial's
/// phases after one it lacks keep their own pose (None). The trials are shared by `threads`
/// threads: a trial's draw depends on its own seed alone, so the poses do not depend on how
/// many (drawn on one thread, they left a core idle for 20 to 45 s at each epoch of a run on
/// two, docs/train-weights-cpu-floor-fall.svg).
pub fn draw(
    model: &FallDecoder,
    phases: &[Vec<PhaseSample>],
    start: &Frame,
    seed: u64,
    epoch: usize,
    threads: usize,
    device: &Device,
) -> Drawn {
    let mut out: Vec<Vec<Option<Frame>>> = phases.iter().map(|p| vec![None; p.len()]).collect();
    let index: Vec<BTreeMap<&str, usize>> =
        phases.iter().map(|p| p.iter().enumerate().map(|(i, s)| (s.trial.as_str(), i)).collect()).collect();
    let Some(first) = phases.first() else { return Drawn { epoch, poses: out } };
    let trials: Vec<&str> = first.iter().map(|s| s.trial.as_str()).collect();
    // One trial's poses: (phase, sample, the pose its phase starts from).
    let trial_poses = |trial: &str| {
        let mut poses = Vec::new();
        let mut initial = *start;
        for (p, at) in index.iter().enumerate() {
            let Some(&i) = at.get(trial) else { break };
            let s = &phases[p][i];
            poses.push((p, i, relative_to(&[initial], &initial)[0]));
            let draw = crate::rng::Rng::new(seed).fork(&format!("exposure {epoch} {trial} {p}")).next_u64();
            let values = decode_phase_batch(model, p, &s.labels, s.frames.len(), &[(draw, initial)], 1.0, true, device)
                .into_data()
                .try_to_vec::<f32>()
                .unwrap_or_default();
            match place_phase(&values, &initial).last() {
                Some(last) => initial = *last,
                None => break,
            }
        }
        poses
    };
    let per_thread = trials.len().div_ceil(threads.max(1)).max(1);
    let drawn: Vec<(usize, usize, Frame)> = std::thread::scope(|scope| {
        let handles: Vec<_> = trials
            .chunks(per_thread)
            .map(|part| scope.spawn(|| part.iter().flat_map(|t| trial_poses(t)).collect::<Vec<_>>()))
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("an exposure thread panicked")).collect()
    });
    for (p, i, pose) in drawn {
        out[p][i] = Some(pose);
    }
    Drawn { epoch, poses: out }
}

/// The samples with their drawn poses.
pub fn apply(phases: &[Vec<PhaseSample>], drawn: &Drawn) -> Vec<Vec<PhaseSample>> {
    phases
        .iter()
        .zip(&drawn.poses)
        .map(|(p, d)| p.iter().zip(d).map(|(s, d)| PhaseSample { drawn_initial: *d, ..s.clone() }).collect())
        .collect()
}

/// Writes the drawn poses beside a checkpoint: a run resumed from it goes on with them.
pub fn write(path: &Path, drawn: &Drawn) -> Result<(), VaeError> {
    let text = serde_json::to_vec(drawn).map_err(|e| VaeError::Settings {
        file: path.display().to_string(),
        what: format!("the drawn poses would not serialise ({e})"),
    })?;
    Ok(error::write(path, text)?)
}

/// Reads drawn poses written by [`write`], checked against the run they are for: drawn at
/// `epoch` (a run killed between a checkpoint's files may leave an earlier epoch's), one list a
/// phase, one pose (or none) a sample, every number finite.
pub fn read(path: &Path, phases: &[Vec<PhaseSample>], epoch: usize) -> Result<Drawn, VaeError> {
    let bad = |what: String| VaeError::Settings { file: path.display().to_string(), what };
    let drawn: Drawn = serde_json::from_slice(&error::read(path)?)
        .map_err(|e| bad(format!("not the drawn poses of a run ({e})")))?;
    if drawn.epoch != epoch {
        return Err(bad(format!("poses drawn at epoch {}; the checkpoint goes on from those of epoch {epoch}", drawn.epoch)));
    }
    let want: Vec<usize> = phases.iter().map(Vec::len).collect();
    let found: Vec<usize> = drawn.poses.iter().map(Vec::len).collect();
    if want != found {
        return Err(bad(format!("poses for {found:?} samples a phase; this run has {want:?}")));
    }
    if drawn.poses.iter().flatten().flatten().flatten().flatten().any(|x| !x.is_finite()) {
        return Err(bad("a pose with a number that is not finite".into()));
    }
    Ok(drawn)
}
