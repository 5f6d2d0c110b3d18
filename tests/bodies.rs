//! The shipped bodies: they load, agree with SMPL's tree, and skin correctly on the CPU.

use std::collections::{HashMap, HashSet};

use fallgen::motion::body::{Body, BodyKind};
use fallgen::motion::demo::strong_pose;
use fallgen::motion::kinematics::{Pose, forward};
use fallgen::motion::skeleton::{JOINT_COUNT, joint};
use glam::Vec3;

fn load(kind: BodyKind) -> Body {
    let path = format!("{}/data/bodies/{}", env!("CARGO_MANIFEST_DIR"), kind.file_name());
    let bytes = std::fs::read(&path).expect("the baked bodies are committed");
    Body::from_glb(&path, &bytes).unwrap()
}

#[test]
fn both_bodies_share_one_triangle_list_and_stand_on_the_floor() {
    let m = load(BodyKind::Male);
    let f = load(BodyKind::Female);
    assert_eq!(m.indices, f.indices);
    assert_eq!(m.positions.len(), f.positions.len());
    for b in [&m, &f] {
        let lowest = b.positions.iter().map(|p| p.y).fold(f32::MAX, f32::min);
        assert!(lowest.abs() < 1e-4, "feet on y = 0, got {lowest}");
        let pelvis = b.rest.joints[0];
        assert!(pelvis.x.abs() < 1e-5 && pelvis.z.abs() < 1e-5, "pelvis above the origin, got {pelvis}");
        for w in &b.weights {
            assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-3);
        }
    }
    assert!((m.height() - 1.73).abs() < 0.02, "male {}", m.height());
    assert!((f.height() - 1.59).abs() < 0.02, "female {}", f.height());
}

#[test]
fn rest_pose_is_a_t_pose_facing_plus_z_with_left_at_plus_x() {
    for kind in BodyKind::ALL {
        let b = load(kind);
        let j = &b.rest.joints;
        for (s, sign) in [(0usize, 1.0f32), (1, -1.0)] {
            let chain = [
                joint::LEFT_SHOULDER + s,
                joint::LEFT_ELBOW + s,
                joint::LEFT_WRIST + s,
                joint::LEFT_HAND + s,
            ];
            for w in chain.windows(2) {
                let d = (j[w[1]] - j[w[0]]).normalize();
                assert!(d.x * sign > 0.99, "{kind:?}: arm segment {w:?} not horizontal: {d:?}");
            }
        }
        assert!(j[joint::LEFT_HIP].x > 0.0 && j[joint::RIGHT_HIP].x < 0.0);
        // The feet point forward, to +Z.
        assert!(j[joint::LEFT_FOOT].z > j[joint::LEFT_ANKLE].z + 0.05);
        assert!(j[joint::HEAD].y > j[joint::NECK].y && j[joint::NECK].y > j[joint::PELVIS].y);
    }
}

#[test]
fn rest_pose_skinning_reproduces_the_rest_mesh() {
    for kind in BodyKind::ALL {
        let b = load(kind);
        let (pos, nrm) = b.skin(&forward(&b.rest, &Pose::rest()));
        for v in 0..pos.len() {
            assert!((pos[v] - b.positions[v]).length() < 1e-5, "{kind:?} vertex {v}");
            assert!((nrm[v] - b.normals[v]).length() < 1e-4, "{kind:?} normal {v}");
        }
    }
}

/// Edges of the triangle list, each once.
fn edges(indices: &[u32]) -> HashSet<(u32, u32)> {
    let mut e = HashSet::new();
    for t in indices.chunks_exact(3) {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            e.insert((a.min(b), a.max(b)));
        }
    }
    e
}

fn components(n: usize, edges: &HashSet<(u32, u32)>) -> usize {
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], x: usize) -> usize {
        let mut r = x;
        while p[r] != r {
            r = p[r];
        }
        p[x] = r;
        r
    }
    for &(a, b) in edges {
        let (ra, rb) = (find(&mut parent, a as usize), find(&mut parent, b as usize));
        parent[ra] = rb;
    }
    (0..n).filter(|&x| find(&mut parent, x) == x).count()
}

#[test]
fn a_strongly_posed_body_stays_connected_and_unstretched() {
    for kind in BodyKind::ALL {
        let b = load(kind);
        let e = edges(&b.indices);
        // The skin is one closed piece: every edge borders exactly two triangles.
        let mut count: HashMap<(u32, u32), u32> = HashMap::new();
        for t in b.indices.chunks_exact(3) {
            for (x, y) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *count.entry((x.min(y), x.max(y))).or_default() += 1;
            }
        }
        assert!(count.values().all(|&c| c == 2), "{kind:?}: the skin is not closed");
        assert_eq!(components(b.positions.len(), &e), 1, "{kind:?}: the rest mesh is one piece");

        let (posed, _) = b.skin(&forward(&b.rest, &strong_pose()));
        // Linear blend skinning folds and stretches at the groin and armpits but never tears:
        // no edge grows by more than a few centimetres.
        let mut worst = 0.0f32;
        for &(x, y) in &e {
            let rest = (b.positions[x as usize] - b.positions[y as usize]).length();
            let now = (posed[x as usize] - posed[y as usize]).length();
            worst = worst.max(now - rest);
        }
        assert!(worst < 0.04, "{kind:?}: an edge grew by {worst} m: the skin tears");
        assert!(posed.iter().all(|p| p.is_finite()));
        // And the pose really moved the body.
        let moved = posed.iter().zip(&b.positions).filter(|(a, b)| (**a - **b).length() > 0.05).count();
        assert!(moved > posed.len() / 4, "{kind:?}: only {moved} vertices moved");
    }
}

