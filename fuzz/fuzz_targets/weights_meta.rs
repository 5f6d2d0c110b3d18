//! The JSON half of a weights pair (the model's and the critic's), with the shipped bytes.
#![no_main]

use burn::prelude::Device;
use fallgen::vae::critic::CriticWeights;
use fallgen::vae::weights::Weights;
use libfuzzer_sys::fuzz_target;

const MODEL: &[u8] = include_bytes!("../../weights/concat.bin");
const CRITIC: &[u8] = include_bytes!("../../weights/critic.bin");

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let device = Device::flex();
    let _ = Weights::from_bytes("fuzz.json", text, "concat.bin", MODEL.to_vec(), &device);
    let _ = CriticWeights::from_bytes("fuzz.json", text, "critic.bin", CRITIC.to_vec(), &device);
});
