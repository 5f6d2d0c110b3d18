//! A glTF binary opened as motion, as the page and `fallgen convert` open a `.glb` (the body
//! reader's checks, then the animation's channels and extras).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = fallgen::motion::formats::open_motion("fuzz.glb", data, None);
});
