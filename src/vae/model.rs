//! The cyclic attribute-conditioned VAE: one transformer encoder/decoder pair per phase of the
//! score, attribute tokens, sinusoidal positions, and the previous phase's last frame as the
//! decoder's initial pose, joined by addition or concatenation. The ACTOR baseline is the same
//! pair over the whole fall, conditioned on every label, with no initial pose.

use burn::module::Module;
use burn::nn::transformer::{
    TransformerDecoder, TransformerDecoderConfig, TransformerDecoderInput, TransformerEncoder,
    TransformerEncoderConfig, TransformerEncoderInput,
};
use burn::nn::{
    Embedding, EmbeddingConfig, Linear, LinearConfig, PositionalEncoding, PositionalEncodingConfig,
};
use burn::prelude::*;
use burn::tensor::Distribution;
use serde::{Deserialize, Serialize};

use super::config::ModelSettings;
use super::data::ROWS;
use crate::score::ontology::Ontology;

/// Numbers a frame: 25 rows of six.
pub const FEATURES: usize = ROWS * 6;

/// How the decoder takes the initial pose.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Combine {
    /// Embedded initial pose added to the latent.
    Add,
    /// Embedded initial pose concatenated with the latent, then projected.
    Concat,
    /// No initial pose: the ACTOR baseline.
    None,
}

/// The model's config as Burn builds it: the attribute groups (from the ontology) and the
/// settings, which are defined once in `ModelSettings` (the `[model]` table of a config file,
/// saved in the weights' metadata and in the PyTorch export).
#[derive(Config, Debug)]
pub struct VaeConfig {
    /// Value counts of each attribute group, per phase (from the ontology). The baseline has
    /// one "phase" holding every group.
    pub groups: Vec<Vec<usize>>,
    pub model: ModelSettings,
}

/// What a stop gate adds to its pre-activation, so that a new decoder starts as the ungated
/// one nearly does (sigmoid(2) = 0.88 of each change passes) and learns where to close.
pub const STOP_GATE_OPEN: f32 = 2.0;

/// An onset gate (`onset_phases`) holds an area at the initial pose until its onset, a frame of
/// the phase read off the decoder's condition as `ONSET_SCALE * head - ONSET_LEAD`: the head
/// starts at zero, so a new decoder's areas all start `ONSET_LEAD` frames before the phase
/// (sigmoid(3) = 0.95 of each change passes at its first frame) and each learns its own.
pub const ONSET_LEAD: f32 = 3.0;
/// Frames an onset moves for a unit of its head: the data's areas begin 5 to 25 frames into
/// an impact at 15 fps.
pub const ONSET_SCALE: f32 = 10.0;
/// Frames over which an onset gate opens (its sigmoid's scale): one frame, as sharp as the
/// data's starts.
pub const ONSET_WIDTH: f32 = 1.0;

/// Each row's body area (an index into `skeleton::AREAS`): the translation row goes with the
/// torso, which carries it.
pub fn area_of_row() -> [usize; ROWS] {
    use crate::motion::skeleton::{AREA_OF_JOINT, AREAS, JOINT_COUNT};
    let torso = AREAS.iter().position(|a| *a == "torso").expect("the torso is an area");
    std::array::from_fn(|r| if r < JOINT_COUNT { AREA_OF_JOINT[r] } else { torso })
}

/// [AREAS, ROWS]: 1 where a row belongs to an area.
fn area_rows(device: &Device) -> Tensor<2> {
    let areas = crate::motion::skeleton::AREAS.len();
    let mut v = vec![0.0f32; areas * ROWS];
    for (r, a) in area_of_row().into_iter().enumerate() {
        v[a * ROWS + r] = 1.0;
    }
    Tensor::from_data(TensorData::new(v, [areas, ROWS]), device)
}

/// The fastest sinusoid of the full-band time table, rad a frame: a 7 Hz shake at 15 fps is
/// 2.9 rad a frame, just under Nyquist's pi.
pub const FULL_BAND_MAX: f32 = 3.0;

