//! The zip and npy layers under every npz fallgen reads.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = fallgen::motion::formats::npz::read_npz("fuzz.npz", data);
});
