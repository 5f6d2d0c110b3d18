//! The browser app: state (clip, playhead, camera, bodies), the immediate-mode UI around the
//! viewport, and its start-up on the page.

mod generator;
mod js_api;
mod loader;
mod score;
mod timeline;
mod viewport;

use std::collections::HashMap;

use eframe::egui_wgpu;
use egui::{Color32, RichText};
use wasm_bindgen::JsCast;
use wasm_bindgen::JsValue;

use crate::error::report;
use crate::figures::camera::OrbitCamera;
use crate::motion::body::{Body, BodyKind};
use crate::motion::clip::Clip;
use crate::motion::kinematics::forward;
use crate::motion::playback::Playback;
use crate::score::ontology::Ontology;
use crate::score::preset::{CameraPreset, Limits, Preset};

/// Behind the floor's horizon, sRGB.
const BACKGROUND: [f32; 3] = [0.16, 0.17, 0.19];

pub struct FallgenApp {
    clip: Clip,
    playback: Playback,
    camera: OrbitCamera,
    /// The body on screen (once loaded).
    body: BodyKind,
    /// The body the user asked for, while it loads.
    wanted: Option<BodyKind>,
    bodies: HashMap<BodyKind, Body>,
    loading: Vec<BodyKind>,
    inbox: loader::Inbox,
    /// The dataset's manifest, once fetched.
    manifest: Option<crate::dataset::Manifest>,
    /// The trial being fetched, if any.
    fetching: Option<String>,
    /// Problems to tell the user about; the app keeps running.
    notices: Vec<String>,
    backend: String,
    render_state: egui_wgpu::RenderState,
    /// Colour encoding of the surface, fixed at start.
    output_exponent: f32,
    frames_drawn: u64,
    ontology: Ontology,
    /// The fall asked for: what the URL holds and the menus show.
    preset: Preset,
    limits: Limits,
    /// Per phase: keep it when re-rolling or surprising.
    locks: Vec<bool>,
    seed_counter: u64,
    /// The model, once its weights are loaded.
    generator: Option<generator::Generator>,
    /// Why there is no model, if it failed to load.
    model_error: Option<String>,
    /// Milliseconds of the last generation (total, per generated phase).
    last_timing: Option<(f64, Vec<f64>)>,
    /// What the critic read in each phase of the generated fall on screen.
    readings: Vec<crate::vae::inference::PhaseReading>,
    /// The fragment last written to the address bar.
    written_fragment: String,
    /// The preset's motion changed while a run was under way: run again when it ends.
    stale: bool,
    /// Notices from a `generate()` call, for its answer.
    ticket_notices: Vec<(u32, Vec<String>)>,
    /// Time from navigation to the first generated fall on screen, ms.
    first_fall_ms: Option<f64>,
    /// The run under way is the one made at start, not one the user asked for.
    auto_run: bool,
    /// The user opened something (a trial, a file, the demo) since the page opened.
    chosen_clip: bool,
    /// The generated fall as the model made it, before settling on the floor, and the body
    /// the clip on screen is settled for.
    raw_fall: Option<Clip>,
    settled_for: Option<BodyKind>,
    /// Where the user wants the model to run.
    inference: Inference,
    /// The page's WebGPU device (eframe's), when the view runs on WebGPU.
    webgpu: Option<WebGpu>,
}

/// Where the model runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Inference {
    /// WebGPU on a hardware adapter, the CPU otherwise (a software adapter is slower than
    /// the CPU backend for a decoder this small).
    Auto,
    Cpu,
    WebGpu,
}

impl Inference {
    fn parse(s: &str) -> Option<Inference> {
        match s {
            "auto" => Some(Inference::Auto),
            "cpu" => Some(Inference::Cpu),
            "webgpu" => Some(Inference::WebGpu),
            _ => None,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Inference::Auto => "auto",
            Inference::Cpu => "cpu",
            Inference::WebGpu => "webgpu",
        }
    }
}

/// The view's WebGPU adapter, whose device Burn shares (one device for drawing and
/// inference), and Burn's device on it once registered.
struct WebGpu {
    adapter: String,
    software: bool,
    burn: Option<burn::prelude::Device>,
}

impl WebGpu {
    /// Burn's device on the view's handles `r` (registered on first use).
    fn device(&mut self, r: &egui_wgpu::RenderState) -> Result<burn::prelude::Device, AppError> {
        if let Some(d) = &self.burn {
            return Ok(d.clone());
        }
        let setup = burn::tensor::wgpu::WgpuSetup {
            instance: r.instance.clone(),
            adapter: r.adapter.clone(),
            device: r.device.clone(),
            queue: r.queue.clone(),
            backend: wgpu::Backend::BrowserWebGpu,
        };
        let d = burn::prelude::Device::wgpu_options()
            .setup(setup)
            .init()
            .map_err(|e| AppError::Compute { what: e.to_string() })?;
        self.burn = Some(d.clone());
        Ok(d)
    }
}

