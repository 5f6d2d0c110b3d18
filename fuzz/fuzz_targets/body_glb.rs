//! A body as the page loads it: a skinned glTF binary.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = fallgen::motion::body::Body::from_glb("fuzz.glb", data);
});
