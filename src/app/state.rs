//! What the page's API reads, as typed values: `state()` (what the app last drew), `backend()`
//! (where things run), a `generate()` call's answer, and the critic's reading of the fall on
//! screen. Serialised with serde and handed to JavaScript by serde-wasm-bindgen.

use serde::Serialize;

use super::{FallgenApp, generator};
use crate::motion::clip::{ClipSource, PhaseSpan};

/// `fallgen.state()`.
#[derive(Clone, Debug, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct State {
    /// The body on screen has loaded.
    pub ready: bool,
    pub body: &'static str,
    /// Bodies still loading.
    pub loading: Vec<&'static str>,
    pub frame: usize,
    pub frames: usize,
    pub fps: f32,
    pub time: f32,
    pub duration: f32,
    pub playing: bool,
    pub looping: bool,
    pub speed: f32,
    /// The phase the playhead is in.
    pub phase: Option<String>,
    pub clip: ClipState,
    /// Trials in the dataset's manifest (0 until it loads).
    pub trials: usize,
    /// The trial being fetched.
    pub fetching: Option<String>,
    /// The renderer: "WebGPU" or "WebGL2".
    pub backend: String,
    pub camera: CameraState,
    pub frames_drawn: u64,
    pub notices: Vec<String>,
    /// The preset as the link's fragment holds it.
    pub preset: String,
    /// "loading", "ready" or "failed".
    pub model: &'static str,
    pub generating: bool,
    pub last_generation_ms: Option<f64>,
    pub pick: usize,
    pub reading: Vec<Reading>,
    pub first_fall_ms: Option<f64>,
    /// The frame (`framesDrawn`) that first drew a generated fall on its body.
    pub first_fall_frame: Option<u64>,
    /// The first frame that laid out the side panel's words (they wait for the first fall).
    pub words_frame: Option<u64>,
    pub locks: Vec<bool>,
    /// What an export of the clip on screen is called (without extension).
    pub file_name: String,
    pub mirror: bool,
    /// The variations beside the fall, left to right.
    pub variations: Vec<VariationState>,
    pub recording: bool,
    pub export_fps: f32,
    /// The person's own model in use (its name), or null for the shipped one.
    pub own_model: Option<String>,
    /// The score's words, as the model in use has them: per phase, per group, the values.
    pub words: Vec<PhaseWords>,
    /// The labelling of the clip on screen (when it is one to label).
    pub labelling: Option<LabellingState>,
    /// The person's saved falls, oldest first; `myFallsLoaded` once read from this browser.
    pub my_falls: Vec<SavedFallState>,
    pub my_falls_loaded: bool,
    /// Where the timeline's bar is on the page: x, y, width, height in CSS pixels.
    pub timeline_bar: [f32; 4],
}

#[derive(Clone, Debug, Serialize)]
pub struct LabellingState {
    /// Where each phase begins and the last ends, in frames (null: not marked yet).
    pub marks: Vec<Option<usize>>,
    /// The words chosen, as a preset's fragment writes them.
    pub words: String,
    /// What saving still needs, or null when it can save.
    pub missing: Option<String>,
    /// The saved fall the draft was opened from (saving replaces it), or null.
    pub editing: Option<String>,
}

#[derive(Clone, Debug, Serialize)]
pub struct SavedFallState {
    pub id: String,
    pub origin: String,
    pub frames: usize,
    pub words: String,
    pub body: &'static str,
}

#[derive(Clone, Debug, Serialize)]
pub struct PhaseWords {
    pub phase: String,
    pub groups: Vec<GroupWords>,
}

#[derive(Clone, Debug, Serialize)]
pub struct GroupWords {
    pub group: String,
    pub values: Vec<String>,
}

#[derive(Clone, Debug, Serialize)]
pub struct VariationState {
    pub seeds: Vec<u64>,
    pub frames: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct ClipState {
    pub name: String,
    pub source: ClipSource,
    pub phases: Vec<PhaseState>,
    /// False while a generated fall plays as the model made it because the body it is
    /// settled on is still loading (its frames change once it is in).
    pub settled: bool,
    /// What reading it from a file found (a BVH's joint map, units, up axis).
    pub notes: Vec<String>,
}

#[derive(Clone, Debug, Serialize)]
pub struct PhaseState {
    pub phase: String,
    pub start: usize,
    pub end: usize,
    /// "group=value".
    pub labels: Vec<String>,
}

impl From<&PhaseSpan> for PhaseState {
    fn from(p: &PhaseSpan) -> PhaseState {
        PhaseState {
            phase: p.phase.clone(),
            start: p.start,
            end: p.end,
            labels: p.labels.iter().map(|l| format!("{}={}", l.group, l.value)).collect(),
        }
    }
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct CameraState {
    pub yaw: f32,
    pub pitch: f32,
    pub distance: f32,
}

/// The critic's reading of one generated phase: each group's asked and read value by name.
#[derive(Clone, Debug, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Reading {
    pub phase: String,
    pub asked: Vec<Option<String>>,
    pub read: Vec<Option<String>>,
    pub confidence: Vec<f32>,
    pub as_asked: bool,
}

/// `fallgen.backend()`.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Backend {
    /// Where the model runs, for people.
    pub inference: String,
    /// The renderer.
    pub renderer: String,
    /// What the visitor chose: "auto", "cpu" or "webgpu".
    pub choice: &'static str,
    pub webgpu: Option<WebGpuState>,
    /// Whether this build can run the model on WebGPU (built with the `wgpu` feature).
    #[serde(rename = "gpuInference")]
    pub gpu_inference: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct WebGpuState {
    pub adapter: String,
    pub software: bool,
}

/// What a `generate()` call's promise resolves with.
#[derive(Clone, Debug, Serialize)]
#[serde(untagged)]
pub enum Answer {
    Made(Made),
    /// No model to generate with.
    Failed {
        error: String,
        notices: Vec<String>,
    },
    /// A later call replaced this one before its fall was made: the later call's fall is the
    /// one on screen.
    Superseded {
        error: String,
        superseded: bool,
        by: u32,
    },
}

impl Answer {
    pub fn superseded(by: u32) -> Answer {
        Answer::Superseded { error: "a later generate() call replaced this one".into(), superseded: true, by }
    }
}

#[derive(Clone, Debug, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Made {
    /// From the call to the fall on screen.
    pub ms: f64,
    /// Of which generating.
    pub compute_ms: f64,
    /// Settling it on the floor for the body on screen (skinning every frame's vertices).
    pub settle_ms: Option<f64>,
    /// Of `compute_ms`, the critic's reading of the phases made.
    pub read_ms: f64,
    pub phase_ms: Vec<f64>,
    /// The phases made afresh.
    pub phases: Vec<usize>,
    pub frames: usize,
    pub fps: f32,
    pub preset: String,
    pub notices: Vec<String>,
    pub inference: String,
    pub reading: Vec<Reading>,
}

