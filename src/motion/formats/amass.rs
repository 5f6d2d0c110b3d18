//! Motion as AMASS stores it: an `.npz` with `poses` (T, 72) axis-angle in SMPL joint order,
//! `trans` (T, 3), `mocap_framerate` and `gender`, in AMASS's Z-up world. SMPL-H (156) and
//! SMPL-X (165) pose widths are read too (their body joints; SMPL's hand joints stay at rest).
//!
//! AMASS's `trans` puts the pelvis at `trans + J0`, where J0 is the rest pelvis of the SMPL
//! body (its shape); fallgen writes `trans` for the SMPL mean shape's J0 and also stores
//! `fallgen_pelvis_height`, so its own files come back exactly.

use glam::{Quat, Vec3};

use super::FormatError;
use super::npz::{Array, read_npz, write_npz};
use crate::motion::clip::{Clip, ClipSource};
use crate::motion::rotation::{quat_from_axis_angle, quat_to_axis_angle};
use crate::motion::skeleton::JOINT_COUNT;

/// The SMPL mean shape's rest pelvis (J0), metres, in SMPL's model frame.
pub const SMPL_MEAN_PELVIS: Vec3 = Vec3::new(0.0019, -0.2242, 0.0282);
/// Rest pelvis height assumed for files that do not say (a typical adult SMPL body).
pub const DEFAULT_PELVIS_HEIGHT: f32 = 0.93;

/// fallgen's Y-up world to AMASS's Z-up world.
fn to_z_up() -> Quat {
    Quat::from_rotation_x(std::f32::consts::FRAC_PI_2)
}

/// Writes a clip as AMASS npz. `gender` is "male", "female" or "neutral".
pub fn write(clip: &Clip, gender: &str) -> Vec<u8> {
    let t = clip.frame_count();
    let up = to_z_up();
    let mut poses = Vec::with_capacity(t * 72);
    let mut trans = Vec::with_capacity(t * 3);
    for f in 0..t {
        for j in 0..JOINT_COUNT {
            let q = if j == 0 { up * clip.rotations[f][0] } else { clip.rotations[f][j] };
            poses.extend(quat_to_axis_angle(q).to_array());
        }
        let pelvis = Vec3::new(clip.trans[f].x, clip.pelvis_height + clip.trans[f].y, clip.trans[f].z);
        trans.extend((up * pelvis - SMPL_MEAN_PELVIS).to_array());
    }
    write_npz(&[
        ("poses", Array::f32(vec![t, 72], poses)),
        ("trans", Array::f32(vec![t, 3], trans)),
        ("betas", Array::f32(vec![16], vec![0.0; 16])),
        ("gender", Array::string(gender)),
        ("mocap_framerate", Array::scalar_f64(clip.fps as f64)),
        ("fallgen_pelvis_height", Array::scalar_f64(clip.pelvis_height as f64)),
    ])
}