/// Why the app cannot start, or cannot use a device.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    #[error("this browser offers neither WebGPU nor WebGL2, so the 3D view cannot start")]
    NoGraphics,
    #[error("{what}")]
    Compute { what: String },
}

impl FallgenApp {
    pub fn new(cc: &eframe::CreationContext<'_>) -> Result<Self, AppError> {
        let render_state = cc.wgpu_render_state.clone().ok_or(AppError::NoGraphics)?;
        viewport::install(&render_state);
        let info = render_state.adapter.get_info();
        let backend = match info.backend {
            wgpu::Backend::BrowserWebGpu => "WebGPU".to_string(),
            wgpu::Backend::Gl => "WebGL2".to_string(),
            other => format!("{other:?}"),
        };
        let webgpu = (info.backend == wgpu::Backend::BrowserWebGpu).then(|| WebGpu {
            // Browsers often keep the adapter's name to themselves.
            adapter: match (info.name.is_empty(), info.device_type == wgpu::DeviceType::Cpu) {
                (false, _) => info.name.clone(),
                (true, true) => "a software WebGPU adapter".to_string(),
                (true, false) => "the browser's WebGPU adapter".to_string(),
            },
            software: info.device_type == wgpu::DeviceType::Cpu,
            burn: None,
        });
        let (inference, inference_notice) = inference_from_query();
        js_api::install(&cc.egui_ctx);
        // A dark stage: the body reads best against it, whatever the system theme.
        cc.egui_ctx.set_theme(egui::Theme::Dark);
        let ontology = Ontology::falls();
        let limits = Limits::default();
        let (preset, link_notices) =
            Preset::parse_over(&Preset::default_for(&ontology), &ontology, &limits, &location_hash());
        let mut app = FallgenApp {
            clip: crate::motion::demo::demo_clip(),
            playback: Playback::default(),
            camera: OrbitCamera::default(),
            body: BodyKind::Male,
            wanted: Some(BodyKind::Male),
            bodies: HashMap::new(),
            loading: Vec::new(),
            inbox: Default::default(),
            manifest: None,
            fetching: None,
            notices: Vec::new(),
            backend,
            output_exponent: viewport::output_exponent(&render_state),
            render_state,
            frames_drawn: 0,
            locks: vec![false; ontology.phases.len()],
            ontology,
            preset: preset.clone(),
            limits,
            seed_counter: 0,
            generator: None,
            model_error: None,
            last_timing: None,
            readings: Vec::new(),
            written_fragment: String::new(),
            stale: false,
            ticket_notices: Vec::new(),
            first_fall_ms: None,
            auto_run: true,
            chosen_clip: false,
            raw_fall: None,
            settled_for: None,
            inference,
            webgpu,
        };
        app.notices.extend(inference_notice);
        if !link_notices.is_empty() {
            app.notices.push(format!("Parts of the link were left out: {}.", link_notices.join("; ")));
        }
        app.apply_view(&preset);
        app.request_body(preset.body, &cc.egui_ctx);
        loader::load_weights(app.inbox.clone(), cc.egui_ctx.clone());
        install_hash_listener();
        app.publish_backend();
        loader::load_manifest(app.inbox.clone(), cc.egui_ctx.clone());
        loader::install_file_input(app.inbox.clone(), cc.egui_ctx.clone());
        Ok(app)
    }

    fn request_body(&mut self, kind: BodyKind, ctx: &egui::Context) {
        if self.bodies.contains_key(&kind) {
            self.body = kind;
            self.wanted = None;
            return;
        }
        self.wanted = Some(kind);
        if !self.loading.contains(&kind) {
            self.loading.push(kind);
            loader::load_body(kind, self.inbox.clone(), ctx.clone());
        }
    }

    fn receive(&mut self) {
        let arrived: Vec<_> = self.inbox.borrow_mut().drain(..).collect();
        for a in arrived {
            match a {
                loader::Arrival::Body(kind, result) => self.receive_body(kind, *result),
                loader::Arrival::Manifest(Ok(m)) => self.manifest = Some(m),
                loader::Arrival::Manifest(Err(e)) => {
                    self.notices.push(format!("The dataset could not be loaded: {}.", report(&e)));
                }
                loader::Arrival::Clip(result) => {
                    self.fetching = None;
                    self.show_clip(result);
                }
                loader::Arrival::Critic(result) => match (*result, self.generator.as_mut()) {
                    (Ok(c), Some(g)) => {
                        let picks = self.preset.pick > 1;
                        g.set_critic(c.model);
                        self.readings = g.readings().to_vec();
                        if picks {
                            self.restart_generation();
                        }
                    }
                    (Ok(_), None) => {}
                    (Err(e), _) => {
                        let e = report(&e);
                        log::warn!("{e}");
                        self.notices.push(format!(
                            "The critic could not be loaded, so the page cannot say how each phase reads: {e}."
                        ));
                    }
                },
                loader::Arrival::Weights(result) => match *result {
                    Ok(w) => {
                        self.generator = Some(generator::Generator::new(w));
                        self.place_model();
                        if let Some(g) = self.generator.as_mut() {
                            g.start(&self.preset, None);
                        }
                        self.publish_backend();
                    }
                    Err(e) => {
                        let e = report(&e);
                        log::warn!("{e}");
                        self.notices.push(format!(
                            "The model could not be loaded, so no fall can be generated: {e}. The viewer, \
                             the dataset and opened files still work."
                        ));
                        self.model_error = Some(e);
                        self.publish_backend();
                    }
                },
            }
        }
    }

