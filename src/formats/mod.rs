//! File formats motion comes in and goes out as: NumPy `.npy`/`.npz`, AMASS-style motion npz,
//! and BVH.

pub mod amass;
pub mod bvh;
pub mod npz;

/// A problem with a file: which file, where in it, and what was expected.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("{file}: {place}: {what}")]
pub struct FormatError {
    pub file: String,
    /// A line, a field or an entry.
    pub place: String,
    pub what: String,
}

impl FormatError {
    pub fn new(file: &str, place: impl Into<String>, what: impl Into<String>) -> FormatError {
        FormatError { file: file.to_string(), place: place.into(), what: what.into() }
    }
}
