//! What every layer's error shares: a failed read or write keeps the path it was about and the
//! operating system's error as its source, and a chain of causes reads as one line.

use std::path::{Path, PathBuf};

/// A file or folder that could not be read, written or made.
#[derive(Debug, thiserror::Error)]
#[error("{}", path.display())]
pub struct IoError {
    pub path: PathBuf,
    #[source]
    pub source: std::io::Error,
}

impl IoError {
    pub fn new(path: &Path, source: std::io::Error) -> IoError {
        IoError { path: path.to_path_buf(), source }
    }
}

/// `std::fs::read`, keeping the path.
pub fn read(path: &Path) -> Result<Vec<u8>, IoError> {
    std::fs::read(path).map_err(|e| IoError::new(path, e))
}

/// `std::fs::read_to_string`, keeping the path.
pub fn read_to_string(path: &Path) -> Result<String, IoError> {
    std::fs::read_to_string(path).map_err(|e| IoError::new(path, e))
}

/// `std::fs::write`, keeping the path.
pub fn write(path: &Path, bytes: impl AsRef<[u8]>) -> Result<(), IoError> {
    std::fs::write(path, bytes).map_err(|e| IoError::new(path, e))
}

/// `std::fs::create_dir_all`, keeping the path.
pub fn create_dir_all(path: &Path) -> Result<(), IoError> {
    std::fs::create_dir_all(path).map_err(|e| IoError::new(path, e))
}

/// An error and its causes as one line, outermost first: "a: b: c". Messages do not repeat
/// their source's text, so each cause appears once.
pub fn report(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        s.push_str(": ");
        s.push_str(&c.to_string());
        cause = c.source();
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_file_names_its_path_and_the_cause() {
        let e = read(Path::new("no/such/file.npz")).unwrap_err();
        assert_eq!(e.path, Path::new("no/such/file.npz"));
        assert_eq!(e.source.kind(), std::io::ErrorKind::NotFound);
        let line = report(&e);
        assert!(line.starts_with("no/such/file.npz: "), "{line}");
        assert_eq!(line.matches("no/such/file.npz").count(), 1, "{line}");
    }
}
