//! fallgen: design falls for performance. The motion toolkit (SMPL's 24-joint tree, rotations,
//! kinematics, clips), the bodies, and the browser viewer built on them.

pub mod body;
pub mod camera;
pub mod clip;
pub mod contact;
pub mod dataset;
pub mod demo;
pub mod formats;
pub mod kinematics;
pub mod ontology;
pub mod performer;
pub mod playback;
pub mod plot;
pub mod preset;
pub mod rng;
pub mod rotation;
pub mod skeleton;
pub mod vae;

#[cfg(not(target_arch = "wasm32"))]
pub mod eval;
#[cfg(not(target_arch = "wasm32"))]
pub mod render;

#[cfg(target_arch = "wasm32")]
pub mod app;
