//! The burnpack half of a weights pair, loaded into the decoders the shipped metadata makes.
#![no_main]

use std::sync::OnceLock;

use burn::prelude::Device;
use fallgen::vae::model::FallDecoder;
use fallgen::vae::weights::{WeightsMeta, load_into, parse_meta};
use libfuzzer_sys::fuzz_target;

fn decoders() -> &'static FallDecoder {
    static MODEL: OnceLock<FallDecoder> = OnceLock::new();
    MODEL.get_or_init(|| {
        let meta: WeightsMeta =
            parse_meta("concat.json", "fallgen weights", include_str!("../../weights/concat.json"))
                .expect("the shipped metadata reads");
        meta.settings.vae_config(meta.groups.clone()).init_decoders(&Device::flex())
    })
}

fuzz_target!(|data: &[u8]| {
    let _ = load_into(decoders().clone(), "fuzz.bin", "concat.json", data.to_vec());
});
