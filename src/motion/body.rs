//! A skinned body read from glTF binary (the baked male and female bodies) and linear blend
//! skinning on the CPU.

use glam::{Mat4, Quat, Vec3};

use crate::motion::kinematics::{JointTransforms, RestSkeleton};
use crate::motion::skeleton::{JOINT_COUNT, JOINT_NAMES};

/// Which of the shipped bodies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BodyKind {
    Male,
    Female,
}

impl BodyKind {
    pub const ALL: [BodyKind; 2] = [BodyKind::Male, BodyKind::Female];

    pub fn name(self) -> &'static str {
        match self {
            BodyKind::Male => "male",
            BodyKind::Female => "female",
        }
    }

    pub fn from_name(s: &str) -> Option<BodyKind> {
        BodyKind::ALL.into_iter().find(|b| b.name() == s)
    }

    /// File name under the app's `bodies/` folder and the repo's `data/bodies/`.
    pub fn file_name(self) -> String {
        format!("{}.glb", self.name())
    }
}

#[derive(Clone, Debug)]
pub struct Body {
    pub name: String,
    pub rest: RestSkeleton,
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    /// Up to four SMPL joint indices a vertex; unused slots carry weight 0.
    pub joints: Vec<[u8; 4]>,
    pub weights: Vec<[f32; 4]>,
    /// Triangle list.
    pub indices: Vec<u32>,
}

#[derive(Debug, thiserror::Error)]
pub enum BodyError {
    #[error("{file}: not a readable glTF binary ({reason})")]
    Format { file: String, reason: String },
    #[error("{file}: {what}")]
    Content { file: String, what: String },
}

fn content(file: &str, what: impl Into<String>) -> BodyError {
    BodyError::Content { file: file.to_string(), what: what.into() }
}

impl Body {
    /// Reads a body from `.glb` bytes; `file` names it in error messages. The file must hold one
    /// skinned triangle mesh whose skin has SMPL's 24 joint names, with identity rest
    /// orientations.
    pub fn from_glb(file: &str, bytes: &[u8]) -> Result<Body, BodyError> {
        let format = |e: gltf::Error| BodyError::Format { file: file.to_string(), reason: e.to_string() };
        let gltf::Gltf { document, blob } =
            gltf::Gltf::from_slice_without_validation(bytes).map_err(format)?;
        // gltf-json's own validation reads a primitive's POSITION accessor without checking that
        // it exists (a panic, found by fuzz/fuzz_targets/body_glb.rs): the links it follows are
        // checked first, then the crate validates the rest.
        check_mesh_links(file, document.as_json())?;
        let blob = blob.as_deref();
        let document = gltf::Document::from_json(document.into_json()).map_err(format)?;
        let doc = &document;
        check_accessors(file, doc, blob.map_or(0, <[u8]>::len))?;

        let skin = doc.skins().next().ok_or_else(|| content(file, "no skin: the body has no skeleton"))?;
        let node_world = node_world_transforms(file, doc)?;
        let mut slot_to_smpl = Vec::new();
        let mut rest = [None::<Vec3>; JOINT_COUNT];
        for node in skin.joints() {
            let name = node.name().unwrap_or("");
            let j = crate::motion::skeleton::joint_index(name).ok_or_else(|| {
                content(file, format!("skin joint '{name}' is not one of SMPL's 24 joint names"))
            })?;
            let (_, r, t) = node_world[node.index()].to_scale_rotation_translation();
            if r.angle_between(Quat::IDENTITY) > 1e-3 {
                return Err(content(
                    file,
                    format!(
                        "joint '{name}' has a rest rotation; rest frames must be axis-aligned (identity)"
                    ),
                ));
            }
            rest[j] = Some(t);
            slot_to_smpl.push(j as u8);
        }
        let missing: Vec<&str> =
            (0..JOINT_COUNT).filter(|&j| rest[j].is_none()).map(|j| JOINT_NAMES[j]).collect();
        if !missing.is_empty() {
            return Err(content(file, format!("skin lacks joints: {}", missing.join(", "))));
        }
        let rest = RestSkeleton { joints: rest.map(|r| r.unwrap()) };

        let mesh_node = doc
            .nodes()
            .find(|n| n.mesh().is_some() && n.skin().is_some())
            .ok_or_else(|| content(file, "no skinned mesh node"))?;
        let mesh = mesh_node.mesh().unwrap();
        let mut prims = mesh.primitives();
        let prim = prims.next().ok_or_else(|| content(file, "mesh has no primitive"))?;
        if prims.next().is_some() {
            return Err(content(file, "mesh has more than one primitive; the body is one skin"));
        }
        if prim.mode() != gltf::mesh::Mode::Triangles {
            return Err(content(file, "mesh is not a triangle list"));
        }
        let reader = prim.reader(|b| match b.source() {
            gltf::buffer::Source::Bin => blob,
            gltf::buffer::Source::Uri(_) => None,
        });
        let need = |what: &str| content(file, format!("mesh lacks {what} (or its data is missing)"));
        let positions: Vec<Vec3> =
            reader.read_positions().ok_or_else(|| need("POSITION"))?.map(Vec3::from_array).collect();
        // The shipped bodies carry no normals (a fifth of their bytes): they are the mesh's own,
        // made here as the bake made them.
        let normals: Option<Vec<Vec3>> = reader.read_normals().map(|n| n.map(Vec3::from_array).collect());
        let slots: Vec<[u16; 4]> =
            reader.read_joints(0).ok_or_else(|| need("JOINTS_0"))?.into_u16().collect();
        let weights: Vec<[f32; 4]> =
            reader.read_weights(0).ok_or_else(|| need("WEIGHTS_0"))?.into_f32().collect();
        let indices: Vec<u32> = reader.read_indices().ok_or_else(|| need("indices"))?.into_u32().collect();

        let n = positions.len();
        if n > MAX_VERTICES {
            return Err(content(
                file,
                format!("{n} vertices, more than {MAX_VERTICES}, the most fallgen reads"),
            ));
        }
        let normal_count = normals.as_ref().map_or(n, Vec::len);
        if n == 0 || normal_count != n || slots.len() != n || weights.len() != n {
            return Err(content(
                file,
                format!(
                    "vertex attributes disagree: {n} positions, {normal_count} normals, {} joint sets, {} weight sets",
                    slots.len(),
                    weights.len()
                ),
            ));
        }
        if !indices.len().is_multiple_of(3) || indices.iter().any(|&i| i as usize >= n) {
            return Err(content(file, "triangle indices are not a list of triangles over the vertices"));
        }
        let normals = normals.unwrap_or_else(|| vertex_normals(&positions, &indices));
        let mut joints = Vec::with_capacity(n);
        for (v, (s, w)) in slots.iter().zip(&weights).enumerate() {
            let sum: f32 = w.iter().sum();
            if !(0.98..=1.02).contains(&sum) {
                return Err(content(file, format!("vertex {v}: skin weights sum to {sum}, not 1")));
            }
            let mut j = [0u8; 4];
            for k in 0..4 {
                j[k] = *slot_to_smpl.get(s[k] as usize).ok_or_else(|| {
                    content(file, format!("vertex {v}: joint slot {} is not in the skin", s[k]))
                })?;
            }
            joints.push(j);
        }
        Ok(Body { name: file.to_string(), rest, positions, normals, joints, weights, indices })
    }
}

