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
//!                        //  webgpu: {adapter: "...", software: true} or null}
//! fallgen.setInference("webgpu");  // or "cpu", "auto": where the model runs
//! fallgen.reroll(); fallgen.surprise(); fallgen.setLock({phase: 0, locked: true});
//! fallgen.copyLink(); fallgen.lastLink();
//! fallgen.frames();      // the fall on screen: {fps, trans: [[x,y,z]...], rotations: [[[x,y,z,w] x24]...]}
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
    /// `generate()` promises waiting for their fall: ticket -> resolve.
    static WAITING: RefCell<Vec<(u32, js_sys::Function)>> = const { RefCell::new(Vec::new()) };
    static NEXT_TICKET: RefCell<u32> = const { RefCell::new(1) };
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

    /// A promise of the fall's timings, resolved when the fall is on screen.
    pub fn generate(&self, preset: JsValue) -> js_sys::Promise {
        let fragment = preset.as_string().unwrap_or_default();
        js_sys::Promise::new(&mut |resolve, _reject| {
            let ticket = NEXT_TICKET.with(|n| {
                let t = *n.borrow();
                *n.borrow_mut() = t + 1;
                t
            });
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
