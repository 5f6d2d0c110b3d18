//! glTF 2.0 binary out: the skinned body and a clip as its animation (a rotation channel per
//! joint, the pelvis's translation, time in seconds, the phases and labels in the animation's
//! `extras`), so Blender, three.js, Unity and Unreal open a fall as fallgen shows it.

use glam::{Mat4, Vec3};
use serde_json::json;

use super::FormatError;
use crate::motion::body::Body;
use crate::motion::clip::Clip;
use crate::motion::skeleton::{JOINT_COUNT, JOINT_NAMES, PARENTS, children};

/// glTF's component types and buffer-view targets, by the numbers the format gives them.
const FLOAT: u32 = 5126;
const UNSIGNED_BYTE: u32 = 5121;
const UNSIGNED_INT: u32 = 5125;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;

/// The binary chunk and the views and accessors that point into it.
#[derive(Default)]
struct Chunk {
    bin: Vec<u8>,
    views: Vec<serde_json::Value>,
    accessors: Vec<serde_json::Value>,
}

impl Chunk {
    /// Appends a view of `bytes` (4-byte aligned, as every accessor here needs) and one accessor
    /// over it; gives the accessor's index.
    fn push(&mut self, bytes: &[u8], target: Option<u32>, mut accessor: serde_json::Value) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut view = json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len() });
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        accessor["bufferView"] = json!(self.views.len());
        self.views.push(view);
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    fn floats(
        &mut self,
        values: &[f32],
        kind: &str,
        count: usize,
        target: Option<u32>,
        bounds: bool,
    ) -> usize {
        let mut a = json!({ "componentType": FLOAT, "count": count, "type": kind });
        if bounds {
            // Per component, as the format asks for positions and animation times.
            let n = values.len() / count.max(1);
            let lo: Vec<f32> = (0..n)
                .map(|c| values.iter().skip(c).step_by(n).copied().fold(f32::INFINITY, f32::min))
                .collect();
            let hi: Vec<f32> = (0..n)
                .map(|c| values.iter().skip(c).step_by(n).copied().fold(f32::NEG_INFINITY, f32::max))
                .collect();
            a["min"] = json!(lo);
            a["max"] = json!(hi);
        }
        self.push(&f32_bytes(values), target, a)
    }
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// Writes `clip` on `body` as a `.glb`, sampled at `fps` (interpolated as the viewer
/// interpolates). `extras` goes into the animation's extras beside the phases (the preset,
/// for instance). `file` names the output in errors.
pub fn write(
    file: &str,
    clip: &Clip,
    body: &Body,
    fps: f32,
    extras: serde_json::Value,
) -> Result<Vec<u8>, FormatError> {
    if !(super::MIN_FPS..=super::MAX_FPS).contains(&fps) {
        return Err(FormatError::new(
            file,
            "frame rate",
            format!("{fps} fps is outside {}-{} fps", super::MIN_FPS, super::MAX_FPS),
        ));
    }
    clip.validate().map_err(|e| FormatError::new(file, "clip", e.to_string()))?;
    let clip = clip.resample(fps);
    let frames = clip.frame_count();
    let scale = body.rest.pelvis_height() / clip.pelvis_height;
    let mut c = Chunk::default();

    // The body: rest-pose skin, SMPL's joint indices (the skin's joints are in SMPL order).
    let positions: Vec<f32> = body.positions.iter().flat_map(Vec3::to_array).collect();
    let normals: Vec<f32> = body.normals.iter().flat_map(|n| n.normalize_or(Vec3::Y).to_array()).collect();
    let joints: Vec<u8> = body.joints.iter().flatten().copied().collect();
    let weights: Vec<f32> = body.weights.iter().flatten().copied().collect();
    let indices: Vec<u8> = body.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
    let n = body.positions.len();
    let position = c.floats(&positions, "VEC3", n, Some(ARRAY_BUFFER), true);
    let normal = c.floats(&normals, "VEC3", n, Some(ARRAY_BUFFER), false);
    let joint = c.push(
        &joints,
        Some(ARRAY_BUFFER),
        json!({ "componentType": UNSIGNED_BYTE, "count": n, "type": "VEC4" }),
    );
    let weight = c.floats(&weights, "VEC4", n, Some(ARRAY_BUFFER), false);
    let index = c.push(
        &indices,
        Some(ELEMENT_ARRAY_BUFFER),
        json!({ "componentType": UNSIGNED_INT, "count": body.indices.len(), "type": "SCALAR" }),
    );
    // Rest frames are axis-aligned, so a joint's bind matrix is its rest position alone.
    let bind: Vec<f32> =
        (0..JOINT_COUNT).flat_map(|j| Mat4::from_translation(-body.rest.joints[j]).to_cols_array()).collect();
    let inverse_bind = c.floats(&bind, "MAT4", JOINT_COUNT, None, false);

    // The animation: one time line for every channel.
    let times: Vec<f32> = (0..frames).map(|f| f as f32 / fps).collect();
    let time = c.floats(&times, "SCALAR", frames, None, true);
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    let pelvis: Vec<f32> =
        clip.trans.iter().flat_map(|t| (body.rest.joints[0] + *t * scale).to_array()).collect();
    let output = c.floats(&pelvis, "VEC3", frames, None, false);
    samplers.push(json!({ "input": time, "output": output, "interpolation": "LINEAR" }));
    channels.push(json!({ "sampler": 0, "target": { "node": 0, "path": "translation" } }));
    for j in 0..JOINT_COUNT {
        let q: Vec<f32> = clip.rotations.iter().flat_map(|r| r[j].normalize().to_array()).collect();
        let output = c.floats(&q, "VEC4", frames, None, false);
        channels.push(json!({ "sampler": samplers.len(), "target": { "node": j, "path": "rotation" } }));
        samplers.push(json!({ "input": time, "output": output, "interpolation": "LINEAR" }));
    }

    let mut nodes: Vec<serde_json::Value> = (0..JOINT_COUNT)
        .map(|j| {
            let offset = match PARENTS[j] {
                Some(p) => body.rest.joints[j] - body.rest.joints[p],
                None => body.rest.joints[j],
            };
            let mut node = json!({ "name": JOINT_NAMES[j], "translation": offset.to_array() });
            let kids: Vec<usize> = children(j).collect();
            if !kids.is_empty() {
                node["children"] = json!(kids);
            }
            node
        })
        .collect();
    nodes.push(json!({ "name": body.name, "mesh": 0, "skin": 0 }));
    let phases: Vec<serde_json::Value> = clip
        .phases
        .iter()
        .map(|p| {
            json!({
                "phase": p.phase,
                "start": p.start as f32 / fps,
                "end": p.end.saturating_sub(1).max(p.start) as f32 / fps,
                "labels": p.labels.iter().map(|l| (l.group.clone(), json!(l.value))).collect::<serde_json::Map<_, _>>(),
            })
        })
        .collect();
    let mut animation_extras = json!({ "phases": phases, "source": clip.source.describe(), "fps": fps });
    if let (Some(into), serde_json::Value::Object(more)) = (animation_extras.as_object_mut(), extras) {
        into.extend(more);
    }
    let doc = json!({
        "asset": { "version": "2.0", "generator": concat!("fallgen ", env!("CARGO_PKG_VERSION")) },
        "scene": 0,
        "scenes": [{ "name": clip.name, "nodes": [0, JOINT_COUNT] }],
        "nodes": nodes,
        "skins": [{ "name": "SMPL", "joints": (0..JOINT_COUNT).collect::<Vec<_>>(), "skeleton": 0, "inverseBindMatrices": inverse_bind }],
        "meshes": [{ "name": body.name, "primitives": [{
            "attributes": { "POSITION": position, "NORMAL": normal, "JOINTS_0": joint, "WEIGHTS_0": weight },
            "indices": index,
            "material": 0,
        }] }],
        "materials": [{ "name": "skin", "pbrMetallicRoughness": {
            "baseColorFactor": [0.6, 0.37, 0.27, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.7,
        } }],
        "animations": [{ "name": clip.name, "samplers": samplers, "channels": channels, "extras": animation_extras }],
        "accessors": c.accessors,
        "bufferViews": c.views,
        "buffers": [{ "byteLength": c.bin.len() }],
    });
    let mut text = serde_json::to_vec(&doc).map_err(|e| FormatError::new(file, "JSON", e.to_string()))?;
    // Both chunks padded to four bytes: the JSON with spaces, the binary with zeros.
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let mut bin = c.bin;
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let length = 12 + 8 + text.len() + 8 + bin.len();
    let length = u32::try_from(length)
        .map_err(|_| FormatError::new(file, "size", "the fall is too long for one glTF binary (4 GiB)"))?;
    let glb = gltf::binary::Glb {
        header: gltf::binary::Header { magic: *b"glTF", version: 2, length },
        json: text.into(),
        bin: Some(bin.into()),
    };
    glb.to_vec().map_err(|e| FormatError::new(file, "glTF binary", e.to_string()))
}

/// Most frames a glb's animation may give (as many as a BVH may hold).
pub const MAX_FRAMES: usize = super::bvh::MAX_FRAMES;

/// Reads the motion of a `.glb` whose nodes carry SMPL's joint names (as `write` makes them):
/// its first animation, sampled at its own key rate, onto the 24 joints. Joints it does not
/// animate keep their rest rotation. Source: imported (a glb does not say where motion came
/// from); the phases come back from the animation's extras when `write` put them there.
pub fn read(file: &str, bytes: &[u8]) -> Result<Clip, FormatError> {
    let format = |place: &str, e: String| FormatError::new(file, place, e);
    // The body reader's checks first: the links a primitive names, then the crate's validation.
    let body = Body::from_glb(file, bytes).map_err(|e| format("body", e.to_string()))?;
    let gltf::Gltf { document, blob } =
        gltf::Gltf::from_slice(bytes).map_err(|e| format("glTF", e.to_string()))?;
    let mut node_joint = vec![None; document.nodes().len()];
    for n in document.nodes() {
        node_joint[n.index()] = n.name().and_then(crate::motion::skeleton::joint_index);
    }
    let anim = document.animations().next().ok_or_else(|| {
        format("animations", "the file has a body but no animation: nothing to play".into())
    })?;
    let mut rotations: [Option<(Vec<f32>, Vec<glam::Quat>)>; JOINT_COUNT] = Default::default();
    let mut pelvis: Option<(Vec<f32>, Vec<Vec3>)> = None;
    for (c, ch) in anim.channels().enumerate() {
        let Some(j) = node_joint[ch.target().node().index()] else { continue };
        let place = format!("animation channel {c}");
        let r = ch.reader(|_| blob.as_deref());
        let times: Vec<f32> =
            r.read_inputs().ok_or_else(|| format(&place, "its times cannot be read".into()))?.collect();
        if times.len() > MAX_FRAMES {
            return Err(format(&place, format!("{} keys; at most {MAX_FRAMES} are read", times.len())));
        }
        if times.is_empty() || times.windows(2).any(|w| w[1] <= w[0]) || times.iter().any(|t| !t.is_finite())
        {
            return Err(format(&place, "its times must be finite and strictly increasing".into()));
        }
        match r.read_outputs() {
            Some(gltf::animation::util::ReadOutputs::Rotations(q)) => {
                let q: Vec<glam::Quat> = q.into_f32().map(glam::Quat::from_array).collect();
                if q.len() != times.len() {
                    return Err(format(&place, format!("{} rotations for {} times", q.len(), times.len())));
                }
                rotations[j] = Some((times, q));
            }
            Some(gltf::animation::util::ReadOutputs::Translations(t)) if j == 0 => {
                let t: Vec<Vec3> = t.map(Vec3::from_array).collect();
                if t.len() != times.len() {
                    return Err(format(
                        &place,
                        format!("{} translations for {} times", t.len(), times.len()),
                    ));
                }
                pelvis = Some((times, t));
            }
            _ => {}
        }
    }
    // The key rate: the densest channel's, which `write` gives every channel.
    let keys = rotations
        .iter()
        .flatten()
        .map(|(t, _)| t)
        .chain(pelvis.iter().map(|(t, _)| t))
        .max_by_key(|t| t.len());
    let Some(keys) = keys.filter(|t| t.len() >= 2) else {
        return Err(format(
            "animation",
            "no joint of SMPL's skeleton is animated over two keys or more".into(),
        ));
    };
    let span = keys[keys.len() - 1] - keys[0];
    let fps = (keys.len() - 1) as f32 / span;
    if !(super::MIN_FPS..=super::MAX_FPS).contains(&fps) {
        return Err(format(
            "animation",
            format!("{fps} keys a second is outside {}-{} fps", super::MIN_FPS, super::MAX_FPS),
        ));
    }
    let frames = keys.len();
    let start = keys[0];
    // Linear between keys, clamped at the ends, as glTF's LINEAR plays them.
    fn at<T: Copy>(times: &[f32], values: &[T], t: f32, mix: impl Fn(T, T, f32) -> T) -> T {
        let i = times.partition_point(|&x| x <= t);
        match i {
            0 => values[0],
            i if i >= times.len() => values[times.len() - 1],
            i => mix(values[i - 1], values[i], (t - times[i - 1]) / (times[i] - times[i - 1])),
        }
    }
    let rest_pelvis = body.rest.joints[0];
    let mut clip = Clip {
        name: file.rsplit('/').next().unwrap_or(file).trim_end_matches(".glb").to_string(),
        source: crate::motion::clip::ClipSource::Imported,
        fps: if (fps - fps.round()).abs() < 1e-3 * fps { fps.round() } else { fps },
        trans: Vec::with_capacity(frames),
        rotations: Vec::with_capacity(frames),
        pelvis_height: body.rest.pelvis_height(),
        phases: Vec::new(),
    };
    for f in 0..frames {
        let t = start + f as f32 / fps;
        clip.rotations.push(std::array::from_fn(|j| match &rotations[j] {
            Some((times, q)) => at(times, q, t, glam::Quat::slerp).normalize(),
            None => glam::Quat::IDENTITY,
        }));
        clip.trans.push(match &pelvis {
            Some((times, p)) => at(times, p, t, Vec3::lerp) - rest_pelvis,
            None => Vec3::ZERO,
        });
    }
    clip.phases = phases_from_extras(anim.extras().as_ref().map(|e| e.get()), fps, start, frames);
    clip.validate().map_err(|e| format("animation", e.to_string()))?;
    Ok(clip)
}

/// The phases `write` keeps in the animation's extras, back in frames; none when they are
/// missing or do not fit the clip (a file's extras are a courtesy, not a contract).
fn phases_from_extras(
    extras: Option<&str>,
    fps: f32,
    start: f32,
    frames: usize,
) -> Vec<crate::motion::clip::PhaseSpan> {
    #[derive(serde::Deserialize)]
    struct Extras {
        phases: Vec<Phase>,
    }
    #[derive(serde::Deserialize)]
    struct Phase {
        phase: String,
        start: f32,
        end: f32,
        #[serde(default)]
        labels: std::collections::BTreeMap<String, String>,
    }
    let Some(e) = extras.and_then(|t| serde_json::from_str::<Extras>(t).ok()) else { return Vec::new() };
    let frame = |s: f32| ((s - start) * fps).round();
    let mut out: Vec<crate::motion::clip::PhaseSpan> = Vec::new();
    for p in e.phases {
        let (a, b) = (frame(p.start), frame(p.end) + 1.0);
        let prev = out.last().map_or(0, |x| x.end);
        if !(a.is_finite() && b.is_finite() && a >= prev as f32 && b > a && b <= frames as f32) {
            return Vec::new();
        }
        out.push(crate::motion::clip::PhaseSpan {
            phase: p.phase,
            start: a as usize,
            end: b as usize,
            labels: p
                .labels
                .into_iter()
                .map(|(group, value)| crate::motion::clip::Label { group, value })
                .collect(),
        });
    }
    if let Some(last) = out.last_mut().filter(|l| l.end + 1 == frames) {
        last.end = frames;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::kinematics::forward;

    fn body() -> Body {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/data/bodies/male.glb");
        Body::from_glb("male.glb", &std::fs::read(path).unwrap()).unwrap()
    }

    /// The gltf crate reads the file back: the skeleton's rest and the animation's pelvis and
    /// rotations at a frame give the joints fallgen's forward kinematics gives.
    #[test]
    fn a_fall_reads_back_as_the_same_joints() {
        let body = body();
        let clip = crate::motion::demo::demo_clip();
        let bytes = write("demo.glb", &clip, &body, 30.0, json!({ "preset": "x" })).unwrap();
        // Our body reader takes the written body as it takes the shipped one.
        let again = Body::from_glb("demo.glb", &bytes).unwrap();
        assert_eq!(again.positions.len(), body.positions.len());
        for j in 0..JOINT_COUNT {
            assert!((again.rest.joints[j] - body.rest.joints[j]).length() < 1e-6);
        }
        let gltf::Gltf { document: doc, blob } = gltf::Gltf::from_slice(&bytes).unwrap();
        let anim = doc.animations().next().unwrap();
        let frames = clip.resample(30.0);
        let f = frames.frame_count() / 2;
        let mut pose = crate::motion::kinematics::Pose::rest();
        for ch in anim.channels() {
            let r = ch.reader(|_| blob.as_deref());
            let j = ch.target().node().index();
            match r.read_outputs().unwrap() {
                gltf::animation::util::ReadOutputs::Rotations(q) => {
                    let q: Vec<[f32; 4]> = q.into_f32().collect();
                    pose.rotations[j] = glam::Quat::from_array(q[f]);
                }
                gltf::animation::util::ReadOutputs::Translations(t) => {
                    let t: Vec<[f32; 3]> = t.collect();
                    pose.trans = Vec3::from_array(t[f]) - body.rest.joints[0];
                }
                _ => panic!("only rotations and translations are written"),
            }
            let times: Vec<f32> = r.read_inputs().unwrap().collect();
            assert_eq!(times.len(), frames.frame_count());
        }
        let want = forward(&body.rest, &frames.frame_for_body(f, body.rest.pelvis_height()));
        let got = forward(&body.rest, &pose);
        for j in 0..JOINT_COUNT {
            assert!((want.positions[j] - got.positions[j]).length() < 1e-5, "joint {j}");
        }
        let extras = anim.extras().as_ref().unwrap().get();
        assert!(extras.contains("\"preset\":\"x\""), "{extras}");
    }

    /// What `write` makes, `read` gives back: the frames at the written rate (on the body), the
    /// phases and their labels.
    #[test]
    fn a_written_fall_reads_back() {
        let body = body();
        let clip = crate::motion::demo::demo_clip();
        let bytes = write("demo.glb", &clip, &body, 30.0, json!({})).unwrap();
        let back = read("demo.glb", &bytes).unwrap();
        let want = clip.resample(30.0).for_body(body.rest.pelvis_height());
        assert_eq!(back.frame_count(), want.frame_count());
        assert_eq!(back.fps, 30.0);
        for f in [0, want.frame_count() / 3, want.frame_count() - 1] {
            let a = forward(&body.rest, &want.frame(f)).positions;
            let b = forward(&body.rest, &back.frame(f)).positions;
            for j in 0..JOINT_COUNT {
                assert!((a[j] - b[j]).length() < 1e-4, "frame {f} joint {j}");
            }
        }
        assert_eq!(back.phases.len(), want.phases.len());
        for (a, b) in back.phases.iter().zip(&want.phases) {
            assert_eq!((a.start, a.end, &a.phase), (b.start, b.end, &b.phase));
            assert_eq!(a.labels.len(), b.labels.len());
        }
        // The shipped body alone has no animation: said so.
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/data/bodies/male.glb");
        let e = read("male.glb", &std::fs::read(path).unwrap()).unwrap_err();
        assert!(e.to_string().contains("no animation"), "{e}");
    }

    #[test]
    fn a_frame_rate_out_of_range_is_refused() {
        let e = write("x.glb", &crate::motion::demo::demo_clip(), &body(), 0.0, json!({})).unwrap_err();
        assert!(e.to_string().contains("frame rate"), "{e}");
    }
}
