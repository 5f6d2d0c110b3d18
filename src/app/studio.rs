//! What takes a fall out of the page and into the studio: files (glb, bvh, npz, with the
//! CLI's writers), a PNG still of the view, a WebM recording of the whole fall, and the
//! variations drawn beside the fall to choose from.

use std::cell::RefCell;
use std::rc::Rc;

use glam::{Mat4, Vec3};
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

use super::{FallgenApp, js_api};
use crate::motion::clip::{Clip, ClipSource};
use crate::motion::formats::{Export, SAVED_FORMATS};
use crate::motion::kinematics::forward;

/// The frame rate files are written at unless the person picks another: what studios expect.
pub const DEFAULT_EXPORT_FPS: f32 = 30.0;

/// Metres between the figures of a row of variations.
pub const SPACING: f32 = 1.4;

/// Colours of the variations, after the fall's own.
const VARIATION_COLORS: [[f32; 4]; 3] =
    [[0.55, 0.68, 0.80, 1.0], [0.62, 0.78, 0.58, 1.0], [0.80, 0.70, 0.48, 1.0]];

/// Where a result goes: a `Promise` of the page's API, the person's downloads, or both.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Delivery {
    pub ticket: Option<u32>,
    pub download: bool,
}

impl Delivery {
    pub const DOWNLOAD: Delivery = Delivery { ticket: None, download: true };

    /// Hands `bytes` over; an error rejects the promise and becomes a notice.
    pub(super) fn deliver(self, name: &str, mime: &str, result: Result<Vec<u8>, String>) -> Option<String> {
        match result {
            Ok(bytes) => {
                if self.download {
                    download(name, mime, &bytes);
                }
                if let Some(t) = self.ticket {
                    js_api::resolve(t, js_sys::Uint8Array::from(bytes.as_slice()).into());
                }
                None
            }
            Err(e) => {
                if let Some(t) = self.ticket {
                    js_api::reject(t, &e);
                }
                Some(e)
            }
        }
    }
}

/// Saves `bytes` as a file in the person's downloads (an object URL clicked as a link).
pub fn download(name: &str, mime: &str, bytes: &[u8]) {
    let blob = gloo_file::Blob::new_with_options(bytes, Some(mime));
    let url = gloo_file::ObjectUrl::from(blob);
    let link = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.create_element("a").ok())
        .and_then(|a| a.dyn_into::<web_sys::HtmlAnchorElement>().ok());
    if let Some(a) = link {
        a.set_href(&url);
        a.set_download(name);
        a.click();
    }
    // The URL is revoked when dropped: after the click's navigation has taken it.
    gloo_timers::callback::Timeout::new(60_000, move || drop(url)).forget();
}

/// The page's canvas.
fn canvas() -> Option<web_sys::HtmlCanvasElement> {
    web_sys::window()?
        .document()?
        .get_element_by_id(super::page::CANVAS_ID)?
        .dyn_into::<web_sys::HtmlCanvasElement>()
        .ok()
}

/// The view's part of the page's canvas (`px`: x, y, width, height in canvas pixels) copied
/// into `into` (a 2D canvas, sized to it when `resize`). Called in the microtask after a frame's
/// paint, while a WebGL canvas still holds what was drawn.
fn copy_view(px: [f64; 4], into: &web_sys::HtmlCanvasElement, resize: bool) -> Result<(), String> {
    let source = canvas().ok_or("the page has no canvas")?;
    let [x, y, w, h] = px;
    if w < 1.0 || h < 1.0 {
        return Err("the view has no size".into());
    }
    if resize {
        into.set_width(w as u32);
        into.set_height(h as u32);
    }
    let g = into
        .get_context("2d")
        .ok()
        .flatten()
        .and_then(|c| c.dyn_into::<web_sys::CanvasRenderingContext2d>().ok())
        .ok_or("no 2D canvas to copy the view into")?;
    let (dw, dh) = (f64::from(into.width()), f64::from(into.height()));
    g.draw_image_with_html_canvas_element_and_sw_and_sh_and_dx_and_dy_and_dw_and_dh(
        &source, x, y, w, h, 0.0, 0.0, dw, dh,
    )
    .map_err(|e| format!("the view could not be copied ({e:?})"))
}

/// A canvas of the page's, not in it.
fn offscreen_canvas() -> Option<web_sys::HtmlCanvasElement> {
    web_sys::window()?.document()?.create_element("canvas").ok()?.dyn_into().ok()
}

