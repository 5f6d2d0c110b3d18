//! The model and training settings as a config file holds them (`configs/*.toml`), and the
//! per-epoch log row: one definition read by the trainer, the CLI and the app (through the
//! weights' metadata).

use serde::{Deserialize, Serialize};

use super::model::{Combine, VaeConfig};

/// The `[model]` table of a training config file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelSettings {
    pub combine: Combine,
    pub d_model: usize,
    pub d_ff: usize,
    pub heads: usize,
    pub layers: usize,
    pub dropout: f64,
    pub max_frames: usize,
    /// The decoder outputs a change from the initial pose rather than a pose (cyclic model
    /// only): every phase then starts where the last one ended unless it learns otherwise.
    #[serde(default)]
    pub residual: bool,
    /// Frames a second the model works at (the data is resampled to it).
    #[serde(default = "default_fps")]
    pub fps: f32,
    /// The decoder's memory holds several tokens: the joined condition, the latent, each
    /// label's embedding and the pose (the first weights had one token).
    #[serde(default)]
    pub memory_tokens: bool,
    /// The joined condition is added to each of the decoder's time queries.
    #[serde(default)]
    pub query_condition: bool,
    /// The decoder's time queries reach 3 rad a frame (see `model::full_band_table`).
    #[serde(default)]
    pub full_band: bool,
    /// The phases (by the ontology's names) whose decoders alone take the full-band table,
    /// where `full_band` gives it to all: a shake is a glitch, and the full band everywhere
    /// also jitters the impact and the fall's ending.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub full_band_phases: Vec<String>,
    /// Each joint's change from the initial pose passes a gate of its own each frame (a
    /// sigmoid, `model::STOP_GATE_OPEN` open at the start), so a decoder can hold a joint
    /// outright: a smooth output layer only nears zero, a saturated gate reaches it (residual
    /// models only: the gate needs a pose to hold).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub stop_gate: bool,
    /// The phases (by the ontology's names) whose decoders hold each body area
    /// (`skeleton::AREAS`) at the initial pose until an onset of its own, a frame the decoder
    /// reads off its condition (`model::ONSET_LEAD`): in the data the area hit moves first and
    /// the rest follow frames later, which one gate a joint a frame did not learn for a torso
    /// impact (docs/choosing-the-model.md). Residual models only.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub onset_phases: Vec<String>,
}

/// The largest model a weights file may describe: its sizes decide what is allocated before
/// a single weight is read, so they are checked first (the shipped models are far inside).
pub const MAX_D_MODEL: usize = 1024;
pub const MAX_D_FF: usize = 8192;
pub const MAX_HEADS: usize = 64;
pub const MAX_LAYERS: usize = 32;
pub const MAX_FRAMES: usize = 10_000;

impl ModelSettings {
    /// Refuses sizes past the stated limits, or that Burn's layers cannot be built with,
    /// naming the setting, its value and the limit.
    pub fn check(&self) -> Result<(), String> {
        let ranged = |name: &str, v: usize, max: usize| {
            if (1..=max).contains(&v) { Ok(()) } else { Err(format!("{name} = {v}: it must be 1 to {max}")) }
        };
        ranged("d_model", self.d_model, MAX_D_MODEL)?;
        ranged("d_ff", self.d_ff, MAX_D_FF)?;
        ranged("heads", self.heads, MAX_HEADS)?;
        ranged("layers", self.layers, MAX_LAYERS)?;
        ranged("max_frames", self.max_frames, MAX_FRAMES)?;
        if !self.d_model.is_multiple_of(self.heads) {
            return Err(format!("d_model = {} is not a multiple of heads = {}", self.d_model, self.heads));
        }
        if !(self.fps.is_finite() && (1.0..=240.0).contains(&self.fps)) {
            return Err(format!("fps = {}: it must be 1 to 240", self.fps));
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return Err(format!("dropout = {}: it must be at least 0 and below 1", self.dropout));
        }
        let o = crate::score::ontology::Ontology::falls();
        for (setting, named) in
            [("full_band_phases", &self.full_band_phases), ("onset_phases", &self.onset_phases)]
        {
            if let Some(bad) = named.iter().find(|n| !o.phases.iter().any(|p| &p.name == *n)) {
                let names: Vec<&str> = o.phases.iter().map(|p| p.name.as_str()).collect();
                return Err(format!("{setting}: no phase {bad:?} (the phases: {})", names.join(", ")));
            }
        }
        if !self.onset_phases.is_empty() && !self.uses_residual() {
            return Err(
                "onset_phases needs residual = true and an initial pose (combine add or concat)".into()
            );
        }
        if self.stop_gate && !self.uses_residual() {
            return Err("stop_gate needs residual = true and an initial pose (combine add or concat)".into());
        }
        Ok(())
    }