/// Sinusoids [1, t, d] whose frequencies fall geometrically from `FULL_BAND_MAX` rad a frame to
/// one cycle over 200 frames (the longest phase's scale): unlike Burn's table they reach the
/// data's shakes and stings.
pub fn full_band_table(t: usize, d: usize, device: &Device) -> Tensor<3> {
    let pairs = (d / 2).max(1);
    let low = std::f32::consts::TAU / 200.0;
    let mut v = Vec::with_capacity(t * d);
    for i in 0..t {
        for k in 0..d {
            let pair = k / 2;
            let w = FULL_BAND_MAX
                * (low / FULL_BAND_MAX).powf(pair as f32 / (pairs.saturating_sub(1)).max(1) as f32);
            let a = w * i as f32;
            v.push(if k % 2 == 0 { a.sin() } else { a.cos() });
        }
    }
    Tensor::from_data(TensorData::new(v, [1, t, d]), device)
}

impl VaeConfig {
    /// Value counts of the attribute groups each encoder/decoder pair sees: per phase for the
    /// cyclic model, all groups in one for the baseline.
    pub fn groups_for(o: &Ontology, baseline: bool) -> Vec<Vec<usize>> {
        if baseline {
            vec![o.groups().map(|(_, _, g)| g.values.len()).collect()]
        } else {
            o.phases.iter().map(|p| p.groups.iter().map(|g| g.values.len()).collect()).collect()
        }
    }

    /// The cyclic model for an ontology: one pair per phase.
    pub fn cyclic(o: &Ontology, combine: Combine) -> VaeConfig {
        VaeConfig::new(VaeConfig::groups_for(o, false), ModelSettings { combine, ..ModelSettings::default() })
    }

    /// The ACTOR baseline: one pair over the whole fall, conditioned on all labels.
    pub fn baseline(o: &Ontology) -> VaeConfig {
        VaeConfig::new(
            VaeConfig::groups_for(o, true),
            ModelSettings { combine: Combine::None, ..ModelSettings::default() },
        )
    }

    pub fn init(&self, device: &Device) -> FallVae {
        FallVae {
            phases: self.groups.iter().enumerate().map(|(p, g)| self.init_phase(p, g, device)).collect(),
        }
    }

    /// The decoders alone (what generation needs and the weights files hold).
    pub fn init_decoders(&self, device: &Device) -> FallDecoder {
        FallDecoder {
            phases: self.groups.iter().enumerate().map(|(p, g)| self.init_decoder(p, g, device)).collect(),
        }
    }

    fn embeddings(&self, groups: &[usize], device: &Device) -> Vec<Embedding> {
        groups.iter().map(|&n| EmbeddingConfig::new(n, self.model.d_model).init(device)).collect()
    }

    fn positions(&self, device: &Device) -> PositionalEncoding {
        PositionalEncodingConfig::new(self.model.d_model)
            .with_max_sequence_size(self.model.max_frames + 2)
            .init(device)
    }

    fn init_phase(&self, p: usize, groups: &[usize], device: &Device) -> PhaseVae {
        let d = self.model.d_model;
        // Burn makes a parameter's first values lazily, when it is first used, from its one
        // generator: training makes them inside its first step's seeded turns (training::train).
        let encoder = PhaseEncoder {
            skel_embedding: LinearConfig::new(FEATURES, d).init(device),
            mu_tokens: self.embeddings(groups, device),
            sigma_tokens: self.embeddings(groups, device),
            positions: self.positions(device),
            encoder: TransformerEncoderConfig::new(d, self.model.d_ff, self.model.heads, self.model.layers)
                .with_dropout(self.model.dropout)
                .init(device),
        };
        PhaseVae { encoder, decoder: self.init_decoder(p, groups, device) }
    }

    fn init_decoder(&self, p: usize, groups: &[usize], device: &Device) -> PhaseDecoder {
        let d = self.model.d_model;
        PhaseDecoder {
            bias: self.embeddings(groups, device),
            initial: (self.model.combine != Combine::None)
                .then(|| LinearConfig::new(FEATURES, d).init(device)),
            join: (self.model.combine == Combine::Concat).then(|| LinearConfig::new(2 * d, d).init(device)),
            positions: self.positions(device),
            decoder: TransformerDecoderConfig::new(d, self.model.d_ff, self.model.heads, self.model.layers)
                .with_dropout(self.model.dropout)
                .init(device),
            out: LinearConfig::new(d, FEATURES).init(device),
            gate: (self.model.stop_gate && self.model.uses_residual())
                .then(|| LinearConfig::new(d, ROWS).init(device)),
            onset: self.model.onset_at(p, self.groups.len()).then(|| {
                LinearConfig::new(d, crate::motion::skeleton::AREAS.len())
                    .with_initializer(nn::Initializer::Zeros)
                    .init(device)
            }),
            d_model: d,
            residual: self.model.uses_residual(),
            memory_tokens: self.model.memory_tokens,
            query_condition: self.model.query_condition,
            full_band: self.model.full_band_at(p, self.groups.len()),
        }
    }
}