#[test]
fn skin_follows_the_joints() {
    // A vertex bound only to the left wrist moves rigidly with it.
    let b = load(BodyKind::Female);
    let v = (0..b.positions.len())
        .find(|&v| b.joints[v][0] as usize == joint::LEFT_WRIST && b.weights[v][0] > 0.999)
        .expect("some vertex is bound to the wrist alone");
    let pose = strong_pose();
    let fk = forward(&b.rest, &pose);
    let (posed, _) = b.skin(&fk);
    let want = fk.positions[joint::LEFT_WRIST]
        + fk.rotations[joint::LEFT_WRIST] * (b.positions[v] - b.rest.joints[joint::LEFT_WRIST]);
    assert!((posed[v] - want).length() < 1e-3);
    assert_eq!(fk.positions.len(), JOINT_COUNT);
    let _: Vec3 = want;
}

#[test]
fn broken_files_give_errors_that_name_the_file() {
    let good = std::fs::read(format!("{}/data/bodies/male.glb", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("empty.glb", vec![]),
        ("text.glb", b"<html>not found</html>".to_vec()),
        ("truncated.glb", good[..good.len() / 2].to_vec()),
        ("flipped.glb", {
            let mut g = good.clone();
            for b in &mut g[20..400] {
                *b ^= 0x5a;
            }
            g
        }),
    ];
    for (name, bytes) in cases {
        let err = Body::from_glb(name, &bytes).expect_err(name).to_string();
        assert!(err.starts_with(name), "{err}");
    }
}

#[test]
fn a_glb_header_followed_by_garbage_is_an_error_not_a_panic() {
    let bytes = b"glTF\x02\x00\x00\x00garbage".repeat(40);
    let err = Body::from_glb("male.glb", &bytes).unwrap_err().to_string();
    assert!(err.contains("male.glb"), "{err}");
}

/// The JSON and binary chunks of a glb, and a glb made of them again.
fn split_glb(glb: &[u8]) -> (serde_json::Value, Vec<u8>) {
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let json = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let bin_at = 20 + json_len;
    let bin_len = u32::from_le_bytes(glb[bin_at..bin_at + 4].try_into().unwrap()) as usize;
    (json, glb[bin_at + 8..bin_at + 8 + bin_len].to_vec())
}

fn join_glb(json: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    let mut j = serde_json::to_vec(json).unwrap();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let total = 12 + 8 + j.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out
}

/// Counts, offsets and links a glb's JSON gives are checked before anything is read or
/// walked: an accessor past its view, a buffer past the binary chunk, a node cycle.
#[test]
fn hostile_counts_offsets_and_node_trees_are_refused_by_name() {
    let good = std::fs::read(format!("{}/data/bodies/male.glb", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let (json, bin) = split_glb(&good);
    assert!(Body::from_glb("again.glb", &join_glb(&json, &bin)).is_ok(), "the split and join keep the body");
    let skin_root = json["skins"][0]["joints"][0].as_u64().unwrap() as usize;
    let last_joint = json["skins"][0]["joints"].as_array().unwrap().last().unwrap().as_u64().unwrap();
    type Change = Box<dyn Fn(&mut serde_json::Value)>;
    let cases: Vec<(&str, Change, &str)> = vec![
        (
            "count.glb",
            Box::new(|j| j["accessors"][0]["count"] = 400_000_000u64.into()),
            "the most fallgen reads",
        ),
        ("past-view.glb", Box::new(|j| j["accessors"][0]["count"] = 20_000u64.into()), "do not fit its view"),
        ("buffer.glb", Box::new(|j| j["buffers"][0]["byteLength"] = 900_000_000u64.into()), "binary chunk"),
        (
            "cycle.glb",
            Box::new(move |j| {
                let n = last_joint as usize;
                let kids = j["nodes"][n]["children"].as_array().cloned().unwrap_or_default();
                let mut kids = kids;
                kids.push(skin_root.into());
                j["nodes"][n]["children"] = kids.into();
            }),
            "glTF's nodes form trees",
        ),
    ];
    for (name, change, want) in cases {
        let mut j = json.clone();
        change(&mut j);
        let err = match Body::from_glb(name, &join_glb(&j, &bin)) {
            Ok(_) => panic!("{name}: read without complaint (wanted '{want}')"),
            Err(e) => e.to_string(),
        };
        assert!(err.contains(name) && err.contains(want), "{name}: {err}");
    }
}

/// The shipped bodies carry no normals: the reader makes the mesh's smooth normals, unit and
/// pointing out of the body (away from the nearest joint) at most vertices (86% here; inverted
/// normals give 14%, unordered ones half).
#[test]
fn normals_are_made_from_the_mesh_and_point_outwards() {
    for kind in BodyKind::ALL {
        let b = load(kind);
        assert_eq!(b.normals.len(), b.positions.len());
        let mut outward = 0;
        for (p, n) in b.positions.iter().zip(&b.normals) {
            assert!((n.length() - 1.0).abs() < 1e-4, "{kind:?}: a normal of length {}", n.length());
            let nearest =
                b.rest.joints.iter().min_by(|a, c| a.distance(*p).total_cmp(&c.distance(*p))).unwrap();
            outward += usize::from(n.dot(*p - *nearest) > 0.0);
        }
        let share = outward as f32 / b.positions.len() as f32;
        assert!(share > 0.8, "{kind:?}: only {:.1}% of normals point outwards", share * 100.0);
        eprintln!("{kind:?}: {:.1}% of normals point outwards", share * 100.0);
    }
}
