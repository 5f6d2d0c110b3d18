//! The browser app, split by role as rerun's viewer is: the app's state and its frame (here),
//! what happens on a command or an arrival (`commands`), the panels (`panels`, `score`,
//! `timeline`), the viewport's paint callback (`viewport`), generation (`generator`), loading
//! (`loader`), what the page's API reads (`state`) and the API itself (`js_api`), and the page
//! glue (`page`).

mod commands;
mod generator;
mod js_api;
mod labelling;
mod loader;
mod models;
mod page;
mod panels;
mod score;
mod state;
mod studio;
mod timeline;
mod viewport;

pub use page::start;

use std::collections::HashMap;

use eframe::egui_wgpu;
use egui::Color32;

use crate::figures::camera::OrbitCamera;
use crate::motion::body::{Body, BodyKind};
use crate::motion::clip::Clip;
use crate::motion::playback::Playback;
use crate::score::ontology::Ontology;
use crate::score::preset::{Limits, Preset};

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
    /// How long the last settling on the floor took, ms.
    last_settle_ms: Option<f64>,
    /// What the critic read in each phase of the generated fall on screen.
    readings: Vec<crate::vae::inference::PhaseReading>,
    /// The fragment last written to the address bar.
    written_fragment: String,
    /// The preset's motion changed while a run was under way: run again when it ends.
    stale: bool,
    /// Notices from a `generate()` call, for its answer.
    ticket_notices: Vec<(u32, Vec<String>)>,
    /// `generate()` calls made while the model loads, in order.
    waiting_tickets: Vec<u32>,
    /// When the first generated fall was first on screen on its body (ms since navigation):
    /// the start of the frame after the one that drew it, whose paint is then done.
    first_fall_ms: Option<f64>,
    /// The frame (`frames_drawn`) that first drew a generated fall on its body.
    first_fall_frame: Option<u64>,
    /// The first frame that laid out the side panel's words.
    words_frame: Option<u64>,
    /// Whether a fall has been generated yet (the first one starts playing from its start).
    made_first_fall: bool,
    /// The run under way is the one made at start, not one the user asked for.
    auto_run: bool,
    /// The model is in but the preset asks for the best of several candidates: the link's
    /// fall waits for the critic that picks them, so the fall a link names is the first shown.
    run_awaits_critic: bool,
    /// The user opened something (a trial, a file, the demo) since the page opened.
    chosen_clip: bool,
    /// The generated fall as the model made it, before settling on the floor, and the body
    /// the clip on screen is settled for.
    raw_fall: Option<Clip>,
    settled_for: Option<(BodyKind, bool)>,
    /// What reading the clip on screen from a file found (a BVH's joint map, units, up axis).
    clip_notes: Vec<String>,
    /// The frame rate files are exported at.
    export_fps: f32,
    /// A WebM recording under way.
    recording: Option<studio::Recording>,
    /// How many falls the view shows side by side (1: the fall alone), the variations drawn
    /// beside the fall, and what they were drawn for.
    variation_count: usize,
    variations: Vec<studio::Variation>,
    variations_key: Option<studio::VariationsKey>,
    /// The name of the person's own model, while it is the one in use.
    own_model: Option<String>,
    /// The link's fragment, kept to be read over the ontology of the model that loads (a link
    /// that names a model of its own words).
    pending_fragment: Option<String>,
    /// The shipped critic, asked for with the model and read once the first fall is on screen.
    pending_critic: Option<loader::PendingCritic>,
    egui_ctx: egui::Context,
    /// Where the 3D view is on the page's canvas (x, y, width, height in canvas pixels): what
    /// a still or a recording takes.
    view_px: [f64; 4],
    /// Where the user wants the model to run.
    inference: Inference,
    /// The labelling of the clip on screen, and the person's saved falls.
    labelling: labelling::Labelling,
    /// Where the timeline's bar is on the page (x, y, width, height in CSS pixels).
    timeline_bar: [f32; 4],
    /// The page's WebGPU device (eframe's), when the view runs on WebGPU.
    webgpu: Option<WebGpu>,
}

