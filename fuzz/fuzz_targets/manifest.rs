//! A dataset manifest (the page fetches it; `fallgen` reads it from disk) and its entries
//! applied to a trial's motion.
#![no_main]

use fallgen::dataset::{Manifest, trial_clip};
use fallgen::score::ontology::Ontology;
use libfuzzer_sys::fuzz_target;

const TRIAL: &[u8] = include_bytes!("../../data/dataset/trial_000.npz");

fuzz_target!(|data: &[u8]| {
    let Ok(m) = serde_json::from_slice::<Manifest>(data) else { return };
    let o = Ontology::falls();
    for t in m.trials.iter().take(4) {
        if let Ok(clip) = trial_clip(&o, t, "fuzz.npz", TRIAL) {
            let _ = fallgen::dataset::entry_labels(&o, t);
            let _ = clip.duration();
        }
    }
});
