//! A *my falls* download (`my-falls.zip`, which `fallgen dataset add` reads): the zip, its
//! manifest, and each trial's npz read as the manifest labels it.
#![no_main]

use fallgen::dataset::{mine, trial_clip};
use fallgen::score::ontology::Ontology;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok((_, trials)) = mine::unbundle("fuzz.zip", data) else { return };
    let o = Ontology::falls();
    for (t, bytes) in trials.iter().take(4) {
        if let Ok(clip) = trial_clip(&o, t, "fuzz.npz", bytes) {
            let _ = fallgen::dataset::entry_labels(&o, t);
            let _ = clip.duration();
        }
    }
});
