//! Trained weights as shipped: the decoders' record (Burn's burnpack bytes; the encoders are
//! only for training and evaluation) and the metadata everything else needs to use them (ontology, model config, frame rate, duration statistics,
//! the start pose, a hash of the training data, the losses it reached). Loaded from bytes, so
//! the app reads the same files the CLI writes.

use burn::prelude::*;
use burn::store::ModuleRecord;
use serde::{Deserialize, Serialize};

use super::VaeError;
use super::config::{LogRow, TrainFile};
use super::data::{DurationStats, Frame};
use super::model::{FallDecoder, FallVae};
use crate::error;
use crate::score::ontology::Ontology;

/// The model the page generates with, as a path from the repository's root and from the page's
/// origin alike: the concatenation variant (the paper's better one) trained with three critics'
/// label loss for 600 epochs, with a stop gate, the full-band time table in its glitch decoder
/// and the limit term on its fall phase, trained with exposure to the initial poses its own
/// chaining gives (`exposure_epochs`) and the floor term on its prior draws, read through the
/// skin's heights alone at every second frame (`floor_prior_weight`, `floor_prior_every`), its
/// losses' kinematics by broadcast products (`broadcast_kinematics`), chosen by the README's
/// rule (`generate-check` on both training seeds: signatures, plausibility, three positions
/// readers it never trained against), not by the evaluation table (README, *Choosing the page's
/// model*).
// On one line: scripts/train-weights and tests/browser/lib.mjs read the name from it.
#[rustfmt::skip]
pub const APP_MODEL: &str = "weights/concat-critic-ensemble-longer-gate-band-limit-exposure-floor-sparse-broadcast";

/// The first critic, the one every critic-trained model's label loss reads (`fallgen
/// train-critic`'s default).
pub const CRITIC: &str = "weights/critic";

/// What reads each generated phase in the page and the CLI, and picks the best of several
/// candidates, likewise: a positions reader (the critic's network over world joint
/// positions), a network of another family than the critics no model trained against, so
/// that its reading is not one a model learnt to show (README, *Does it read?*).
pub const READER: &str = "weights/reader-31";

/// The evaluation's recognizer.
pub const RECOGNIZER: &str = "weights/recognizer";

/// Format version of the metadata; a file with another version is refused by name.
pub const FORMAT: u32 = 1;

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct WeightsMeta {
    pub format: u32,
    /// "concat", "add" or "baseline".
    pub variant: String,
    pub ontology: Ontology,
    pub baseline: bool,
    /// Value counts of each attribute group, per encoder/decoder pair.
    pub groups: Vec<Vec<usize>>,
    pub settings: TrainFile,
    /// Frames a second of the generated motion.
    pub fps: f32,
    pub durations: DurationStats,
    pub start_frame: Frame,
    /// FNV-1a of the manifest the model was trained on.
    pub data_hash: String,
    pub final_losses: Option<LogRow>,
    /// Mean joint error reconstructing the held-out trials, mm.
    pub held_out_joint_error_mm: Option<f32>,
    pub training_seconds: f32,
}

/// Loaded weights: what they are and the model.
pub struct Weights {
    pub meta: WeightsMeta,
    pub model: FallDecoder,
}

/// FNV-1a of some bytes, as hex.
pub fn fnv(bytes: &[u8]) -> String {
    format!("{:016x}", crate::rng::fnv1a(bytes))
}

impl Weights {
    /// Reads metadata (`meta_name` names it in errors) and the weights record, and checks that
    /// they fit together and fit this build's ontology.
    pub fn from_bytes(
        meta_name: &str,
        meta_text: &str,
        bin_name: &str,
        bin: Vec<u8>,
        device: &Device,
    ) -> Result<Weights, VaeError> {
        Weights::read_pair(meta_name, meta_text, bin_name, bin, device, Some(&Ontology::falls()))
    }

    /// As `from_bytes`, for a model a person trained on an ontology of their own (the page's
    /// *open model*): the file's ontology is checked for what a score needs, not compared
    /// with this build's.
    pub fn from_bytes_any_ontology(
        meta_name: &str,
        meta_text: &str,
        bin_name: &str,
        bin: Vec<u8>,
        device: &Device,
    ) -> Result<Weights, VaeError> {
        Weights::read_pair(meta_name, meta_text, bin_name, bin, device, None)
    }