    /// Fewer weights than the decoders of `phases` phases hold (their attention and
    /// feed-forward matrices alone): a file smaller than this many 16-bit numbers cannot be
    /// them, whatever else it says.
    pub fn decoder_weights_at_least(&self, phases: usize) -> u64 {
        let (d, ff) = (self.d_model as u64, self.d_ff as u64);
        phases as u64 * self.layers as u64 * (8 * d * d + 2 * d * ff)
    }
}

/// What a file from before the field was made at (not a setting's default: see `Default`).
fn default_fps() -> f32 {
    30.0
}

impl Default for ModelSettings {
    /// The shipped models' size (configs/*.toml): what a model built in code starts from.
    fn default() -> ModelSettings {
        ModelSettings {
            combine: Combine::Concat,
            d_model: 64,
            d_ff: 128,
            heads: 4,
            layers: 2,
            dropout: 0.1,
            max_frames: 200,
            residual: false,
            fps: 15.0,
            memory_tokens: false,
            query_condition: false,
            full_band: false,
            full_band_phases: Vec::new(),
            stop_gate: false,
            onset_phases: Vec::new(),
        }
    }
}

impl ModelSettings {
    /// The residual output applies only where there is an initial pose to add to.
    pub fn uses_residual(&self) -> bool {
        self.residual && self.combine != Combine::None
    }

    /// Whether the decoder of phase `p` of `phases` takes the full-band table. The baseline's
    /// one pair (`phases` = 1) is the whole fall, no phase of the ontology's.
    pub fn full_band_at(&self, p: usize, phases: usize) -> bool {
        self.full_band || named_phase(&self.full_band_phases, p, phases)
    }

    /// Whether phase `p` of `phases` holds each area until its onset (`onset_phases`; never
    /// the baseline's one pair, which has no initial pose).
    pub fn onset_at(&self, p: usize, phases: usize) -> bool {
        self.uses_residual() && named_phase(&self.onset_phases, p, phases)
    }
}

/// Whether phase `p` of a model of `phases` phases is one of the ontology's phases `names`
/// (a cyclic model's; the baseline's one pair is no phase of the score).
fn named_phase(names: &[String], p: usize, phases: usize) -> bool {
    let o = crate::score::ontology::Ontology::falls();
    phases == o.phases.len() && o.phases.get(p).is_some_and(|ph| names.contains(&ph.name))
}

