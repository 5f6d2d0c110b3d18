//! `window.fallgen`: a small JavaScript API for automation and embedding. Calls queue commands
//! that the app applies at its next frame; `state()` reads what the app last drew.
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

use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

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

thread_local! {
    static COMMANDS: RefCell<Vec<Command>> = const { RefCell::new(Vec::new()) };
    static STATE: RefCell<String> = RefCell::new("{\"ready\":false}".to_string());
    static CONTEXT: RefCell<Option<egui::Context>> = const { RefCell::new(None) };
    /// `generate()` promises waiting for their fall: ticket -> resolve.
    static WAITING: RefCell<Vec<(u32, js_sys::Function)>> = const { RefCell::new(Vec::new()) };
    static NEXT_TICKET: RefCell<u32> = const { RefCell::new(1) };
    static BACKEND: RefCell<String> = RefCell::new("{}".to_string());
    static FRAMES: RefCell<String> = RefCell::new("null".to_string());
    static LINK: RefCell<String> = const { RefCell::new(String::new()) };
}

/// Resolves the `generate()` promise holding `ticket` with a JSON answer.
pub fn answer(ticket: u32, json: &str) {
    let resolve = WAITING.with(|w| {
        let mut w = w.borrow_mut();
        w.iter().position(|(t, _)| *t == ticket).map(|i| w.remove(i).1)
    });
    if let Some(f) = resolve {
        let _ = f.call1(&JsValue::NULL, &js_sys::JSON::parse(json).unwrap_or(JsValue::NULL));
    }
}

/// What `backend()` returns (a JSON object).
pub fn publish_backend(json: String) {
    BACKEND.with(|b| *b.borrow_mut() = json);
}

/// What `frames()` returns: the clip on screen (a JSON object).
pub fn publish_frames(json: String) {
    FRAMES.with(|b| *b.borrow_mut() = json);
}

fn push(c: Command) {
    COMMANDS.with(|q| q.borrow_mut().push(c));
    CONTEXT.with(|ctx| {
        if let Some(ctx) = ctx.borrow().as_ref() {
            ctx.request_repaint();
        }
    });
}

/// Queues a command from elsewhere in the page (an event listener).
pub fn queue(c: Command) {
    push(c);
}

/// The last link "copy link" made (readable by `lastLink()`, for when the clipboard is not
/// available).
pub fn publish_link(link: String) {
    LINK.with(|l| *l.borrow_mut() = link);
}

/// Commands queued since the last frame.
pub fn take_commands() -> Vec<Command> {
    COMMANDS.with(|q| std::mem::take(&mut *q.borrow_mut()))
}

/// Publishes the state `state()` returns (a JSON object).
pub fn publish_state(json: String) {
    STATE.with(|s| *s.borrow_mut() = json);
}

fn number(v: &JsValue, field: &str) -> Option<f32> {
    js_sys::Reflect::get(v, &field.into()).ok().and_then(|x| x.as_f64()).map(|x| x as f32)
}

fn set(obj: &js_sys::Object, name: &str, f: JsValue) {
    let _ = js_sys::Reflect::set(obj, &name.into(), &f);
}

fn command(obj: &js_sys::Object, name: &str, make: impl Fn(JsValue) -> Option<Command> + 'static) {
    let f = Closure::<dyn Fn(JsValue) -> bool>::new(move |arg: JsValue| match make(arg) {
        Some(c) => {
            push(c);
            true
        }
        None => false,
    });
    set(obj, name, f.into_js_value());
}