    fn read_pair(
        meta_name: &str,
        meta_text: &str,
        bin_name: &str,
        bin: Vec<u8>,
        device: &Device,
        ours: Option<&Ontology>,
    ) -> Result<Weights, VaeError> {
        let meta: WeightsMeta = parse_meta(meta_name, "fallgen weights", meta_text)?;
        if meta.format != FORMAT {
            return Err(VaeError::Version { file: meta_name.into(), found: meta.format, expected: FORMAT });
        }
        match ours {
            Some(o) if meta.ontology != *o => return Err(VaeError::Ontology { file: meta_name.into() }),
            Some(_) => {}
            None => meta.ontology.validate().map_err(|e| VaeError::Settings {
                file: meta_name.into(),
                what: format!("its ontology: {e}"),
            })?,
        }
        let groups = super::model::VaeConfig::groups_for(&meta.ontology, meta.baseline);
        if meta.groups != groups {
            return Err(VaeError::Groups { file: meta_name.into(), found: meta.groups, expected: groups });
        }
        let settings = &meta.settings.model;
        settings.check().map_err(|what| VaeError::Settings { file: meta_name.into(), what })?;
        check_holds(bin_name, settings.decoder_weights_at_least(groups.len()), bin.len())?;
        let cfg = meta.settings.vae_config(meta.groups.clone());
        let model = load_into(cfg.init_decoders(device), bin_name, meta_name, bin)?;
        Ok(Weights { meta, model })
    }

    /// Reads `path.json` and `path.bin`.
    pub fn read(path: &std::path::Path, device: &Device) -> Result<Weights, VaeError> {
        let f = Pair::read(path)?;
        Weights::from_bytes(&f.json_name, &f.json, &f.bin_name, f.bin, device)
    }

    /// Writes `path.json` and `path.bin` (the decoders in f16: what the page downloads; with
    /// a memory of one token, the cross-attention's scores stored as zeros and its output
    /// projection folded into its value: [`FallDecoder::with_cross_output_folded`]).
    pub fn write(meta: &WeightsMeta, model: &FallDecoder, path: &std::path::Path) -> Result<(), VaeError> {
        if meta.settings.model.memory_tokens {
            Pair::write(path, meta, model, Precision::Half)
        } else {
            Pair::write(path, meta, &without_cross_scores(model).with_cross_output_folded(), Precision::Half)
        }
    }
}

/// A training checkpoint: the whole model (encoders too, to go on training) and the metadata
/// as it stood.
pub fn write_checkpoint(meta: &WeightsMeta, model: &FallVae, path: &std::path::Path) -> Result<(), VaeError> {
    Pair::write(path, meta, model, Precision::Full)
}

/// The start of a checkpoint's optimiser file (`OUT.ckpt.adam`), with its format's version.
const ADAM_MAGIC: &[u8; 8] = b"FGADAM01";

/// A checkpoint's optimiser states in one file: [`ADAM_MAGIC`], the epochs done (u64), the
/// FNV-1a hash of the checkpoint's model record (`OUT.ckpt.bin`, u64), the phase count (u32),
/// each phase's burn-pack record (u64 length, the bytes), then an FNV-1a hash of everything
/// before it (u64), all little-endian. The epoch and the model's hash tie it to its checkpoint
/// (the states are keyed by that model's parameter ids); the last hash makes a file cut short
/// by a killed run an error, not a wrong load.
pub fn optimizer_states_bytes(epoch: usize, model_hash: u64, states: &[Vec<u8>]) -> Vec<u8> {
    let mut out = ADAM_MAGIC.to_vec();
    out.extend_from_slice(&(epoch as u64).to_le_bytes());
    out.extend_from_slice(&model_hash.to_le_bytes());
    out.extend_from_slice(&(states.len() as u32).to_le_bytes());
    for s in states {
        out.extend_from_slice(&(s.len() as u64).to_le_bytes());
        out.extend_from_slice(s);
    }
    let hash = crate::rng::fnv1a(&out);
    out.extend_from_slice(&hash.to_le_bytes());
    out
}

