//! The models the evaluation table compares, as shipped in a weights folder: each model's
//! weights (`NAME`), any further training seeds (`seeds/NAME-SEED`), and the whole model where
//! it was kept (`NAME.vae`, for the reconstruction row).

use std::path::{Path, PathBuf};

use burn::prelude::Device;

use super::{EvalError, ModelRows, SeedModel};
use crate::vae::model::FallVae;
use crate::vae::weights::{Weights, read_checkpoint, with_ext};

/// The table's models: its row name, the weights' name, and whether it gets the diagnostic
/// rows (temperature 0 and 0.5, reconstruction, best of k).
pub const TABLE: [(&str, &str, bool); 18] = [
    ("ACTOR baseline", "baseline", false),
    ("Ours (addition)", "add", false),
    ("Ours (concatenation)", "concat", false),
    ("Ours (concatenation), critic and spectrum terms", "concat-critic", false),
    // Ablations of concat-critic (configs/concat-switches*.toml): its decoder alone, and with
    // a KL ten times weaker.
    ("Ours (concatenation), decoder switches alone", "concat-switches", false),
    ("Ours (concatenation), decoder switches, KL 1e-3", "concat-switches-kl", false),
    // concat-critic on Burn's time table (configs/concat-critic-band.toml): is its jitter the
    // full-band one?
    ("Ours (concatenation), critic and spectrum terms, Burn's time table", "concat-critic-band", false),
    // The first concatenation model with the critic's label loss alone
    // (configs/concat-critic-alone.toml): what the critic term does without the rest.
    // The page's model until session 18; its diagnostic rows in docs/eval.* are from the
    // evaluation of 2026-12-17 (a whole `fallgen eval` now gives them to the page's model only).
    ("Ours (concatenation), critic term alone", "concat-critic-alone", false),
    // It with the full-band time table (configs/concat-critic-full-band.toml): its shakes.
    ("Ours (concatenation), critic term alone, full-band time table", "concat-critic-full-band", false),
    // It with three critics of different seeds in the label loss (configs/concat-critic-ensemble.toml).
    ("Ours (concatenation), critic term with three critics", "concat-critic-ensemble", false),
    // It trained half as long again (configs/concat-critic-ensemble-long.toml): the first model
    // the README's rule passed, on both seeds; the page's from session 18 to 29, so its
    // diagnostic rows in docs/eval.* are from its evaluation of session 18.
    ("Ours (concatenation), three critics, 450 epochs", "concat-critic-ensemble-long", false),
    // It trained longer still (configs/concat-critic-ensemble-longer.toml, 600 epochs; session
    // 20): refused by the README's rule, third version (seed 8's signature share), before
    // these rows were read; they chose nothing (docs/choosing-the-model.md).
    ("Ours (concatenation), three critics, 600 epochs (refused by the rule)", "concat-critic-ensemble-longer", false),
    // The stop gate with five critics in the label loss (configs/concat-critic-ensemble5-long-gate.toml;
    // session 28): every per-seed gate of the rule's fourth version passed on both seeds, its
    // critic-29 mean over the two did not (0.9886 under 0.990), before these rows were read;
    // they chose nothing (docs/choosing-the-model.md).
    ("Ours (concatenation), five critics, stop gate (refused by the rule)", "concat-critic-ensemble5-long-gate", false),
    // It with an onset gate per body area on the impact (configs/concat-critic-ensemble5-long-gate-onset.toml;
    // session 29): the rule's fourth version passed it on both seeds; the page's in sessions 30
    // to 32, so its diagnostic rows in docs/eval.* are from its evaluation of session 31.
    ("Ours (concatenation), five critics, stop and onset gates", "concat-critic-ensemble5-long-gate-onset", false),
    // The 600-epoch three-critic model with the stop gate, the full band in the glitch decoder
    // and the limit term on the fall phase (configs/concat-critic-ensemble-longer-gate-band-limit.toml; session 32): the rule's sixth
    // version passed it on both seeds; the page's in sessions 32 to 35, so its diagnostic rows
    // in docs/eval.* are from its evaluation of session 33.
    ("Ours (concatenation), three critics, 600 epochs, stop gate, glitch band, fall limits", "concat-critic-ensemble-longer-gate-band-limit", false),
    // It with exposure to the initial poses its own chaining gives, drawn at epochs 300, 400
    // and 500 (configs/concat-critic-ensemble-longer-gate-band-limit-exposure.toml; session 35):
    // the rule's sixth version passed it on both seeds; the page's in sessions 36 to 41, so its
    // diagnostic rows in docs/eval.* are from its evaluation of session 36.
    ("Ours (concatenation), three critics, 600 epochs, stop gate, glitch band, fall limits, exposure", "concat-critic-ensemble-longer-gate-band-limit-exposure", false),
    // It with the floor term at a tenth on its prior draws (configs/concat-critic-ensemble-longer-gate-band-limit-exposure-floor.toml;
    // sessions 37 and 38): the rule's sixth version passed it on both seeds, and
    // `scripts/train-weights` made it in 4,064 s, past the hour the page's weights must train in,
    // so the page did not switch (docs/choosing-the-model.md).
    ("Ours (concatenation), three critics, 600 epochs, stop gate, glitch band, fall limits, exposure, prior's floor", "concat-critic-ensemble-longer-gate-band-limit-exposure-floor", false),
    // It with the floor term read through the skin's heights alone at every second frame and
    // the losses' kinematics by broadcast products
    // (configs/concat-critic-ensemble-longer-gate-band-limit-exposure-floor-sparse-broadcast.toml;
    // sessions 41 and 42): the rule's sixth version passed it on both seeds and
    // `scripts/train-weights` made it in 3,344 s; the page's since session 42, so the diagnostic
    // rows (temperatures, best of k, reconstruction) are its.
    ("Ours (concatenation), three critics, 600 epochs, stop gate, glitch band, fall limits, exposure, prior's floor at every second frame", "concat-critic-ensemble-longer-gate-band-limit-exposure-floor-sparse-broadcast", true),
];

