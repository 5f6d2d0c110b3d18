//! An AMASS-style motion npz as the page and `fallgen convert` open it (bytes, by extension).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = fallgen::motion::formats::open_motion("fuzz.npz", data, None);
});
