//! A link's fragment over the default preset; what it gives must write a fragment that reads
//! back to itself without notices.
#![no_main]

use fallgen::score::ontology::Ontology;
use fallgen::score::preset::{Limits, Preset};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let o = Ontology::falls();
    let limits = Limits::default();
    let base = Preset::default_for(&o);
    let (p, _) = Preset::parse_over(&base, &o, &limits, text);
    let _ = p.frames(15.0);
    let written = p.fragment(&o);
    let (again, notices) = Preset::parse_over(&base, &o, &limits, &written);
    assert!(notices.is_empty(), "{written}: {notices:?}");
    assert_eq!(again.fragment(&o), written);
});
