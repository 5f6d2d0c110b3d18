//! File formats motion comes in and goes out as: NumPy `.npy`/`.npz`, AMASS-style motion npz,
//! and BVH.

pub mod amass;
pub mod bvh;
pub mod npz;

/// The frame rates a motion file may have: anything slower than a frame every 10 s or faster
/// than 2000 a second is a broken header, not capture.
pub const MIN_FPS: f32 = 0.1;
pub const MAX_FPS: f32 = 2000.0;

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

/// Reads motion from a file's bytes, by its extension: `.npz` (AMASS-style) or `.bvh` (SMPL
/// joint names, or `map` for other skeletons).
pub fn open_motion(
    name: &str,
    bytes: &[u8],
    map: Option<&bvh::JointMap>,
) -> Result<crate::motion::clip::Clip, FormatError> {
    let ext = name.rsplit('.').next().unwrap_or("").to_ascii_lowercase();
    match ext.as_str() {
        "npz" => amass::read(name, bytes),
        "bvh" => {
            let text = std::str::from_utf8(bytes).map_err(|e| {
                FormatError::new(
                    name,
                    "text",
                    format!("a BVH file is text, but byte {} is not UTF-8", e.valid_up_to()),
                )
            })?;
            bvh::read(name, text, map)
        }
        _ => Err(FormatError::new(name, "file name", "not a motion file: open a .bvh or an .npz")),
    }
}

/// Writes a clip in the format its file name asks for: `.npz` (AMASS-style, `body` as its
/// gender), `.bvh` (on `rest`, the body's skeleton) or `.json` (the frames as the page's API
/// gives them).
pub fn save_motion(
    name: &str,
    clip: &crate::motion::clip::Clip,
    body: crate::motion::body::BodyKind,
    rest: &crate::motion::kinematics::RestSkeleton,
) -> Result<Vec<u8>, FormatError> {
    let ext = name.rsplit('.').next().unwrap_or("").to_ascii_lowercase();
    match ext.as_str() {
        "npz" => Ok(amass::write(clip, body.name())),
        "bvh" => Ok(bvh::write(clip, rest).into_bytes()),
        "json" => Ok(clip.frames_json().to_string().into_bytes()),
        _ => Err(FormatError::new(name, "file name", "write .npz, .bvh or .json")),
    }
}