/// The `[train]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainSettings {
    pub epochs: usize,
    pub batch: usize,
    pub learning_rate: f64,
    /// The learning rate at the last epoch: it falls from `learning_rate` along a half cosine
    /// (none given: it stays).
    #[serde(default)]
    pub final_learning_rate: Option<f64>,
    pub kl_weight: f32,
    /// The KL term summed over the batch and the latent's dimensions, as ACTOR's code sums it
    /// (with its weight of 1e-5); otherwise averaged over both (a d-64 latent at batch 16 makes
    /// the sum 1024 times the mean).
    #[serde(default)]
    pub kl_sum: bool,
    /// Weight of the L2 between the first frame and the initial pose, on the parameters.
    pub initial_weight: f32,
    /// And on the skin sample's vertices.
    #[serde(default)]
    pub initial_vertex_weight: f32,
    /// Weight of the L2 on world joint positions (forward kinematics of both sequences).
    #[serde(default)]
    pub joint_weight: f32,
    /// Weight of the L2 on skinned vertices (a sample of the body's skin, linear blend skinning).
    #[serde(default)]
    pub vertex_weight: f32,
    /// Every how many-th vertex the skin sample takes.
    #[serde(default = "default_vertex_stride")]
    pub vertex_stride: usize,
    /// Weight of the penalty on skin-sample vertices below the floor (squared depth).
    #[serde(default)]
    pub floor_weight: f32,
    /// Weight of the L1 between the magnitude spectra (over time) of the joints' velocities:
    /// unlike L2 it does not reward averaging away a tremor or a sting whose timing varies from
    /// take to take, since it ignores the phase.
    #[serde(default)]
    pub spectrum_weight: f32,
    /// Weight of the label loss on samples drawn from the prior, read by the critic
    /// (`critic`, a separate network trained by `fallgen train-critic`; never the evaluation's
    /// recognizer).
    #[serde(default)]
    pub critic_weight: f32,
    /// The critic's weights (path without extension), needed when `critic_weight` > 0.
    #[serde(default)]
    pub critic: Option<String>,
    /// Further critics (the same network trained on other seeds): the label loss is the mean
    /// over `critic` and these.
    #[serde(default)]
    pub critic_ensemble: Vec<String>,
    /// Weight of the penalty on prior samples' joints past their human range
    /// (`kinematics::limit_excess`).
    #[serde(default)]
    pub limit_weight: f32,
    /// The phases (by name) whose decoders the limit term trains; empty: every phase.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub limit_phases: Vec<String>,
    /// Weight of the mean squared joint speed over the last half second of the fall's last
    /// phase, on prior samples: every trial ends lying still.
    #[serde(default)]
    pub ending_weight: f32,
    /// Weight of the squared height of the pelvis above lying (`clip::LYING_PELVIS_SHARE` of
    /// the skin sample's body's pelvis height, above its lowest vertex where that is below the
    /// floor) at the last frame of the fall, on prior samples: alone, the ending term was met by
    /// falls that stop before they are down. Zero on every trial.
    #[serde(default)]
    pub ending_low_weight: f32,
    /// Weight of the squared shortfall of the fall's last frame from the side its end
    /// position asks for (`back`: the pelvis's forward axis at least half up, `front`: at least
    /// half down, as `dataset::check` reads it), on prior samples: with the lying term alone every
    /// fall lay on one side whatever its words. Zero on every trial.
    #[serde(default)]
    pub ending_side_weight: f32,
    /// Weight of the mean squared difference (m/s) between the decoded and the trial's
    /// horizontal foot velocities where the trial's foot bears weight, on the posterior path
    /// (`training::planted_feet`): position L2 lets a planted foot drift a little every frame,
    /// and the feet of generated falls skate in the standing phases (docs/choosing-the-model.md).
    #[serde(default)]
    pub feet_weight: f32,
    /// The phases (by name) whose decoders the feet term trains; empty: every phase.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub feet_phases: Vec<String>,
    /// Weight of the mean, over the frames of falls drawn from the prior, of how far the skin
    /// sample's lowest vertex is more than 1 cm below the floor (linear, metres): the squared
    /// floor term on the posterior path (`floor_weight`) all but vanishes a few centimetres
    /// down, and before settling most generated falls go more than 2 cm below the floor.
    #[serde(default)]
    pub floor_prior_weight: f32,
    /// The phases (by name) whose decoders the prior's floor term trains; empty: every phase.
    /// The term skins every named phase's draws each step, which on every phase took the page's
    /// run past its hour (docs/choosing-the-model.md, session 38); on the fall alone, where most
    /// of the page's frames below the floor are, the glitch's still sink (session 39).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub floor_prior_phases: Vec<String>,
    /// The prior's floor term on every this-many-th frame of the draws, each read through the
    /// heights alone (`kinematics::SkinSample::lowest`; 1: every frame). 0: every frame through
    /// the whole rotation chain and skin, as the configs before this setting were trained
    /// (the same term to 1e-5, not to the bit). Through the whole skin on every phase, the term
    /// took the page's run past its hour (session 38); the skin is per frame and a sink lasts
    /// many frames.
    #[serde(default, skip_serializing_if = "is_zero_count")]
    pub floor_prior_every: usize,
    /// Weight of the L1 between the magnitude spectra (over time) of the joints' velocities of
    /// falls drawn from the prior and of the trials whose words and lengths they were drawn
    /// with: the posterior path's spectrum term (`spectrum_weight`) teaches a tremor only from
    /// a latent that holds it, and generation draws its latent from the prior, where a seed's
    /// glitch may come out still. The spectrum ignores the phase, so no timing is asked for.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub spectrum_prior_weight: f32,
    /// Weight of the L1 between the joints' velocity amplitude above
    /// `dataset::check::SHAKE_BAND_HZ` (`training::band_amplitude`) of each fall drawn from the
    /// prior and of the trial whose words and length it was drawn with: one number a fall, so
    /// which frequency of the band a tremor takes is free, where the spectrum term per frequency
    /// pulls each to the median over takes, which for a tremor spread over 4-7 Hz is next to
    /// nothing.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub band_prior_weight: f32,
    /// The band term asks only for the amplitude a draw lacks (`relu(trial - drawn)`), never
    /// for less: as a two-sided L1 it taught the glitch that less motion of any kind lowers it
    /// (docs/choosing-the-model.md, *A term on the tremor's band*).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub band_prior_floor: bool,
    /// The band term per joint: each joint's amplitude above the band's edge against the same
    /// joint's in the trial, summed over joints. Over the whole body a draw's jitter in its legs
    /// met the floor for a shake's missing arm and head tremor (session 34's floor candidate:
    /// the term was 0 at 131 of 344 epochs).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub band_prior_per_joint: bool,
    /// The band term window by window: the phase cut into this many equal stretches, the
    /// band's amplitude taken in each and the gaps summed, so that the trial's tremor is asked
    /// for all through the phase (0 or 1: over the whole phase). Over the whole phase one step
    /// meets it (a spike's spectrum is flat): session 35's per-joint floor jumped into the
    /// glitch's first frame.
    #[serde(default, skip_serializing_if = "is_zero_count")]
    pub band_prior_windows: usize,
    /// Weight of the L1 between each joint's mean speed (m/s) in falls drawn from the prior and
    /// in the trial whose words and length each was drawn with, window by window
    /// (`speed_prior_windows`; `training::windowed_speed`): the band term asks for a tremor, and
    /// nothing asks a draw for a trial's pace, so a freeze wobbles at 0.04-0.07 m/s where the
    /// data is still and a fast glitch reads as a medium one.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub speed_prior_weight: f32,
    /// The speed term window by window: the phase cut into this many equal stretches, each
    /// joint's mean speed taken in each (0 or 1: over the whole phase), so that a stop within the
    /// phase is asked for where the trial stops.
    #[serde(default, skip_serializing_if = "is_zero_count")]
    pub speed_prior_windows: usize,
    /// The speed term only where the trial is still: at each window and joint whose speed in
    /// the trial is under this (m/s; `training::still_speed_gap`); 0: everywhere. Asked
    /// everywhere, the term took the shakes' tremor with the freeze's wobble (session 39).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub speed_prior_still_below: f32,
    /// The still bound read on the body: a window is still where the mean of its joints' speeds
    /// in the trial is under `speed_prior_still_below`, and then every joint of it is asked
    /// (`training::still_speed_gap`). Read joint by joint, a shake's still joints were asked,
    /// and its tremor went (session 40).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub speed_prior_still_body: bool,
    /// The phases (by name) whose decoders the prior's spectrum, band and speed terms train;
    /// empty: every phase.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub spectrum_prior_phases: Vec<String>,
    /// Exposure: at each of these epochs (strictly rising, each within the run) every training
    /// trial's fall is drawn phase by phase from the model as it then is, as generation draws
    /// it (from the start pose, at the trial's words and phase lengths, latents from the
    /// prior), and until the next, the prior's draws of each phase after the first start from
    /// the pose its previous phase ended in (`PhaseSample::drawn_initial`) instead of the
    /// trial's: the label, limit, ending and floor terms then look at falls as the page chains
    /// them. The posterior's path keeps the trial's pose (teacher forcing): its target starts
    /// there. Empty: off.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub exposure_epochs: Vec<usize>,
    /// The losses' forward kinematics and skin by broadcast products and sums, and the skin's
    /// blend as one matrix product over all frames (`kinematics::Chain::with`), where Burn's
    /// batched `matmul` makes one gemm call a frame for each 3 x 3 product: the same numbers
    /// to 1e-6, not to the bit, so the configs trained before it leave it off and keep their
    /// weights.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub broadcast_kinematics: bool,
    /// Epochs between checkpoints (0: none).
    #[serde(default)]
    pub checkpoint_every: usize,
    pub seed: u64,
    /// Replace each sample by an augmented copy each epoch (the original when rejected).
    pub augment: bool,
    /// The augmented copies keep the trial's still frames still (`augment::keep_still`); the
    /// critics and the evaluation's recognizer train on plain copies either way.
    #[serde(default)]
    pub augment_keeps_still: bool,
}