/// Installs `window.fallgen`.
pub fn install(ctx: &egui::Context) {
    CONTEXT.with(|c| *c.borrow_mut() = Some(ctx.clone()));
    let obj = js_sys::Object::new();
    let state = Closure::<dyn Fn() -> JsValue>::new(|| {
        STATE.with(|s| js_sys::JSON::parse(&s.borrow()).unwrap_or(JsValue::NULL))
    });
    set(&obj, "state", state.into_js_value());
    command(&obj, "play", |_| Some(Command::Play));
    command(&obj, "pause", |_| Some(Command::Pause));
    command(&obj, "seek", |v| v.as_f64().filter(|x| x.is_finite()).map(|t| Command::Seek(t as f32)));
    command(&obj, "seekFrame", |v| {
        v.as_f64().filter(|x| x.is_finite() && *x >= 0.0).map(|f| Command::SeekFrame(f.round() as usize))
    });
    command(&obj, "setBody", |v| v.as_string().map(Command::SetBody));
    command(&obj, "setCamera", |v| {
        v.is_object().then(|| Command::SetCamera {
            yaw: number(&v, "yaw"),
            pitch: number(&v, "pitch"),
            distance: number(&v, "distance"),
        })
    });
    command(&obj, "setSpeed", |v| {
        v.as_f64().filter(|x| *x > 0.0 && x.is_finite()).map(|s| Command::SetSpeed(s as f32))
    });
    command(&obj, "setLoop", |v| v.as_bool().map(Command::SetLoop));
    command(&obj, "redraw", |_| Some(Command::Redraw));
    command(&obj, "loadTrial", |v| v.as_string().map(Command::LoadTrial));
    command(&obj, "showDemo", |_| Some(Command::ShowDemo));
    // openFile({name: "fall.bvh", bytes: Uint8Array})
    command(&obj, "openFile", |v| {
        let name = js_sys::Reflect::get(&v, &"name".into()).ok()?.as_string()?;
        let bytes = js_sys::Reflect::get(&v, &"bytes".into()).ok()?;
        let bytes = bytes.dyn_into::<js_sys::Uint8Array>().ok()?.to_vec();
        Some(Command::OpenBytes(name, bytes))
    });
    command(&obj, "setPreset", |v| v.as_string().map(Command::SetPreset));
    command(&obj, "reroll", |_| Some(Command::Reroll));
    command(&obj, "surprise", |_| Some(Command::Surprise));
    command(&obj, "copyLink", |_| Some(Command::CopyLink));
    command(&obj, "setInference", |v| v.as_string().map(Command::SetInference));
    // setLock({phase: 0, locked: true})
    command(&obj, "setLock", |v| {
        let phase = number(&v, "phase")?;
        let locked = js_sys::Reflect::get(&v, &"locked".into()).ok()?.as_bool()?;
        (phase >= 0.0).then_some(Command::SetLock(phase as usize, locked))
    });
    let get_preset = Closure::<dyn Fn() -> JsValue>::new(|| {
        STATE.with(|s| {
            js_sys::JSON::parse(&s.borrow())
                .ok()
                .and_then(|st| js_sys::Reflect::get(&st, &"preset".into()).ok())
                .unwrap_or(JsValue::NULL)
        })
    });
    set(&obj, "getPreset", get_preset.into_js_value());
    let backend = Closure::<dyn Fn() -> JsValue>::new(|| {
        BACKEND.with(|b| js_sys::JSON::parse(&b.borrow()).unwrap_or(JsValue::NULL))
    });
    set(&obj, "backend", backend.into_js_value());
    let frames = Closure::<dyn Fn() -> JsValue>::new(|| {
        FRAMES.with(|b| js_sys::JSON::parse(&b.borrow()).unwrap_or(JsValue::NULL))
    });
    set(&obj, "frames", frames.into_js_value());
    let link = Closure::<dyn Fn() -> JsValue>::new(|| LINK.with(|l| JsValue::from_str(&l.borrow())));
    set(&obj, "lastLink", link.into_js_value());
    // generate(preset) -> Promise of the timings, resolved when the fall is on screen.
    let generate = Closure::<dyn Fn(JsValue) -> js_sys::Promise>::new(|v: JsValue| {
        let fragment = v.as_string().unwrap_or_default();
        js_sys::Promise::new(&mut |resolve, _reject| {
            let ticket = NEXT_TICKET.with(|n| {
                let t = *n.borrow();
                *n.borrow_mut() = t + 1;
                t
            });
            WAITING.with(|w| w.borrow_mut().push((ticket, resolve)));
            push(Command::Generate(fragment.clone(), ticket));
        })
    });
    set(&obj, "generate", generate.into_js_value());
    if let Some(w) = web_sys::window() {
        let _ = js_sys::Reflect::set(w.unchecked_ref(), &"fallgen".into(), &obj);
    }
}