/// A blob's bytes.
async fn blob_bytes(blob: web_sys::Blob) -> Result<Vec<u8>, String> {
    gloo_file::futures::read_as_bytes(&gloo_file::Blob::from(blob)).await.map_err(|e| e.to_string())
}

/// A recording under way: the recorder on the stream of a canvas the view is copied into each
/// frame (the view alone, not the panels around it).
pub struct Recording {
    recorder: web_sys::MediaRecorder,
    view: web_sys::HtmlCanvasElement,
    delivery: Delivery,
    name: String,
    /// Looping as it was before the recording (put back after it).
    looping: bool,
    /// Frames drawn since the fall ended (a few, so the last pose is in the video).
    tail: u32,
    /// Its first frame has been drawn (the playhead moves from the next one on).
    pub running: bool,
}

/// A fall drawn beside the one on screen, with its seeds (the rest of its preset is the
/// fall's own).
pub struct Variation {
    pub seeds: Vec<u64>,
    pub clip: Clip,
}

impl FallgenApp {
    /// The clip on screen, as a file of `format` ("glb", "bvh", "npz") at `fps`, on the body on
    /// screen; its name carries the preset when the clip is the generated fall.
    pub(super) fn export_file(&self, format: &str, fps: f32) -> Result<(String, Vec<u8>), String> {
        if !SAVED_FORMATS.contains(&format) || format == "json" {
            return Err(format!("export '{format}': the formats are glb, bvh and npz"));
        }
        let body = self
            .bodies
            .get(&self.body)
            .ok_or_else(|| format!("the {} body has not loaded yet", self.body.name()))?;
        let stem = self.file_stem();
        let name = format!("{stem}.{format}");
        let clip = self.clip.for_body(body.rest.pelvis_height());
        let mut extras = serde_json::json!({ "clip": self.clip.name });
        if self.clip.source == ClipSource::Generated {
            extras["preset"] = serde_json::json!(self.preset.fragment(&self.ontology));
        }
        let export = Export { fps: Some(fps), extras };
        let bytes = crate::motion::formats::save_motion(&name, &clip, body, self.body, &export)
            .map_err(|e| crate::error::report(&e))?;
        Ok((name, bytes))
    }

    /// A file name for what is on screen: the preset's for the generated fall, else the clip's.
    pub(super) fn file_stem(&self) -> String {
        if self.clip.source == ClipSource::Generated {
            self.preset.file_stem(&self.ontology)
        } else {
            let stem: String = self
                .clip
                .name
                .chars()
                .map(|c| if c.is_ascii_alphanumeric() || "._-".contains(c) { c } else { '_' })
                .collect();
            if self.mirrored_on_screen() { format!("{stem}_mirrored") } else { stem }
        }
    }

    fn mirrored_on_screen(&self) -> bool {
        self.preset.mirror && self.clip.source == ClipSource::Generated
    }

    pub(super) fn export(&mut self, format: &str, fps: f32, delivery: Delivery) {
        let mime = match format {
            "glb" => "model/gltf-binary",
            "bvh" => "text/plain",
            _ => "application/octet-stream",
        };
        let result = self.export_file(format, fps);
        let name = result.as_ref().map(|r| r.0.clone()).unwrap_or_default();
        if let Some(e) = delivery.deliver(&name, mime, result.map(|r| r.1)) {
            self.notices.push(format!("Could not export: {e}."));
        }
    }

    /// A PNG of the view (without the panels) as it is drawn this frame: copied in the
    /// microtask after the frame's paint, before the browser composites (a WebGL canvas is
    /// cleared after that).
    pub(super) fn still(&mut self, delivery: Delivery) {
        let name = format!("{}_{:.2}s.png", self.file_stem(), self.playback.time);
        let Some(canvas) = offscreen_canvas() else {
            delivery.deliver(&name, "image/png", Err("the page cannot make a canvas".into()));
            return;
        };
        let px = self.view_px;
        wasm_bindgen_futures::spawn_local(async move {
            if let Err(e) = copy_view(px, &canvas, true) {
                delivery.deliver(&name, "image/png", Err(e));
                return;
            }
            let mut taken = Ok(());
            let blob = js_sys::Promise::new(&mut |resolve, _| {
                let done = Closure::once_into_js(move |b: JsValue| {
                    let _ = resolve.call1(&JsValue::NULL, &b);
                });
                taken = canvas.to_blob_with_type(done.unchecked_ref(), "image/png");
            });
            let result = match taken {
                Ok(()) => match wasm_bindgen_futures::JsFuture::from(blob)
                    .await
                    .map(JsCast::dyn_into::<web_sys::Blob>)
                {
                    Ok(Ok(b)) => blob_bytes(b).await,
                    _ => Err("the view could not be read".into()),
                },
                Err(e) => Err(format!("the view could not be read ({e:?})")),
            };
            delivery.deliver(&name, "image/png", result);
        });
    }

