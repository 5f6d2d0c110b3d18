//! Hostile inputs (tests/fixtures/hostile/: what fuzzing and people found): each goes through
//! the reader its name says and is refused with a message or read, never a panic; the CLI
//! refuses the 13-line BVH of issue 16 with a message that names the limit.

use std::path::{Path, PathBuf};
use std::process::Command;

use burn::prelude::Device;
use fallgen::motion::body::Body;
use fallgen::motion::formats::bvh::JointMap;
use fallgen::motion::formats::open_motion;
use fallgen::score::ontology::Ontology;
use fallgen::score::preset::{Limits, Preset};
use fallgen::vae::weights::Weights;

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/hostile")
}

fn shipped(name: &str) -> Vec<u8> {
    std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("weights").join(name)).expect("shipped weights")
}

/// Feeds `bytes` to the reader `name` stands for; gives what it said (Ok: "read").
fn read_as(name: &str, bytes: &[u8]) -> Option<String> {
    let text = || String::from_utf8_lossy(bytes).into_owned();
    let said = |r: Result<(), String>| Some(r.err().unwrap_or_else(|| "read".into()));
    if name.ends_with(".bvh") || name.ends_with(".npz") {
        said(open_motion(name, bytes, None).map(drop).map_err(|e| e.to_string()))
    } else if name.ends_with(".glb") {
        said(Body::from_glb(name, bytes).map(drop).map_err(|e| e.to_string()))
    } else if name.ends_with(".map.json") {
        said(JointMap::from_json(name, &text()).map(drop).map_err(|e| e.to_string()))
    } else if name.ends_with(".meta.json") {
        let w = Weights::from_bytes(name, &text(), "concat.bin", shipped("concat.bin"), &Device::flex());
        said(w.map(drop).map_err(|e| e.to_string()))
    } else if name.ends_with(".bin") {
        let meta = String::from_utf8(shipped("concat.json")).expect("text");
        let w = Weights::from_bytes("concat.json", &meta, name, bytes.to_vec(), &Device::flex());
        said(w.map(drop).map_err(|e| e.to_string()))
    } else if name.ends_with(".manifest.json") {
        let m = serde_json::from_slice::<fallgen::dataset::Manifest>(bytes);
        said(m.map(drop).map_err(|e| e.to_string()))
    } else if name.ends_with(".link") {
        let o = Ontology::falls();
        let (p, notices) = Preset::parse_over(&Preset::default_for(&o), &o, &Limits::default(), &text());
        let _ = p.fragment(&o);
        Some(notices.join("; "))
    } else {
        None
    }
}

#[test]
fn every_hostile_file_is_refused_or_read_never_a_panic() {
    let mut seen = 0;
    let mut files: Vec<_> =
        std::fs::read_dir(dir()).expect("the folder").map(|e| e.expect("entry").path()).collect();
    files.sort();
    for path in files {
        let name = path.file_name().and_then(|n| n.to_str()).expect("a name").to_string();
        if name == "README.md" {
            continue;
        }
        let bytes = std::fs::read(&path).expect("readable");
        let said = std::panic::catch_unwind(|| read_as(&name, &bytes))
            .unwrap_or_else(|_| panic!("{name}: the reader panicked"));
        let said =
            said.unwrap_or_else(|| panic!("{name}: no reader for this name (see the folder's README)"));
        eprintln!("{name}: {said}");
        seen += 1;
    }
    assert!(seen >= 1, "no hostile files");
}

#[test]
fn the_cli_refuses_a_bvh_that_claims_four_billion_frames() {
    let out_dir = std::env::temp_dir().join(format!("fallgen-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&out_dir).expect("a scratch folder");
    let out = Command::new(env!("CARGO_BIN_EXE_fallgen"))
        .arg("convert")
        .arg(dir().join("frames-4000000000.bvh"))
        .arg(out_dir.join("out.npz"))
        .output()
        .expect("fallgen runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        stderr.contains("frames-4000000000.bvh")
            && stderr.contains("'Frames: 4000000000'")
            && stderr.contains("100000"),
        "{stderr}"
    );
    assert!(!out_dir.join("out.npz").exists(), "nothing is written");
}
