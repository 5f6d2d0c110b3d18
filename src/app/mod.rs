//! The browser app: state (clip, playhead, camera, bodies), the immediate-mode UI around the
//! viewport, and its start-up on the page.

mod js_api;
mod loader;
mod timeline;
mod viewport;

use std::collections::HashMap;

use eframe::egui_wgpu;
use egui::{Color32, RichText};
use wasm_bindgen::JsCast;

use crate::body::{Body, BodyKind};
use crate::camera::OrbitCamera;
use crate::clip::Clip;
use crate::kinematics::forward;
use crate::playback::Playback;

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
}

impl FallgenApp {
    pub fn new(cc: &eframe::CreationContext<'_>) -> Result<Self, String> {
        let render_state = cc
            .wgpu_render_state
            .clone()
            .ok_or("this browser offers neither WebGPU nor WebGL2, so the 3D view cannot start")?;
        viewport::install(&render_state);
        let info = render_state.adapter.get_info();
        let backend = match info.backend {
            wgpu::Backend::BrowserWebGpu => "WebGPU".to_string(),
            wgpu::Backend::Gl => "WebGL2".to_string(),
            other => format!("{other:?}"),
        };
        js_api::install(&cc.egui_ctx);
        // A dark stage: the body reads best against it, whatever the system theme.
        cc.egui_ctx.set_theme(egui::Theme::Dark);
        let mut app = FallgenApp {
            clip: crate::demo::demo_clip(),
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
        };
        app.request_body(BodyKind::Male, &cc.egui_ctx);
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
                loader::Arrival::Body(kind, result) => self.receive_body(kind, result),
                loader::Arrival::Manifest(Ok(m)) => self.manifest = Some(m),
                loader::Arrival::Manifest(Err(e)) => {
                    self.notices.push(format!("The dataset could not be loaded: {e}."))
                }
                loader::Arrival::Clip(result) => {
                    self.fetching = None;
                    self.show_clip(result);
                }
            }
        }
    }

    /// Plays a new clip from its start, or says why it cannot and keeps the current one.
    fn show_clip(&mut self, result: Result<Clip, String>) {
        match result {
            Ok(clip) => {
                self.clip = clip;
                self.playback.time = 0.0;
                self.playback.playing = true;
            }
            Err(e) => self.notices.push(format!("Could not open it: {e}. The clip on screen stays.")),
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

    fn receive_body(&mut self, kind: BodyKind, result: Result<Body, String>) {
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
            ShowDemo => self.show_clip(Ok(crate::demo::demo_clip())),
            OpenBytes(name, bytes) => self.show_clip(loader::open_bytes(&name, &bytes)),
            Redraw => {}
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
        })
        .to_string()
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
        self.motion_section(ui);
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
                            t.labels.values().flat_map(|g| g.values().map(|v| v.as_str())).collect();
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
                self.show_clip(Ok(crate::demo::demo_clip()));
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
        let rest = shown.map_or_else(crate::kinematics::RestSkeleton::reference, |b| b.rest.clone());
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
                        self.playback.playing = false
                    } else {
                        self.playback.play(duration)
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

        egui::Panel::left("side").resizable(false).exact_size(250.0).show(ui, |ui| self.side_panel(ui));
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

        self.frames_drawn += 1;
        js_api::publish_state(self.state_json());
        if self.playback.playing || !self.loading.is_empty() || self.fetching.is_some() {
            ctx.request_repaint();
        }
    }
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
