//! What the model learns from: clips as ACTOR's per-frame feature rows (24 joint rotations in 6D
//! plus the root translation as a 25th row), cut into phase samples with their labels and the
//! previous phase's last frame, a fixed train/test split by trial, per-attribute phase-length
//! statistics. The augmentation of samples for training is in `augment`.

use std::collections::BTreeMap;

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::motion::clip::{Clip, ClipSource};
use crate::motion::kinematics::{Pose, RestSkeleton};
use crate::motion::rotation::{quat_from_6d, quat_to_6d};
use crate::motion::skeleton::JOINT_COUNT;
use crate::score::ontology::{LabelSet, Ontology};

/// Rows a frame: the joints, then the root translation.
pub const ROWS: usize = JOINT_COUNT + 1;
/// One frame: `ROWS` rows of six numbers (the translation row is x, y, z, 0, 0, 0).
pub type Frame = [[f32; 6]; ROWS];

/// The pelvis height translations are measured against: every clip's root translation is
/// scaled to a body of this pelvis height (the reference skeleton's), so the two bodies' falls
/// teach the model one motion and not two sizes of it.
pub fn reference_pelvis_height() -> f32 {
    RestSkeleton::reference().pelvis_height()
}

/// A clip's frames as feature rows. The root translation is taken relative to the first
/// frame's horizontal position (sequences start at the origin, as in the paper); its height is
/// kept, as SMPL's `trans` is; it is scaled to the reference pelvis height.
pub fn encode(clip: &Clip) -> Vec<Frame> {
    let origin = Vec3::new(clip.trans[0].x, 0.0, clip.trans[0].z);
    let k = reference_pelvis_height() / clip.pelvis_height;
    (0..clip.frame_count())
        .map(|f| {
            let mut frame = [[0.0; 6]; ROWS];
            for j in 0..JOINT_COUNT {
                frame[j] = quat_to_6d(clip.rotations[f][j]);
            }
            let t = (clip.trans[f] - origin) * k;
            frame[JOINT_COUNT] = [t.x, t.y, t.z, 0.0, 0.0, 0.0];
            frame
        })
        .collect()
}

/// Poses from feature rows (any six numbers a joint give a rotation: Gram-Schmidt).
pub fn decode(frames: &[Frame]) -> Vec<Pose> {
    frames
        .iter()
        .map(|frame| {
            let t = frame[JOINT_COUNT];
            Pose {
                trans: Vec3::new(t[0], t[1], t[2]),
                rotations: std::array::from_fn(|j| quat_from_6d(frame[j])),
            }
        })
        .collect()
}

/// A clip from feature rows (its translations are for the reference pelvis height, and the
/// clip says so: any body plays it at its own scale).
pub fn decode_clip(name: &str, frames: &[Frame], fps: f32) -> Clip {
    let poses = decode(frames);
    Clip {
        name: name.to_string(),
        source: ClipSource::Generated,
        fps,
        trans: poses.iter().map(|p| p.trans).collect(),
        rotations: poses.iter().map(|p| p.rotations).collect(),
        pelvis_height: reference_pelvis_height(),
        phases: Vec::new(),
    }
}

/// One phase of one trial, as a training sample.
#[derive(Clone, Debug, PartialEq)]
pub struct PhaseSample {
    pub trial: String,
    pub phase: usize,
    /// Value index of each of the phase's attribute groups.
    pub labels: Vec<usize>,
    pub frames: Vec<Frame>,
    /// The previous phase's last frame (the first phase gets its own first frame): the pose
    /// the decoder starts from. The phase's frames and this pose are moved together so that
    /// this pose stands above the origin.
    pub initial: Frame,
    /// The pose generation started this phase from for this trial, drawn phase by phase from
    /// the model in training (`TrainSettings::exposure_epochs`), moved above the origin like
    /// `initial`: the prior's draws start from it, the posterior's from `initial`. None: from
    /// `initial` too.
    pub drawn_initial: Option<Frame>,
}