    /// Records the view as WebM from the fall's first frame to its last, at the playback
    /// speed and camera on screen.
    pub(super) fn record(&mut self, delivery: Delivery) {
        if self.recording.is_some() {
            delivery.deliver("", "", Err("a recording is already under way".into()));
            return;
        }
        match self.start_recording(delivery) {
            Ok(r) => {
                self.recording = Some(r);
                self.playback.time = 0.0;
                self.playback.looping = false;
                self.playback.playing = true;
            }
            Err(e) => {
                if let Some(e) = delivery.deliver("", "", Err(e)) {
                    self.notices.push(format!("Could not record: {e}."));
                }
            }
        }
    }

    fn start_recording(&self, delivery: Delivery) -> Result<Recording, String> {
        let view = offscreen_canvas().ok_or("the page cannot make a canvas")?;
        let [_, _, w, h] = self.view_px;
        // Even sizes: video encoders take those.
        view.set_width((w as u32).max(2) & !1);
        view.set_height((h as u32).max(2) & !1);
        let stream = view.capture_stream().map_err(|e| format!("the view cannot be captured ({e:?})"))?;
        let options = web_sys::MediaRecorderOptions::new();
        let mime = ["video/webm;codecs=vp9", "video/webm;codecs=vp8", "video/webm"]
            .into_iter()
            .find(|m| web_sys::MediaRecorder::is_type_supported(m))
            .ok_or("this browser cannot record WebM video")?;
        options.set_mime_type(mime);
        let recorder =
            web_sys::MediaRecorder::new_with_media_stream_and_media_recorder_options(&stream, &options)
                .map_err(|e| format!("the view cannot be recorded ({e:?})"))?;
        let parts: Rc<RefCell<Vec<web_sys::Blob>>> = Rc::default();
        let into = parts.clone();
        let data = Closure::<dyn FnMut(web_sys::BlobEvent)>::new(move |e: web_sys::BlobEvent| {
            if let Some(b) = e.data().filter(|b| b.size() > 0.0) {
                into.borrow_mut().push(b);
            }
        });
        recorder.set_ondataavailable(Some(data.as_ref().unchecked_ref()));
        let name = format!("{}.webm", self.file_stem());
        let file = name.clone();
        // The last data arrives after `stop()`, before the stop event: the data handler lives
        // until then.
        let handlers = recorder.clone();
        let stopped = Closure::once_into_js(move || {
            handlers.set_ondataavailable(None);
            drop(data);
            let sequence = js_sys::Array::new();
            for b in parts.borrow().iter() {
                sequence.push(b);
            }
            let props = web_sys::BlobPropertyBag::new();
            props.set_type("video/webm");
            let blob = web_sys::Blob::new_with_blob_sequence_and_options(&sequence, &props);
            wasm_bindgen_futures::spawn_local(async move {
                let result = match blob {
                    Ok(b) => blob_bytes(b).await,
                    Err(e) => Err(format!("the recording could not be put together ({e:?})")),
                };
                delivery.deliver(&file, "video/webm", result);
            });
        });
        recorder.set_onstop(Some(stopped.unchecked_ref()));
        recorder.start().map_err(|e| format!("the recording could not start ({e:?})"))?;
        Ok(Recording {
            recorder,
            view,
            delivery,
            name,
            looping: self.playback.looping,
            tail: 0,
            running: false,
        })
    }

    /// Ends the recording once the fall has played to its end (and a few frames more).
    pub(super) fn recording_step(&mut self) {
        let Some(r) = self.recording.as_mut() else { return };
        // This frame's view into the recorded canvas, once it is painted.
        let (px, view) = (self.view_px, r.view.clone());
        wasm_bindgen_futures::spawn_local(async move {
            if let Err(e) = copy_view(px, &view, false) {
                log::warn!("recording: {e}");
            }
        });
        if self.playback.playing {
            return;
        }
        r.tail += 1;
        if r.tail < 4 {
            return;
        }
        let r = self.recording.take().expect("checked above");
        self.playback.looping = r.looping;
        if let Err(e) = r.recorder.stop() {
            r.delivery.deliver(&r.name, "", Err(format!("the recording could not stop ({e:?})")));
        }
    }