impl FallgenApp {
    /// What `state()` returns after this frame.
    pub(super) fn state(&self) -> State {
        let frame = self.playback.frame(self.clip.fps).min(self.clip.frame_count() - 1);
        State {
            ready: self.bodies.contains_key(&self.body),
            body: self.body.name(),
            loading: self.loading.iter().map(|k| k.name()).collect(),
            frame,
            frames: self.clip.frame_count(),
            fps: self.clip.fps,
            time: self.playback.time,
            duration: self.clip.duration(),
            playing: self.playback.playing,
            looping: self.playback.looping,
            speed: self.playback.speed,
            phase: self.clip.phase_at(frame).map(|p| p.phase.clone()),
            clip: ClipState {
                name: self.clip.name.clone(),
                source: self.clip.source.clone(),
                phases: self.clip.phases.iter().map(PhaseState::from).collect(),
                settled: self.fall_settled(),
                notes: self.clip_notes.clone(),
            },
            trials: self.manifest.as_ref().map_or(0, |m| m.trials.len()),
            fetching: self.fetching.clone(),
            backend: self.backend.clone(),
            camera: CameraState {
                yaw: self.camera.yaw,
                pitch: self.camera.pitch,
                distance: self.camera.distance,
            },
            frames_drawn: self.frames_drawn,
            notices: self.notices.clone(),
            preset: self.preset.fragment(&self.ontology),
            model: match (&self.generator, &self.model_error) {
                (Some(_), _) => "ready",
                (None, Some(_)) => "failed",
                (None, None) => "loading",
            },
            generating: self.generator.as_ref().is_some_and(generator::Generator::busy)
                || self.stale
                || self.run_awaits_critic,
            last_generation_ms: self.last_timing.as_ref().map(|t| t.0),
            pick: self.preset.pick,
            reading: self.readings_shown(),
            first_fall_ms: self.first_fall_ms,
            first_fall_frame: self.first_fall_frame,
            words_frame: self.words_frame,
            locks: self.locks.clone(),
            file_name: self.file_stem(),
            mirror: self.preset.mirror,
            variations: self
                .variations
                .iter()
                .map(|v| VariationState { seeds: v.seeds.clone(), frames: v.clip.frame_count() })
                .collect(),
            recording: self.recording.is_some(),
            export_fps: self.export_fps,
            own_model: self.own_model.clone(),
            labelling: self.labelling_state(),
            my_falls: self
                .labelling
                .falls
                .iter()
                .map(|f| SavedFallState {
                    id: f.id.clone(),
                    origin: f.origin.clone(),
                    frames: f.entry.frames,
                    words: super::labelling::words_of(&self.labelling.ontology, &f.entry),
                    body: f.entry.body.name(),
                })
                .collect(),
            my_falls_loaded: self.labelling.loaded,
            timeline_bar: self.timeline_bar,
            words: self
                .ontology
                .phases
                .iter()
                .map(|p| PhaseWords {
                    phase: p.name.clone(),
                    groups: p
                        .groups
                        .iter()
                        .map(|g| GroupWords {
                            group: g.name.clone(),
                            values: g.values.iter().map(|v| v.name.clone()).collect(),
                        })
                        .collect(),
                })
                .collect(),
        }
    }

    /// The critic's reading of the generated fall on screen, per phase (none when the screen
    /// shows something else).
    pub(super) fn readings_shown(&self) -> Vec<Reading> {
        if self.clip.source != ClipSource::Generated {
            return Vec::new();
        }
        let o = &self.ontology;
        self.readings
            .iter()
            .filter_map(|r| {
                let phase = o.phases.get(r.phase)?;
                let name = |g: usize, v: usize| {
                    phase.groups.get(g).and_then(|gr| gr.values.get(v)).map(|x| x.name.clone())
                };
                Some(Reading {
                    phase: phase.name.clone(),
                    asked: r.asked.iter().enumerate().map(|(g, &v)| name(g, v)).collect(),
                    read: r.read.iter().enumerate().map(|(g, &v)| name(g, v)).collect(),
                    confidence: r.confidence.clone(),
                    as_asked: r.as_asked(),
                })
            })
            .collect()
    }

    /// What `backend()` returns now.
    pub(super) fn backend_state(&self) -> Backend {
        Backend {
            inference: self.inference_name(),
            renderer: self.backend.clone(),
            choice: self.inference.name(),
            webgpu: self
                .webgpu
                .as_ref()
                .map(|w| WebGpuState { adapter: w.adapter.clone(), software: w.software }),
            gpu_inference: super::GPU_INFERENCE,
        }
    }
}