/// Cuts a labelled clip into phase samples.
pub fn phase_samples(o: &Ontology, trial: &str, clip: &Clip, labels: &LabelSet) -> Vec<PhaseSample> {
    let frames = encode(clip);
    o.phases
        .iter()
        .enumerate()
        .filter_map(|(p, phase)| {
            let span = clip.phases.iter().find(|s| s.phase == phase.name)?;
            let initial = frames[span.start.saturating_sub(1)];
            Some(PhaseSample {
                trial: trial.to_string(),
                phase: p,
                labels: labels.choices[p].clone(),
                frames: relative_to(&frames[span.start..span.end], &initial),
                initial: relative_to(&[initial], &initial)[0],
                drawn_initial: None,
            })
        })
        .collect()
}

/// Frames moved so that `initial` stands above the origin: each phase starts where the last
/// one ended, and its decoder works near the origin whatever came before.
pub fn relative_to(frames: &[Frame], initial: &Frame) -> Vec<Frame> {
    let (x, z) = (initial[JOINT_COUNT][0], initial[JOINT_COUNT][2]);
    frames
        .iter()
        .map(|f| {
            let mut g = *f;
            g[JOINT_COUNT][0] -= x;
            g[JOINT_COUNT][2] -= z;
            g
        })
        .collect()
}

/// A whole trial as one sample, labelled with every group of every phase in order: what the
/// ACTOR baseline learns from (one encoder/decoder over the whole fall).
pub fn whole_sample(trial: &str, clip: &Clip, labels: &LabelSet) -> PhaseSample {
    let frames = encode(clip);
    PhaseSample {
        trial: trial.to_string(),
        phase: 0,
        labels: labels.choices.iter().flatten().copied().collect(),
        initial: frames[0],
        drawn_initial: None,
        frames,
    }
}

/// The fixed split: 30% of the trials are held out, chosen by trial name (not by position, so
/// adding trials does not move the others).
pub fn held_out(trial: &str) -> bool {
    crate::rng::fnv1a(trial.as_bytes()) % 10 < 3
}

/// The dataset as the model sees it: phase samples at the model's frame rate, split into
/// training and held-out trials, and which body performed each trial.
#[derive(Clone, Debug)]
pub struct Split {
    /// `train[p]`: samples of phase p (the baseline has one "phase": whole falls).
    pub train: Vec<Vec<PhaseSample>>,
    pub test: Vec<Vec<PhaseSample>>,
    /// Per-phase samples of the training trials (also for the baseline): the duration
    /// statistics and the start pose come from these.
    pub train_phases: Vec<PhaseSample>,
    pub bodies: BTreeMap<String, crate::motion::body::BodyKind>,
}

impl Split {
    /// Loads every trial of the dataset in `dir`, resampled to `fps`.
    pub fn load(
        o: &Ontology,
        dir: &std::path::Path,
        baseline: bool,
        fps: f32,
    ) -> Result<Split, crate::dataset::DatasetError> {
        let m = crate::dataset::read_manifest(dir)?;
        let slots = if baseline { 1 } else { o.phases.len() };
        let mut split = Split {
            train: vec![Vec::new(); slots],
            test: vec![Vec::new(); slots],
            train_phases: Vec::new(),
            bodies: BTreeMap::new(),
        };
        for t in &m.trials {
            let clip = crate::dataset::load_trial(o, dir, t)?.resample(fps);
            let labels = crate::dataset::entry_labels(o, t)?;
            split.bodies.insert(t.trial.clone(), t.body);
            let held = held_out(&t.trial);
            let per_phase = phase_samples(o, &t.trial, &clip, &labels);
            if !held {
                split.train_phases.extend(per_phase.iter().cloned());
            }
            let side = if held { &mut split.test } else { &mut split.train };
            if baseline {
                side[0].push(whole_sample(&t.trial, &clip, &labels));
            } else {
                for s in per_phase {
                    side[s.phase].push(s);
                }
            }
        }
        if split.train.iter().any(Vec::is_empty) {
            return Err(crate::dataset::DatasetError::NoTrials { dir: dir.display().to_string() });
        }
        Ok(split)
    }