    /// Plays a new clip from its start, or says why it cannot and keeps the current one.
    fn show_clip(&mut self, result: Result<Clip, loader::LoadError>) {
        match result {
            Ok(clip) => {
                self.clip = clip;
                self.playback.time = 0.0;
                self.playback.playing = true;
                self.chosen_clip = true;
                self.raw_fall = None;
            }
            Err(e) => {
                self.notices.push(format!("Could not open it: {}. The clip on screen stays.", report(&e)));
            }
        }
    }

    fn request_trial(&mut self, name: &str, ctx: &egui::Context) {
        let entry = self.manifest.as_ref().and_then(|m| m.trials.iter().find(|t| t.trial == name)).cloned();
        match entry {
            Some(t) => {
                self.fetching = Some(t.trial.clone());
                loader::load_trial(t, self.inbox.clone(), ctx.clone());
            }
            None => self.notices.push(format!("No trial named '{name}' in the dataset.")),
        }
    }

    fn receive_body(&mut self, kind: BodyKind, result: Result<Body, loader::LoadError>) {
        self.loading.retain(|k| *k != kind);
        match result {
            Ok(body) => {
                viewport::upload_body(&self.render_state, kind, &body);
                self.bodies.insert(kind, body);
                if self.wanted == Some(kind) {
                    self.body = kind;
                    self.wanted = None;
                }
            }
            Err(e) => {
                let e = report(&e);
                log::warn!("{e}");
                let keep = if self.bodies.contains_key(&self.body) {
                    format!(" The {} body stays on screen.", self.body.name())
                } else {
                    String::new()
                };
                self.notices.push(format!("The {} body could not be loaded: {e}.{keep}", kind.name()));
                if self.wanted == Some(kind) {
                    self.wanted = None;
                }
            }
        }
    }

    fn apply(&mut self, command: js_api::Command, ctx: &egui::Context) {
        use js_api::Command::*;
        let d = self.clip.duration();
        match command {
            Play => self.playback.play(d),
            Pause => self.playback.playing = false,
            Seek(t) => self.playback.seek(t, d),
            SeekFrame(f) => self.playback.seek_frame(f, self.clip.fps, d),
            SetBody(name) => match BodyKind::from_name(&name) {
                Some(k) => self.request_body(k, ctx),
                None => self.notices.push(format!("setBody: no body named '{name}' (male, female)")),
            },
            SetCamera { yaw, pitch, distance } => {
                self.camera.set_angles(yaw.unwrap_or(self.camera.yaw), pitch.unwrap_or(self.camera.pitch));
                if let Some(d) = distance {
                    self.camera.distance = d.clamp(0.8, 25.0);
                }
            }
            SetSpeed(s) => self.playback.speed = s,
            SetLoop(l) => self.playback.looping = l,
            LoadTrial(name) => self.request_trial(&name, ctx),
            ShowDemo => self.show_clip(Ok(crate::motion::demo::demo_clip())),
            OpenBytes(name, bytes) => self.show_clip(loader::open_bytes(&name, &bytes)),
            Redraw => {}
            Reroll | Surprise | SetLock(..) => {
                let old = self.preset.clone();
                match command {
                    Reroll => score::reroll(&mut self.preset, &self.locks, &mut self.seed_counter),
                    Surprise => {
                        score::surprise(
                            &self.ontology,
                            &mut self.preset,
                            &self.locks,
                            &mut self.seed_counter,
                        );
                    }
                    SetLock(p, l) => {
                        if let Some(x) = self.locks.get_mut(p) {
                            *x = l;
                        }
                    }
                    _ => {}
                }
                if old.first_changed_phase(&self.preset).is_some() {
                    self.restart_generation();
                }
            }
            CopyLink => self.copy_link(),
            SetInference(name) => match Inference::parse(&name) {
                Some(c) => self.set_inference(c),
                None => {
                    self.notices.push(format!("setInference: no backend named '{name}' (auto, cpu, webgpu)"));
                }
            },
            SetPreset(text) => {
                let old = self.preset.clone();
                let notices = self.take_preset(&text, ctx);
                if old.first_changed_phase(&self.preset).is_some() {
                    self.restart_generation();
                }
                if !notices.is_empty() {
                    self.notices.push(format!("Parts of the preset were left out: {}.", notices.join("; ")));
                }
            }
            Generate(text, ticket) => {
                let notices = self.take_preset(&text, ctx);
                match self.generator.as_mut() {
                    Some(g) => {
                        self.auto_run = false;
                        g.start(&self.preset, Some(ticket));
                        self.stale = false;
                        self.ticket_notices.push((ticket, notices));
                    }
                    None => {
                        let why =
                            self.model_error.clone().unwrap_or_else(|| "the model is still loading".into());
                        js_api::answer(
                            ticket,
                            &serde_json::json!({ "error": why, "notices": notices }).to_string(),
                        );
                    }
                }
            }
        }
    }

