//! What more than one test file needs: real phase samples from the shipped dataset.

use std::path::Path;

use fallgen::dataset;
use fallgen::score::ontology::Ontology;
use fallgen::vae::data::{self, PhaseSample};

/// The phase samples of the dataset's first `n` trials, per phase.
pub fn samples(o: &Ontology, n: usize) -> Vec<Vec<PhaseSample>> {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/dataset"));
    let m = dataset::read_manifest(dir).unwrap();
    let mut phases = vec![Vec::new(); o.phases.len()];
    for t in m.trials.iter().take(n) {
        let clip = dataset::load_trial(o, dir, t).unwrap();
        let labels = dataset::entry_labels(o, t).unwrap();
        for s in data::phase_samples(o, &t.trial, &clip, &labels) {
            phases[s.phase].push(s);
        }
    }
    phases
}
