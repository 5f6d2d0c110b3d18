//! `window.fallgen`: a small JavaScript API for automation and embedding, exported by
//! wasm-bindgen as a class whose one instance the page holds. Calls queue commands that the app
//! applies at its next frame; `state()` reads what the app last drew (typed values in
//! `state`, handed over by serde-wasm-bindgen).
//!
//! ```js
//! fallgen.state()        // {ready, body, frame, frames, time, duration, playing, ..., error}
//! fallgen.play(); fallgen.pause();
//! fallgen.seek(1.5);     // seconds
//! fallgen.seekFrame(40);
//! fallgen.setBody("female");
//! fallgen.setCamera({yaw: 1.2, pitch: 0.3, distance: 4});
//! fallgen.setSpeed(0.5); fallgen.setLoop(false);
//! fallgen.loadTrial("trial_007"); fallgen.showDemo();
//! fallgen.openFile({name: "fall.bvh", bytes: new Uint8Array(...)});
//! fallgen.redraw();      // draws two more frames (state().framesDrawn counts them)
//! fallgen.setPreset("impact=head.shot&glitch=stumble&fall=release&seed=7.3.12");
//! fallgen.getPreset();   // the current preset, as the URL fragment holds it
//! await fallgen.generate("impact=legs.push&seed=4.4.4")
//!                        // {ms, phaseMs, phases, frames, fps, preset, notices, inference}
//! fallgen.backend();     // {inference: "CPU (burn-flex)", renderer: "WebGPU", choice: "auto",
//!                        //  webgpu: {adapter: "...", software: true} or null,
//!                        //  gpuInference: false (true in a build with the wgpu feature)}
//! fallgen.setInference("webgpu");  // or "cpu", "auto": where the model runs
//! fallgen.reroll(); fallgen.surprise(); fallgen.setLock({phase: 0, locked: true});
//! fallgen.copyLink(); fallgen.lastLink();
//! fallgen.frames();      // the fall on screen: {fps, trans: [[x,y,z]...], rotations: [[[x,y,z,w] x24]...]}
//! await fallgen.jointsAt(1.2)      // the 24 joints' world positions on screen at 1.2 s
//! await fallgen.export("glb", {fps: 30, download: false})   // the file's bytes (Uint8Array);
//!                        // "bvh" and "npz" too; the name is state().fileName + extension
//! await fallgen.still({download: false})    // a PNG of the view (Uint8Array)
//! await fallgen.record({download: false})   // a WebM of the whole fall as the view shows it
//! fallgen.setMirror(true); fallgen.setVariations(4); fallgen.keepVariation(2);
//! await fallgen.openModel({name: "mine", json: "{...}", bin: new Uint8Array(...)})
//!                        // {model: "own-1a2b3c4d", name}; refused with the reason
//! fallgen.useShippedModel();
//! // Labelling an opened clip into my falls (state().labelling, state().myFalls):
//! fallgen.label({marks: [2, 14, 24, 70], words: {impact: {location: "torso", quality: "push"}}});
//! fallgen.markHere(1);   // mark 1 (the glitch begins) at the playhead
//! fallgen.trimToMarks();
//! await fallgen.saveFall()          // {id, frames, words}; refused with what is missing
//!                        // (an opened saved fall is saved over; {asNew: true} adds one)
//! fallgen.openFall(id); fallgen.deleteFall(id);
//! await fallgen.downloadFalls({download: false})   // my-falls.zip's bytes
//! ```

use std::cell::RefCell;

use serde::{Deserialize, Serialize};
use wasm_bindgen::prelude::*;

use super::state::{Answer, Backend, State};