/// Reads [`optimizer_states_bytes`]' file (`name` in errors), checking it before trusting any
/// length in it: its hash, that it is of the checkpoint at `epoch` whose model record hashes to
/// `model_hash`, and that it has `phases` states.
pub fn read_optimizer_states(
    name: &str,
    bytes: &[u8],
    epoch: usize,
    model_hash: u64,
    phases: usize,
) -> Result<Vec<Vec<u8>>, VaeError> {
    let bad = |reason: String| VaeError::Record { file: name.into(), reason };
    let head = ADAM_MAGIC.len() + 8 + 8 + 4;
    if bytes.len() < head + 8 || &bytes[..ADAM_MAGIC.len()] != ADAM_MAGIC {
        return Err(bad("not a checkpoint's optimiser states".into()));
    }
    let (body, tail) = bytes.split_at(bytes.len() - 8);
    let u64_at = |b: &[u8], at: usize| u64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"));
    if u64_at(tail, 0) != crate::rng::fnv1a(body) {
        return Err(bad("its hash does not match: cut short or changed since it was written".into()));
    }
    let written = u64_at(body, ADAM_MAGIC.len());
    if written != epoch as u64 {
        return Err(bad(format!("written at epoch {written}, but the checkpoint is of epoch {epoch}")));
    }
    if u64_at(body, ADAM_MAGIC.len() + 8) != model_hash {
        return Err(bad("written beside another model than the checkpoint's".into()));
    }
    let count = u32::from_le_bytes(body[ADAM_MAGIC.len() + 16..head].try_into().expect("4 bytes")) as usize;
    if count != phases {
        return Err(bad(format!("{count} phases' states for a model of {phases} phases")));
    }
    let mut at = head;
    let mut states = Vec::with_capacity(count);
    for p in 0..count {
        let len = (at + 8 <= body.len())
            .then(|| u64_at(body, at))
            .ok_or_else(|| bad(format!("phase {p}'s state is missing")))?;
        at += 8;
        let end = usize::try_from(len).ok().and_then(|l| at.checked_add(l)).filter(|&e| e <= body.len());
        let end =
            end.ok_or_else(|| bad(format!("phase {p}'s state runs past the end of the file ({len} bytes)")))?;
        states.push(body[at..end].to_vec());
        at = end;
    }
    if at != body.len() {
        return Err(bad(format!("{} bytes after the last phase's state", body.len() - at)));
    }
    Ok(states)
}

/// How a record keeps its float weights. Every reader takes either: a record's tensors are
/// cast to the model's f32 as they load.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    /// f32, bit for bit: checkpoints (training goes on from them exactly) and the evaluation's
    /// recognizer.
    Full,
    /// f16: half the bytes for what the page downloads (the decoders, the critic); the
    /// generated frames stay within [`HALF_TOLERANCE_M`] of the f32 weights' (a test checks
    /// each shipped model).
    Half,
}

/// How far (metres, any joint, any frame) a fall generated from f16 weights may be from the
/// same fall from the f32 weights they were rounded from.
pub const HALF_TOLERANCE_M: f32 = 0.005;

/// Reads a checkpoint written by [`write_checkpoint`].
pub fn read_checkpoint(path: &std::path::Path, device: &Device) -> Result<(WeightsMeta, FallVae), VaeError> {
    let f = Pair::read(path)?;
    let meta: WeightsMeta = parse_meta(&f.json_name, "checkpoint", &f.json)?;
    meta.settings.model.check().map_err(|what| VaeError::Settings { file: f.json_name.clone(), what })?;
    let model = meta.settings.vae_config(meta.groups.clone()).init(device);
    let model = load_into(model, &f.bin_name, &f.json_name, f.bin)?;
    Ok((meta, model))
}

/// A weights file's two halves, `path.json` (text) and `path.bin` (bytes), with their names
/// for messages: every model the project ships (decoders, checkpoints, the critic, the
/// recognizer) is read and written as one.
pub struct Pair {
    pub json_name: String,
    pub json: String,
    pub bin_name: String,
    pub bin: Vec<u8>,
}

impl Pair {
    pub fn read(path: &std::path::Path) -> Result<Pair, VaeError> {
        let (json, bin) = (with_ext(path, "json"), with_ext(path, "bin"));
        Ok(Pair {
            json: error::read_to_string(&json)?,
            bin: error::read(&bin)?,
            json_name: json.display().to_string(),
            bin_name: bin.display().to_string(),
        })
    }

    /// Writes `path.bin` (the module's record, its floats at `precision`) and `path.json`
    /// (the metadata), making the folder if needed.
    pub fn write<M: Module>(
        path: &std::path::Path,
        meta: &impl Serialize,
        model: &M,
        precision: Precision,
    ) -> Result<(), VaeError> {
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            error::create_dir_all(parent)?;
        }
        let bytes = match precision {
            Precision::Full => model_bytes(model)?,
            Precision::Half => model_bytes(&model.clone().map(&mut ToHalf))?,
        };
        error::write(&with_ext(path, "bin"), bytes)?;
        let json = serde_json::to_string_pretty(meta).expect("metadata is plain data");
        Ok(error::write(&with_ext(path, "json"), json)?)
    }
}