impl TrainSettings {
    /// The phase names the terms are limited to are the ontology's.
    pub fn check(&self) -> Result<(), String> {
        let o = crate::score::ontology::Ontology::falls();
        let names: Vec<&str> = o.phases.iter().map(|p| p.name.as_str()).collect();
        for (key, list) in [
            ("feet_phases", &self.feet_phases),
            ("limit_phases", &self.limit_phases),
            ("spectrum_prior_phases", &self.spectrum_prior_phases),
            ("floor_prior_phases", &self.floor_prior_phases),
        ] {
            if let Some(bad) = list.iter().find(|n| !names.contains(&n.as_str())) {
                return Err(format!("{key}: no phase {bad:?} (the phases: {})", names.join(", ")));
            }
        }
        let e = &self.exposure_epochs;
        if e.windows(2).any(|w| w[0] >= w[1]) || e.iter().any(|&x| x == 0 || x >= self.epochs) {
            return Err(format!(
                "exposure_epochs {e:?}: need strictly rising epochs after the first and before the last ({})",
                self.epochs
            ));
        }
        if self.speed_prior_still_body && self.speed_prior_still_below <= 0.0 {
            return Err(
                "speed_prior_still_body: reads the bound speed_prior_still_below, which is not set".into()
            );
        }
        Ok(())
    }