#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    Play,
    Pause,
    Seek(f32),
    SeekFrame(usize),
    SetBody(String),
    SetCamera {
        yaw: Option<f32>,
        pitch: Option<f32>,
        distance: Option<f32>,
    },
    SetSpeed(f32),
    SetLoop(bool),
    /// Play a dataset trial by name (`trial_007`).
    LoadTrial(String),
    /// Back to the built-in demo clip.
    ShowDemo,
    /// Open motion from bytes, as if the user had opened a file of that name.
    OpenBytes(String, Vec<u8>),
    /// Draw again (a frame more after it), so a caller can wait for what is on screen.
    Redraw,
    /// Apply a preset (a URL fragment, with or without `#`) over the current one.
    SetPreset(String),
    /// Apply a preset and answer ticket `.1` when its fall is ready.
    Generate(String, u32),
    /// What the score panel's buttons do: new seeds for the unlocked phases, random words
    /// for them, lock or unlock a phase, copy the link.
    Reroll,
    Surprise,
    SetLock(usize, bool),
    CopyLink,
    /// Where the model runs: "auto", "cpu" or "webgpu".
    SetInference(String),
    /// The clip on screen as a file ("glb", "bvh", "npz") at a frame rate.
    Export {
        format: String,
        fps: Option<f32>,
        delivery: super::studio::Delivery,
    },
    /// A PNG of the view.
    Still(super::studio::Delivery),
    /// A WebM of the whole fall, as the view shows it.
    Record(super::studio::Delivery),
    /// World joint positions on screen at a time (seconds), for ticket `.1`.
    JointsAt(f32, u32),
    /// Time how generation grows (`runs` runs a row), answering the ticket.
    BenchGrowth(usize, u32),
    SetMirror(bool),
    /// How many falls the view shows side by side (1: the fall alone).
    SetVariations(usize),
    /// Keep variation k (1 and on): its seeds become the fall's.
    KeepVariation(usize),
    /// Open files given together as a model's pair (name, bytes), for ticket `.1`.
    OpenModel(Vec<(String, Vec<u8>)>, u32),
    /// Back to the model the page ships with.
    UseShippedModel,
    /// The labelling's marks (frames; None leaves one as it is) and words (phase, group, word).
    Label {
        marks: Vec<Option<usize>>,
        words: Vec<(String, String, String)>,
    },
    /// Mark `k` (0: the first phase begins, ..., phases: the last ends) at the playhead.
    MarkHere(usize),
    TrimToMarks,
    /// Save the labelled clip into *my falls* (over the saved fall it was opened from unless
    /// `.1`, as a new one), answering the ticket.
    SaveFall(u32, bool),
    OpenFall(String),
    DeleteFall(String),
    /// *my falls* as one zip.
    DownloadFalls(super::studio::Delivery),
}

/// What the page's API reads, as the app last published it.
struct Published {
    state: Option<State>,
    backend: Backend,
    /// The clip on screen, as `Clip::frames_json` gives it.
    frames: serde_json::Value,
    /// The last link "copy link" made.
    link: String,
}

thread_local! {
    static COMMANDS: RefCell<Vec<Command>> = const { RefCell::new(Vec::new()) };
    static PUBLISHED: RefCell<Published> = RefCell::new(Published {
        state: None,
        backend: Backend::default(),
        frames: serde_json::Value::Null,
        link: String::new(),
    });
    static CONTEXT: RefCell<Option<egui::Context>> = const { RefCell::new(None) };
    static FRAME_COSTS: RefCell<FrameCosts> = const { RefCell::new(FrameCosts { ui: Vec::new(), frame: Vec::new() }) };
    /// `generate()` promises waiting for their fall: ticket -> resolve.
    static WAITING: RefCell<Vec<(u32, js_sys::Function)>> = const { RefCell::new(Vec::new()) };
    static NEXT_TICKET: RefCell<u32> = const { RefCell::new(1) };
    /// Other promises waiting for the app: ticket -> (resolve, reject).
    static PROMISED: RefCell<Vec<(u32, js_sys::Function, js_sys::Function)>> = const { RefCell::new(Vec::new()) };
}

/// Frames' CPU times since `frameCost()` last read them, ms.
#[derive(Default)]
struct FrameCosts {
    ui: Vec<f32>,
    frame: Vec<f32>,
}

/// At most this many frames are kept between reads (a minute at 60 fps).
const FRAME_COSTS_KEPT: usize = 3600;