/// The encoder of one phase: frames and labels to a latent distribution.
#[derive(Module, Debug)]
pub struct PhaseEncoder {
    skel_embedding: Linear,
    /// Attribute-dependent tokens, one embedding per group: a label set's token is the sum
    /// over its groups (as ACTOR's per-action tokens, summed as the paper's code does).
    mu_tokens: Vec<Embedding>,
    sigma_tokens: Vec<Embedding>,
    positions: PositionalEncoding,
    encoder: TransformerEncoder,
}

/// The decoder of one phase: a latent, labels and the initial pose to frames.
#[derive(Module, Debug)]
pub struct PhaseDecoder {
    /// Attribute bias added to the latent before decoding.
    bias: Vec<Embedding>,
    initial: Option<Linear>,
    join: Option<Linear>,
    positions: PositionalEncoding,
    decoder: TransformerDecoder,
    out: Linear,
    /// A gate a row (joint) a frame on the change from the initial pose (`stop_gate`).
    gate: Option<Linear>,
    /// Each body area's onset from the joined condition (`onset_phases`).
    onset: Option<Linear>,
    d_model: usize,
    residual: bool,
    memory_tokens: bool,
    query_condition: bool,
    full_band: bool,
}

/// Encoder and decoder of one phase.
#[derive(Module, Debug)]
pub struct PhaseVae {
    pub encoder: PhaseEncoder,
    pub decoder: PhaseDecoder,
}

#[derive(Module, Debug)]
pub struct FallVae {
    pub phases: Vec<PhaseVae>,
}

/// The decoders of every phase: what the weights files ship.
#[derive(Module, Debug)]
pub struct FallDecoder {
    pub phases: Vec<PhaseDecoder>,
}

impl FallVae {
    pub fn decoders(&self) -> FallDecoder {
        FallDecoder { phases: self.phases.iter().map(|p| p.decoder.clone()).collect() }
    }
}

impl FallDecoder {
    /// The same decoders with each cross-attention's output projection folded into its value
    /// projection, where the memory is one token: every step then takes that token's value
    /// (a softmax over one score is 1), so the layer adds `(m Wv + bv) Wo + bo`, which is
    /// `m (Wv Wo) + (bv Wo + bo)` through an identity output. An identity and a zero bias cost
    /// a file almost nothing; the frames move only by the rounding of the product.
    pub fn with_cross_output_folded(&self) -> FallDecoder {
        let mut folded = self.clone();
        for phase in folded.phases.iter_mut().filter(|p| !p.memory_tokens) {
            for layer in &mut phase.decoder.layers {
                let attn = &mut layer.cross_attn;
                fold_into(&mut attn.value, &mut attn.output);
            }
        }
        folded
    }
}

/// `value` becomes `value` then `output`, and `output` the identity. Both need their biases
/// (Burn's default); without them nothing changes.
fn fold_into(value: &mut Linear, output: &mut Linear) {
    let (Some(bv), Some(bo)) = (value.bias.take(), output.bias.take()) else { return };
    let wo = output.weight.val();
    let [d_in, d_out] = wo.dims();
    if d_in != d_out {
        value.bias = Some(bv);
        output.bias = Some(bo);
        return;
    }
    let device = wo.device();
    let bias = bv.val().unsqueeze_dim::<2>(0).matmul(wo.clone()).squeeze_dim::<1>(0) + bo.val();
    value.weight = value.weight.clone().map(|w| w.matmul(wo));
    value.bias = Some(bv.map(|_| bias));
    output.weight = output.weight.clone().map(|_| Tensor::eye(d_out, &device));
    output.bias = Some(bo.map(|b| b.zeros_like()));
}

/// What the encoder made of a batch: the latent distribution.
pub struct Latent {
    pub mu: Tensor<2>,
    pub logvar: Tensor<2>,
}

/// Sum over groups of each label's embedding: [batch, d].
fn label_sum(tables: &[Embedding], labels: &Tensor<2, Int>) -> Tensor<2> {
    let mut acc: Option<Tensor<2>> = None;
    for (g, table) in tables.iter().enumerate() {
        let ids = labels.clone().slice(s![.., g..g + 1]);
        let e = table.forward(ids).squeeze_dim::<2>(1);
        acc = Some(match acc {
            Some(a) => a + e,
            None => e,
        });
    }
    acc.expect("a phase has at least one attribute group")
}

