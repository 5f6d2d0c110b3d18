//! The app on its page: start-up on the canvas, the status line, the address (its fragment and
//! `?inference=`), and the page's events.

use wasm_bindgen::JsCast;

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
        js_api::queue(js_api::Command::SetPreset(location_hash()));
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