/// Smooth normals of a triangle mesh: each vertex's is the sum of its triangles' area-weighted
/// normals, made unit (tools/bake/bake_bodies.py makes them so too).
fn vertex_normals(positions: &[Vec3], indices: &[u32]) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; positions.len()];
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [t[0], t[1], t[2]].map(|i| i as usize);
        let f = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
        for v in [a, b, c] {
            n[v] += f;
        }
    }
    n.into_iter().map(Vec3::normalize_or_zero).collect()
}

impl Body {
    pub fn height(&self) -> f32 {
        self.positions.iter().map(|p| p.y).fold(f32::MIN, f32::max)
    }

    /// Height of the skinned vertex `v` under these skinning matrices.
    pub fn skinned_height(&self, mats: &[Mat4; JOINT_COUNT], v: usize) -> f32 {
        (0..4)
            .filter(|&k| self.weights[v][k] > 0.0)
            .map(|k| {
                self.weights[v][k] * mats[self.joints[v][k] as usize].transform_point3(self.positions[v]).y
            })
            .sum()
    }

    /// World joint transforms of every frame of `clip` played by this body (its translations
    /// scaled to this body's pelvis height).
    pub fn poses(&self, clip: &crate::motion::clip::Clip) -> Vec<JointTransforms> {
        (0..clip.frame_count())
            .map(|f| {
                crate::motion::kinematics::forward(
                    &self.rest,
                    &clip.frame_for_body(f, self.rest.pelvis_height()),
                )
            })
            .collect()
    }

    /// The lowest point of the skinned body, looking at every `stride`-th vertex (1: all).
    pub fn lowest_point(&self, joints: &JointTransforms, stride: usize) -> f32 {
        let mats = joints.skinning_matrices(&self.rest);
        (0..self.positions.len())
            .step_by(stride.max(1))
            .map(|v| self.skinned_height(&mats, v))
            .fold(f32::MAX, f32::min)
    }