/// Refuses a record of `len` bytes that cannot hold `weights` numbers of 16 bits, before any
/// model of that size is allocated.
pub fn check_holds(bin_name: &str, weights: u64, len: usize) -> Result<(), VaeError> {
    if weights.saturating_mul(2) > len as u64 {
        return Err(VaeError::Record {
            file: bin_name.into(),
            reason: format!("{len} bytes cannot hold the {weights} or more weights its metadata describes"),
        });
    }
    Ok(())
}

/// Reads metadata of type `T` from `text`; `what` says what `file` was expected to be.
pub fn parse_meta<T: serde::de::DeserializeOwned>(
    file: &str,
    what: &'static str,
    text: &str,
) -> Result<T, VaeError> {
    serde_json::from_str(text).map_err(|source| VaeError::Meta { file: file.into(), what, source })
}

/// Loads burnpack bytes into `model` (built from what `meta_name` describes), or says which
/// file does not fit.
pub fn load_into<M: Module>(
    model: M,
    bin_name: &str,
    meta_name: &str,
    bytes: Vec<u8>,
) -> Result<M, VaeError> {
    // The record arrives in f32 and is loaded as it is: Burn's cast-to-the-module policy would
    // first run every parameter's random initialisation (to read its dtype), then convert
    // element by element, and on the page's first visit both were on the way to the first fall
    // (README, where a first visit's time goes).
    let record = ModuleRecord::from_bytes(widened(bin_name, bytes)?)
        .map_err(|e| VaeError::Record { file: bin_name.into(), reason: format!("{e:?}") })?;
    model.try_load_record(record).map_err(|e| VaeError::Fit {
        bin: bin_name.into(),
        meta: meta_name.into(),
        reason: format!("{e:?}"),
    })
}

/// The burnpack `bytes` again with every tensor in f32: f16 ones ([`Precision::Half`]) widened
/// in one pass over their slice, f32 ones as they were. Any other type is refused by the
/// tensor's name, and so is a tensor whose bytes are not its shape's count of numbers (burnpack's
/// reader checks that too; this does not lean on it before slicing).
fn widened(bin_name: &str, bytes: Vec<u8>) -> Result<burn::tensor::Bytes, VaeError> {
    use burn::tensor::{Bytes, DType, f16};
    let refused = |reason: String| VaeError::Record { file: bin_name.into(), reason };
    let tensors = burn_pack::Reader::from_bytes(Bytes::from_bytes_vec(bytes))
        .and_then(burn_pack::Reader::into_tensors)
        .map_err(|e| refused(e.to_string()))?;
    let mut wide = Vec::with_capacity(tensors.len());
    for t in tensors {
        let (name, dtype, shape, id, data) = t.into_parts().map_err(|e| refused(e.to_string()))?;
        let count = shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d)).unwrap_or(usize::MAX);
        let data = match dtype {
            DType::F32 if Some(data.len()) == count.checked_mul(4) => data,
            DType::F16 if Some(data.len()) == count.checked_mul(2) => Bytes::from_elems(
                data.chunks_exact(2).map(|b| f16::from_le_bytes([b[0], b[1]]).to_f32()).collect::<Vec<f32>>(),
            ),
            DType::F32 | DType::F16 => {
                return Err(refused(format!(
                    "tensor {name}: {} bytes for {count} numbers of {dtype:?}",
                    data.len()
                )));
            }
            other => {
                return Err(refused(format!(
                    "tensor {name} holds {other:?} (fallgen's weights are f16 or f32)"
                )));
            }
        };
        wide.push(burn_pack::Tensor::new(name, DType::F32, shape, id, data));
    }
    burn_pack::Writer::new(wide).into_bytes().map_err(|e| refused(e.to_string()))
}

/// The decoders with the query and key of every cross-attention set to zero. With a memory of
/// one token they do nothing: a softmax over one score is 1 whatever the score, so each step
/// takes that token's value. Zeros cost a file (and its download) almost nothing; the frames
/// are the same bit for bit (a test checks).
pub fn without_cross_scores(model: &FallDecoder) -> FallDecoder {
    model.clone().map(&mut ZeroCrossScores { path: Vec::new() })
}

struct ZeroCrossScores {
    path: Vec<String>,
}

impl burn::module::ModuleMapper for ZeroCrossScores {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }

    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }

    fn map_float<const D: usize>(
        &mut self,
        param: burn::module::Param<Tensor<D>>,
    ) -> burn::module::Param<Tensor<D>> {
        let scores = self.path.iter().any(|p| p == "cross_attn")
            && self.path.iter().any(|p| p == "query" || p == "key");
        if scores { param.map(|t| t.zeros_like()) } else { param }
    }
}

