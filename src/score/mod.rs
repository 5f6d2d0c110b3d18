//! The score: the words of a fall (phases, attribute groups, values) and the presets that carry
//! a choice of them in a link.

pub mod ontology;
pub mod preset;
