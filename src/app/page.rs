//! The app on its page: start-up on the canvas, the status line, the address (its fragment and
//! `?inference=`), the page's events, and what the page glue (`www/page.js`) needs to start
//! the app again after a panic.
//!
//! Why a restart and not a guard around each reader: on `wasm32-unknown-unknown` a panic aborts
//! (stable Rust has no unwinding there), and after the trap the instance's memory can hold
//! half-made state (a `RefCell` left borrowed, a collection half written), so nothing in it can
//! be trusted to go on. The panic hook tells the page glue; the glue answers the calls in
//! flight, starts a fresh instance on a fresh canvas from the same address, and shows again
//! what this instance said was on screen ([`keep`]). The person's work lives in the address
//! and in the glue, never only in the instance that failed.

use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};

use wasm_bindgen::{JsCast, JsValue};

use super::{FallgenApp, Inference, js_api, viewport};

/// `?inference=cpu|webgpu|auto` in the page's address: where the model runs (not part of a
/// preset: it says what the visitor's machine should do, not what the fall is).
pub(super) fn inference_from_query() -> (Inference, Option<String>) {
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

/// The page's fragment (with its `#`).
pub(super) fn location_hash() -> String {
    web_sys::window().and_then(|w| w.location().hash().ok()).unwrap_or_default()
}

/// A link pasted into the address bar, or a fragment edited by hand, applies at once.
pub(super) fn install_hash_listener() {
    let Some(w) = web_sys::window() else { return };
    let f = wasm_bindgen::closure::Closure::<dyn Fn()>::new(|| {
        if !panicked() {
            js_api::queue(js_api::Command::SetPreset(location_hash()));
        }
    });
    let _ = w.add_event_listener_with_callback("hashchange", f.as_ref().unchecked_ref());
    f.forget();
}

pub(super) fn set_status(text: &str) {
    let el = web_sys::window().and_then(|w| w.document()).and_then(|d| d.get_element_by_id("status"));
    if let Some(el) = el {
        el.set_text_content(Some(text));
        let _ = el.set_attribute("class", if text.is_empty() { "hidden" } else { "error" });
    }
}

/// Set once this instance has panicked: its listeners do nothing from then on.
static PANICKED: AtomicBool = AtomicBool::new(false);

/// Which start of the app on this page this instance is (the glue's `fallgenGeneration`), so
/// the glue can tell this instance's panic from an older one's.
static GENERATION: AtomicU32 = AtomicU32::new(0);

pub(super) fn panicked() -> bool {
    PANICKED.load(Ordering::Relaxed)
}

/// A function the page glue defines on `window`, if it does.
fn glue(name: &str) -> Option<js_sys::Function> {
    let w = web_sys::window()?;
    js_sys::Reflect::get(&w, &name.into()).ok()?.dyn_into().ok()
}

/// Tells the page glue the first fall is on screen: the offline cache may fill now.
pub(super) fn first_fall_shown() {
    if let Some(f) = glue("fallgenFirstFall") {
        let _ = f.call0(&JsValue::NULL);
    }
}

/// What is on screen, for the page glue to show again after a restart (a generated fall
/// needs nothing: the address makes it again).
pub(super) enum Kept<'a> {
    Generated,
    Demo,
    Trial(&'a str),
    File(&'a str, &'a [u8]),
}

/// Tells the page glue what is on screen.
pub(super) fn keep(what: Kept) {
    let Some(f) = glue("fallgenKeep") else { return };
    let o = js_sys::Object::new();
    let set = |k: &str, v: &JsValue| {
        let _ = js_sys::Reflect::set(&o, &k.into(), v);
    };
    let kind = match what {
        Kept::Generated => "generated",
        Kept::Demo => "demo",
        Kept::Trial(name) => {
            set("name", &name.into());
            "trial"
        }
        Kept::File(name, bytes) => {
            set("name", &name.into());
            set("bytes", &js_sys::Uint8Array::from(bytes).into());
            "file"
        }
    };
    set("kind", &kind.into());
    let _ = f.call1(&JsValue::NULL, &o);
}

/// Why the page glue started this instance, if it did: the panic that stopped the last one.
pub(super) fn restart_reason() -> Option<String> {
    let w = web_sys::window()?;
    js_sys::Reflect::get(&w, &"fallgenRestarted".into()).ok()?.as_string()
}

/// Hands `api` (`window.fallgen`) to the page glue, which keeps one `window.fallgen` across
/// restarts; without the glue it is `window.fallgen` itself.
pub(super) fn attach(api: JsValue) {
    match glue("fallgenAttach") {
        Some(f) => {
            let _ = f.call1(&JsValue::NULL, &api);
        }
        None => {
            if let Some(w) = web_sys::window() {
                let _ = js_sys::Reflect::set(&w, &"fallgen".into(), &api);
            }
        }
    }
}

/// The panic hook: the page glue is told (it restarts the app once this instance has trapped).
/// eframe's runner, which chains this hook, writes the message and the stack to the console.
fn on_panic(info: &std::panic::PanicHookInfo) {
    if PANICKED.swap(true, Ordering::Relaxed) {
        return;
    }
    if let Some(f) = glue("fallgenPanicked") {
        let message = info.to_string();
        let _ = f.call2(&JsValue::NULL, &message.into(), &GENERATION.load(Ordering::Relaxed).into());
    }
}

/// The id of the page's canvas (www/index.html).
pub(super) const CANVAS_ID: &str = "fallgen_canvas";

/// Starts the app on the page's `#fallgen_canvas`.
pub fn start() {
    // The wasm runs: what comes before eframe's start is the download and the compile.
    super::generator::mark("wasm");
    let generation = web_sys::window()
        .and_then(|w| js_sys::Reflect::get(&w, &"fallgenGeneration".into()).ok())
        .and_then(|g| g.as_f64())
        .unwrap_or(0.0);
    GENERATION.store(generation as u32, Ordering::Relaxed);
    // Before eframe's runner, which chains whatever hook is set when it starts.
    std::panic::set_hook(Box::new(on_panic));
    let _ = eframe::WebLogger::init(log::LevelFilter::Warn);
    // The body and the model the link asks for are read while eframe starts (the app takes
    // them over: `loader::take_early`).
    {
        let o = crate::score::ontology::Ontology::falls();
        let (preset, _) = crate::score::preset::Preset::parse_over(
            &crate::score::preset::Preset::default_for(&o),
            &o,
            &crate::score::preset::Limits::default(),
            &location_hash(),
        );
        super::loader::start_early(preset.body, preset.model.is_none());
    }
    wasm_bindgen_futures::spawn_local(async {
        let canvas = web_sys::window()
            .and_then(|w| w.document())
            .and_then(|d| d.get_element_by_id(CANVAS_ID))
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
