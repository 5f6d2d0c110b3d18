//! Fetches the app's assets (the body files) from its own origin without blocking a frame.

use std::cell::RefCell;
use std::rc::Rc;

use wasm_bindgen::JsCast;
use wasm_bindgen_futures::JsFuture;

use crate::body::{Body, BodyKind};

/// Results that arrived since the last frame.
pub type Inbox = Rc<RefCell<Vec<(BodyKind, Result<Body, String>)>>>;

/// Path of a body file, relative to the page.
pub fn body_url(kind: BodyKind) -> String {
    format!("bodies/{}", kind.file_name())
}

async fn fetch_bytes(url: &str) -> Result<Vec<u8>, String> {
    let window = web_sys::window().ok_or("no window")?;
    let resp = JsFuture::from(window.fetch_with_str(url))
        .await
        .map_err(|e| format!("{url}: could not be fetched ({})", describe(&e)))?;
    let resp: web_sys::Response = resp.dyn_into().map_err(|_| format!("{url}: fetch gave no response"))?;
    if !resp.ok() {
        return Err(format!("{url}: the server answered HTTP {} {}", resp.status(), resp.status_text()));
    }
    let buf = JsFuture::from(resp.array_buffer().map_err(|e| format!("{url}: {}", describe(&e)))?)
        .await
        .map_err(|e| format!("{url}: {}", describe(&e)))?;
    Ok(js_sys::Uint8Array::new(&buf).to_vec())
}

fn describe(e: &wasm_bindgen::JsValue) -> String {
    e.as_string()
        .or_else(|| js_sys::Reflect::get(e, &"message".into()).ok().and_then(|m| m.as_string()))
        .unwrap_or_else(|| format!("{e:?}"))
}

/// Starts loading a body; the result lands in `inbox` and wakes the UI.
pub fn load_body(kind: BodyKind, inbox: Inbox, ctx: egui::Context) {
    wasm_bindgen_futures::spawn_local(async move {
        let url = body_url(kind);
        let result = match fetch_bytes(&url).await {
            Ok(bytes) => Body::from_glb(&url, &bytes).map_err(|e| e.to_string()),
            Err(e) => Err(e),
        };
        inbox.borrow_mut().push((kind, result));
        ctx.request_repaint();
    });
}