    /// The pose falls start from: the first training trial's first frame.
    pub fn start_frame(&self) -> Frame {
        self.train_phases.iter().find(|s| s.phase == 0).map(|s| s.frames[0]).unwrap_or([[0.0; 6]; ROWS])
    }
}

/// Phase lengths (frames) in the data: by phase and by each attribute value, the defaults a
/// user starts from when asking for a phase.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DurationStats {
    /// phase -> (mean, standard deviation, count).
    pub phase: BTreeMap<String, (f32, f32, usize)>,
    /// "phase.group.value" -> (mean, standard deviation, count).
    pub value: BTreeMap<String, (f32, f32, usize)>,
}

fn mean_std(v: &[f32]) -> (f32, f32, usize) {
    let n = v.len().max(1) as f32;
    let m = v.iter().sum::<f32>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f32>() / n;
    (m, var.sqrt(), v.len())
}

impl DurationStats {
    pub fn from_samples(o: &Ontology, samples: &[PhaseSample]) -> DurationStats {
        let mut by_phase: BTreeMap<String, Vec<f32>> = BTreeMap::new();
        let mut by_value: BTreeMap<String, Vec<f32>> = BTreeMap::new();
        for s in samples {
            let phase = &o.phases[s.phase];
            by_phase.entry(phase.name.clone()).or_default().push(s.frames.len() as f32);
            for (g, &v) in s.labels.iter().enumerate() {
                let key =
                    format!("{}.{}.{}", phase.name, phase.groups[g].name, phase.groups[g].values[v].name);
                by_value.entry(key).or_default().push(s.frames.len() as f32);
            }
        }
        DurationStats {
            phase: by_phase.into_iter().map(|(k, v)| (k, mean_std(&v))).collect(),
            value: by_value.into_iter().map(|(k, v)| (k, mean_std(&v))).collect(),
        }
    }

    /// The length to ask for a phase with these labels: the phase's mean plus each label
    /// value's departure from it (a main-effects model, which on the balanced dataset is the
    /// least-squares fit). Averaging the values' means instead pulls every request towards
    /// the phase mean whenever one group sets the length and the others do not: a *let go*
    /// (25 frames at 30 fps in the data) was asked for at 38.
    pub fn default_frames(&self, o: &Ontology, phase: usize, labels: &[usize]) -> usize {
        let p = &o.phases[phase];
        let Some(&(mean, _, _)) = self.phase.get(&p.name) else {
            return 30;
        };
        let effect: f32 = labels
            .iter()
            .enumerate()
            .filter_map(|(g, &v)| {
                let group = p.groups.get(g)?;
                self.value.get(&format!("{}.{}.{}", p.name, group.name, group.values.get(v)?.name))
            })
            .map(|s| s.0 - mean)
            .sum();
        (mean + effect).round().max(1.0) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn features_round_trip_and_start_at_the_origin() {
        let mut clip = crate::motion::demo::demo_clip();
        for t in &mut clip.trans {
            t.x += 2.0;
        }
        let f = encode(&clip);
        assert_eq!(f[0][JOINT_COUNT][0], 0.0);
        let back = decode(&f);
        for (i, p) in back.iter().enumerate() {
            for j in 0..JOINT_COUNT {
                assert!(p.rotations[j].angle_between(clip.rotations[i][j]) < 1e-3);
            }
            assert!((p.trans.x + 2.0 - clip.trans[i].x).abs() < 1e-5);
        }
    }

    #[test]
    fn the_split_holds_out_about_thirty_percent() {
        let n = (0..1000).filter(|i| held_out(&format!("trial_{i:03}"))).count();
        assert!((250..350).contains(&n), "{n}");
    }
}
