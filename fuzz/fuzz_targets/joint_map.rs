//! A joint-name map (`--map`), then a BVH with other joint names read through it.
#![no_main]

use std::sync::OnceLock;

use fallgen::motion::formats::bvh::{self, JointMap};
use libfuzzer_sys::fuzz_target;

/// The committed SMPL-named BVH with its joints renamed as CMU's map names them.
fn cmu_bvh() -> &'static str {
    static TEXT: OnceLock<String> = OnceLock::new();
    TEXT.get_or_init(|| {
        let map = JointMap::from_json("cmu.json", include_str!("../../data/bvh-maps/cmu.json"))
            .expect("the committed CMU map reads");
        let mut text = include_str!("../../tests/fixtures/trial_003.bvh").to_string();
        for (theirs, smpl) in &map.joints {
            for kind in ["ROOT", "JOINT"] {
                text = text.replace(&format!("{kind} {smpl}\n"), &format!("{kind} {theirs}\n"));
            }
        }
        text
    })
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(map) = JointMap::from_json("fuzz.json", text) {
        let _ = bvh::read("cmu.bvh", cmu_bvh(), Some(&map));
    }
});