    /// Applies a preset fragment over the current preset; gives the notices for the parts
    /// left out.
    fn take_preset(&mut self, text: &str, ctx: &egui::Context) -> Vec<String> {
        let (p, notices) = Preset::parse_over(&self.preset, &self.ontology, &self.limits, text);
        self.apply_view(&p);
        if p.body != self.wanted.unwrap_or(self.body) {
            self.request_body(p.body, ctx);
        }
        self.preset = p;
        notices
    }

    /// The preset's camera and speed, on screen.
    fn apply_view(&mut self, p: &Preset) {
        if let Some(c) = p.camera {
            self.camera.set_angles(c.yaw.to_radians(), c.pitch.to_radians());
            self.camera.distance = c.distance.clamp(0.8, 25.0);
        }
        self.playback.speed = p.speed;
    }

    /// The view as the preset records it (so a shared link opens from the same angle).
    fn capture_view(&mut self) {
        self.preset.body = self.wanted.unwrap_or(self.body);
        self.preset.speed = self.playback.speed;
        let round = |x: f32| (x * 10.0).round() / 10.0;
        let c = CameraPreset {
            yaw: round(self.camera.yaw.to_degrees()),
            pitch: round(self.camera.pitch.to_degrees()),
            distance: round(self.camera.distance),
        };
        let default = OrbitCamera::default();
        let is_default = (c.yaw - round(default.yaw.to_degrees())).abs() < 0.05
            && (c.pitch - round(default.pitch.to_degrees())).abs() < 0.05
            && (c.distance - round(default.distance)).abs() < 0.05;
        self.preset.camera = if is_default && self.preset.camera.is_none() { None } else { Some(c) };
    }

    /// Where the model runs now, for people.
    fn inference_name(&self) -> String {
        match (&self.generator, &self.model_error) {
            (Some(g), _) => g.inference(),
            (None, Some(_)) => "none (the model did not load)".to_string(),
            (None, None) => "loading".to_string(),
        }
    }

    fn publish_backend(&self) {
        let webgpu =
            self.webgpu.as_ref().map(|w| serde_json::json!({ "adapter": w.adapter, "software": w.software }));
        js_api::publish_backend(
            serde_json::json!({
                "inference": self.inference_name(),
                "renderer": self.backend,
                "choice": self.inference.name(),
                "webgpu": webgpu,
            })
            .to_string(),
        );
    }

    /// Puts the model where the user's choice says (WebGPU only on the page's WebGPU device);
    /// says whether it moved (the generator then makes its next run from the start).
    fn place_model(&mut self) -> bool {
        let Some(g) = self.generator.as_mut() else { return false };
        let want = match (self.inference, &self.webgpu) {
            (Inference::Cpu, _) | (_, None) => false,
            (Inference::WebGpu, Some(_)) => true,
            (Inference::Auto, Some(w)) => !w.software,
        };
        if g.on_gpu() == want {
            return false;
        }
        if !want {
            g.set_gpu(None);
        } else if let Some(w) = self.webgpu.as_mut() {
            match w.device(&self.render_state) {
                Ok(device) => {
                    use burn::module::Module as _;
                    let model = g.weights.model.clone().to_device(&device);
                    g.set_gpu(Some(generator::Gpu { device, model, adapter: w.adapter.clone() }));
                }
                Err(e) => {
                    self.notices.push(format!("WebGPU could not run the model ({e}); it runs on the CPU."));
                    return false;
                }
            }
        }
        true
    }

    fn set_inference(&mut self, choice: Inference) {
        if choice == self.inference {
            return;
        }
        self.inference = choice;
        if choice == Inference::WebGpu && self.webgpu.is_none() {
            self.notices.push(
                "This page has no WebGPU (the view runs on WebGL2), so the model stays on the CPU."
                    .to_string(),
            );
        }
        if self.place_model() {
            self.restart_generation();
        }
        self.publish_backend();
    }

