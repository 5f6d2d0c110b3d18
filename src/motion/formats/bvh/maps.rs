//! Which BVH joint is which SMPL joint: joint-name maps (the shipped ones in `data/bvh-maps`,
//! or the user's), and finding the one that fits a file from its joint names.

use std::collections::HashMap;
use std::sync::OnceLock;

use serde::Deserialize;

use super::super::FormatError;
use crate::motion::skeleton::{JOINT_COUNT, JOINT_NAMES, joint_index};

/// A joint-name map, as `data/bvh-maps/*.json` and `--map` give it.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointMap {
    /// What skeleton it is for, in words.
    #[serde(default)]
    pub about: Option<String>,
    /// BVH joint name -> SMPL joint name.
    pub joints: HashMap<String, String>,
    /// Metres per file unit; found from the skeleton's legs when absent.
    #[serde(default)]
    pub scale: Option<f32>,
    /// The file's up axis ("y", "z", "-x" ...); found from the motion when absent.
    #[serde(default)]
    pub up: Option<String>,
    /// Joints a file must have for this map to be found for it (names another rig shares do
    /// not tell the rigs apart: CMU's `Spine` is SMPL's second spine joint only above CMU's
    /// `LowerBack`).
    #[serde(default)]
    pub requires: Vec<String>,
}

/// The longest a map's joint list may be: more names than any rig has.
pub const MAX_MAP_JOINTS: usize = 4096;

impl JointMap {
    pub fn from_json(file: &str, text: &str) -> Result<JointMap, FormatError> {
        let m: JointMap = serde_json::from_str(text).map_err(|e| {
            FormatError::new(file, format!("line {}", e.line()), format!("not a joint map: {e}"))
        })?;
        if m.joints.len() > MAX_MAP_JOINTS {
            return Err(FormatError::new(
                file,
                "joints",
                format!("{} joints, more than the {MAX_MAP_JOINTS} a map may name", m.joints.len()),
            ));
        }
        let mut seen: HashMap<String, &str> = HashMap::new();
        for (bvh, smpl) in &m.joints {
            // Names are matched case aside: two that differ only in case would be one.
            if let Some(other) = seen.insert(bvh.to_ascii_lowercase(), bvh)
                && m.joints[other] != *smpl
            {
                return Err(FormatError::new(
                    file,
                    format!("joint '{bvh}'"),
                    format!(
                        "maps to '{smpl}' but '{other}', the same name but for case, to '{}'",
                        m.joints[other]
                    ),
                ));
            }
            if joint_index(smpl).is_none() {
                return Err(FormatError::new(
                    file,
                    format!("joint '{bvh}'"),
                    format!("maps to '{smpl}', which is not an SMPL joint name ({})", JOINT_NAMES.join(", ")),
                ));
            }
        }
        if let Some(s) = m.scale.filter(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(FormatError::new(
                file,
                "scale",
                format!("{s} metres a unit: expected a positive number"),
            ));
        }
        if let Some(u) = &m.up
            && super::retarget::Up::parse(u).is_none()
        {
            return Err(FormatError::new(file, "up", format!("'{u}': expected x, y, z, -x, -y or -z")));
        }
        Ok(m)
    }
}

/// The shipped maps, by name, in the order a tie between them is settled.
const SHIPPED: [(&str, &str); 6] = [
    ("cmu", include_str!("../../../../data/bvh-maps/cmu.json")),
    ("cmu-3dsmax", include_str!("../../../../data/bvh-maps/cmu-3dsmax.json")),
    ("cmu-daz", include_str!("../../../../data/bvh-maps/cmu-daz.json")),
    ("mixamo", include_str!("../../../../data/bvh-maps/mixamo.json")),
    ("lafan1", include_str!("../../../../data/bvh-maps/lafan1.json")),
    ("humanik", include_str!("../../../../data/bvh-maps/humanik.json")),
];

/// The shipped maps, read once.
pub fn shipped() -> &'static [(&'static str, JointMap)] {
    static MAPS: OnceLock<Vec<(&'static str, JointMap)>> = OnceLock::new();
    MAPS.get_or_init(|| {
        SHIPPED
            .iter()
            .map(|(name, text)| {
                // Checked by the test suite (`shipped_maps_read`): a broken map fails there.
                (*name, JointMap::from_json(name, text).unwrap_or_default())
            })
            .collect()
    })
}

/// A name without its namespace (`mixamorig:Hips`, `Character1|Hips` → `Hips`).
fn bare(name: &str) -> &str {
    name.rsplit([':', '|']).next().unwrap_or(name)
}

/// A name without a character prefix (MotionBuilder's `Character1_Hips` → `Hips`).
fn unprefixed(name: &str) -> Option<&str> {
    bare(name).split_once('_').map(|(_, rest)| rest).filter(|r| !r.is_empty())
}

/// How well a map fits a file's joints: the SMPL joint of each file joint, how many SMPL
/// joints that finds, and how many of its names matched exactly (namespace and all).
#[derive(Clone, Debug)]
pub struct Fit {
    pub smpl_of: Vec<Option<usize>>,
    pub found: usize,
    exact: usize,
}

/// A file joint's SMPL joint under `map` (`None`: SMPL's own names): its name as written,
/// case aside, or else without its namespace, or else without a character prefix.
pub fn fit(map: Option<&JointMap>, names: &[&str]) -> Fit {
    let table: HashMap<String, usize> = match map {
        None => JOINT_NAMES.iter().enumerate().map(|(i, n)| (n.to_string(), i)).collect(),
        Some(m) => {
            m.joints.iter().filter_map(|(k, v)| Some((k.to_ascii_lowercase(), joint_index(v)?))).collect()
        }
    };
    let mut smpl_of = Vec::with_capacity(names.len());
    let mut exact = 0;
    for n in names {
        let hit = match table.get(&n.to_ascii_lowercase()) {
            Some(s) => {
                exact += 1;
                Some(*s)
            }
            None => table
                .get(&bare(n).to_ascii_lowercase())
                .or_else(|| table.get(&unprefixed(n)?.to_ascii_lowercase()))
                .copied(),
        };
        smpl_of.push(hit);
    }
    let mut seen = [false; JOINT_COUNT];
    for s in smpl_of.iter().flatten() {
        seen[*s] = true;
    }
    Fit { found: seen.iter().filter(|s| **s).count(), smpl_of, exact }
}

/// Fewer SMPL joints than this found by a map is no fit: a body cannot be told from it.
pub const MIN_FOUND: usize = 10;

/// The map that fits a file's joint names best: SMPL's own names or a shipped map, by the most
/// SMPL joints found (the pelvis among them), then the most exact names.
pub fn detect(names: &[&str]) -> Option<(&'static str, Option<&'static JointMap>, Fit)> {
    let mut best: Option<(&'static str, Option<&'static JointMap>, Fit)> = None;
    let candidates = std::iter::once(("smpl", None)).chain(shipped().iter().map(|(n, m)| (*n, Some(m))));
    for (name, map) in candidates {
        let f = fit(map, names);
        if f.found < MIN_FOUND || !f.smpl_of.contains(&Some(0)) {
            continue;
        }
        let has =
            |r: &String| names.iter().any(|n| n.eq_ignore_ascii_case(r) || bare(n).eq_ignore_ascii_case(r));
        if map.is_some_and(|m| !m.requires.iter().all(has)) {
            continue;
        }
        let better = match &best {
            None => true,
            Some((_, _, b)) => (f.found, f.exact) > (b.found, b.exact),
        };
        if better {
            best = Some((name, map, f));
        }
    }
    best
}
