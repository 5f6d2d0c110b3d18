//! File formats motion comes in and goes out as: NumPy `.npy`/`.npz`, AMASS-style motion npz,
//! and BVH.

pub mod amass;
pub mod bvh;
pub mod glb;
pub mod npz;
pub mod zip;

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

/// A clip read from a file, and what reading it found and decided (a BVH's joint map, units,
/// up axis, a frame count that disagreed), for the user to read.
#[derive(Clone, Debug)]
pub struct Opened {
    pub clip: crate::motion::clip::Clip,
    pub notes: Vec<String>,
}

/// Reads motion from a file's bytes, by its extension: `.npz` (AMASS-style), `.glb` or `.bvh`
/// (through `map`, or the joint map that fits its names), with what reading it found.
pub fn open_motion(name: &str, bytes: &[u8], map: Option<&bvh::JointMap>) -> Result<Opened, FormatError> {
    let ext = name.rsplit('.').next().unwrap_or("").to_ascii_lowercase();
    let plain = |clip| Opened { clip, notes: Vec::new() };
    match ext.as_str() {
        "npz" => amass::read(name, bytes).map(plain),
        "glb" => glb::read(name, bytes).map(plain),
        "bvh" => {
            let text = std::str::from_utf8(bytes).map_err(|e| {
                FormatError::new(
                    name,
                    "text",
                    format!("a BVH file is text, but byte {} is not UTF-8", e.valid_up_to()),
                )
            })?;
            bvh::read_noted(name, text, map)
        }
        _ => Err(FormatError::new(name, "file name", "not a motion file: open a .bvh, an .npz or a .glb")),
    }
}

/// The frame rate a `.glb` is written at when none is asked for: what studios expect (the
/// model's own rate is an internal detail).
pub const GLB_FPS: f32 = 30.0;

/// How a clip goes out: at what frame rate (`None`: the clip's own, and `GLB_FPS` for a
/// `.glb`), and what a `.glb`'s animation carries in its extras beside the phases (the
/// preset, so a file leads back to its link).
#[derive(Clone, Debug, Default)]
pub struct Export {
    pub fps: Option<f32>,
    pub extras: serde_json::Value,
}

/// The formats `save_motion` writes, by extension.
pub const SAVED_FORMATS: [&str; 4] = ["glb", "bvh", "npz", "json"];

/// Writes a clip in the format its file name asks for: `.glb` (the skinned body with the clip
/// as its animation), `.npz` (AMASS-style, `kind` as its gender), `.bvh` (on `body`'s
/// skeleton) or `.json` (the frames as the page's API gives them, at the clip's own rate).
pub fn save_motion(
    name: &str,
    clip: &crate::motion::clip::Clip,
    body: &crate::motion::body::Body,
    kind: crate::motion::body::BodyKind,
    export: &Export,
) -> Result<Vec<u8>, FormatError> {
    let ext = name.rsplit('.').next().unwrap_or("").to_ascii_lowercase();
    if let Some(fps) = export.fps.filter(|f| !(MIN_FPS..=MAX_FPS).contains(f)) {
        return Err(FormatError::new(
            name,
            "frame rate",
            format!("{fps} fps is outside {MIN_FPS}-{MAX_FPS} fps"),
        ));
    }
    let at_rate = || match export.fps {
        Some(fps) if fps != clip.fps => std::borrow::Cow::Owned(clip.resample(fps)),
        _ => std::borrow::Cow::Borrowed(clip),
    };
    match ext.as_str() {
        "glb" => glb::write(name, clip, body, export.fps.unwrap_or(GLB_FPS), export.extras.clone()),
        "npz" => Ok(amass::write(&at_rate(), kind.name())),
        // On the body's own offsets: the path scaled to the body, as the viewer scales it.
        "bvh" => Ok(bvh::write(&at_rate().for_body(body.rest.pelvis_height()), &body.rest).into_bytes()),
        "json" => Ok(clip.frames_json().to_string().into_bytes()),
        _ => Err(FormatError::new(name, "file name", "write .glb, .npz, .bvh or .json")),
    }
}
