//! The cyclic attribute-conditioned VAE (issue 4), split as Burn's examples are: `data` (this
//! session: features, samples, augmentation, duration statistics), then `model`, `training`,
//! `inference`.

pub mod data;
