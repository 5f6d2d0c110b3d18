//! The person's own models: a weights pair made by `fallgen train`, opened in the page (picker,
//! drop or the API), its ontology made the score's menus, kept in IndexedDB for offline use
//! (through the page glue's `fallgenModels`), named in the link, and the way back to the
//! shipped model.

use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use wasm_bindgen_futures::JsFuture;

use super::loader::{self, Arrival, Inbox, LoadError};
use super::{FallgenApp, generator, js_api};
use crate::score::ontology::Ontology;
use crate::score::preset::Preset;
use crate::vae::weights::Weights;

#[wasm_bindgen]
extern "C" {
    #[wasm_bindgen(js_namespace = fallgenModels, js_name = put, catch)]
    fn store_put(id: &str, record: &JsValue) -> Result<js_sys::Promise, JsValue>;
    #[wasm_bindgen(js_namespace = fallgenModels, js_name = get, catch)]
    fn store_get(id: &str) -> Result<js_sys::Promise, JsValue>;
}

/// A model the person opened: its weights, its id in links, its name, and its files' bytes
/// (to keep).
pub struct OwnModel {
    pub id: String,
    pub name: String,
    pub weights: Weights,
    json: String,
    bin: Vec<u8>,
}

/// A model's id in links: from its files' contents, so the same pair always has the same id.
pub fn model_id(json: &str, bin: &[u8]) -> String {
    let mut all = json.as_bytes().to_vec();
    all.extend_from_slice(bin);
    format!("own-{}", &crate::vae::weights::fnv(&all)[..8])
}

/// Reads a weights pair the person gave: `json_name` / `bin_name` name them in errors.
pub fn read_own(json_name: &str, json: &[u8], bin_name: &str, bin: Vec<u8>) -> Result<OwnModel, LoadError> {
    let json =
        String::from_utf8(json.to_vec()).map_err(|_| LoadError::NotText { url: json_name.to_string() })?;
    let weights = Weights::from_bytes_any_ontology(
        json_name,
        &json,
        bin_name,
        bin.clone(),
        &burn::prelude::Device::flex(),
    )?;
    let name = json_name.rsplit('/').next().unwrap_or(json_name).trim_end_matches(".json").to_string();
    Ok(OwnModel { id: model_id(&json, &bin), name, weights, json, bin })
}

/// Of files given together, the weights pair (one `.json` and one `.bin`), if they are one.
pub fn pair_of(files: &[(String, Vec<u8>)]) -> Option<Result<(usize, usize), String>> {
    let json: Vec<usize> =
        (0..files.len()).filter(|&i| files[i].0.to_ascii_lowercase().ends_with(".json")).collect();
    let bin: Vec<usize> =
        (0..files.len()).filter(|&i| files[i].0.to_ascii_lowercase().ends_with(".bin")).collect();
    match (json.as_slice(), bin.as_slice()) {
        ([], []) => None,
        ([j], [b]) => Some(Ok((*j, *b))),
        _ => Some(Err(format!(
            "a model is two files, its .json and its .bin, opened together ({} given: {})",
            files.len(),
            files.iter().map(|f| f.0.as_str()).collect::<Vec<_>>().join(", ")
        ))),
    }
}

/// Files given together (picker or drop): a weights pair becomes the model, anything else is
/// motion, each file on its own.
pub fn open_files(files: Vec<(String, Vec<u8>)>, inbox: &Inbox, ctx: &egui::Context, ticket: Option<u32>) {
    match pair_of(&files) {
        None => {
            for (name, bytes) in files {
                loader::deliver(inbox, ctx, Arrival::Clip(loader::open_bytes(&name, &bytes)));
            }
        }
        Some(Err(e)) => loader::deliver(inbox, ctx, Arrival::OwnModel(Box::new(Err(e)), ticket)),
        Some(Ok((j, b))) => {
            let (json_name, json) = &files[j];
            let (bin_name, bin) = &files[b];
            let result =
                read_own(json_name, json, bin_name, bin.clone()).map_err(|e| crate::error::report(&e));
            loader::deliver(inbox, ctx, Arrival::OwnModel(Box::new(result), ticket));
        }
    }
}

/// Keeps a model's files in IndexedDB under its id; says why not when it cannot.
async fn keep(id: &str, name: &str, json: &str, bin: &[u8]) -> Result<(), String> {
    let record = js_sys::Object::new();
    let set = |k: &str, v: &JsValue| js_sys::Reflect::set(&record, &JsValue::from_str(k), v).map(|_| ());
    set("name", &JsValue::from_str(name))
        .and_then(|()| set("json", &JsValue::from_str(json)))
        .and_then(|()| set("bin", &js_sys::Uint8Array::from(bin).into()))
        .map_err(|e| format!("{e:?}"))?;
    let p = store_put(id, &record).map_err(|e| describe(&e))?;
    JsFuture::from(p).await.map(|_| ()).map_err(|e| describe(&e))
}

fn describe(e: &JsValue) -> String {
    e.dyn_ref::<js_sys::Error>().map_or_else(|| format!("{e:?}"), |e| String::from(e.message()))
}

