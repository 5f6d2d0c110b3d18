//! Fetches the app's assets (bodies, the dataset) from its own origin and reads files the user
//! opens, without blocking a frame: results land in an inbox the app drains each frame.

use std::cell::RefCell;
use std::rc::Rc;

use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use wasm_bindgen_futures::JsFuture;

use crate::dataset::{DatasetError, Manifest, TrialEntry};
use crate::motion::body::{Body, BodyKind};
use crate::motion::formats::Opened;
use crate::vae::weights::{APP_MODEL, READER};

/// What can go wrong loading: the request, or what came back. The page shows it with its
/// causes (`crate::error::report`).
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error("{url}: {what}")]
    Fetch { url: String, what: String },
    #[error("{name}: could not be read ({what})")]
    Read { name: String, what: String },
    #[error("{url}: not text")]
    NotText { url: String },
    #[error("{url}: not a dataset manifest")]
    Manifest {
        url: String,
        #[source]
        source: serde_json::Error,
    },
    #[error(transparent)]
    Body(#[from] crate::motion::body::BodyError),
    #[error(transparent)]
    Format(#[from] crate::motion::formats::FormatError),
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    #[error(transparent)]
    Vae(#[from] crate::vae::VaeError),
}

/// Something that finished loading.
pub enum Arrival {
    Body(BodyKind, Box<Result<Body, LoadError>>),
    Manifest(Result<Manifest, LoadError>),
    /// A clip to play (a dataset trial or a file the user opened), with what reading it found.
    Clip(Result<Opened, LoadError>),
    /// The model's weights, loaded and checked.
    Weights(Box<Result<crate::vae::weights::Weights, LoadError>>),
    /// The critic that reads each generated phase (after the weights: the first fall does not
    /// wait for it).
    Critic(Box<Result<crate::vae::critic::CriticWeights, LoadError>>),
    /// A model the person opened (and the `openModel()` call that opened it, if any).
    OwnModel(Box<Result<super::models::OwnModel, String>>, Option<u32>),
    /// The model a link names, from this browser's store (`None`: not kept here).
    KeptModel(String, Box<Result<Option<super::models::OwnModel>, String>>),
    /// The person's saved falls from this browser, and why some could not be read.
    Falls(Result<(Vec<super::labelling::SavedFall>, Vec<String>), String>),
    /// Something to tell the person.
    Notice(String),
}

pub type Inbox = Rc<RefCell<Vec<Arrival>>>;

/// Path of a body file, relative to the page.
pub fn body_url(kind: BodyKind) -> String {
    format!("bodies/{}", kind.file_name())
}

pub const DATASET: &str = "dataset";

async fn fetch_bytes(url: &str) -> Result<Vec<u8>, LoadError> {
    finish_fetch(url, start_fetch(url)).await
}

/// Asks for `url` now (a Rust future would wait to be polled): files wanted together are
/// then fetched at once, not one after another.
fn start_fetch(url: &str) -> Option<JsFuture> {
    web_sys::window().map(|w| JsFuture::from(w.fetch_with_str(url)))
}

/// The bytes of a fetch [`start_fetch`] began.
async fn finish_fetch(url: &str, started: Option<JsFuture>) -> Result<Vec<u8>, LoadError> {
    let fail = |what: String| LoadError::Fetch { url: url.to_string(), what };
    let resp = started
        .ok_or_else(|| fail("no window".into()))?
        .await
        .map_err(|e| fail(format!("could not be fetched ({})", describe(&e))))?;
    let resp: web_sys::Response = resp.dyn_into().map_err(|_| fail("fetch gave no response".into()))?;
    if !resp.ok() {
        return Err(fail(format!("the server answered HTTP {} {}", resp.status(), resp.status_text())));
    }
    let buf = JsFuture::from(resp.array_buffer().map_err(|e| fail(describe(&e)))?)
        .await
        .map_err(|e| fail(describe(&e)))?;
    Ok(js_sys::Uint8Array::new(&buf).to_vec())
}

fn describe(e: &JsValue) -> String {
    e.as_string()
        .or_else(|| js_sys::Reflect::get(e, &"message".into()).ok().and_then(|m| m.as_string()))
        .unwrap_or_else(|| format!("{e:?}"))
}

pub(super) fn deliver(inbox: &Inbox, ctx: &egui::Context, a: Arrival) {
    inbox.borrow_mut().push(a);
    ctx.request_repaint();
}

/// Who is asked to repaint when a load started by [`load_body`] or [`load_weights`] lands: the
/// app's context, or for the loads started before eframe ([`start_early`]) a slot the app
/// fills as it starts.
#[derive(Clone, Default)]
pub struct Wake(Rc<RefCell<Option<egui::Context>>>);

impl From<egui::Context> for Wake {
    fn from(ctx: egui::Context) -> Wake {
        Wake(Rc::new(RefCell::new(Some(ctx))))
    }
}

impl Wake {
    fn deliver(&self, inbox: &Inbox, a: Arrival) {
        inbox.borrow_mut().push(a);
        if let Some(ctx) = self.0.borrow().as_ref() {
            ctx.request_repaint();
        }
    }
}

/// The loads the page starts before eframe: on a software WebGL2 renderer eframe's start takes
/// half a second (the context and egui's shaders), and the body and the model can be read in it,
/// so that the first frame already has what the first fall needs.
pub struct Early {
    pub inbox: Inbox,
    wake: Wake,
    /// The body asked for.
    pub body: BodyKind,
    /// The shipped critic, when the shipped model was asked for (a link to a kept model loads
    /// that one instead, once the app is up).
    pub critic: Option<PendingCritic>,
}

impl Early {
    /// The app is up: what lands from now on asks it to repaint (and what landed already is
    /// read in its first frame).
    pub fn attach(&self, ctx: &egui::Context) {
        *self.wake.0.borrow_mut() = Some(ctx.clone());
    }
}

thread_local! {
    static EARLY: RefCell<Option<Early>> = const { RefCell::new(None) };
}

/// Starts loading `body` and, when `weights`, the shipped model and critic, for the app that
/// [`take_early`] hands them to.
pub fn start_early(body: BodyKind, weights: bool) {
    let (inbox, wake) = (Inbox::default(), Wake::default());
    load_body(body, inbox.clone(), wake.clone());
    let critic = weights.then(|| load_weights(inbox.clone(), wake.clone()));
    EARLY.with(|e| *e.borrow_mut() = Some(Early { inbox, wake, body, critic }));
}

/// The loads [`start_early`] started, once.
pub fn take_early() -> Option<Early> {
    EARLY.with(|e| e.borrow_mut().take())
}

pub fn load_body(kind: BodyKind, inbox: Inbox, wake: Wake) {
    wasm_bindgen_futures::spawn_local(async move {
        let url = body_url(kind);
        let result = match fetch_bytes(&url).await {
            Ok(bytes) => Body::from_glb(&url, &bytes).map_err(LoadError::from),
            Err(e) => Err(e),
        };
        // Read (the app takes it in its next frame: the `body` mark).
        super::generator::mark("body-read");
        wake.deliver(&inbox, Arrival::Body(kind, Box::new(result)));
    });
}

pub fn load_manifest(inbox: Inbox, ctx: egui::Context) {
    wasm_bindgen_futures::spawn_local(async move {
        let url = format!("{DATASET}/manifest.json");
        let result = fetch_bytes(&url).await.and_then(|b| {
            serde_json::from_slice::<Manifest>(&b)
                .map_err(|source| LoadError::Manifest { url: url.clone(), source })
        });
        deliver(&inbox, &ctx, Arrival::Manifest(result));
    });
}

/// A weights pair (`NAME.json` and `NAME.bin`) from the page's origin, both halves asked for
/// at once.
struct PairFetch {
    json_name: String,
    bin_name: String,
    json: Option<JsFuture>,
    bin: Option<JsFuture>,
}

impl PairFetch {
    fn start(name: &str) -> PairFetch {
        let (json_name, bin_name) = (format!("{name}.json"), format!("{name}.bin"));
        PairFetch { json: start_fetch(&json_name), bin: start_fetch(&bin_name), json_name, bin_name }
    }

    async fn finish(self) -> Result<crate::vae::weights::Pair, LoadError> {
        let json = finish_fetch(&self.json_name, self.json).await?;
        let json = String::from_utf8(json).map_err(|_| LoadError::NotText { url: self.json_name.clone() })?;
        let bin = finish_fetch(&self.bin_name, self.bin).await?;
        Ok(crate::vae::weights::Pair { json_name: self.json_name, json, bin_name: self.bin_name, bin })
    }
}

/// How a model is read from its pair: the metadata's name and text, the record's name and
/// bytes, the device (`Weights::from_bytes`, `CriticWeights::from_bytes`).
type ReadPair<T> = fn(&str, &str, &str, Vec<u8>, &burn::prelude::Device) -> Result<T, crate::vae::VaeError>;

/// A weights pair from the page's origin (its fetches already under way), read by `read`.
async fn fetch_model<T>(fetch: PairFetch, read: ReadPair<T>) -> Result<T, LoadError> {
    let f = fetch.finish().await?;
    Ok(read(&f.json_name, &f.json, &f.bin_name, f.bin, &burn::prelude::Device::flex())?)
}

/// The model: its files and the critic's asked for at once (index.html preloads the model's);
/// the critic is read when the app asks ([`PendingCritic::read`]), so the first fall does not
/// wait for it.
pub fn load_weights(inbox: Inbox, wake: Wake) -> PendingCritic {
    let model = PairFetch::start(APP_MODEL);
    let critic = PendingCritic(PairFetch::start(READER));
    wasm_bindgen_futures::spawn_local(async move {
        read_model(model, &inbox, &wake).await;
    });
    critic
}

/// The model, then the critic once the model is in (when no first fall waits on them: the
/// app's critic slot is only filled over a model).
pub fn load_weights_then_critic(inbox: Inbox, wake: Wake) {
    let model = PairFetch::start(APP_MODEL);
    let critic = PendingCritic(PairFetch::start(READER));
    wasm_bindgen_futures::spawn_local(async move {
        if read_model(model, &inbox, &wake).await {
            critic.read(inbox, wake);
        }
    });
}

/// Reads the model and hands it to the app; whether it could be read.
async fn read_model(model: PairFetch, inbox: &Inbox, wake: &Wake) -> bool {
    let result = fetch_model(model, crate::vae::weights::Weights::from_bytes).await;
    super::generator::mark("model-read");
    let ok = result.is_ok();
    wake.deliver(inbox, Arrival::Weights(Box::new(result)));
    ok
}

/// The critic's pair, asked for with the model's and read when the app wants it (the model
/// in and the first fall on screen, or at once for a score that picks the best of several
/// candidates): reading it costs the main thread time that the first fall need not wait for.
pub struct PendingCritic(PairFetch);

impl PendingCritic {
    pub fn read(self, inbox: Inbox, wake: Wake) {
        wasm_bindgen_futures::spawn_local(async move {
            let critic = fetch_model(self.0, crate::vae::critic::CriticWeights::from_bytes).await;
            super::generator::mark("critic-read");
            wake.deliver(&inbox, Arrival::Critic(Box::new(critic)));
        });
    }
}

pub fn load_trial(entry: TrialEntry, inbox: Inbox, ctx: egui::Context) {
    wasm_bindgen_futures::spawn_local(async move {
        let url = format!("{DATASET}/{}", entry.file);
        let o = crate::score::ontology::Ontology::falls();
        let result = match fetch_bytes(&url).await {
            Ok(b) => crate::dataset::trial_clip(&o, &entry, &url, &b)
                .map(|clip| Opened { clip, notes: Vec::new() })
                .map_err(LoadError::from),
            Err(e) => Err(e),
        };
        deliver(&inbox, &ctx, Arrival::Clip(result));
    });
}

/// Reads a file the user gave (picker or drop) as motion.
pub fn open_bytes(name: &str, bytes: &[u8]) -> Result<Opened, LoadError> {
    // The test build's deliberately failing input: proves the page outlives a panic.
    #[cfg(feature = "test-hooks")]
    if name.ends_with(".panic") {
        panic!("a deliberate panic of the test build, opening {name}");
    }
    let opened = crate::motion::formats::open_motion(name, bytes, None)?;
    super::page::keep(super::page::Kept::File(name, bytes));
    Ok(opened)
}

/// Reads files dropped on the page together (a model's pair, or motion files).
pub fn open_dropped(files: Vec<egui::DroppedFileHandle>, inbox: Inbox, ctx: egui::Context) {
    wasm_bindgen_futures::spawn_local(async move {
        let mut read = Vec::new();
        for file in files {
            let name = file.path().display().to_string();
            match file.bytes_async().await {
                Ok(bytes) => read.push((name, bytes.to_vec())),
                Err(e) => {
                    deliver(&inbox, &ctx, Arrival::Clip(Err(LoadError::Read { name, what: e.to_string() })));
                }
            }
        }
        super::models::open_files(read, &inbox, &ctx, None);
    });
}

fn file_input() -> Option<web_sys::HtmlInputElement> {
    web_sys::window()?.document()?.get_element_by_id("fallgen_open")?.dyn_into().ok()
}

/// Listens on the page's hidden file input (`#fallgen_open`).
pub fn install_file_input(inbox: Inbox, ctx: egui::Context) {
    let Some(input) = file_input() else { return };
    let target = input.clone();
    let on_change = Closure::<dyn Fn()>::new(move || {
        let Some(files) = target.files() else { return };
        let chosen: Vec<web_sys::File> = (0..files.length()).filter_map(|i| files.get(i)).collect();
        let (inbox, ctx) = (inbox.clone(), ctx.clone());
        // Read together: two files chosen at once may be a model's pair.
        wasm_bindgen_futures::spawn_local(async move {
            let mut read = Vec::new();
            for file in chosen {
                let name = file.name();
                match JsFuture::from(file.array_buffer()).await {
                    Ok(buf) => read.push((name, js_sys::Uint8Array::new(&buf).to_vec())),
                    Err(e) => {
                        deliver(
                            &inbox,
                            &ctx,
                            Arrival::Clip(Err(LoadError::Read { name, what: describe(&e) })),
                        );
                    }
                }
            }
            super::models::open_files(read, &inbox, &ctx, None);
        });
        // The same file chosen again is a change too.
        target.set_value("");
    });
    input.set_onchange(Some(on_change.as_ref().unchecked_ref()));
    on_change.forget();
}

/// Opens the browser's file picker.
pub fn pick_file() {
    if let Some(input) = file_input() {
        input.click();
    }
}
