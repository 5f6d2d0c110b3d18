//! The cyclic attribute-conditioned VAE (issue 4), split as Burn's examples are: `data`
//! (features, samples, augmentation, duration statistics), `model`, `training`, `inference`.

pub mod data;
#[cfg(not(target_arch = "wasm32"))]
pub mod inference;
#[cfg(not(target_arch = "wasm32"))]
pub mod kinematics;
#[cfg(not(target_arch = "wasm32"))]
pub mod model;
#[cfg(not(target_arch = "wasm32"))]
pub mod training;