/// A kept model by its id: `Ok(None)` when this browser does not keep it.
async fn kept(id: &str) -> Result<Option<OwnModel>, String> {
    let p = store_get(id).map_err(|e| describe(&e))?;
    let record = JsFuture::from(p).await.map_err(|e| describe(&e))?;
    if record.is_undefined() || record.is_null() {
        return Ok(None);
    }
    let get = |k: &str| js_sys::Reflect::get(&record, &JsValue::from_str(k)).unwrap_or(JsValue::UNDEFINED);
    let (name, json, bin) = (get("name").as_string(), get("json").as_string(), get("bin"));
    let (Some(name), Some(json)) = (name, json) else {
        return Err(format!("the kept model '{id}' is damaged"));
    };
    let bin = bin
        .dyn_into::<js_sys::Uint8Array>()
        .map_err(|_| format!("the kept model '{id}' is damaged"))?
        .to_vec();
    read_own(&format!("{name}.json"), json.as_bytes(), &format!("{name}.bin"), bin)
        .map(Some)
        .map_err(|e| crate::error::report(&e))
}

/// Loads the kept model `id` at start-up (a link that names it); the shipped model when it is
/// not kept here or cannot be read, with the reason.
pub fn load_kept(id: String, inbox: Inbox, ctx: egui::Context) {
    wasm_bindgen_futures::spawn_local(async move {
        let result = kept(&id).await;
        let found = matches!(result, Ok(Some(_)));
        loader::deliver(&inbox, &ctx, Arrival::KeptModel(id, Box::new(result)));
        if !found {
            loader::load_weights_then_critic(inbox, ctx.into());
        }
    });
}

impl FallgenApp {
    /// Makes `w` the model: its ontology the score's, the preset read again over it (what it
    /// cannot hold is named), the critic kept only when it reads the same words.
    pub(super) fn install_model(&mut self, w: Weights, id: Option<String>) {
        let ontology = w.meta.ontology.clone();
        let pending = self.pending_fragment.take();
        let reread = pending.is_some();
        let fragment = pending.unwrap_or_else(|| self.preset.fragment(&self.ontology));
        let critic = self.generator.as_mut().and_then(generator::Generator::take_critic);
        if reread || ontology != self.ontology || self.preset.model != id {
            let (mut p, notices) =
                Preset::parse_over(&Preset::default_for(&ontology), &ontology, &self.limits, &fragment);
            p.model = id.clone();
            self.preset = p;
            self.locks = vec![false; ontology.phases.len()];
            let dropped: Vec<String> = notices.into_iter().filter(|n| !n.starts_with("model")).collect();
            if !dropped.is_empty() {
                self.notices.push(format!("The model's words: {}.", dropped.join("; ")));
            }
        }
        let same_words = ontology == Ontology::falls();
        self.ontology = ontology;
        let mut g = generator::Generator::new(w);
        if let (Some(c), true) = (critic, same_words) {
            g.set_critic(c);
        }
        self.generator = Some(g);
        self.model_error = None;
        self.readings.clear();
        self.variations_key = None;
        self.place_model();
        self.publish_backend();
    }

    /// A model the person opened arrived (or could not be read: the model on screen stays).
    pub(super) fn receive_own(&mut self, result: Result<OwnModel, String>, ticket: Option<u32>) {
        match result {
            Ok(m) => {
                let answer = serde_json::json!({ "model": m.id, "name": m.name });
                let (inbox, ctx) = (self.inbox.clone(), self.egui_ctx.clone());
                self.own_model = Some(m.name.clone());
                self.notices.push(format!(
                    "Your model '{}' is open: the score's words are its own. It is kept in this browser for offline use; the link names it ({}).",
                    m.name, m.id
                ));
                let OwnModel { id, name, weights, json, bin } = m;
                self.install_model(weights, Some(id.clone()));
                self.start_run(None);
                wasm_bindgen_futures::spawn_local(async move {
                    if let Err(e) = keep(&id, &name, &json, &bin).await {
                        inbox.borrow_mut().push(Arrival::Notice(format!(
                            "Your model could not be kept for offline use ({e}); it works until the page closes."
                        )));
                        ctx.request_repaint();
                    }
                });
                if let Some(t) = ticket {
                    js_api::resolve_with(t, &answer);
                }
            }
            Err(e) => {
                self.notices.push(format!("That model cannot be opened: {e}. The model in use stays."));
                if let Some(t) = ticket {
                    js_api::reject(t, &e);
                }
            }
        }
    }

    /// The model a link names arrived from this browser's store, or was not there.
    pub(super) fn receive_kept(&mut self, id: String, result: Result<Option<OwnModel>, String>) {
        match result {
            Ok(Some(m)) => {
                self.own_model = Some(m.name.clone());
                self.install_model(m.weights, Some(id));
                self.after_model_arrived();
            }
            Ok(None) | Err(_) => {
                let why = match result {
                    Err(e) => e,
                    _ => "this browser does not keep it".to_string(),
                };
                self.notices.push(format!(
                    "The link's fall needs the model '{id}' ({why}): open its .json and .bin together (Studio, open model…). Until then the shipped model makes the fall."
                ));
                // The link's words are read over the shipped model's when it arrives.
                if let Some(f) = self.pending_fragment.as_mut() {
                    *f = f.split('&').filter(|p| !p.starts_with("model=")).collect::<Vec<_>>().join("&");
                }
                self.preset.model = None;
            }
        }
    }

    /// Back to the model that ships with the page.
    pub(super) fn use_shipped_model(&mut self) {
        if self.preset.model.is_none() {
            return;
        }
        self.preset.model = None;
        self.own_model = None;
        self.pending_fragment = Some(self.preset.fragment(&self.ontology));
        self.generator = None;
        loader::load_weights_then_critic(self.inbox.clone(), self.egui_ctx.clone().into());
    }
}