/// Reads an AMASS-style npz into a clip (source: synthetic when fallgen wrote it, else imported).
pub fn read(file: &str, bytes: &[u8]) -> Result<Clip, FormatError> {
    let arrays = read_npz(file, bytes)?;
    let get = |k: &str| {
        arrays.get(k).ok_or_else(|| {
            FormatError::new(
                file,
                format!("field '{k}'"),
                format!("missing (the file has: {})", arrays.keys().cloned().collect::<Vec<_>>().join(", ")),
            )
        })
    };
    let poses = get("poses")?;
    let width = match poses.shape.as_slice() {
        [_, w] if [72, 156, 165].contains(w) => *w,
        s => {
            return Err(FormatError::new(
                file,
                "field 'poses'",
                format!("shape {s:?}, expected (frames, 72), (frames, 156) or (frames, 165)"),
            ));
        }
    };
    let frames = poses.shape[0];
    if frames == 0 {
        return Err(FormatError::new(file, "field 'poses'", "has no frames"));
    }
    let trans = get("trans")?;
    if trans.shape != [frames, 3] {
        return Err(FormatError::new(
            file,
            "field 'trans'",
            format!("shape {:?}, expected ({frames}, 3) to match 'poses'", trans.shape),
        ));
    }
    let rate = arrays
        .get("mocap_framerate")
        .or_else(|| arrays.get("mocap_frame_rate"))
        .ok_or_else(|| FormatError::new(file, "field 'mocap_framerate'", "missing"))?
        .to_f64()
        .and_then(|v| v.first().copied())
        .filter(|r| r.is_finite() && *r > 0.0)
        .ok_or_else(|| FormatError::new(file, "field 'mocap_framerate'", "is not a positive number"))?;
    if !(super::MIN_FPS..=super::MAX_FPS).contains(&(rate as f32)) {
        return Err(FormatError::new(
            file,
            "field 'mocap_framerate'",
            format!("{rate} frames a second: fallgen reads {} to {}", super::MIN_FPS, super::MAX_FPS),
        ));
    }
    let pelvis_height = arrays
        .get("fallgen_pelvis_height")
        .and_then(Array::to_f64)
        .and_then(|v| v.first().copied())
        .map(|h| h as f32)
        .unwrap_or(DEFAULT_PELVIS_HEIGHT);
    let p = poses.to_f64().ok_or_else(|| FormatError::new(file, "field 'poses'", "is not numeric"))?;
    if p.len() != frames * width {
        return Err(FormatError::new(file, "field 'poses'", "holds fewer values than its shape says"));
    }
    let tr = trans.to_f64().ok_or_else(|| FormatError::new(file, "field 'trans'", "is not numeric"))?;
    if tr.len() != frames * 3 {
        return Err(FormatError::new(file, "field 'trans'", "holds fewer values than its shape says"));
    }
    let down = to_z_up().inverse();
    // SMPL-H and SMPL-X share SMPL's first 22 body joints.
    let body_joints = if width == 72 { 24 } else { 22 };
    let mut rotations = Vec::with_capacity(frames);
    let mut out_trans = Vec::with_capacity(frames);
    for f in 0..frames {
        let mut r = [Quat::IDENTITY; JOINT_COUNT];
        for (j, q) in r.iter_mut().enumerate().take(body_joints) {
            let a = &p[f * width + 3 * j..f * width + 3 * j + 3];
            if a.iter().any(|x| !x.is_finite()) {
                return Err(FormatError::new(
                    file,
                    format!("field 'poses', frame {f}"),
                    "holds a value that is not finite",
                ));
            }
            *q = quat_from_axis_angle(Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32));
        }
        r[0] = down * r[0];
        let t = Vec3::new(tr[f * 3] as f32, tr[f * 3 + 1] as f32, tr[f * 3 + 2] as f32);
        if !t.is_finite() {
            return Err(FormatError::new(
                file,
                format!("field 'trans', frame {f}"),
                "holds a value that is not finite",
            ));
        }
        let pelvis = down * (t + SMPL_MEAN_PELVIS);
        out_trans.push(Vec3::new(pelvis.x, pelvis.y - pelvis_height, pelvis.z));
        rotations.push(r);
    }
    let ours = arrays.contains_key("fallgen_pelvis_height");
    let clip = Clip {
        name: file.rsplit('/').next().unwrap_or(file).to_string(),
        source: if ours { ClipSource::Synthetic } else { ClipSource::Imported },
        fps: rate as f32,
        trans: out_trans,
        rotations,
        pelvis_height,
        phases: Vec::new(),
    };
    clip.validate().map_err(|e| FormatError::new(file, "motion", e.to_string()))?;
    Ok(clip)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::kinematics::{RestSkeleton, forward};

    #[test]
    fn round_trip_keeps_joint_positions_within_a_millimetre() {
        let clip = crate::motion::demo::demo_clip();
        let back = read("demo.npz", &write(&clip, "male")).unwrap();
        let rest = RestSkeleton::reference();
        assert_eq!(back.frame_count(), clip.frame_count());
        assert_eq!(back.fps, clip.fps);
        for f in 0..clip.frame_count() {
            let a = forward(&rest, &clip.frame(f));
            let b = forward(&rest, &back.frame(f));
            for j in 0..JOINT_COUNT {
                assert!((a.positions[j] - b.positions[j]).length() < 1e-3, "frame {f} joint {j}");
            }
        }
    }

    #[test]
    fn wrong_fields_are_named() {
        let good = write(&crate::motion::demo::demo_clip(), "male");
        let mut arrays = read_npz("x", &good).unwrap();
        arrays.remove("trans");
        let entries: Vec<(&str, Array)> = arrays.iter().map(|(k, v)| (k.as_str(), v.clone())).collect();
        let e = read("m.npz", &write_npz(&entries)).unwrap_err().to_string();
        assert!(e.starts_with("m.npz: field 'trans': missing"), "{e}");
        let e = read("p.npz", &write_npz(&[("poses", Array::f32(vec![2, 10], vec![0.0; 20]))]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("expected (frames, 72)"), "{e}");
    }
}