/// Whether this build can run the model on WebGPU (burn-wgpu): only with the `wgpu` feature.
/// The page as served runs it on the CPU: a whole fall takes a few milliseconds there, while
/// burn-wgpu and CubeCL would double the download (docs/size.md).
pub const GPU_INFERENCE: bool = cfg!(feature = "wgpu");

/// Where the model runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Inference {
    /// WebGPU on a hardware adapter where the build has it, the CPU otherwise (a software
    /// adapter is slower than the CPU backend for a decoder this small).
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
    #[cfg(feature = "wgpu")]
    burn: Option<burn::prelude::Device>,
}

impl WebGpu {
    /// Without burn-wgpu in the build: the reason, for the notice.
    #[cfg(not(feature = "wgpu"))]
    fn device(&mut self, _: &egui_wgpu::RenderState) -> Result<burn::prelude::Device, AppError> {
        Err(AppError::Compute {
            what: "this build has no WebGPU inference (built without the `wgpu` feature)".into(),
        })
    }

    /// Burn's device on the view's handles `r` (registered on first use).
    #[cfg(feature = "wgpu")]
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

impl FallgenApp {
    /// The page has just opened and its first fall is on its way (the model loading, or the
    /// fall being made), with nothing else asked for.
    pub(super) fn first_fall_pending(&self) -> bool {
        !self.made_first_fall
            && !self.chosen_clip
            && self.model_error.is_none()
            && (self.run_awaits_critic || self.generator.as_ref().is_none_or(generator::Generator::busy))
    }

    /// This frame is the first to draw a generated fall on its body.
    fn first_fall_in_this_frame(&self) -> bool {
        self.first_fall_frame.is_none() && self.raw_fall.is_some() && self.bodies.contains_key(&self.body)
    }

    /// The side panel's words still wait: no generated fall has been on screen yet, nothing
    /// else was asked for, and the wait is not over. (Words not yet laid out also skip the frame
    /// that first draws the fall, whenever it comes.)
    fn words_wait(&self) -> bool {
        self.first_fall_frame.is_none()
            && !self.chosen_clip
            && self.model_error.is_none()
            && generator::now_ms() < WORDS_WAIT_MS
    }