/// One model of the table with every seed found.
pub struct Loaded {
    pub name: String,
    pub diagnostics: bool,
    /// (training seed, weights, the whole model where kept).
    pub seeds: Vec<(u64, Weights, Option<FallVae>)>,
}

impl Loaded {
    /// Its rows; `best_of` (k, the critic) applies to the diagnosed model only.
    pub fn rows<'a>(&'a self, best_of: Option<(usize, &'a crate::vae::critic::Critic)>) -> ModelRows<'a> {
        ModelRows {
            name: self.name.clone(),
            seeds: self
                .seeds
                .iter()
                .map(|(seed, w, vae)| SeedModel { seed: *seed, weights: w, vae: vae.as_ref() })
                .collect(),
            diagnostics: self.diagnostics,
            best_of: best_of.filter(|_| self.diagnostics),
        }
    }
}

/// The further seeds of `name` in `weights/seeds`: `NAME-SEED` with a number after the name,
/// so that concat-critic-8 is not taken for a seed of concat.
pub fn seed_paths(weights: &Path, name: &str) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(weights.join("seeds")) else { return Vec::new() };
    let mut paths: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.extension().is_some_and(|x| x == "json")
                && !p.to_string_lossy().ends_with(".vae.json")
                && p.file_stem().is_some_and(|s| {
                    s.to_string_lossy()
                        .strip_prefix(&format!("{name}-"))
                        .is_some_and(|seed| seed.parse::<u64>().is_ok())
                })
        })
        .map(|p| p.with_extension(""))
        .collect();
    paths.sort();
    paths
}

/// Every model of [`TABLE`] from `weights`.
pub fn load(weights: &Path, device: &Device) -> Result<Vec<Loaded>, EvalError> {
    load_only(weights, &[], device)
}

/// The models of [`TABLE`] whose weights are named in `only` (all of them if it is empty).
pub fn load_only(weights: &Path, only: &[String], device: &Device) -> Result<Vec<Loaded>, EvalError> {
    let mut loaded = Vec::new();
    for (name, file, diagnostics) in TABLE {
        if !only.is_empty() && !only.iter().any(|o| o == file) {
            continue;
        }
        let mut seeds = Vec::new();
        for path in std::iter::once(weights.join(file)).chain(seed_paths(weights, file)) {
            let w = Weights::read(&path, device)?;
            let vae = read_checkpoint(&with_ext(&path, "vae"), device).ok().map(|(_, m)| m);
            seeds.push((w.meta.settings.train.seed, w, vae));
        }
        loaded.push(Loaded { name: name.to_string(), diagnostics, seeds });
    }
    Ok(loaded)
}