impl PhaseEncoder {
    /// frames [B, T, F], pad [B, T] (true = padding), labels [B, G].
    pub fn encode(&self, frames: Tensor<3>, pad: Tensor<2, Bool>, labels: &Tensor<2, Int>) -> Latent {
        let [b, _, _] = frames.dims();
        let device = frames.device();
        let h = self.skel_embedding.forward(frames);
        let mu_t = label_sum(&self.mu_tokens, labels).unsqueeze_dim::<3>(1);
        let sigma_t = label_sum(&self.sigma_tokens, labels).unsqueeze_dim::<3>(1);
        let seq = self.positions.forward(Tensor::cat(vec![mu_t, sigma_t, h], 1));
        let tokens = Tensor::<2, Bool>::from_data(TensorData::new(vec![false; b * 2], [b, 2]), &device);
        let mask = Tensor::cat(vec![tokens, pad], 1);
        let enc = self.encoder.forward(TransformerEncoderInput::new(seq).mask_pad(mask));
        let mu = enc.clone().slice(s![.., 0..1, ..]).squeeze_dim::<2>(1);
        let logvar = enc.slice(s![.., 1..2, ..]).squeeze_dim::<2>(1);
        Latent { mu, logvar }
    }
}

impl PhaseDecoder {
    pub fn d_model(&self) -> usize {
        self.d_model
    }

    /// z [B, d], labels [B, G], initial [B, F] (ignored by the baseline), T frames.
    pub fn decode(
        &self,
        z: Tensor<2>,
        labels: &Tensor<2, Int>,
        initial: Option<Tensor<2>>,
        pad: Tensor<2, Bool>,
    ) -> Tensor<3> {
        let [b, t] = pad.dims();
        let device = z.device();
        let mut joined = z.clone() + label_sum(&self.bias, labels);
        let mut base = None;
        let mut pose = None;
        if let (Some(embed), Some(init)) = (&self.initial, initial) {
            if self.residual {
                base = Some(init.clone().unsqueeze_dim::<3>(1));
            }
            let p = embed.forward(init);
            joined = match &self.join {
                Some(join) => join.forward(Tensor::cat(vec![joined, p.clone()], 1)),
                None => joined + p.clone(),
            };
            pose = Some(p);
        }
        // One memory token makes cross-attention add the same vector at every step; several
        // (what was joined, and each part on its own) let each step attend to what it needs.
        let memory = if self.memory_tokens {
            let mut tokens = vec![joined.clone().unsqueeze_dim::<3>(1), z.unsqueeze_dim::<3>(1)];
            for (g, table) in self.bias.iter().enumerate() {
                tokens.push(table.forward(labels.clone().slice(s![.., g..g + 1])));
            }
            if let Some(p) = pose {
                tokens.push(p.unsqueeze_dim::<3>(1));
            }
            Tensor::cat(tokens, 1)
        } else {
            joined.clone().unsqueeze_dim::<3>(1)
        };
        let mut queries = if self.full_band {
            full_band_table(t, self.d_model, &device).repeat_dim(0, b)
        } else {
            self.positions.forward(Tensor::<3>::zeros([b, t, self.d_model], &device))
        };
        if self.query_condition {
            queries = queries + joined.clone().unsqueeze_dim::<3>(1).repeat_dim(1, t);
        }
        let dec =
            self.decoder.forward(TransformerDecoderInput::new(queries, memory).target_mask_pad(pad.clone()));
        let valid = pad.bool_not().float().unsqueeze_dim::<3>(2);
        let stop = self.gate.as_ref().map(|gate| {
            burn::tensor::activation::sigmoid(gate.forward(dec.clone()).add_scalar(STOP_GATE_OPEN))
        });
        let onset = self.onset.as_ref().map(|head| {
            // Each row's onset [B, 1, ROWS] against each frame [1, T, 1].
            let at = head.forward(joined).mul_scalar(ONSET_SCALE).sub_scalar(ONSET_LEAD);
            let rows = at.matmul(area_rows(&device)).unsqueeze_dim::<3>(1);
            let frames = Tensor::<1, Int>::arange(0..t as i64, &device).float().reshape([1, t, 1]);
            burn::tensor::activation::sigmoid((frames - rows).div_scalar(ONSET_WIDTH))
        });
        let open = match (stop, onset) {
            (Some(s), Some(o)) => Some(s * o),
            (s, o) => s.or(o),
        };
        let out = match open {
            Some(open) => {
                // Each row's gate over its six numbers: [B, T, ROWS] to [B, T, ROWS * 6].
                let open = open.unsqueeze_dim::<4>(3).repeat_dim(3, 6).reshape([b, t, FEATURES]);
                self.out.forward(dec) * open
            }
            None => self.out.forward(dec),
        };
        let out = match base {
            Some(b) => out + b,
            None => out,
        };
        out * valid
    }
}

