//! The cyclic attribute-conditioned VAE of the paper, split as Burn's examples are: `data`
//! (features, samples, augmentation, duration statistics), `model`, `training`, `inference`,
//! and `weights` (the shipped files). Training and the tensor kinematics its losses use are
//! native only; the browser loads weights and generates.

pub mod bench;

native! {
    pub mod augment;
    pub mod export;
    pub mod kinematics;
    pub mod training;
}

pub mod config;
pub mod critic;
pub mod data;
pub mod inference;
pub mod model;
pub mod weights;

use crate::error::IoError;

/// What can go wrong reading a config or a weights pair, or training: the file concerned is
/// always named.
#[derive(Debug, thiserror::Error)]
pub enum VaeError {
    #[error(transparent)]
    Io(#[from] IoError),
    #[error(transparent)]
    Dataset(#[from] crate::dataset::DatasetError),
    #[error("{file}: not a training config")]
    Config {
        file: String,
        #[source]
        source: toml::de::Error,
    },
    #[error("{file}: not {what} metadata")]
    Meta {
        file: String,
        what: &'static str,
        #[source]
        source: serde_json::Error,
    },
    #[error("{file}: weights format {found} (this build reads {expected})")]
    Version { file: String, found: u32, expected: u32 },
    #[error("{file}: the weights were trained on another ontology than this build's data/ontology.json")]
    Ontology { file: String },
    /// The weights' attribute groups, or a critic's, are not the ones expected.
    #[error("{file}: attribute groups {found:?} do not match {expected:?}")]
    Groups { file: String, found: Vec<Vec<usize>>, expected: Vec<Vec<usize>> },
    /// Burn's record reader refused the bytes (its errors are not `std::error::Error`).
    #[error("{file}: not a weights file ({reason})")]
    Record { file: String, reason: String },
    #[error("{bin}: the weights do not fit the model that {meta} describes ({reason})")]
    Fit { bin: String, meta: String, reason: String },
    #[error("{what}: {reason}")]
    Tensor { what: String, reason: String },
    #[error("{file}: {what}")]
    Settings { file: String, what: String },
}