    /// No generated fall waits to be settled on the body on screen (with the mirror asked for).
    pub(super) fn fall_settled(&self) -> bool {
        self.raw_fall.is_none() || self.settled_for == Some((self.body, self.preset.mirror))
    }
}

/// How long after navigation (ms) the side panel's words wait for the first fall at most.
const WORDS_WAIT_MS: f64 = 2000.0;

/// One typeface for all text, monospace too (its digits are all one width, which is what the
/// timeline's numbers need), and egui's icons. The typeface is egui's Ubuntu Light cut to the
/// characters the page shows (data/fonts; tests/fonts.rs checks it holds all the app writes).
fn fonts() -> egui::FontDefinitions {
    use egui::{FontData, FontFamily, FontTweak};
    let mut f = egui::FontDefinitions::empty();
    f.font_data.insert(
        "Ubuntu-Light".into(),
        std::sync::Arc::new(FontData::from_static(include_bytes!(
            "../../data/fonts/ubuntu-light-fallgen.ttf"
        ))),
    );
    let icons = FontData::from_static(epaint_default_fonts::EGUI_ICONS)
        .tweak(FontTweak { scale: 0.9, ..Default::default() });
    f.font_data.insert("egui-icons".into(), std::sync::Arc::new(icons));
    for family in [FontFamily::Proportional, FontFamily::Monospace] {
        f.families.insert(family, vec!["Ubuntu-Light".into(), "egui-icons".into()]);
    }
    f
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
        generator::mark("start");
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
            #[cfg(feature = "wgpu")]
            burn: None,
        });
        let (inference, inference_notice) = page::inference_from_query();
        js_api::install(&cc.egui_ctx);
        // A dark stage: the body reads best against it, whatever the system theme.
        cc.egui_ctx.set_theme(egui::Theme::Dark);
        cc.egui_ctx.set_fonts(fonts());
        let ontology = Ontology::falls();
        let limits = Limits::default();
        let hash = page::location_hash();
        let (preset, mut link_notices) =
            Preset::parse_over(&Preset::default_for(&ontology), &ontology, &limits, &hash);
        // A link for a model of the person's own: its words are read once that model is here.
        let pending_fragment = preset.model.is_some().then(|| {
            link_notices.clear();
            hash.clone()
        });
        // What the page began loading before eframe started (`page::start`).
        let mut early = loader::take_early();
        let pending_critic = early.as_mut().and_then(|e| e.critic.take());
        let model_asked = pending_critic.is_some();
        if let Some(e) = &early {
            e.attach(&cc.egui_ctx);
        }
        let mut app = FallgenApp {
            clip: crate::motion::demo::demo_clip(),
            playback: Playback::default(),
            camera: OrbitCamera::default(),
            body: BodyKind::Male,
            wanted: Some(BodyKind::Male),
            bodies: HashMap::new(),
            loading: early.iter().map(|e| e.body).collect(),
            inbox: early.as_ref().map(|e| e.inbox.clone()).unwrap_or_default(),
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
            last_settle_ms: None,
            readings: Vec::new(),
            written_fragment: String::new(),
            stale: false,
            ticket_notices: Vec::new(),
            waiting_tickets: Vec::new(),
            first_fall_ms: None,
            first_fall_frame: None,
            words_frame: None,
            made_first_fall: false,
            auto_run: true,
            run_awaits_critic: false,
            chosen_clip: false,
            raw_fall: None,
            settled_for: None,
            clip_notes: Vec::new(),
            export_fps: studio::DEFAULT_EXPORT_FPS,
            recording: None,
            variation_count: 1,
            variations: Vec::new(),
            variations_key: None,
            own_model: None,
            pending_fragment,
            pending_critic,
            egui_ctx: cc.egui_ctx.clone(),
            view_px: [0.0; 4],
            inference,
            webgpu,
            labelling: Default::default(),
            timeline_bar: [0.0; 4],
        };
        app.notices.extend(inference_notice);
        if app.inference == Inference::WebGpu && !GPU_INFERENCE {
            app.notices.push(
                "The address asks for the model on WebGPU; this build of the page runs it on the CPU \
                 (WebGPU inference is in the build made with `--features wgpu`)."
                    .to_string(),
            );
        }
        if let Some(why) = page::restart_reason() {
            app.notices.push(format!(
                "fallgen stopped on an internal error and started again; the fall and the link are kept. The error: {why}"
            ));
        }
        if !link_notices.is_empty() {
            app.notices.push(format!("From the link: {}.", link_notices.join("; ")));
        }
        app.apply_view(&preset);
        app.request_body(preset.body, &cc.egui_ctx);
        match app.preset.model.clone() {
            Some(id) => models::load_kept(id, app.inbox.clone(), cc.egui_ctx.clone()),
            None if model_asked => {}
            None => {
                app.pending_critic =
                    Some(loader::load_weights(app.inbox.clone(), cc.egui_ctx.clone().into()));
            }
        }
        page::install_hash_listener();
        app.publish_backend();
        loader::load_manifest(app.inbox.clone(), cc.egui_ctx.clone());
        loader::install_file_input(app.inbox.clone(), cc.egui_ctx.clone());
        Ok(app)
    }
}

