//! The shipped decoders for other frameworks: every tensor by its path in the model and one
//! reference fall (its inputs and each phase's frames) in an `.npz`, so that a port
//! (benches/torch_decoder.py) can load the same numbers and check itself against ours before
//! anyone times it.

use burn::prelude::*;
use burn::store::ModuleSnapshot;

use super::inference::{generate, latent, requests};
use super::model::FEATURES;
use super::weights::Weights;
use crate::motion::formats::npz::{Array, Data};

/// Seeds of the reference fall: the first fall `fallgen bench-generate` times.
pub const REFERENCE_SEEDS: [u64; 3] = [100, 200, 300];

/// What the `.npz` holds, by entry name:
/// - `config`: the decoder's config as JSON (d_model, d_ff, heads, layers, combine, residual,
///   max_frames, memory_tokens, query_condition, full_band, full_band_max, stop_gate,
///   stop_gate_open (what the gate adds before its sigmoid), `onset_by_phase` (whether each
///   phase's decoder holds each body area until its onset), onset_lead, onset_scale,
///   onset_width, `area_of_row` (each row's body area), and
///   `full_band_by_phase`: whether each phase's decoder takes the full-band table),
///   `variant`: "concat", "add" or "baseline";
/// - `param/<path>`: each tensor, Burn's layout (a Linear's weight is [in, out]);
/// - `start`: the pose the fall starts from, [25, 6];
/// - `phase<p>/labels`, `phase<p>/z` (the latent, temperature applied), `phase<p>/frames`
///   (what generation made of them, each phase from the last frame of the one before, [T, 150]).
pub fn decoder_npz(w: &Weights, temperature: f32, device: &Device) -> Result<Vec<u8>, super::VaeError> {
    let mut entries: Vec<(String, Array)> = Vec::new();
    let cfg = w.meta.settings.vae_config(w.meta.groups.clone());
    // The settings as the config file and the weights' metadata hold them, with what the
    // port needs besides.
    let mut config = serde_json::to_value(&cfg.model).expect("settings are plain data");
    config["residual"] = cfg.model.uses_residual().into();
    config["full_band_max"] = super::model::FULL_BAND_MAX.into();
    config["stop_gate"] = cfg.model.stop_gate.into();
    config["stop_gate_open"] = super::model::STOP_GATE_OPEN.into();
    let phases = cfg.groups.len();
    config["full_band_by_phase"] = (0..phases).map(|p| cfg.model.full_band_at(p, phases)).collect::<Vec<_>>().into();
    config["onset_by_phase"] = (0..phases).map(|p| cfg.model.onset_at(p, phases)).collect::<Vec<_>>().into();
    config["onset_lead"] = super::model::ONSET_LEAD.into();
    config["onset_scale"] = super::model::ONSET_SCALE.into();
    config["onset_width"] = super::model::ONSET_WIDTH.into();
    config["area_of_row"] = super::model::area_of_row().to_vec().into();
    config["features"] = FEATURES.into();
    entries.push(("config".into(), Array::string(&config.to_string())));
    entries.push(("variant".into(), Array::string(&w.meta.variant)));
    for t in w.model.collect(None, None, true) {
        let tensor_error = |e: &dyn std::fmt::Debug| super::VaeError::Tensor {
            what: t.name.clone(),
            reason: format!("{e:?}"),
        };
        let data = burn::store::bridge::to_data(&t).map_err(|e| tensor_error(&e))?;
        let shape = data.shape().to_vec();
        let values = data.convert::<f32>().try_into_vec::<f32>().map_err(|e| tensor_error(&e))?;
        entries.push((format!("param/{}", t.name), Array::f32(shape, values)));
    }
    let start = w.meta.start_frame;
    entries
        .push(("start".into(), Array::f32(vec![start.len(), 6], start.iter().flatten().copied().collect())));

    let l = w.meta.ontology.default_labels();
    let (reqs, _) = requests(&w.meta, &l, &REFERENCE_SEEDS, &[]);
    let phases = generate(&w.model, &reqs, start, temperature, !w.meta.baseline, device);
    for (p, (req, frames)) in reqs.iter().zip(&phases).enumerate() {
        let d = w.model.phases[p].d_model();
        let z: Vec<f32> = latent(req.seed, d).into_iter().map(|x| x * temperature).collect();
        entries.push((
            format!("phase{p}/labels"),
            Array {
                shape: vec![req.labels.len()],
                data: Data::I64(req.labels.iter().map(|&v| v as i64).collect()),
            },
        ));
        entries.push((format!("phase{p}/z"), Array::f32(vec![d], z)));
        entries.push((
            format!("phase{p}/frames"),
            Array::f32(vec![frames.len(), FEATURES], frames.iter().flatten().flatten().copied().collect()),
        ));
    }
    Ok(crate::motion::formats::npz::write_npz(&entries))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_is_the_fall_generation_makes_and_every_tensor_is_there() {
        let w = Weights::read(std::path::Path::new("weights/concat"), &Device::flex()).unwrap();
        let bytes = decoder_npz(&w, 1.0, &Device::flex()).unwrap();
        let npz = crate::motion::formats::npz::read_npz("export", &bytes).unwrap();
        let params = npz.keys().filter(|k| k.starts_with("param/")).count();
        assert_eq!(params, w.model.collect(None, None, true).len());
        assert!(
            npz.contains_key("param/phases.0.decoder.layers.0.self_attn.query.weight"),
            "{:?}",
            npz.keys()
        );

        let l = w.meta.ontology.default_labels();
        let (reqs, _) = requests(&w.meta, &l, &REFERENCE_SEEDS, &[]);
        let phases = generate(&w.model, &reqs, w.meta.start_frame, 1.0, true, &Device::flex());
        for (p, frames) in phases.iter().enumerate() {
            let got = npz[&format!("phase{p}/frames")].to_f64().unwrap();
            let want: Vec<f64> = frames.iter().flatten().flatten().map(|&x| x as f64).collect();
            assert_eq!(got, want, "phase {p}");
        }
    }
}