    /// The settings one phase's decoder trains with (`phase`: its name; None for the baseline's
    /// one pair over the whole fall, which every term trains): the terms limited to other
    /// phases weigh 0 in it.
    pub fn in_phase(&self, phase: Option<&str>) -> TrainSettings {
        let mut s = self.clone();
        let outside =
            |list: &[String]| phase.is_some_and(|p| !list.is_empty() && !list.iter().any(|n| n == p));
        if outside(&self.feet_phases) {
            s.feet_weight = 0.0;
        }
        if outside(&self.limit_phases) {
            s.limit_weight = 0.0;
        }
        if outside(&self.floor_prior_phases) {
            s.floor_prior_weight = 0.0;
        }
        if outside(&self.spectrum_prior_phases) {
            s.spectrum_prior_weight = 0.0;
            s.band_prior_weight = 0.0;
            s.speed_prior_weight = 0.0;
        }
        s
    }
}

/// A count left out of a file: as before it existed.
fn is_zero_count(n: &usize) -> bool {
    *n == 0
}

/// A weight left out of a file: the term is off (files written before it existed read the same).
fn is_zero(w: &f32) -> bool {
    w.to_bits() == 0
}

fn default_vertex_stride() -> usize {
    50
}

/// A training config file (TOML).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainFile {
    pub model: ModelSettings,
    pub train: TrainSettings,
}