    /// Seeds of variation `k` (1 and on): the fall's own for locked phases, others drawn anew.
    pub(super) fn variation_seeds(&self, k: usize) -> Vec<u64> {
        self.preset
            .seeds
            .iter()
            .enumerate()
            .map(|(p, &s)| {
                if self.locks.get(p).copied().unwrap_or(false) {
                    s
                } else {
                    crate::vae::inference::candidate_seed(s ^ 0x5eed_0000, k)
                }
            })
            .collect()
    }

    /// Makes the variations again when what they depend on changed (checked every frame: the
    /// preset's motion, the body, the mirror, their number), each a generation of its own on
    /// the CPU.
    pub(super) fn refresh_variations(&mut self) {
        let wanted = if self.clip.source == ClipSource::Generated { self.variation_count - 1 } else { 0 };
        let (Some(g), Some(body)) = (self.generator.as_ref(), self.bodies.get(&self.body)) else { return };
        let p = &self.preset;
        let key = VariationsKey {
            labels: p.labels.clone(),
            seeds: p.seeds.clone(),
            frames: p.frames(g.weights.meta.fps),
            temperature: p.temperature,
            mirror: p.mirror,
            model: self.own_model.clone(),
            body: self.body,
            wanted,
            locks: self.locks.clone(),
        };
        if self.variations_key.as_ref() == Some(&key) {
            return;
        }
        if g.busy() || self.stale {
            return;
        }
        self.variations_key = Some(key);
        self.variations.clear();
        let w = &g.weights;
        let device = burn::prelude::Device::flex();
        let lengths = self.preset.frames(w.meta.fps);
        // All the variations in one batch through each phase's decoder (docs: how generation
        // grows with the falls made at once).
        let seeds: Vec<Vec<u64>> = (1..=wanted).map(|k| self.variation_seeds(k)).collect();
        let raws = crate::vae::inference::generate_falls(
            w,
            &self.preset.labels,
            &seeds,
            &lengths,
            self.preset.temperature,
            &device,
        );
        for (seeds, raw) in seeds.into_iter().zip(raws) {
            let mut clip = crate::vae::inference::settle(&raw, body);
            if self.preset.mirror {
                clip = clip.mirrored();
            }
            self.variations.push(Variation { seeds, clip });
        }
    }

    /// Keeps variation `k` (1 and on): its seeds become the fall's, in the score and the link.
    pub(super) fn keep_variation(&mut self, k: usize) {
        match self.variations.get(k.wrapping_sub(1)) {
            Some(v) => {
                self.preset.seeds = v.seeds.clone();
                self.restart_generation();
            }
            None => self.notices.push(format!(
                "keepVariation {k}: there are {} variations beside the fall (1 to {})",
                self.variations.len(),
                self.variations.len()
            )),
        }
    }

    /// The variations' figures for the view at `time`, beside the first at `origin`: their skin
    /// matrices, joints and colour, each shifted along x.
    pub(super) fn variation_figures(
        &self,
        rest: &crate::motion::kinematics::RestSkeleton,
        time: f32,
    ) -> Vec<(
        [Mat4; crate::motion::skeleton::JOINT_COUNT],
        [Vec3; crate::motion::skeleton::JOINT_COUNT],
        [f32; 4],
    )> {
        self.variations
            .iter()
            .enumerate()
            .map(|(i, v)| {
                let shift = Mat4::from_translation(Vec3::X * SPACING * (i + 1) as f32);
                let fk = forward(rest, &v.clip.sample_for_body(time, rest.pelvis_height()));
                let skin = fk.skinning_matrices(rest).map(|m| shift * m);
                let joints = fk.positions.map(|p| shift.transform_point3(p));
                (skin, joints, VARIATION_COLORS[i % VARIATION_COLORS.len()])
            })
            .collect()
    }
}

/// What the variations' motion depends on: the score, seeds, lengths and temperature, the
/// mirror, the model, the body, how many and which phases are locked (not the camera or the
/// speed, which the link also holds). Compared every frame, so a plain value, not a string.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct VariationsKey {
    labels: crate::score::ontology::LabelSet,
    seeds: Vec<u64>,
    frames: Vec<Option<usize>>,
    temperature: f32,
    mirror: bool,
    model: Option<String>,
    body: crate::motion::body::BodyKind,
    wanted: usize,
    locks: Vec<bool>,
}
