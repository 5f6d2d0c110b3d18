//! What the app does when something happens: a command from the page's API or a panel, an
//! asset that finished loading, a step of generation, a preset that changed.

use wasm_bindgen::JsValue;

use super::js_api::{self, Command};
use super::state::{Answer, Made};
use super::{FallgenApp, Inference, generator, loader, page, score, viewport};
use crate::error::report;
use crate::figures::camera::{DISTANCE_RANGE, OrbitCamera};
use crate::motion::body::{Body, BodyKind};
use crate::motion::formats::Opened;
use crate::score::preset::{CameraPreset, Preset};

impl FallgenApp {
    pub(super) fn request_body(&mut self, kind: BodyKind, ctx: &egui::Context) {
        if self.bodies.contains_key(&kind) {
            self.body = kind;
            self.wanted = None;
            return;
        }
        self.wanted = Some(kind);
        if !self.loading.contains(&kind) {
            self.loading.push(kind);
            loader::load_body(kind, self.inbox.clone(), ctx.clone().into());
        }
    }

    /// Reads the shipped critic, if it is still waiting to be read and the model it reads for
    /// is in (a critic that lands before a model has nothing to read).
    pub(super) fn read_critic(&mut self) {
        if self.generator.is_none() {
            return;
        }
        if let Some(c) = self.pending_critic.take() {
            c.read(self.inbox.clone(), self.egui_ctx.clone().into());
        }
    }

    pub(super) fn receive(&mut self) {
        let arrived: Vec<_> = self.inbox.borrow_mut().drain(..).collect();
        for a in arrived {
            match a {
                loader::Arrival::Body(kind, result) => {
                    generator::mark("body");
                    self.receive_body(kind, *result);
                }
                loader::Arrival::Manifest(Ok(m)) => self.manifest = Some(m),
                loader::Arrival::Manifest(Err(e)) => {
                    self.notices.push(format!("The dataset could not be loaded: {}.", report(&e)));
                }
                loader::Arrival::Clip(result) => {
                    self.fetching = None;
                    self.show_clip(result);
                }
                loader::Arrival::OwnModel(result, ticket) => self.receive_own(*result, ticket),
                loader::Arrival::KeptModel(id, result) => self.receive_kept(id, *result),
                loader::Arrival::Notice(n) => self.notices.push(n),
                loader::Arrival::Falls(result) => self.receive_falls(result),
                // The shipped critic reads the shipped words only.
                loader::Arrival::Critic(result) => {
                    let awaited = std::mem::take(&mut self.run_awaits_critic);
                    match (*result, self.generator.as_mut()) {
                        _ if self.ontology != crate::score::ontology::Ontology::falls() => {}
                        (Ok(c), Some(g)) => {
                            g.set_critic(c.model);
                            self.readings = g.readings().to_vec();
                            if self.preset.pick > 1 && !awaited {
                                self.restart_generation();
                            }
                        }
                        (Ok(_), None) => {}
                        (Err(e), _) => {
                            let e = report(&e);
                            log::warn!("{e}");
                            self.notices.push(format!(
                                "The reader could not be loaded, so the page cannot say how each phase reads: {e}."
                            ));
                        }
                    }
                    if awaited {
                        self.after_model_arrived();
                    }
                }
                loader::Arrival::Weights(result) => match *result {
                    Ok(w) => {
                        generator::mark("model");
                        self.install_model(w, None);
                        // A best-of-k score waits for the critic: read now if it was waiting
                        // for the model (otherwise the loader reads it after the model).
                        if self.preset.pick > 1 && self.pending_critic.is_some() {
                            self.read_critic();
                            self.run_awaits_critic = true;
                        } else {
                            self.after_model_arrived();
                        }
                    }
                    Err(e) => {
                        let e = report(&e);
                        log::warn!("{e}");
                        self.notices.push(format!(
                            "The model could not be loaded, so no fall can be generated: {e}. The viewer, \
                             the dataset and opened files still work."
                        ));
                        for t in std::mem::take(&mut self.waiting_tickets) {
                            let notices = self.take_ticket_notices(t);
                            js_api::answer(t, &Answer::Failed { error: e.clone(), notices });
                        }
                        self.model_error = Some(e);
                        self.publish_backend();
                    }
                },
            }
        }
    }