/// Counts one frame: the app's own work, and eframe's whole previous frame (when it says).
pub fn record_frame_cost(ui_ms: f32, frame_ms: Option<f32>) {
    FRAME_COSTS.with(|c| {
        let mut c = c.borrow_mut();
        if c.ui.len() < FRAME_COSTS_KEPT {
            c.ui.push(ui_ms);
            c.frame.extend(frame_ms);
        }
    });
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct FrameCostSummary {
    frames: usize,
    ui_ms: Option<f32>,
    ui_ms_p95: Option<f32>,
    frame_ms: Option<f32>,
    frame_ms_p95: Option<f32>,
}

impl FrameCosts {
    fn summary(mut self) -> FrameCostSummary {
        let at = |v: &mut Vec<f32>, q: f32| {
            v.sort_by(f32::total_cmp);
            (!v.is_empty()).then(|| v[((v.len() as f32 * q) as usize).min(v.len() - 1)])
        };
        FrameCostSummary {
            frames: self.ui.len(),
            ui_ms: at(&mut self.ui, 0.5),
            ui_ms_p95: at(&mut self.ui, 0.95),
            frame_ms: at(&mut self.frame, 0.5),
            frame_ms_p95: at(&mut self.frame, 0.95),
        }
    }
}

fn next_ticket() -> u32 {
    NEXT_TICKET.with(|n| {
        let t = *n.borrow();
        *n.borrow_mut() = t + 1;
        t
    })
}

/// A promise that the app settles (`resolve` / `reject` with its ticket) after it has applied
/// the command `make` gives for the ticket.
fn promise(make: impl FnOnce(u32) -> Command) -> js_sys::Promise {
    let ticket = next_ticket();
    let mut make = Some(make);
    js_sys::Promise::new(&mut |resolve, reject| {
        PROMISED.with(|w| w.borrow_mut().push((ticket, resolve, reject)));
        if let Some(m) = make.take() {
            queue(m(ticket));
        }
    })
}

fn take_promised(ticket: u32) -> Option<(js_sys::Function, js_sys::Function)> {
    PROMISED.with(|w| {
        let mut w = w.borrow_mut();
        w.iter().position(|(t, _, _)| *t == ticket).map(|i| {
            let (_, a, b) = w.remove(i);
            (a, b)
        })
    })
}

/// Resolves the promise holding `ticket` with `value`.
pub fn resolve(ticket: u32, value: JsValue) {
    if let Some((ok, _)) = take_promised(ticket) {
        let _ = ok.call1(&JsValue::NULL, &value);
    }
}

/// Rejects the promise holding `ticket` with an `Error` saying `why`.
pub fn reject(ticket: u32, why: &str) {
    if let Some((_, fail)) = take_promised(ticket) {
        let _ = fail.call1(&JsValue::NULL, &js_sys::Error::new(why).into());
    }
}

/// Resolves the promise holding `ticket` with a serialised value.
pub fn resolve_with(ticket: u32, value: &impl Serialize) {
    resolve(ticket, to_js(value));
}

/// A value for JavaScript: plain objects and numbers, `null` for what is missing (as JSON).
fn to_js(value: &impl Serialize) -> JsValue {
    value.serialize(&serde_wasm_bindgen::Serializer::json_compatible()).unwrap_or(JsValue::NULL)
}

/// Resolves the `generate()` promise holding `ticket`.
pub fn answer(ticket: u32, answer: &Answer) {
    let resolve = WAITING.with(|w| {
        let mut w = w.borrow_mut();
        w.iter().position(|(t, _)| *t == ticket).map(|i| w.remove(i).1)
    });
    if let Some(f) = resolve {
        let _ = f.call1(&JsValue::NULL, &to_js(answer));
    }
}

/// What `backend()` returns.
pub fn publish_backend(backend: Backend) {
    PUBLISHED.with(|p| p.borrow_mut().backend = backend);
}

/// What `frames()` returns: the clip on screen.
pub fn publish_frames(frames: serde_json::Value) {
    PUBLISHED.with(|p| p.borrow_mut().frames = frames);
}

/// The last link "copy link" made (readable by `lastLink()`, for when the clipboard is not
/// available).
pub fn publish_link(link: String) {
    PUBLISHED.with(|p| p.borrow_mut().link = link);
}

/// What `state()` returns.
pub fn publish_state(state: State) {
    PUBLISHED.with(|p| p.borrow_mut().state = Some(state));
}

/// Queues a command for the app's next frame (from the API or an event listener).
pub fn queue(c: Command) {
    COMMANDS.with(|q| q.borrow_mut().push(c));
    CONTEXT.with(|ctx| {
        if let Some(ctx) = ctx.borrow().as_ref() {
            ctx.request_repaint();
        }
    });
}

/// Commands queued since the last frame.
pub fn take_commands() -> Vec<Command> {
    COMMANDS.with(|q| std::mem::take(&mut *q.borrow_mut()))
}

/// Queues `c` when there is one; says whether there was.
fn queued(c: Option<Command>) -> bool {
    c.map(queue).is_some()
}

fn finite(v: &JsValue) -> Option<f64> {
    v.as_f64().filter(|x| x.is_finite())
}

/// `setCamera`'s argument: any of the three.
#[derive(Deserialize)]
struct CameraArgs {
    yaw: Option<f32>,
    pitch: Option<f32>,
    distance: Option<f32>,
}

/// The options of `export`, `still` and `record`.
#[derive(Deserialize, Default)]
struct OutArgs {
    fps: Option<f32>,
    #[serde(default)]
    download: bool,
}

impl OutArgs {
    fn of(v: JsValue) -> Option<OutArgs> {
        if v.is_undefined() || v.is_null() {
            return Some(OutArgs::default());
        }
        serde_wasm_bindgen::from_value::<OutArgs>(v).ok()
    }
}

/// `openModel`'s argument: a model's two files.
#[derive(Deserialize)]
struct ModelArgs {
    #[serde(default)]
    name: Option<String>,
    json: String,
    #[serde(with = "serde_wasm_bindgen::preserve")]
    bin: js_sys::Uint8Array,
}

/// A promise rejected at once: a call whose arguments are of the wrong kind.
fn refused(why: &str) -> js_sys::Promise {
    js_sys::Promise::reject(&js_sys::Error::new(why).into())
}

/// `label`'s argument: marks (frames or null) and words (phase -> group -> word), either left out.
#[derive(Deserialize)]
struct LabelArgs {
    #[serde(default)]
    marks: Vec<Option<f64>>,
    #[serde(default)]
    words: std::collections::BTreeMap<String, std::collections::BTreeMap<String, String>>,
}

/// `saveFall`'s options.
#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
struct SaveArgs {
    #[serde(default)]
    as_new: bool,
}

/// `setLock`'s argument.
#[derive(Deserialize)]
struct LockArgs {
    phase: f64,
    locked: bool,
}

/// `openFile`'s argument: a name and the bytes.
#[derive(Deserialize)]
struct FileArgs {
    name: String,
    #[serde(with = "serde_wasm_bindgen::preserve")]
    bytes: js_sys::Uint8Array,
}

/// `window.fallgen`. Each command returns whether it was taken (a value of the wrong kind is
/// refused with `false`, never thrown).
#[wasm_bindgen]
pub struct FallgenApi {
    _private: (),
}

#[wasm_bindgen]
impl FallgenApi {
    pub fn state(&self) -> JsValue {
        PUBLISHED.with(|p| match &p.borrow().state {
            Some(s) => to_js(s),
            None => to_js(&serde_json::json!({ "ready": false })),
        })
    }

    pub fn play(&self) -> bool {
        queued(Some(Command::Play))
    }

    pub fn pause(&self) -> bool {
        queued(Some(Command::Pause))
    }

    /// Seconds.
    pub fn seek(&self, t: JsValue) -> bool {
        queued(finite(&t).map(|t| Command::Seek(t as f32)))
    }

    #[wasm_bindgen(js_name = seekFrame)]
    pub fn seek_frame(&self, f: JsValue) -> bool {
        queued(finite(&f).filter(|f| *f >= 0.0).map(|f| Command::SeekFrame(f.round() as usize)))
    }

    #[wasm_bindgen(js_name = setBody)]
    pub fn set_body(&self, name: JsValue) -> bool {
        queued(name.as_string().map(Command::SetBody))
    }

    /// `{yaw, pitch, distance}`, any of them.
    #[wasm_bindgen(js_name = setCamera)]
    pub fn set_camera(&self, v: JsValue) -> bool {
        let c = v.is_object().then(|| serde_wasm_bindgen::from_value::<CameraArgs>(v).ok()).flatten();
        queued(c.map(|c| Command::SetCamera { yaw: c.yaw, pitch: c.pitch, distance: c.distance }))
    }

    #[wasm_bindgen(js_name = setSpeed)]
    pub fn set_speed(&self, s: JsValue) -> bool {
        queued(finite(&s).filter(|s| *s > 0.0).map(|s| Command::SetSpeed(s as f32)))
    }

    #[wasm_bindgen(js_name = setLoop)]
    pub fn set_loop(&self, l: JsValue) -> bool {
        queued(l.as_bool().map(Command::SetLoop))
    }

    /// Draws two more frames (`state().framesDrawn` counts them).
    pub fn redraw(&self) -> bool {
        queued(Some(Command::Redraw))
    }

    #[wasm_bindgen(js_name = loadTrial)]
    pub fn load_trial(&self, name: JsValue) -> bool {
        queued(name.as_string().map(Command::LoadTrial))
    }

    #[wasm_bindgen(js_name = showDemo)]
    pub fn show_demo(&self) -> bool {
        queued(Some(Command::ShowDemo))
    }

    /// `{name: "fall.bvh", bytes: Uint8Array}`.
    #[wasm_bindgen(js_name = openFile)]
    pub fn open_file(&self, v: JsValue) -> bool {
        let f = serde_wasm_bindgen::from_value::<FileArgs>(v).ok();
        queued(f.map(|f| Command::OpenBytes(f.name, f.bytes.to_vec())))
    }

    #[wasm_bindgen(js_name = setPreset)]
    pub fn set_preset(&self, fragment: JsValue) -> bool {
        queued(fragment.as_string().map(Command::SetPreset))
    }

    pub fn reroll(&self) -> bool {
        queued(Some(Command::Reroll))
    }

    pub fn surprise(&self) -> bool {
        queued(Some(Command::Surprise))
    }

    #[wasm_bindgen(js_name = copyLink)]
    pub fn copy_link(&self) -> bool {
        queued(Some(Command::CopyLink))
    }

    /// "auto", "cpu" or "webgpu".
    #[wasm_bindgen(js_name = setInference)]
    pub fn set_inference(&self, name: JsValue) -> bool {
        queued(name.as_string().map(Command::SetInference))
    }

    /// `{phase: 0, locked: true}`.
    #[wasm_bindgen(js_name = setLock)]
    pub fn set_lock(&self, v: JsValue) -> bool {
        let l = serde_wasm_bindgen::from_value::<LockArgs>(v).ok().filter(|l| l.phase >= 0.0);
        queued(l.map(|l| Command::SetLock(l.phase as usize, l.locked)))
    }

    /// The current preset, as the URL fragment holds it.
    #[wasm_bindgen(js_name = getPreset)]
    pub fn get_preset(&self) -> JsValue {
        PUBLISHED.with(|p| p.borrow().state.as_ref().map_or(JsValue::NULL, |s| JsValue::from_str(&s.preset)))
    }

    pub fn backend(&self) -> JsValue {
        PUBLISHED.with(|p| to_js(&p.borrow().backend))
    }

    pub fn frames(&self) -> JsValue {
        PUBLISHED.with(|p| to_js(&p.borrow().frames))
    }

    #[wasm_bindgen(js_name = lastLink)]
    pub fn last_link(&self) -> String {
        PUBLISHED.with(|p| p.borrow().link.clone())
    }

    /// How generation's time grows with a fall's length and with the falls made at once, in
    /// this page (the benchmark's rows, as `fallgen bench-generate --growth` times them
    /// natively): `{runs}`, 5 by default. The page is busy meanwhile (a few seconds).
    #[wasm_bindgen(js_name = benchGrowth)]
    pub fn bench_growth(&self, options: JsValue) -> js_sys::Promise {
        let runs = js_sys::Reflect::get(&options, &"runs".into()).ok().and_then(|v| v.as_f64());
        let runs = runs.filter(|r| r.is_finite() && *r >= 1.0).map_or(5, |r| r.min(100.0) as usize);
        promise(|ticket| Command::BenchGrowth(runs, ticket))
    }

    /// The CPU time of the page's frames since the last call (and clears it): medians and
    /// 95th percentiles, ms, of the app's own work in a frame (`uiMs`: playback, the panels,
    /// generation steps, the figures' matrices) and of eframe's whole frame on the CPU
    /// (`frameMs`: that, plus tessellation and issuing the draw calls).
    #[wasm_bindgen(js_name = frameCost)]
    pub fn frame_cost(&self) -> JsValue {
        to_js(&FRAME_COSTS.with(|c| std::mem::take(&mut *c.borrow_mut())).summary())
    }

    /// The 24 joints' world positions (metres, Y up) of the body on screen at `t` seconds.
    #[wasm_bindgen(js_name = jointsAt)]
    pub fn joints_at(&self, t: JsValue) -> js_sys::Promise {
        match finite(&t) {
            Some(t) => promise(|ticket| Command::JointsAt(t as f32, ticket)),
            None => refused("jointsAt(seconds): a number"),
        }
    }

    /// The clip on screen as a file: `"glb"`, `"bvh"` or `"npz"`; `{fps, download}` (30 fps,
    /// no download by default). Resolves with the bytes.
    pub fn export(&self, format: JsValue, options: JsValue) -> js_sys::Promise {
        match (format.as_string(), OutArgs::of(options)) {
            (Some(format), Some(o)) => promise(|ticket| Command::Export {
                format,
                fps: o.fps,
                delivery: super::studio::Delivery { ticket: Some(ticket), download: o.download },
            }),
            _ => refused("export(format, {fps, download}): format is \"glb\", \"bvh\" or \"npz\""),
        }
    }

    /// A PNG of the view; `{download}`. Resolves with the bytes.
    pub fn still(&self, options: JsValue) -> js_sys::Promise {
        match OutArgs::of(options) {
            Some(o) => promise(|ticket| {
                Command::Still(super::studio::Delivery { ticket: Some(ticket), download: o.download })
            }),
            None => refused("still({download})"),
        }
    }

    /// A WebM of the whole fall from its first frame, at the speed and camera on screen;
    /// `{download}`. Resolves with the bytes when the fall has played.
    pub fn record(&self, options: JsValue) -> js_sys::Promise {
        match OutArgs::of(options) {
            Some(o) => promise(|ticket| {
                Command::Record(super::studio::Delivery { ticket: Some(ticket), download: o.download })
            }),
            None => refused("record({download})"),
        }
    }

    /// A model made by `fallgen train`: `{name, json (its .json's text), bin (its .bin's
    /// bytes)}`. Resolves with `{model, name}` once it is the model; rejects with the reason
    /// (the model in use stays).
    #[wasm_bindgen(js_name = openModel)]
    pub fn open_model(&self, v: JsValue) -> js_sys::Promise {
        match serde_wasm_bindgen::from_value::<ModelArgs>(v) {
            Ok(m) => {
                let name = m.name.unwrap_or_else(|| "model".into());
                let files = vec![
                    (format!("{name}.json"), m.json.into_bytes()),
                    (format!("{name}.bin"), m.bin.to_vec()),
                ];
                promise(|ticket| Command::OpenModel(files, ticket))
            }
            Err(_) => refused("openModel({name, json, bin}): json is the .json's text, bin the .bin's bytes"),
        }
    }

    /// The labelling's marks and words: `{marks: [frame or null, ...], words: {phase: {group:
    /// word}}}`; false when they are not numbers and strings (an unknown word is a notice).
    pub fn label(&self, v: JsValue) -> bool {
        let Ok(a) = serde_wasm_bindgen::from_value::<LabelArgs>(v) else { return false };
        if a.marks.iter().flatten().any(|f| !f.is_finite() || *f < 0.0) {
            return false;
        }
        let marks = a.marks.iter().map(|m| m.map(|f| f.round() as usize)).collect();
        let words = a
            .words
            .into_iter()
            .flat_map(|(p, g)| g.into_iter().map(move |(g, v)| (p.clone(), g, v)))
            .collect();
        queued(Some(Command::Label { marks, words }))
    }

    #[wasm_bindgen(js_name = markHere)]
    pub fn mark_here(&self, k: JsValue) -> bool {
        queued(finite(&k).filter(|k| *k >= 0.0).map(|k| Command::MarkHere(k.round() as usize)))
    }

    #[wasm_bindgen(js_name = trimToMarks)]
    pub fn trim_to_marks(&self) -> bool {
        queued(Some(Command::TrimToMarks))
    }

    /// Saves the labelled clip into *my falls* (a saved fall opened again is saved over, unless
    /// `{asNew: true}`): resolves with `{id, frames, words}` once this browser keeps it;
    /// rejects with what is missing or why it cannot be kept.
    #[wasm_bindgen(js_name = saveFall)]
    pub fn save_fall(&self, options: JsValue) -> js_sys::Promise {
        let as_new = if options.is_undefined() || options.is_null() {
            Some(false)
        } else {
            serde_wasm_bindgen::from_value::<SaveArgs>(options).ok().map(|a| a.as_new)
        };
        match as_new {
            Some(as_new) => promise(|ticket| Command::SaveFall(ticket, as_new)),
            None => refused("saveFall({asNew})"),
        }
    }

    #[wasm_bindgen(js_name = openFall)]
    pub fn open_fall(&self, id: JsValue) -> bool {
        queued(id.as_string().map(Command::OpenFall))
    }

    #[wasm_bindgen(js_name = deleteFall)]
    pub fn delete_fall(&self, id: JsValue) -> bool {
        queued(id.as_string().map(Command::DeleteFall))
    }

    /// *my falls* as one zip (`my-falls/manifest.json` and an npz a trial): its bytes, and a
    /// download with `{download: true}`.
    #[wasm_bindgen(js_name = downloadFalls)]
    pub fn download_falls(&self, options: JsValue) -> js_sys::Promise {
        match OutArgs::of(options) {
            Some(o) => promise(|ticket| {
                Command::DownloadFalls(super::studio::Delivery { ticket: Some(ticket), download: o.download })
            }),
            None => refused("downloadFalls({download})"),
        }
    }

    #[wasm_bindgen(js_name = useShippedModel)]
    pub fn use_shipped_model(&self) -> bool {
        queued(Some(Command::UseShippedModel))
    }

    #[wasm_bindgen(js_name = setMirror)]
    pub fn set_mirror(&self, on: JsValue) -> bool {
        queued(on.as_bool().map(Command::SetMirror))
    }

    /// How many falls side by side, 1 to 4.
    #[wasm_bindgen(js_name = setVariations)]
    pub fn set_variations(&self, n: JsValue) -> bool {
        queued(finite(&n).filter(|n| *n >= 1.0).map(|n| Command::SetVariations(n.round() as usize)))
    }

    /// Keeps variation `k` (1 and on, left to right after the fall).
    #[wasm_bindgen(js_name = keepVariation)]
    pub fn keep_variation(&self, k: JsValue) -> bool {
        queued(finite(&k).filter(|k| *k >= 1.0).map(|k| Command::KeepVariation(k.round() as usize)))
    }

    /// A promise of the fall's timings, resolved when the fall is on screen.
    pub fn generate(&self, preset: JsValue) -> js_sys::Promise {
        let fragment = preset.as_string().unwrap_or_default();
        js_sys::Promise::new(&mut |resolve, _reject| {
            let ticket = next_ticket();
            WAITING.with(|w| w.borrow_mut().push((ticket, resolve)));
            queue(Command::Generate(fragment.clone(), ticket));
        })
    }
}

/// Installs `window.fallgen` (through the page glue, which keeps it across restarts).
pub fn install(ctx: &egui::Context) {
    CONTEXT.with(|c| *c.borrow_mut() = Some(ctx.clone()));
    super::page::attach(FallgenApi { _private: () }.into());
}