impl TrainFile {
    pub fn from_toml(file: &str, text: &str) -> Result<TrainFile, super::VaeError> {
        let t: TrainFile =
            toml::from_str(text).map_err(|source| super::VaeError::Config { file: file.into(), source })?;
        t.model.check().map_err(|what| super::VaeError::Settings { file: file.into(), what })?;
        t.train.check().map_err(|what| super::VaeError::Settings { file: file.into(), what })?;
        Ok(t)
    }

    pub fn vae_config(&self, groups: Vec<Vec<usize>>) -> VaeConfig {
        VaeConfig::new(groups, self.model.clone())
    }
}

/// One epoch's averages, as the CSV log writes them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogRow {
    pub epoch: usize,
    pub params: f32,
    pub kl: f32,
    pub initial: f32,
    #[serde(default)]
    pub initial_vertices: f32,
    #[serde(default)]
    pub joints: f32,
    #[serde(default)]
    pub vertices: f32,
    #[serde(default)]
    pub floor: f32,
    #[serde(default)]
    pub spectrum: f32,
    #[serde(default)]
    pub critic: f32,
    #[serde(default)]
    pub limits: f32,
    #[serde(default)]
    pub ending: f32,
    #[serde(default)]
    pub ending_low: f32,
    #[serde(default)]
    pub ending_side: f32,
    #[serde(default)]
    pub feet: f32,
    #[serde(default)]
    pub floor_prior: f32,
    #[serde(default)]
    pub spectrum_prior: f32,
    #[serde(default)]
    pub band_prior: f32,
    #[serde(default)]
    pub speed_prior: f32,
    pub steps_per_s: f32,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every config in `configs/` reads and passes the settings' check (a phase name in
    /// `full_band_phases` that is not the ontology's would stop its training at the start).
    #[test]
    fn every_config_reads() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|x| x == "toml") {
                let text = std::fs::read_to_string(&path).unwrap();
                let name = path.display().to_string();
                if let Err(e) = TrainFile::from_toml(&name, &text) {
                    panic!("{e}");
                }
                n += 1;
            }
        }
        assert!(n >= 10, "only {n} configs in {}", dir.display());
        let bad = "[model]\ncombine = \"concat\"\nd_model = 64\nd_ff = 128\nheads = 4\nlayers = 2\n\
                   dropout = 0.1\nmax_frames = 200\nfull_band_phases = [\"glitches\"]\n\
                   [train]\nepochs = 1\nbatch = 1\nlearning_rate = 0.1\nkl_weight = 0.1\n\
                   initial_weight = 1.0\nseed = 1\naugment = false\n";
        let e = TrainFile::from_toml("bad.toml", bad).unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains("glitches"), "{e}");
    }

    /// A term limited to some phases weighs 0 in the others, and a phase name the ontology does
    /// not have stops the config at its reading.
    #[test]
    fn terms_limited_to_phases() {
        let base = "[model]\ncombine = \"concat\"\nd_model = 16\nd_ff = 32\nheads = 2\nlayers = 1\ndropout = 0.0\n\
                    max_frames = 200\n\n[train]\nepochs = 1\nbatch = 4\nlearning_rate = 0.001\n\
                    kl_weight = 0.01\ninitial_weight = 1.0\nseed = 1\naugment = false\nfeet_weight = 0.1\n\
                    limit_weight = 0.2\n";
        let t = TrainFile::from_toml("a.toml", &format!("{base}feet_phases = [\"impact\", \"glitch\"]\n"))
            .unwrap();
        let w = |p: Option<&str>| {
            let s = t.train.in_phase(p);
            (s.feet_weight, s.limit_weight)
        };
        assert_eq!(w(Some("impact")), (0.1, 0.2));
        assert_eq!(w(Some("glitch")), (0.1, 0.2));
        assert_eq!(w(Some("fall")), (0.0, 0.2));
        assert_eq!(w(None), (0.1, 0.2), "the baseline's one pair: every term");
        let t = TrainFile::from_toml("a.toml", &format!("{base}limit_phases = [\"fall\"]\n")).unwrap();
        assert_eq!(
            (t.train.in_phase(Some("impact")).limit_weight, t.train.in_phase(Some("fall")).limit_weight),
            (0.0, 0.2)
        );
        let e = TrainFile::from_toml("a.toml", &format!("{base}limit_phases = [\"falls\"]\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("limit_phases") && e.contains("\"falls\""), "{e}");
        let t = TrainFile::from_toml(
            "a.toml",
            &format!(
                "{base}spectrum_prior_weight = 0.5\nband_prior_weight = 0.3\nspeed_prior_weight = 0.2\nspectrum_prior_phases = [\"glitch\"]\n"
            ),
        )
        .unwrap();
        let spectrum = |p| t.train.in_phase(Some(p)).spectrum_prior_weight;
        assert_eq!((spectrum("impact"), spectrum("glitch"), spectrum("fall")), (0.0, 0.5, 0.0));
        let band = |p| t.train.in_phase(Some(p)).band_prior_weight;
        assert_eq!((band("impact"), band("glitch"), band("fall")), (0.0, 0.3, 0.0));
        let speed = |p| t.train.in_phase(Some(p)).speed_prior_weight;
        assert_eq!((speed("impact"), speed("glitch"), speed("fall")), (0.0, 0.2, 0.0));
        let t = TrainFile::from_toml(
            "a.toml",
            &format!("{base}floor_prior_weight = 0.1\nfloor_prior_phases = [\"fall\"]\n"),
        )
        .unwrap();
        let floor = |p| t.train.in_phase(Some(p)).floor_prior_weight;
        assert_eq!((floor("impact"), floor("glitch"), floor("fall")), (0.0, 0.0, 0.1));
        let e = TrainFile::from_toml("a.toml", &format!("{base}floor_prior_phases = [\"lying\"]\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("floor_prior_phases") && e.contains("\"lying\""), "{e}");
        let e = TrainFile::from_toml("a.toml", &format!("{base}spectrum_prior_phases = [\"shake\"]\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("spectrum_prior_phases") && e.contains("\"shake\""), "{e}");
        let e = TrainFile::from_toml(
            "a.toml",
            &format!("{base}speed_prior_weight = 0.2\nspeed_prior_still_body = true\n"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("speed_prior_still_below"), "{e}");
        // Off, the term stays out of a model's settings as written, as before it existed.
        let written = serde_json::to_string(&TrainFile::from_toml("a.toml", base).unwrap()).unwrap();
        assert!(
            !written.contains("spectrum_prior")
                && !written.contains("band_prior")
                && !written.contains("speed_prior")
                && !written.contains("floor_prior_phases"),
            "{written}"
        );
        assert!(!written.contains("exposure"), "{written}");
    }

    /// Exposure's epochs rise strictly and fall inside the run: a pose drawn at epoch 0 would
    /// be an untrained model's, and one at the last epoch or after is never used.
    #[test]
    fn exposure_epochs_lie_inside_the_run() {
        let base = "[model]\ncombine = \"concat\"\nd_model = 16\nd_ff = 32\nheads = 2\nlayers = 1\ndropout = 0.0\n\
                    max_frames = 200\n\n[train]\nepochs = 10\nbatch = 4\nlearning_rate = 0.001\n\
                    kl_weight = 0.01\ninitial_weight = 1.0\nseed = 1\naugment = false\n";
        let read = |e: &str| TrainFile::from_toml("a.toml", &format!("{base}exposure_epochs = {e}\n"));
        assert_eq!(read("[3, 7]").unwrap().train.exposure_epochs, vec![3, 7]);
        for bad in ["[0]", "[10]", "[7, 3]", "[3, 3]"] {
            let e = read(bad).unwrap_err().to_string();
            assert!(e.contains("a.toml") && e.contains("exposure_epochs"), "{bad}: {e}");
        }
    }
}