impl eframe::App for FallgenApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let started = generator::now_ms();
        if self.frames_drawn == 1 {
            // The first frame's paint is over: on software WebGL2 it is most of the start-up.
            generator::mark("first-paint");
        }
        if self.first_fall_ms.is_none() && self.first_fall_frame.is_some_and(|f| f < self.frames_drawn) {
            generator::mark("first-fall");
            self.first_fall_ms = Some(generator::now_ms());
            page::first_fall_shown();
        }
        // The saved falls are read once the first fall is on screen (or the page has moved on
        // without one), so that reading them does not delay it.
        if self.first_fall_ms.is_some() || self.chosen_clip || self.model_error.is_some() {
            self.load_falls_once();
            self.read_critic();
        }
        let ctx = ui.ctx().clone();
        self.receive();
        self.follow_clip();
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        if !dropped.is_empty() {
            loader::open_dropped(dropped, self.inbox.clone(), ctx.clone());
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
        // A recording follows the clock (its video is in real time); otherwise a slow frame
        // does not jump the fall ahead.
        let mut dt = ctx.input(|i| i.unstable_dt).min(if self.recording.is_some() { 1.0 } else { 0.1 });
        if let Some(r) = self.recording.as_mut().filter(|r| !r.running) {
            // The recording's first frame shows the fall's first pose: the time since the frame
            // before (the page may have been idle for seconds) is not part of the fall.
            dt = 0.0;
            r.running = true;
        }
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
        if !self.fall_settled() {
            self.settle();
        }
        self.recording_step();
        self.refresh_variations();
        let before = self.preset.clone();
        // The panel's words wait for the first fall (for a while at most): a visit's first
        // layout of them lays out and rasterises every glyph, about 40% of the first frame on
        // two cores (docs/start-up.md), and the fall is what the visitor came for.
        let on_first_fall = self.words_frame.is_none() && self.first_fall_in_this_frame();
        let words_now = !(self.words_wait() || on_first_fall);
        egui::Panel::left("side").resizable(false).exact_size(320.0).show(ui, |ui| {
            if words_now {
                self.words_frame.get_or_insert(self.frames_drawn);
                egui::ScrollArea::vertical().show(ui, |ui| self.side_panel(ui));
            } else {
                ui.label(egui::RichText::new("making the first fall…").weak());
                // Again when the wait is over, if no file arrives before it.
                ui.ctx().request_repaint_after(std::time::Duration::from_millis(250));
            }
        });
        egui::Panel::bottom("timeline").resizable(false).show(ui, |ui| {
            ui.add_space(4.0);
            // The labelling's marks are on the timeline while its clip is one to label.
            let marks = if labelling::labellable(&self.clip) && self.labelling.is_for(&self.clip) {
                self.labelling.timeline_marks()
            } else {
                Vec::new()
            };
            let marks: Vec<(timeline::Mark, &str)> = marks.iter().map(|(m, n)| (*m, n.as_str())).collect();
            let (bar, moved) = timeline::show(ui, &self.clip, &mut self.playback, &marks);
            self.timeline_bar = [bar.left(), bar.top(), bar.width(), bar.height()];
            if let Some((k, f)) = moved {
                self.set_mark(k, Some(f));
            }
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
        if self.first_fall_in_this_frame() {
            self.first_fall_frame = Some(self.frames_drawn);
            // The next frame says when this one is on screen.
            ctx.request_repaint();
        }
        self.notices(&ctx);
        if before.first_changed_phase(&self.preset).is_some() {
            self.restart_generation();
        }
        if !ctx.input(|i| i.pointer.any_down()) {
            self.capture_view();
            self.write_fragment();
        }

        self.frames_drawn += 1;
        js_api::publish_state(self.state());
        // eframe's number is the frame before this one (it is measured after painting).
        let whole = frame.info().cpu_usage.map(|s| s * 1000.0);
        js_api::record_frame_cost((generator::now_ms() - started) as f32, whole);
        let generating = self.generator.as_ref().is_some_and(generator::Generator::busy) || self.stale;
        // Waiting for files draws nothing new: each arrival asks for its own frame (loader
        // `deliver`), so the page does not redraw while it waits (frames cost the fetches' and
        // the model's parsing their time on a slow renderer, and a laptop its battery).
        if self.playback.playing || generating || self.recording.is_some() {
            ctx.request_repaint();
        }
    }
}