    /// Runs a step of generation; shows the fall when it is done, the playhead kept where it
    /// was in proportion.
    fn generation_step(&mut self) {
        let Some(g) = self.generator.as_mut() else { return };
        if !g.busy() {
            if self.stale {
                self.stale = false;
                g.start(&self.preset, None);
            }
            return;
        }
        // As many phases as fit a few milliseconds: a whole fall usually fits one frame, a
        // long one spreads over several instead of stalling the view.
        let budget_start = generator::now_ms();
        let made = loop {
            if let Some(made) = g.step() {
                break made;
            }
            if !g.failures.is_empty() {
                self.notices.append(&mut g.failures);
                self.publish_backend();
                return;
            }
            if g.waiting() || generator::now_ms() - budget_start > 8.0 {
                return;
            }
        };
        let inference = g.inference();
        let auto = std::mem::replace(&mut self.auto_run, false);
        self.last_timing = Some((made.total_ms, made.phase_ms.clone()));
        if auto && self.chosen_clip {
            // The fall made at start arrived after the user opened something else: keep that.
            return;
        }
        let ratio = if self.clip.duration() > 0.0 { self.playback.time / self.clip.duration() } else { 0.0 };
        let first = self.first_fall_ms.is_none();
        self.settled_for = None;
        self.readings = made.readings;
        self.raw_fall = Some(made.clip);
        self.settle();
        if self.settled_for.is_none() {
            // The body is still loading: the fall plays as the model made it until it is in.
            self.clip = self.raw_fall.clone().expect("just set");
            js_api::publish_frames(self.clip.frames_json().to_string());
        }
        self.playback.time =
            if first { 0.0 } else { (ratio * self.clip.duration()).clamp(0.0, self.clip.duration()) };
        if first {
            self.playback.playing = true;
            self.first_fall_ms = Some(generator::now_ms());
        }
        if let Some(ticket) = made.ticket {
            let notices = self
                .ticket_notices
                .iter()
                .position(|(t, _)| *t == ticket)
                .map(|i| self.ticket_notices.remove(i).1)
                .unwrap_or_default();
            let answer = serde_json::json!({
                "ms": made.total_ms,
                "computeMs": made.phase_ms.iter().sum::<f64>(),
                "phaseMs": made.phase_ms,
                "phases": made.generated,
                "frames": self.clip.frame_count(),
                "fps": self.clip.fps,
                "preset": self.preset.fragment(&self.ontology),
                "notices": notices,
                "inference": inference,
                "reading": self.reading_json(),
            });
            js_api::answer(ticket, &answer.to_string());
        }
    }

    /// Writes the preset into the address bar when it changed (replacing the entry: the back
    /// button leaves the app rather than stepping through every tweak).
    fn write_fragment(&mut self) {
        let f = self.preset.fragment(&self.ontology);
        if f != self.written_fragment {
            if let Some(h) = web_sys::window().and_then(|w| w.history().ok()) {
                let _ = h.replace_state_with_url(&JsValue::NULL, "", Some(&format!("#{f}")));
            }
            self.written_fragment = f;
        }
    }

    fn state_json(&self) -> String {
        let frame = self.playback.frame(self.clip.fps).min(self.clip.frame_count() - 1);
        serde_json::json!({
            "ready": self.bodies.contains_key(&self.body),
            "body": self.body.name(),
            "loading": self.loading.iter().map(|k| k.name()).collect::<Vec<_>>(),
            "frame": frame,
            "frames": self.clip.frame_count(),
            "fps": self.clip.fps,
            "time": self.playback.time,
            "duration": self.clip.duration(),
            "playing": self.playback.playing,
            "looping": self.playback.looping,
            "speed": self.playback.speed,
            "phase": self.clip.phase_at(frame).map(|p| p.phase.clone()),
            "clip": {
                "name": self.clip.name,
                "source": self.clip.source,
                "phases": self.clip.phases.iter().map(|p| serde_json::json!({
                    "phase": p.phase, "start": p.start, "end": p.end,
                    "labels": p.labels.iter().map(|l| format!("{}={}", l.group, l.value)).collect::<Vec<_>>(),
                })).collect::<Vec<_>>(),
            },
            "trials": self.manifest.as_ref().map_or(0, |m| m.trials.len()),
            "fetching": self.fetching,
            "backend": self.backend,
            "camera": { "yaw": self.camera.yaw, "pitch": self.camera.pitch, "distance": self.camera.distance },
            "framesDrawn": self.frames_drawn,
            "notices": self.notices,
            "preset": self.preset.fragment(&self.ontology),
            "model": match (&self.generator, &self.model_error) {
                (Some(_), _) => "ready",
                (None, Some(_)) => "failed",
                (None, None) => "loading",
            },
            "generating": self.generator.as_ref().is_some_and(generator::Generator::busy) || self.stale,
            "lastGenerationMs": self.last_timing.as_ref().map(|t| t.0),
            "pick": self.preset.pick,
            "reading": self.reading_json(),
            "firstFallMs": self.first_fall_ms,
            "locks": self.locks,
        })
        .to_string()
    }

    /// The critic's reading of the generated fall on screen, per phase: each group's asked
    /// and read value by name (none when the screen shows something else).
    fn reading_json(&self) -> serde_json::Value {
        if self.clip.source != crate::motion::clip::ClipSource::Generated {
            return serde_json::Value::Array(Vec::new());
        }
        let o = &self.ontology;
        serde_json::Value::Array(
            self.readings
                .iter()
                .filter_map(|r| {
                    let phase = o.phases.get(r.phase)?;
                    let name = |g: usize, v: usize| {
                        phase.groups.get(g).and_then(|gr| gr.values.get(v)).map(|x| x.name.clone())
                    };
                    Some(serde_json::json!({
                        "phase": phase.name,
                        "asked": r.asked.iter().enumerate().map(|(g, &v)| name(g, v)).collect::<Vec<_>>(),
                        "read": r.read.iter().enumerate().map(|(g, &v)| name(g, v)).collect::<Vec<_>>(),
                        "confidence": r.confidence,
                        "asAsked": r.as_asked(),
                    }))
                })
                .collect(),
        )
    }