/// Rounds every float parameter to f16 (what [`Precision::Half`] stores).
struct ToHalf;

impl burn::module::ModuleMapper for ToHalf {
    fn map_float<const D: usize>(
        &mut self,
        param: burn::module::Param<Tensor<D>>,
    ) -> burn::module::Param<Tensor<D>> {
        param.map(|t| t.cast(burn::tensor::DType::F16))
    }
}

/// A model's record as bytes.
pub fn model_bytes<M: Module>(model: &M) -> Result<Vec<u8>, VaeError> {
    let bytes = model
        .clone()
        .into_record()
        .into_bytes()
        .map_err(|e| VaeError::Tensor { what: "saving weights".into(), reason: format!("{e:?}") })?;
    Ok(bytes.to_vec())
}

/// `path` with `.ext` appended (weights paths have no extension of their own).
pub fn with_ext(p: &std::path::Path, ext: &str) -> std::path::PathBuf {
    let mut s = p.as_os_str().to_owned();
    s.push(format!(".{ext}"));
    std::path::PathBuf::from(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Bytes, DType};

    fn pack(tensors: Vec<burn_pack::Tensor>) -> Vec<u8> {
        burn_pack::Writer::new(tensors).into_bytes().unwrap().to_vec()
    }

    /// The shipped f16 decoders widened in one pass load into exactly the model Burn's own
    /// cast (element by element, after each parameter's random initialisation) gives.
    #[test]
    fn widened_f16_loads_the_same_model_as_burns_cast() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(APP_MODEL);
        let pair = Pair::read(&path).unwrap();
        let device = Device::flex();
        let meta: WeightsMeta = parse_meta(&pair.json_name, "fallgen weights", &pair.json).unwrap();
        let cfg = meta.settings.vae_config(meta.groups.clone());
        let ours = load_into(cfg.init_decoders(&device), "b", "m", pair.bin.clone()).unwrap();
        let record =
            ModuleRecord::from_bytes(Bytes::from_bytes_vec(pair.bin)).unwrap().cast_to_module_dtype();
        let burns = cfg.init_decoders(&device).try_load_record(record).unwrap();
        assert_eq!(model_bytes(&ours).unwrap(), model_bytes(&burns).unwrap());
    }

    /// A record whose tensors are not f16 or f32 is refused by the tensor's name before
    /// anything is built from it; f32 passes as it was, f16 is widened exactly.
    #[test]
    fn a_record_of_other_types_is_refused_by_name() {
        let refused = |bytes: Vec<u8>| match widened("w.bin", bytes) {
            Err(VaeError::Record { file, reason }) if file == "w.bin" => reason,
            other => panic!("{:?}", other.map(|b| b.len())),
        };
        let ints = pack(vec![burn_pack::Tensor::new(
            "layer.weight".into(),
            DType::I64,
            [2],
            None,
            Bytes::from_elems(vec![1i64, 2]),
        )]);
        assert!(refused(ints).contains("tensor layer.weight holds I64"));
        let wide = pack(vec![burn_pack::Tensor::new(
            "a".into(),
            DType::F32,
            [3],
            None,
            Bytes::from_elems(vec![1.0f32, 2.0, 3.0]),
        )]);
        // f32 as it was, and f16 widened exactly.
        assert_eq!(widened("w.bin", wide.clone()).unwrap().to_vec(), pack_again(&wide));
        let half = pack(vec![burn_pack::Tensor::new(
            "h".into(),
            DType::F16,
            [2],
            None,
            Bytes::from_elems(vec![burn::tensor::f16::from_f32(0.5), burn::tensor::f16::from_f32(-3.0)]),
        )]);
        let read =
            burn_pack::Reader::from_bytes(widened("w.bin", half).unwrap()).unwrap().into_tensors().unwrap();
        let (_, dtype, _, _, data) = read.into_iter().next().unwrap().into_parts().unwrap();
        assert_eq!(dtype, DType::F32);
        assert_eq!(bytemuck::cast_slice::<u8, f32>(&data), &[0.5, -3.0]);
        assert!(!refused(b"not a pack".to_vec()).is_empty());
    }

    fn pack_again(bytes: &[u8]) -> Vec<u8> {
        pack(
            burn_pack::Reader::from_bytes(Bytes::from_bytes_vec(bytes.to_vec()))
                .unwrap()
                .into_tensors()
                .unwrap(),
        )
    }
}