    /// Linear blend skinning of positions and normals by the joints' world transforms.
    pub fn skin(&self, joints: &JointTransforms) -> (Vec<Vec3>, Vec<Vec3>) {
        let mats = joints.skinning_matrices(&self.rest);
        let mut pos = Vec::with_capacity(self.positions.len());
        let mut nrm = Vec::with_capacity(self.positions.len());
        for v in 0..self.positions.len() {
            let mut m = Mat4::ZERO;
            for k in 0..4 {
                let w = self.weights[v][k];
                if w > 0.0 {
                    m += mats[self.joints[v][k] as usize] * w;
                }
            }
            pos.push(m.transform_point3(self.positions[v]));
            nrm.push(m.transform_vector3(self.normals[v]).normalize_or_zero());
        }
        (pos, nrm)
    }
}

/// World transforms of the nodes. The hierarchy comes from the file, so it is walked without
/// recursion and each node once: a cycle, a node with two parents or a chain thousands deep
/// is refused (glTF's nodes form trees) instead of running the stack or the time out.
fn node_world_transforms(file: &str, doc: &gltf::Document) -> Result<Vec<Mat4>, BodyError> {
    let nodes: Vec<gltf::Node> = doc.nodes().collect();
    let mut parent = vec![None; nodes.len()];
    for n in &nodes {
        for c in n.children() {
            if parent[c.index()].replace(n.index()).is_some() {
                return Err(content(
                    file,
                    format!("node {} has two parents: glTF's nodes form trees", c.index()),
                ));
            }
        }
    }
    let mut world = vec![None::<Mat4>; nodes.len()];
    let mut todo: Vec<(usize, Mat4)> =
        (0..nodes.len()).filter(|&i| parent[i].is_none()).map(|i| (i, Mat4::IDENTITY)).collect();
    while let Some((i, above)) = todo.pop() {
        let m = above * Mat4::from_cols_array_2d(&nodes[i].transform().matrix());
        world[i] = Some(m);
        todo.extend(nodes[i].children().map(|c| (c.index(), m)));
    }
    world
        .into_iter()
        .enumerate()
        .map(|(i, w)| {
            w.ok_or_else(|| content(file, format!("node {i} is in a cycle: glTF's nodes form trees")))
        })
        .collect()
}

/// Every accessor a mesh primitive names (its attributes, indices and morph targets) exists.
fn check_mesh_links(file: &str, root: &gltf::json::Root) -> Result<(), BodyError> {
    let count = root.accessors.len();
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let targets = prim.targets.iter().flatten().flat_map(|t| [&t.positions, &t.normals, &t.tangents]);
            let links = prim.attributes.values().chain(prim.indices.as_ref()).chain(targets.flatten());
            for a in links {
                if a.value() >= count {
                    return Err(content(
                        file,
                        format!("mesh {m} primitive {p} names accessor {}; the file has {count}", a.value()),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// The most vertices and triangle corners a body may have (the shipped ones: 13,348 and
/// 80,076).
pub const MAX_VERTICES: usize = 1_000_000;
pub const MAX_INDICES: usize = 6_000_000;

/// Every accessor's bytes lie inside its buffer view, every view inside its buffer, and every
/// buffer inside the file's binary chunk, checked before any is read (the glTF reader takes
/// the counts and offsets as the file gives them).
fn check_accessors(file: &str, doc: &gltf::Document, blob: usize) -> Result<(), BodyError> {
    for a in doc.accessors() {
        let what = |w: String| content(file, format!("accessor {}: {w}", a.index()));
        if a.sparse().is_some() {
            return Err(what("sparse accessors are not read".into()));
        }
        let Some(view) = a.view() else { return Err(what("it has no buffer view".into())) };
        if a.count() > MAX_INDICES {
            return Err(what(format!(
                "{} items, more than {MAX_INDICES}, the most fallgen reads",
                a.count()
            )));
        }
        let size = a.size();
        let stride = view.stride().unwrap_or(size);
        let end = a.count().checked_sub(1).map_or(Some(0), |last| {
            stride.checked_mul(last).and_then(|s| s.checked_add(size)).and_then(|s| s.checked_add(a.offset()))
        });
        if end.is_none_or(|end| end > view.length()) || stride < size {
            return Err(what(format!(
                "{} items of {size} bytes every {stride} from byte {} do not fit its view of {} bytes",
                a.count(),
                a.offset(),
                view.length()
            )));
        }
        let buffer = view.buffer();
        if view.offset().checked_add(view.length()).is_none_or(|e| e > buffer.length()) {
            return Err(what(format!("its view ends past buffer {}", buffer.index())));
        }
        if matches!(buffer.source(), gltf::buffer::Source::Bin) && buffer.length() > blob {
            return Err(what(format!(
                "buffer {} claims {} bytes; the file's binary chunk has {blob}",
                buffer.index(),
                buffer.length()
            )));
        }
    }
    Ok(())
}
