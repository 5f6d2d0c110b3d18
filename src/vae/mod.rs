//! The cyclic attribute-conditioned VAE (issue 4), split as Burn's examples are: `data`
//! (features, samples, augmentation, duration statistics), `model`, `training`, `inference`,
//! and `weights` (the shipped files). Training and the tensor kinematics its losses use are
//! native only; the browser loads weights and generates.

pub mod config;
pub mod critic;
pub mod data;
#[cfg(not(target_arch = "wasm32"))]
pub mod export;
pub mod inference;
#[cfg(not(target_arch = "wasm32"))]
pub mod kinematics;
pub mod model;
#[cfg(not(target_arch = "wasm32"))]
pub mod training;
pub mod weights;
