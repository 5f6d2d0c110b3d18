//! fallgen: design falls for performance. The crate is layered, each folder one layer:
//! `motion` (SMPL's 24-joint tree, rotations, kinematics, clips, bodies, files), `score` (the
//! words of a fall and the presets that carry them), `performer` and `dataset` (the virtual
//! performer and the labelled trials it makes), `vae` (the model), `eval` (the evaluation,
//! native only), `figures` (pictures for the docs and the orbit camera) and `app` (the page,
//! wasm only).

/// Items only the native build has (training, evaluation, the dataset's making, files on disk,
/// the CPU renderer, benchmarks): the one place the native/wasm boundary is written. The page
/// (`app`) is the wasm side.
macro_rules! native {
    ($($item:item)*) => { $( #[cfg(not(target_arch = "wasm32"))] $item )* };
}

pub mod dataset;
pub mod error;
pub mod figures;
pub mod motion;
pub mod performer;
pub mod rng;
pub mod score;
pub mod vae;

native! {
    pub mod eval;
}

#[cfg(target_arch = "wasm32")]
pub mod app;