/// Samples z = mu + sigma * eps.
pub fn reparameterise(l: &Latent) -> Tensor<2> {
    let eps = Tensor::<2>::random(l.mu.dims(), Distribution::Normal(0.0, 1.0), &l.mu.device());
    l.mu.clone() + l.logvar.clone().mul_scalar(0.5).exp() * eps
}

/// Samples z = mu + sigma * eps with the noise from fallgen's own generator: phases trained on
/// threads of their own then draw the same numbers whatever the threads' order (the backend's
/// generator is shared by the device).
pub fn reparameterise_with(l: &Latent, rng: &mut crate::rng::Rng) -> Tensor<2> {
    let dims = l.mu.dims();
    let eps: Vec<f32> = (0..dims[0] * dims[1]).map(|_| rng.gauss()).collect();
    let eps = Tensor::<2>::from_data(TensorData::new(eps, dims), &l.mu.device());
    l.mu.clone() + l.logvar.clone().mul_scalar(0.5).exp() * eps
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The full-band table's fastest pair turns at FULL_BAND_MAX rad a frame and its slowest
    /// takes 200 frames a cycle; Burn's tops out at 1.
    #[test]
    fn the_full_band_table_reaches_the_shakes() {
        let device = Device::flex();
        let d = 16;
        let v: Vec<f32> = full_band_table(3, d, &device).into_data().try_to_vec::<f32>().unwrap();
        assert!((v[d] - FULL_BAND_MAX.sin()).abs() < 1e-6);
        assert!((v[d + 1] - FULL_BAND_MAX.cos()).abs() < 1e-6);
        let slow = std::f32::consts::TAU / 200.0;
        assert!((v[d + d - 2] - slow.sin()).abs() < 1e-6);
    }

    /// `full_band_phases` gives the table to the named phases' decoders alone, never to the
    /// baseline's one pair, and a name that is not a phase is refused.
    #[test]
    fn the_full_band_goes_to_the_phases_named() {
        let device = Device::flex();
        let o = Ontology::falls();
        let glitch = o.phases.iter().position(|p| p.name == "glitch").unwrap();
        let mut cfg = VaeConfig::cyclic(&o, Combine::Concat);
        cfg.model.full_band_phases = vec!["glitch".into()];
        assert_eq!(cfg.model.check(), Ok(()));
        let bands: Vec<bool> = cfg.init_decoders(&device).phases.iter().map(|d| d.full_band).collect();
        assert_eq!(bands, (0..o.phases.len()).map(|p| p == glitch).collect::<Vec<_>>());
        let mut base = VaeConfig::baseline(&o);
        base.model.full_band_phases = vec!["glitch".into()];
        assert!(!base.init_decoders(&device).phases[0].full_band);
        cfg.model.full_band_phases = vec!["glitches".into()];
        assert!(cfg.model.check().unwrap_err().contains("glitches"));
    }

    /// A closed gate holds every joint at the initial pose in every frame, which the output
    /// layer alone only nears; the gate as made (open) lets the decoder move; a gate without
    /// a pose to hold is refused.
    #[test]
    fn a_closed_stop_gate_holds_the_initial_pose() {
        let device = Device::flex();
        let o = Ontology::falls();
        let mut cfg = VaeConfig::cyclic(&o, Combine::Concat);
        (cfg.model.residual, cfg.model.stop_gate) = (true, true);
        assert_eq!(cfg.model.check(), Ok(()));
        let mut decoders = cfg.init_decoders(&device);
        let (b, t) = (2, 12);
        let groups = cfg.groups[0].len();
        let labels = Tensor::<2, Int>::zeros([b, groups], &device);
        let z = Tensor::<2>::random([b, cfg.model.d_model], Distribution::Normal(0.0, 1.0), &device);
        let initial = Tensor::<2>::random([b, FEATURES], Distribution::Normal(0.0, 1.0), &device);
        let pad = Tensor::<2, Bool>::from_data(TensorData::new(vec![false; b * t], [b, t]), &device);
        let off = |d: &PhaseDecoder| -> f32 {
            let frames = d.decode(z.clone(), &labels, Some(initial.clone()), pad.clone());
            (frames - initial.clone().unsqueeze_dim::<3>(1)).abs().max().into_scalar()
        };
        assert!(off(&decoders.phases[0]) > 1e-2, "an open gate lets the frames move");
        let gate = decoders.phases[0].gate.as_mut().expect("the config asks for a gate");
        gate.bias = gate.bias.take().map(|p| p.map(|v| v.full_like(-200.0)));
        assert!(off(&decoders.phases[0]) < 1e-6, "a closed gate holds the pose");

        let mut base = VaeConfig::baseline(&o);
        base.model.stop_gate = true;
        assert!(base.model.check().unwrap_err().contains("stop_gate"));
        assert!(base.init_decoders(&device).phases[0].gate.is_none());
    }

    /// An onset gate holds its area at the initial pose until the onset and lets it move after:
    /// with the arms' onset set 6 frames in, the arms' rows are still through frame 3 and move
    /// by frame 9, while the other areas move from the start. Only the phases named get one.
    #[test]
    fn an_onset_gate_holds_an_area_until_its_onset() {
        use crate::motion::skeleton::{AREA_OF_JOINT, AREAS};
        let device = Device::flex();
        let o = Ontology::falls();
        let mut cfg = VaeConfig::cyclic(&o, Combine::Concat);
        cfg.model.residual = true;
        cfg.model.onset_phases = vec!["impact".into()];
        assert_eq!(cfg.model.check(), Ok(()));
        let mut decoders = cfg.init_decoders(&device);
        let impact = o.phases.iter().position(|p| p.name == "impact").unwrap();
        let present: Vec<bool> = decoders.phases.iter().map(|d| d.onset.is_some()).collect();
        assert_eq!(present, (0..o.phases.len()).map(|p| p == impact).collect::<Vec<_>>());
        let arms = AREAS.iter().position(|a| *a == "arms").unwrap();
        let head = decoders.phases[impact].onset.as_mut().unwrap();
        let at = (6.0 + ONSET_LEAD) / ONSET_SCALE;
        head.bias = head.bias.take().map(|p| {
            p.map(|v| {
                let mut b = vec![0.0; AREAS.len()];
                b[arms] = at;
                Tensor::from_data(TensorData::new(b, [AREAS.len()]), &v.device())
            })
        });
        let (b, t) = (2, 12);
        let labels = Tensor::<2, Int>::zeros([b, cfg.groups[impact].len()], &device);
        let z = Tensor::<2>::random([b, cfg.model.d_model], Distribution::Normal(0.0, 1.0), &device);
        let initial = Tensor::<2>::random([b, FEATURES], Distribution::Normal(0.0, 1.0), &device);
        let pad = Tensor::<2, Bool>::from_data(TensorData::new(vec![false; b * t], [b, t]), &device);
        let change = |d: &PhaseDecoder| {
            let frames = d.decode(z.clone(), &labels, Some(initial.clone()), pad.clone());
            (frames - initial.clone().unsqueeze_dim::<3>(1)).abs().reshape([b, t, ROWS, 6])
        };
        let gated = change(&decoders.phases[impact]);
        decoders.phases[impact].onset = None;
        let free = change(&decoders.phases[impact]);
        // What passes of an area's change at frame f: the gate, the same for each of its rows.
        let passed = |area: usize, f: usize| -> f32 {
            let r = (0..AREA_OF_JOINT.len()).find(|&j| AREA_OF_JOINT[j] == area).unwrap();
            let at =
                |c: &Tensor<4>| c.clone().slice(s![.., f..f + 1, r..r + 1, ..]).max().into_scalar::<f32>();
            at(&gated) / at(&free)
        };
        assert!(passed(arms, 3) < 0.06, "the arms wait for their onset: {}", passed(arms, 3));
        assert!(passed(arms, 9) > 0.9, "and move after it: {}", passed(arms, 9));
        let torso = AREAS.iter().position(|a| *a == "torso").unwrap();
        assert!(passed(torso, 0) > 0.9, "an area whose onset is before the phase moves at once");

        let mut base = VaeConfig::baseline(&o);
        base.model.onset_phases = vec!["impact".into()];
        assert!(base.model.check().unwrap_err().contains("onset_phases"));
        cfg.model.onset_phases = vec!["impacts".into()];
        assert!(cfg.model.check().unwrap_err().contains("impacts"));
    }
}