    fn side_panel(&mut self, ui: &mut egui::Ui) {
        ui.heading("fallgen");
        ui.label("Design a fall, watch it from every side.");
        ui.separator();
        ui.strong("Body");
        let mut choice = self.wanted.unwrap_or(self.body);
        ui.horizontal(|ui| {
            for k in BodyKind::ALL {
                ui.radio_value(&mut choice, k, k.name());
            }
            if !self.loading.is_empty() {
                ui.spinner();
            }
        });
        if choice != self.wanted.unwrap_or(self.body) {
            self.request_body(choice, ui.ctx());
        }
        ui.separator();
        self.score_section(ui);
        ui.separator();
        egui::CollapsingHeader::new(RichText::new("Motion on screen").strong())
            .default_open(false)
            .show(ui, |ui| self.motion_section(ui));
        ui.separator();
        ui.strong("Camera");
        ui.horizontal(|ui| {
            if ui.button("reset").clicked() {
                self.camera = OrbitCamera::default();
            }
            ui.checkbox(&mut self.camera.follow, "follow the body");
        });
        ui.label(
            RichText::new("drag: orbit · right- or shift-drag: pan · scroll: zoom · double-click: reset")
                .small()
                .weak(),
        );
        ui.separator();
        ui.label(format!("Renderer: {}", self.backend));
        ui.label(format!("Model: {}", self.inference_name()));
        let mut choice = self.inference;
        ui.horizontal(|ui| {
            ui.label("run it on");
            ui.radio_value(&mut choice, Inference::Auto, "auto")
                .on_hover_text("WebGPU on a hardware GPU, the CPU otherwise");
            ui.radio_value(&mut choice, Inference::Cpu, "CPU");
            let why = match &self.webgpu {
                None => "no WebGPU in this browser (the view runs on WebGL2)".to_string(),
                Some(w) if w.software => {
                    format!("{} is a software adapter: slower than the CPU here", w.adapter)
                }
                Some(w) => w.adapter.clone(),
            };
            ui.add_enabled_ui(self.webgpu.is_some(), |ui| {
                ui.radio_value(&mut choice, Inference::WebGpu, "WebGPU")
                    .on_hover_text(&why)
                    .on_disabled_hover_text(&why);
            });
        });
        if choice != self.inference {
            self.set_inference(choice);
        }
        if let Some((_, phases)) = &self.last_timing {
            let ms: f64 = phases.iter().sum();
            ui.label(RichText::new(format!("last fall: {ms:.1} ms of generating")).small().weak());
        }
    }

    fn score_section(&mut self, ui: &mut egui::Ui) {
        let Some(g) = self.generator.as_ref() else {
            ui.strong("Score");
            match &self.model_error {
                Some(e) => {
                    ui.label(RichText::new(format!("No model: {e}")).color(Color32::from_rgb(255, 190, 120)))
                }
                None => {
                    ui.horizontal(|ui| {
                        ui.spinner();
                        ui.label("loading the model…")
                    })
                    .inner
                }
            };
            return;
        };
        let typical = g.default_seconds(&self.preset);
        let busy = g.busy();
        let has_critic = g.has_critic();
        let readings = if self.clip.source == crate::motion::clip::ClipSource::Generated {
            self.readings.as_slice()
        } else {
            &[]
        };
        let asked = score::show(
            ui,
            &self.ontology,
            &mut self.preset,
            &mut self.locks,
            &typical,
            &self.limits,
            busy,
            &mut self.seed_counter,
            readings,
            has_critic,
        );
        if asked.copy_link {
            self.copy_link();
        }
        ui.label(
            RichText::new("generated live in this browser by the model trained on synthetic falls")
                .small()
                .weak(),
        );
    }

    fn copy_link(&mut self) {
        let Some(w) = web_sys::window() else { return };
        let href = w.location().href().unwrap_or_default();
        let base = href.split('#').next().unwrap_or("").to_string();
        let link = format!("{base}#{}", self.preset.fragment(&self.ontology));
        let _ = w.navigator().clipboard().write_text(&link);
        js_api::publish_link(link);
    }

