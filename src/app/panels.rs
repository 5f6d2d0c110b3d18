//! The panels around the viewport: the body, the score, the motion on screen, the camera and
//! where the model runs; the viewport's input and paint callback; the notices.

use eframe::egui_wgpu;
use egui::{Color32, RichText};

use super::{BACKGROUND, FallgenApp, Inference, loader, score, studio, timeline, viewport};
use crate::figures::camera::OrbitCamera;
use crate::motion::body::BodyKind;
use crate::motion::kinematics::forward;

impl FallgenApp {
    pub(super) fn side_panel(&mut self, ui: &mut egui::Ui) {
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
                // Words, not a spinner: a spinner redraws the page every frame while it waits.
                ui.label(RichText::new("loading…").small().weak());
            }
        });
        if choice != self.wanted.unwrap_or(self.body) {
            self.request_body(choice, ui.ctx());
        }
        ui.separator();
        self.score_section(ui);
        ui.separator();
        egui::CollapsingHeader::new(RichText::new("Studio").strong())
            .default_open(true)
            .show(ui, |ui| self.studio_section(ui));
        ui.separator();
        egui::CollapsingHeader::new(RichText::new("Motion on screen").strong())
            .default_open(false)
            .open(self.labelling.reveal.then_some(true))
            .show(ui, |ui| self.motion_section(ui));
        ui.separator();
        let reveal = std::mem::take(&mut self.labelling.reveal);
        let section = egui::CollapsingHeader::new(RichText::new("Label a fall · my falls").strong())
            .default_open(false)
            .open(reveal.then_some(true))
            .show(ui, |ui| self.labelling_section(ui));
        if reveal {
            // A clip to label has just opened: its section comes into view.
            section.header_response.scroll_to_me(Some(egui::Align::TOP));
        }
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
                _ if !super::GPU_INFERENCE => {
                    "this build runs the model on the CPU (WebGPU inference: --features wgpu)".to_string()
                }
                None => "no WebGPU in this browser (the view runs on WebGL2)".to_string(),
                Some(w) if w.software => {
                    format!("{} is a software adapter: slower than the CPU here", w.adapter)
                }
                Some(w) => w.adapter.clone(),
            };
            ui.add_enabled_ui(super::GPU_INFERENCE && self.webgpu.is_some(), |ui| {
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

    pub(super) fn score_section(&mut self, ui: &mut egui::Ui) {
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
        let asked = score::ScorePanel {
            ontology: &self.ontology,
            preset: &mut self.preset,
            locks: &mut self.locks,
            seed_counter: &mut self.seed_counter,
            limits: &self.limits,
            typical_seconds: &typical,
            readings,
            busy,
            has_critic,
        }
        .show(ui);
        if asked.copy_link {
            self.copy_link();
        }
        ui.label(
            RichText::new("generated live in this browser by the model trained on synthetic falls")
                .small()
                .weak(),
        );
    }

    /// Variations, mirror, files and recordings.
    pub(super) fn studio_section(&mut self, ui: &mut egui::Ui) {
        let generated = self.clip.source == crate::motion::clip::ClipSource::Generated;
        ui.horizontal(|ui| {
            ui.label("side by side");
            let mut n = self.variation_count;
            for k in 1..=viewport::MAX_FIGURES {
                ui.radio_value(&mut n, k, k.to_string());
            }
            if n != self.variation_count {
                self.set_variations(n);
            }
        });
        if !self.variations.is_empty() {
            let mut keep = None;
            ui.horizontal(|ui| {
                ui.label("keep");
                for k in 1..=self.variations.len() {
                    if ui.button(format!("{}", k + 1)).on_hover_text("its seeds become the fall's").clicked()
                    {
                        keep = Some(k);
                    }
                }
            });
            if let Some(k) = keep {
                self.keep_variation(k);
            }
            ui.label(RichText::new("or click a figure in the view").small().weak());
        } else if self.variation_count > 1 && !generated {
            ui.label(RichText::new("variations are drawn for a generated fall").small().weak());
        }
        let mut mirror = self.preset.mirror;
        ui.checkbox(&mut mirror, "mirror (left and right swapped)");
        self.preset.mirror = mirror;
        ui.horizontal(|ui| {
            ui.label("files at");
            ui.add(egui::DragValue::new(&mut self.export_fps).range(1.0..=120.0).speed(1.0).suffix(" fps"));
        });
        let fps = self.export_fps;
        ui.horizontal(|ui| {
            for format in ["glb", "bvh", "npz"] {
                if ui.button(format!(".{format}")).clicked() {
                    self.export(format, fps, studio::Delivery::DOWNLOAD);
                }
            }
            if ui.button("PNG").on_hover_text("the view as it is now").clicked() {
                self.still(studio::Delivery::DOWNLOAD);
            }
            let recording = self.recording.is_some();
            ui.add_enabled_ui(!recording, |ui| {
                if ui
                    .button(if recording { "recording…" } else { "WebM" })
                    .on_hover_text("the whole fall, as the view shows it")
                    .clicked()
                {
                    self.record(studio::Delivery::DOWNLOAD);
                }
            });
        });
        ui.label(RichText::new(format!("{}.glb", self.file_stem())).small().weak());
        ui.horizontal(|ui| {
            match &self.own_model {
                Some(name) => {
                    ui.label(format!("model: yours, '{name}'"));
                    if ui.button("shipped model").clicked() {
                        self.use_shipped_model();
                    }
                }
                None => {
                    ui.label("model: shipped");
                }
            }
            if ui
                .button("open model…")
                .on_hover_text("a .json and its .bin from `fallgen train`, chosen together")
                .clicked()
            {
                loader::pick_file();
            }
        });
    }

    pub(super) fn motion_section(&mut self, ui: &mut egui::Ui) {
        ui.strong("Motion");
        ui.label(&self.clip.name);
        ui.label(RichText::new(self.clip.source.describe()).italics());
        ui.label(format!("{} frames at {} fps", self.clip.frame_count(), self.clip.fps));
        // What reading the file found (its joint map, units, up axis), so a wrong guess shows.
        for n in &self.clip_notes {
            ui.label(RichText::new(n).small().weak());
        }
        for (i, p) in self.clip.phases.iter().enumerate() {
            let labels: Vec<&str> = p.labels.iter().map(|l| l.value.as_str()).collect();
            ui.label(
                RichText::new(format!("• {}: {}", p.phase, labels.join(", ")))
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
                self.show_clip(Ok(crate::motion::formats::Opened {
                    clip: crate::motion::demo::demo_clip(),
                    notes: Vec::new(),
                }));
            }
            if self.fetching.is_some() {
                ui.spinner();
            }
        });
        ui.label(RichText::new("or drop a .bvh or .npz file on the view").small().weak());
    }

    pub(super) fn viewport(&mut self, ui: &mut egui::Ui) {
        let rect = ui.available_rect_before_wrap();
        if self.first_fall_pending() {
            // Nothing 3D until the first fall can be drawn: each first use of the view's
            // pipelines costs a long frame on a software renderer, and the files the fall
            // needs are read on the main thread that frame holds.
            ui.put(
                egui::Rect::from_center_size(rect.center(), egui::vec2(200.0, 30.0)),
                egui::Label::new("making the first fall…"),
            );
            return;
        }
        let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
        let size = rect.size().max(egui::vec2(1.0, 1.0));
        let ppp = f64::from(ui.ctx().pixels_per_point());
        self.view_px =
            [rect.left(), rect.top(), rect.width(), rect.height()].map(|v| (f64::from(v) * ppp).round());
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
        let figures = self.variation_figures(&rest, self.playback.time);
        // The middle of the row of figures.
        let centre = figures.iter().fold(fk.positions[0], |a, f| a + f.1[0]) / (1 + figures.len()) as f32;
        self.camera.track(centre);
        let view_proj = self.camera.view_proj(size.x / size.y);
        let mut keep = None;
        if response.clicked()
            && !figures.is_empty()
            && let Some(at) = response.interact_pointer_pos()
        {
            // The figure whose pelvis is drawn nearest the click.
            let on_screen = |p: glam::Vec3| {
                let c = view_proj.project_point3(p);
                egui::pos2(rect.left() + (c.x + 1.0) * 0.5 * size.x, rect.top() + (1.0 - c.y) * 0.5 * size.y)
            };
            let nearest = std::iter::once(fk.positions[0])
                .chain(figures.iter().map(|f| f.1[0]))
                .map(|p| on_screen(p).distance(at))
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((k, d)) = nearest
                && k > 0
                && d < size.y * 0.25
            {
                keep = Some(k);
            }
        }
        let skin = fk.skinning_matrices(&rest);
        let mut callback = viewport::SceneCallback::new(
            view_proj,
            self.camera.eye(),
            &skin,
            &fk.positions,
            self.output_exponent,
            BACKGROUND,
            shown.map(|_| self.body),
        );
        for (skin, joints, color) in &figures {
            callback.add_figure(skin, joints, *color);
        }
        ui.painter().add(egui_wgpu::Callback::new_paint_callback(rect, callback));
        if shown.is_none() && !self.loading.is_empty() {
            ui.put(
                egui::Rect::from_center_size(rect.center(), egui::vec2(160.0, 30.0)),
                egui::Label::new("loading body…"),
            );
        }
        if let Some(k) = keep {
            self.keep_variation(k);
        }
    }

    pub(super) fn notices(&mut self, ctx: &egui::Context) {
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