    /// The first model is here: the calls made while it loaded are answered (the last one is
    /// made, with the preset it left; the ones before it are answered as replaced), or the
    /// link's fall is made.
    pub(super) fn after_model_arrived(&mut self) {
        let waiting = std::mem::take(&mut self.waiting_tickets);
        let last = waiting.last().copied();
        for &t in &waiting[..waiting.len().saturating_sub(1)] {
            self.answer_superseded(t, last.unwrap_or(t));
        }
        self.auto_run = last.is_none();
        self.start_run(last);
    }

    /// Plays a new clip from its start, or says why it cannot and keeps the current one.
    pub(super) fn show_clip(&mut self, result: Result<Opened, loader::LoadError>) {
        match result {
            Ok(Opened { clip, notes }) => {
                match clip.source {
                    crate::motion::clip::ClipSource::Synthetic => page::keep(page::Kept::Trial(&clip.name)),
                    crate::motion::clip::ClipSource::Keyframed => page::keep(page::Kept::Demo),
                    // A file: kept by the loader, which has its bytes.
                    _ => {}
                }
                self.labelling.reveal = super::labelling::labellable(&clip);
                self.labelling.forget();
                self.clip = clip;
                self.clip_notes = notes;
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

    pub(super) fn request_trial(&mut self, name: &str, ctx: &egui::Context) {
        let entry = self.manifest.as_ref().and_then(|m| m.trials.iter().find(|t| t.trial == name)).cloned();
        match entry {
            Some(t) => {
                self.fetching = Some(t.trial.clone());
                loader::load_trial(t, self.inbox.clone(), ctx.clone());
            }
            None => self.notices.push(format!("No trial named '{name}' in the dataset.")),
        }
    }

    pub(super) fn receive_body(&mut self, kind: BodyKind, result: Result<Body, loader::LoadError>) {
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

    pub(super) fn apply(&mut self, command: Command, ctx: &egui::Context) {
        use Command::*;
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
                    self.camera.distance = d.clamp(DISTANCE_RANGE.0, DISTANCE_RANGE.1);
                }
            }
            SetSpeed(s) => {
                let (lo, hi) = self.limits.speed;
                self.playback.speed = s.clamp(lo, hi);
                if self.playback.speed != s {
                    self.notices.push(format!(
                        "setSpeed {s}: playback speed goes from {lo} to {hi}x, so {}x is used",
                        self.playback.speed
                    ));
                }
            }
            SetLoop(l) => self.playback.looping = l,
            LoadTrial(name) => self.request_trial(&name, ctx),
            ShowDemo => {
                self.show_clip(Ok(Opened { clip: crate::motion::demo::demo_clip(), notes: Vec::new() }));
            }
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
            Export { format, fps, delivery } => {
                let fps = fps.unwrap_or(self.export_fps);
                self.export(&format, fps, delivery);
            }
            Still(delivery) => self.still(delivery),
            Record(delivery) => self.record(delivery),
            JointsAt(t, ticket) => match self.bodies.get(&self.body) {
                Some(b) => {
                    let pose = self.clip.sample_for_body(t, b.rest.pelvis_height());
                    let joints =
                        crate::motion::kinematics::forward(&b.rest, &pose).positions.map(|p| p.to_array());
                    js_api::resolve_with(ticket, &joints);
                }
                None => js_api::reject(ticket, &format!("the {} body has not loaded yet", self.body.name())),
            },
            BenchGrowth(runs, ticket) => match self.generator.as_ref() {
                Some(g) => js_api::resolve_with(
                    ticket,
                    &crate::vae::bench::growth(&g.weights, runs, &generator::now_ms),
                ),
                None => js_api::reject(ticket, "the model has not loaded"),
            },
            SetMirror(on) => self.preset.mirror = on,
            Label { marks, words } => {
                for (k, m) in marks.into_iter().enumerate() {
                    if let Some(f) = m
                        && !self.set_mark(k, Some(f))
                    {
                        self.notices
                            .push(format!("label: no mark {k} (0 to {})", self.labelling.marks.len() - 1));
                    }
                }
                for (phase, group, value) in words {
                    if !self.set_word(&phase, &group, &value) {
                        self.notices
                            .push(format!("label: the score has no word '{value}' for {phase}.{group}"));
                    }
                }
            }
            MarkHere(k) => {
                if !self.set_mark(k, None) {
                    self.notices
                        .push(format!("markHere: no mark {k} (0 to {})", self.labelling.marks.len() - 1));
                }
            }
            TrimToMarks => {
                if let Err(e) = self.trim_to_marks() {
                    self.notices.push(format!("Cannot trim: {e}."));
                }
            }
            SaveFall(ticket, as_new) => self.save_fall(Some(ticket), as_new),
            OpenFall(id) => {
                if !self.open_fall(&id) {
                    self.notices.push(format!("openFall: no saved fall '{id}'"));
                }
            }
            DeleteFall(id) => {
                if !self.delete_fall(&id) {
                    self.notices.push(format!("deleteFall: no saved fall '{id}'"));
                }
            }
            DownloadFalls(delivery) => self.download_falls(delivery),
            OpenModel(files, ticket) => super::models::open_files(files, &self.inbox, ctx, Some(ticket)),
            UseShippedModel => self.use_shipped_model(),
            SetVariations(n) => self.set_variations(n),
            KeepVariation(k) => self.keep_variation(k),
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
                    self.notices.push(format!("From the preset: {}.", notices.join("; ")));
                }
            }
            Generate(text, ticket) => {
                let notices = self.take_preset(&text, ctx);
                match (&self.generator, &self.model_error) {
                    (Some(_), _) if !self.run_awaits_critic => {
                        self.auto_run = false;
                        self.ticket_notices.push((ticket, notices));
                        self.start_run(Some(ticket));
                        self.stale = false;
                    }
                    (None, Some(why)) => {
                        js_api::answer(ticket, &Answer::Failed { error: why.clone(), notices });
                    }
                    // The model (or the critic its preset's candidates need) is still loading:
                    // the call waits for it.
                    _ => {
                        self.ticket_notices.push((ticket, notices));
                        self.waiting_tickets.push(ticket);
                    }
                }
            }
        }
    }

    /// Applies a preset fragment over the current preset; gives the notices for what it left
    /// out or brought to a limit.
    pub(super) fn take_preset(&mut self, text: &str, ctx: &egui::Context) -> Vec<String> {
        let (p, notices) = Preset::parse_over(&self.preset, &self.ontology, &self.limits, text);
        self.apply_view(&p);
        if p.body != self.wanted.unwrap_or(self.body) {
            self.request_body(p.body, ctx);
        }
        self.preset = p;
        notices
    }

    /// The preset's camera and speed, on screen.
    pub(super) fn apply_view(&mut self, p: &Preset) {
        if let Some(c) = p.camera {
            self.camera.set_angles(c.yaw.to_radians(), c.pitch.to_radians());
            self.camera.distance = c.distance.clamp(DISTANCE_RANGE.0, DISTANCE_RANGE.1);
        }
        self.playback.speed = p.speed;
    }

    /// The view as the preset records it (so a shared link opens from the same angle).
    pub(super) fn capture_view(&mut self) {
        self.preset.body = self.wanted.unwrap_or(self.body);
        self.preset.speed = self.playback.speed;
        let round = |x: f32| (x * 10.0).round() / 10.0;
        let c = CameraPreset {
            yaw: round(self.camera.yaw.to_degrees()),
            pitch: round(self.camera.pitch.to_degrees()).clamp(self.limits.pitch.0, self.limits.pitch.1),
            distance: round(self.camera.distance).clamp(self.limits.distance.0, self.limits.distance.1),
        };
        let default = OrbitCamera::default();
        let is_default = (c.yaw - round(default.yaw.to_degrees())).abs() < 0.05
            && (c.pitch - round(default.pitch.to_degrees())).abs() < 0.05
            && (c.distance - round(default.distance)).abs() < 0.05;
        self.preset.camera = if is_default && self.preset.camera.is_none() { None } else { Some(c) };
    }

    /// Where the model runs now, for people.
    pub(super) fn inference_name(&self) -> String {
        match (&self.generator, &self.model_error) {
            (Some(g), _) => g.inference(),
            (None, Some(_)) => "none (the model did not load)".to_string(),
            (None, None) => "loading".to_string(),
        }
    }

    pub(super) fn publish_backend(&self) {
        js_api::publish_backend(self.backend_state());
    }

    /// Puts the model where the user's choice says (WebGPU only on the page's WebGPU device);
    /// says whether it moved (the generator then makes its next run from the start).
    pub(super) fn place_model(&mut self) -> bool {
        let Some(g) = self.generator.as_mut() else { return false };
        let want = match (self.inference, &self.webgpu) {
            (Inference::Cpu, _) | (_, None) => false,
            (Inference::WebGpu, Some(_)) => super::GPU_INFERENCE,
            (Inference::Auto, Some(w)) => super::GPU_INFERENCE && !w.software,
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

    pub(super) fn set_inference(&mut self, choice: Inference) {
        if choice == self.inference {
            return;
        }
        self.inference = choice;
        if choice == Inference::WebGpu && self.webgpu.is_none() {
            self.notices.push(
                "This page has no WebGPU (the view runs on WebGL2), so the model stays on the CPU."
                    .to_string(),
            );
        } else if choice == Inference::WebGpu && !super::GPU_INFERENCE {
            self.notices.push(
                "This build of the page runs the model on the CPU, where a whole fall takes a few \
                 milliseconds; WebGPU inference is in the build made with `--features wgpu`."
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
    pub(super) fn generation_step(&mut self) {
        let Some(g) = self.generator.as_mut() else { return };
        if !g.busy() {
            if self.stale {
                self.stale = false;
                self.start_run(None);
            }
            return;
        }
        // As many phases as fit a few milliseconds: a whole fall usually fits one frame, a
        // long one spreads over several instead of stalling the view. The first fall is made
        // whole at once: nothing plays yet, and each frame waited is time to the first fall.
        let budget_start = generator::now_ms();
        let budget = if self.made_first_fall { 8.0 } else { f64::INFINITY };
        let made = loop {
            if let Some(made) = g.step() {
                break made;
            }
            if !g.failures.is_empty() {
                self.notices.append(&mut g.failures);
                self.publish_backend();
                return;
            }
            if g.waiting() || generator::now_ms() - budget_start > budget {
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
        let first = !self.made_first_fall;
        self.made_first_fall = true;
        self.settled_for = None;
        self.readings = made.readings;
        self.raw_fall = Some(made.clip);
        self.clip_notes.clear();
        page::keep(page::Kept::Generated);
        self.settle();
        if self.settled_for.is_none() {
            // The body is still loading: the fall plays as the model made it until it is in.
            self.clip = self.raw_fall.clone().expect("just set");
            js_api::publish_frames(self.clip.frames_json());
        }
        self.playback.time =
            if first { 0.0 } else { (ratio * self.clip.duration()).clamp(0.0, self.clip.duration()) };
        if first {
            self.playback.playing = true;
        }
        if let Some(ticket) = made.ticket {
            let notices = self.take_ticket_notices(ticket);
            let answer = Answer::Made(Made {
                ms: made.total_ms,
                compute_ms: made.phase_ms.iter().sum::<f64>(),
                settle_ms: self.last_settle_ms,
                read_ms: made.read_ms,
                phase_ms: made.phase_ms,
                phases: made.generated,
                frames: self.clip.frame_count(),
                fps: self.clip.fps,
                preset: self.preset.fragment(&self.ontology),
                notices,
                inference,
                reading: self.readings_shown(),
            });
            js_api::answer(ticket, &answer);
        }
    }

    /// Writes the preset into the address bar when it changed (replacing the entry: the back
    /// button leaves the app rather than stepping through every tweak).
    pub(super) fn write_fragment(&mut self) {
        let f = self.preset.fragment(&self.ontology);
        if f != self.written_fragment {
            if let Some(h) = web_sys::window().and_then(|w| w.history().ok()) {
                let _ = h.replace_state_with_url(&JsValue::NULL, "", Some(&format!("#{f}")));
            }
            self.written_fragment = f;
        }
    }

    pub(super) fn copy_link(&mut self) {
        let Some(w) = web_sys::window() else { return };
        let href = w.location().href().unwrap_or_default();
        let base = href.split('#').next().unwrap_or("").to_string();
        let link = format!("{base}#{}", self.preset.fragment(&self.ontology));
        let _ = w.navigator().clipboard().write_text(&link);
        js_api::publish_link(link);
    }

    /// The generated fall, settled on the floor for the body on screen (again when the body
    /// changes: the two bodies are shaped differently).
    pub(super) fn settle(&mut self) {
        let (Some(raw), Some(body)) = (&self.raw_fall, self.bodies.get(&self.body)) else { return };
        let wanted = (self.body, self.preset.mirror);
        if self.settled_for == Some(wanted) {
            return;
        }
        let started = generator::now_ms();
        let settled = crate::vae::inference::settle(raw, body);
        self.last_settle_ms = Some(generator::now_ms() - started);
        // Settling looks at heights only, so mirroring after it is the same as before.
        self.clip = if self.preset.mirror { settled.mirrored() } else { settled };
        self.settled_for = Some(wanted);
        js_api::publish_frames(self.clip.frames_json());
    }

    /// How many falls the view shows side by side (the fall and its variations).
    pub(super) fn set_variations(&mut self, n: usize) {
        let max = viewport::MAX_FIGURES;
        let used = n.clamp(1, max);
        if used != n {
            self.notices.push(format!("setVariations {n}: 1 to {max} falls side by side, so {used}"));
        }
        if used > 1 && self.variation_count == 1 {
            // Far enough back to see the row.
            self.camera.distance = self.camera.distance.max(2.0 + used as f32 * super::studio::SPACING);
        }
        self.variation_count = used;
    }

    /// The preset's motion changed: make it again (only from the phase that changed).
    pub(super) fn restart_generation(&mut self) {
        self.auto_run = false;
        if let Some(g) = self.generator.as_mut() {
            if g.busy() {
                // Let the run under way finish its phase; the next frame starts the new one.
                self.stale = true;
            } else {
                self.start_run(None);
            }
        }
    }

    /// Starts a run for the preset (for `ticket`, a `generate()` call, if any); the call whose
    /// run it replaces is answered as replaced.
    pub(super) fn start_run(&mut self, ticket: Option<u32>) {
        let limited = self.generator.as_ref().map(|g| g.limit_notices(&self.preset)).unwrap_or_default();
        if !limited.is_empty() {
            if let Some((_, n)) = ticket.and_then(|t| self.ticket_notices.iter_mut().find(|(x, _)| *x == t)) {
                n.extend(limited.iter().cloned());
            }
            self.notices.push(format!("{}.", limited.join("; ")));
        }
        let Some(g) = self.generator.as_mut() else { return };
        if let Some(replaced) = g.start(&self.preset, ticket) {
            self.answer_superseded(replaced, ticket.unwrap_or(replaced));
        }
    }

    /// The notices a `generate()` call's preset gave, for its answer.
    pub(super) fn take_ticket_notices(&mut self, ticket: u32) -> Vec<String> {
        self.ticket_notices
            .iter()
            .position(|(t, _)| *t == ticket)
            .map(|i| self.ticket_notices.remove(i).1)
            .unwrap_or_default()
    }

    pub(super) fn answer_superseded(&mut self, ticket: u32, by: u32) {
        self.take_ticket_notices(ticket);
        js_api::answer(ticket, &Answer::superseded(by));
    }
}