    fn motion_section(&mut self, ui: &mut egui::Ui) {
        ui.strong("Motion");
        ui.label(&self.clip.name);
        ui.label(RichText::new(self.clip.source.describe()).italics());
        ui.label(format!("{} frames at {} fps", self.clip.frame_count(), self.clip.fps));
        for (i, p) in self.clip.phases.iter().enumerate() {
            let labels: Vec<&str> = p.labels.iter().map(|l| l.value.as_str()).collect();
            ui.label(
                RichText::new(format!("■ {}: {}", p.phase, labels.join(", ")))
                    .color(timeline::phase_color(i)),
            );
        }
        ui.add_space(4.0);
        let mut pick: Option<String> = None;
        if let Some(m) = &self.manifest {
            let current = self.fetching.clone().unwrap_or_else(|| self.clip.name.clone());
            egui::ComboBox::from_id_salt("trial")
                .width(220.0)
                .selected_text(if m.trials.iter().any(|t| t.trial == current) {
                    current.clone()
                } else {
                    "dataset trial…".into()
                })
                .show_ui(ui, |ui| {
                    for t in &m.trials {
                        let words: Vec<&str> =
                            t.labels.values().flat_map(|g| g.values().map(String::as_str)).collect();
                        if ui
                            .selectable_label(
                                t.trial == current,
                                format!("{} · {}", t.trial, words.join(" ")),
                            )
                            .clicked()
                        {
                            pick = Some(t.trial.clone());
                        }
                    }
                });
            ui.label(
                RichText::new(format!(
                    "{} synthetic trials (the virtual performer, not capture)",
                    m.trials.len()
                ))
                .small()
                .weak(),
            );
        }
        if let Some(name) = pick {
            self.request_trial(&name, ui.ctx());
        }
        ui.horizontal(|ui| {
            if ui.button("Open BVH / npz…").clicked() {
                loader::pick_file();
            }
            if ui.button("demo").clicked() {
                self.show_clip(Ok(crate::motion::demo::demo_clip()));
            }
            if self.fetching.is_some() {
                ui.spinner();
            }
        });
        ui.label(RichText::new("or drop a .bvh or .npz file on the view").small().weak());
    }

    fn viewport(&mut self, ui: &mut egui::Ui) {
        let rect = ui.available_rect_before_wrap();
        let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
        let size = rect.size().max(egui::vec2(1.0, 1.0));
        if response.dragged() {
            let d = response.drag_delta();
            let pan = ui.input(|i| i.modifiers.shift) || response.dragged_by(egui::PointerButton::Secondary);
            if pan {
                self.camera.pan(d.x / size.x, d.y / size.y);
            } else {
                self.camera.orbit(d.x / size.x, d.y / size.y);
            }
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.camera.zoom(scroll / 50.0);
            }
        }
        if response.double_clicked() {
            self.camera = OrbitCamera::default();
        }

        let shown = self.bodies.get(&self.body);
        let rest = shown.map_or_else(crate::motion::kinematics::RestSkeleton::reference, |b| b.rest.clone());
        let pose = self.clip.sample_for_body(self.playback.time, rest.pelvis_height());
        let fk = forward(&rest, &pose);
        self.camera.track(fk.positions[0]);
        let skin = fk.skinning_matrices(&rest);
        let callback = viewport::SceneCallback::new(
            self.camera.view_proj(size.x / size.y),
            self.camera.eye(),
            &skin,
            &fk.positions,
            self.output_exponent,
            BACKGROUND,
            shown.map(|_| self.body),
        );
        ui.painter().add(egui_wgpu::Callback::new_paint_callback(rect, callback));
        if shown.is_none() && !self.loading.is_empty() {
            ui.put(
                egui::Rect::from_center_size(rect.center(), egui::vec2(160.0, 30.0)),
                egui::Label::new("loading body…"),
            );
        }
    }

    /// The generated fall, settled on the floor for the body on screen (again when the body
    /// changes: the two bodies are shaped differently).
    fn settle(&mut self) {
        let (Some(raw), Some(body)) = (&self.raw_fall, self.bodies.get(&self.body)) else { return };
        if self.settled_for == Some(self.body) {
            return;
        }
        self.clip = crate::vae::inference::settle(raw, body);
        self.settled_for = Some(self.body);
        js_api::publish_frames(self.clip.frames_json().to_string());
    }

    /// The preset's motion changed: make it again (only from the phase that changed).
    fn restart_generation(&mut self) {
        self.auto_run = false;
        if let Some(g) = self.generator.as_mut() {
            if g.busy() {
                // Let the run under way finish its phase; the next frame starts the new one.
                self.stale = true;
            } else {
                g.start(&self.preset, None);
            }
        }
    }

    fn notices(&mut self, ctx: &egui::Context) {
        if self.notices.is_empty() {
            return;
        }
        let mut dismiss = false;
        egui::Window::new("Notice")
            .anchor(egui::Align2::CENTER_TOP, egui::vec2(0.0, 12.0))
            .collapsible(false)
            .resizable(false)
            .show(ctx, |ui| {
                for n in &self.notices {
                    ui.label(RichText::new(n).color(Color32::from_rgb(255, 190, 120)));
                }
                dismiss = ui.button("dismiss").clicked();
            });
        if dismiss {
            self.notices.clear();
        }
    }
}

