//! Arguments more than one command takes, defined once.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use fallgen::motion::body::{Body, BodyKind};

/// Where the bodies are.
#[derive(Args)]
pub struct Bodies {
    /// The folder of the bodies' .glb files.
    #[arg(long, default_value = "data/bodies")]
    pub bodies: PathBuf,
}

impl Bodies {
    pub fn load_all(&self) -> anyhow::Result<std::collections::BTreeMap<BodyKind, Body>> {
        Ok(fallgen::dataset::load_bodies(&self.bodies)?)
    }

    pub fn load(&self, kind: BodyKind) -> anyhow::Result<Body> {
        Ok(fallgen::dataset::load_body(&self.bodies.join(kind.file_name()))?)
    }
}

/// The committed dataset.
pub const DATASET: &str = "data/dataset";

/// Where the dataset is.
#[derive(Args)]
pub struct Dataset {
    /// The dataset folder (manifest.json and one npz a trial).
    #[arg(long, default_value = DATASET)]
    pub dir: PathBuf,
}

/// Where the dataset and the bodies are.
#[derive(Args)]
pub struct Data {
    #[command(flatten)]
    pub dataset: Dataset,
    #[command(flatten)]
    pub bodies: Bodies,
}

impl Data {
    pub fn dir(&self) -> &std::path::Path {
        &self.dataset.dir
    }
}

/// A model's weights pair.
#[derive(Args)]
pub struct Model {
    /// The weights' path without extension (as given to `train --out`).
    #[arg(long, default_value = fallgen::vae::weights::APP_MODEL)]
    pub weights: PathBuf,
}

/// The weights pair that reads each phase, as the page's does.
#[derive(Args)]
pub struct Critic {
    /// The reader (`train-critic`, by default the page's positions reader): it reads each
    /// phase, and picks the best of candidates.
    #[arg(long, default_value = fallgen::vae::weights::READER)]
    pub critic: PathBuf,
}

/// One of the shipped bodies.
#[derive(Clone, Copy, ValueEnum)]
pub enum BodyArg {
    Male,
    Female,
}

impl From<BodyArg> for BodyKind {
    fn from(b: BodyArg) -> BodyKind {
        match b {
            BodyArg::Male => BodyKind::Male,
            BodyArg::Female => BodyKind::Female,
        }
    }
}

/// A body and where to find it.
#[derive(Args)]
pub struct BodyChoice {
    /// The body the motion is played on.
    #[arg(long, value_enum, default_value = "male")]
    pub body: BodyArg,
    #[command(flatten)]
    pub bodies: Bodies,
}

impl BodyChoice {
    pub fn kind(&self) -> BodyKind {
        self.body.into()
    }

    pub fn load(&self) -> anyhow::Result<Body> {
        self.bodies.load(self.kind())
    }
}

/// Where the Burn backend trains.
#[derive(Clone, Copy, ValueEnum)]
pub enum Backend {
    /// Burn's CPU backend.
    Flex,
    /// A GPU through wgpu (needs a build with `--features wgpu`).
    Wgpu,
}

impl Backend {
    pub fn device(self) -> anyhow::Result<burn::prelude::Device> {
        match self {
            Backend::Flex => Ok(burn::prelude::Device::flex()),
            #[cfg(feature = "wgpu")]
            Backend::Wgpu => Ok(burn::prelude::Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)),
            #[cfg(not(feature = "wgpu"))]
            Backend::Wgpu => anyhow::bail!(
                "this fallgen was built without the wgpu feature: cargo run --release --features wgpu -- train ..."
            ),
        }
    }
}

/// Reads the weights pair at a path without extension.
pub fn weights(path: &std::path::Path) -> anyhow::Result<fallgen::vae::weights::Weights> {
    Ok(fallgen::vae::weights::Weights::read(path, &burn::prelude::Device::flex())?)
}

/// Writes a file, saying which one failed.
pub fn write(path: &std::path::Path, bytes: impl AsRef<[u8]>) -> anyhow::Result<()> {
    Ok(fallgen::error::write(path, bytes)?)
}