impl eframe::App for FallgenApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.receive();
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        for f in dropped {
            loader::open_dropped(f, self.inbox.clone(), ctx.clone());
        }
        let commands = js_api::take_commands();
        if !commands.is_empty() {
            // One more frame after the one that shows the change, so that a caller waiting for
            // two frames knows the change is on screen.
            ctx.request_repaint();
        }
        for c in commands {
            self.apply(c, &ctx);
        }
        let dt = ctx.input(|i| i.unstable_dt).min(0.1);
        self.playback.advance(dt, self.clip.duration());
        let duration = self.clip.duration();
        if !ctx.egui_wants_keyboard_input() {
            ctx.input(|i| {
                if i.key_pressed(egui::Key::Space) {
                    if self.playback.playing {
                        self.playback.playing = false;
                    } else {
                        self.playback.play(duration);
                    }
                }
                if i.key_pressed(egui::Key::ArrowLeft) {
                    self.playback.step(-1, self.clip.fps, duration);
                }
                if i.key_pressed(egui::Key::ArrowRight) {
                    self.playback.step(1, self.clip.fps, duration);
                }
            });
        }

        self.generation_step();
        if self.raw_fall.is_some() && self.settled_for != Some(self.body) {
            self.settle();
        }
        let before = self.preset.clone();
        egui::Panel::left("side")
            .resizable(false)
            .exact_size(320.0)
            .show(ui, |ui| egui::ScrollArea::vertical().show(ui, |ui| self.side_panel(ui)));
        egui::Panel::bottom("timeline").resizable(false).show(ui, |ui| {
            ui.add_space(4.0);
            timeline::show(ui, &self.clip, &mut self.playback);
            ui.add_space(4.0);
        });
        let bg = Color32::from_rgb(
            (BACKGROUND[0] * 255.0) as u8,
            (BACKGROUND[1] * 255.0) as u8,
            (BACKGROUND[2] * 255.0) as u8,
        );
        egui::CentralPanel::no_frame().show(ui, |ui| {
            ui.painter().rect_filled(ui.max_rect(), 0.0, bg);
            self.viewport(ui);
        });
        self.notices(&ctx);
        if before.first_changed_phase(&self.preset).is_some() {
            self.restart_generation();
        }
        if !ctx.input(|i| i.pointer.any_down()) {
            self.capture_view();
            self.write_fragment();
        }

        self.frames_drawn += 1;
        js_api::publish_state(self.state_json());
        let generating = self.generator.as_ref().is_some_and(generator::Generator::busy) || self.stale;
        if self.playback.playing || !self.loading.is_empty() || self.fetching.is_some() || generating {
            ctx.request_repaint();
        }
    }
}

/// The page's fragment, without `#`.
/// `?inference=cpu|webgpu|auto` in the page's address: where the model runs (not part of a
/// preset: it says what the visitor's machine should do, not what the fall is).
fn inference_from_query() -> (Inference, Option<String>) {
    let search = web_sys::window().and_then(|w| w.location().search().ok()).unwrap_or_default();
    for part in search.trim_start_matches('?').split('&') {
        if let Some(v) = part.strip_prefix("inference=") {
            return match Inference::parse(v) {
                Some(c) => (c, None),
                None => (
                    Inference::Auto,
                    Some(format!(
                        "The address asks for inference on '{v}', which is none of auto, cpu, webgpu: auto it is."
                    )),
                ),
            };
        }
    }
    (Inference::Auto, None)
}

fn location_hash() -> String {
    web_sys::window().and_then(|w| w.location().hash().ok()).unwrap_or_default()
}

/// A link pasted into the address bar, or a fragment edited by hand, applies at once.
fn install_hash_listener() {
    let Some(w) = web_sys::window() else { return };
    let f = wasm_bindgen::closure::Closure::<dyn Fn()>::new(|| {
        js_api::queue(js_api::Command::SetPreset(location_hash()));
    });
    let _ = w.add_event_listener_with_callback("hashchange", f.as_ref().unchecked_ref());
    f.forget();
}

fn set_status(text: &str) {
    let el = web_sys::window().and_then(|w| w.document()).and_then(|d| d.get_element_by_id("status"));
    if let Some(el) = el {
        el.set_text_content(Some(text));
        let _ = el.set_attribute("class", if text.is_empty() { "hidden" } else { "error" });
    }
}

/// Starts the app on the page's `#fallgen_canvas`.
pub fn start() {
    console_error_panic_hook::set_once();
    let _ = eframe::WebLogger::init(log::LevelFilter::Warn);
    wasm_bindgen_futures::spawn_local(async {
        let canvas = web_sys::window()
            .and_then(|w| w.document())
            .and_then(|d| d.get_element_by_id("fallgen_canvas"))
            .and_then(|e| e.dyn_into::<web_sys::HtmlCanvasElement>().ok());
        let Some(canvas) = canvas else {
            set_status("fallgen: the page has no canvas #fallgen_canvas");
            return;
        };
        let options = eframe::WebOptions { depth_buffer: viewport::DEPTH_BITS, ..Default::default() };
        let started = eframe::WebRunner::new()
            .start(
                canvas,
                options,
                Box::new(|cc| {
                    FallgenApp::new(cc).map(|a| Box::new(a) as Box<dyn eframe::App>).map_err(Into::into)
                }),
            )
            .await;
        match started {
            Ok(()) => set_status(""),
            Err(e) => set_status(&format!(
                "fallgen could not start: {}",
                e.as_string().unwrap_or_else(|| format!("{e:?}"))
            )),
        }
    });
}
