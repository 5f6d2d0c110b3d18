//! Labelling an opened clip as a trial of *my falls*: the marks where each phase begins and the
//! last one ends, the words of each phase, trimming, saving into this browser's IndexedDB
//! (through the page glue's `fallgenFalls`), the saved falls, and their download as one zip
//! that `fallgen dataset add` reads.

use egui::RichText;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use wasm_bindgen_futures::JsFuture;

use super::loader::{self, Arrival, Inbox};
use super::{FallgenApp, js_api, studio, timeline};
use crate::dataset::{TrialEntry, mine};
use crate::motion::clip::{Clip, ClipSource};
use crate::motion::formats::Opened;
use crate::score::ontology::Ontology;

#[wasm_bindgen]
extern "C" {
    #[wasm_bindgen(js_namespace = fallgenFalls, js_name = put, catch)]
    fn store_put(id: &str, record: &JsValue) -> Result<js_sys::Promise, JsValue>;
    #[wasm_bindgen(js_namespace = fallgenFalls, js_name = all, catch)]
    fn store_all() -> Result<js_sys::Promise, JsValue>;
    #[wasm_bindgen(js_namespace = fallgenFalls, js_name = remove, catch)]
    fn store_remove(id: &str) -> Result<js_sys::Promise, JsValue>;
}

/// What the download of *my falls* is called.
pub const BUNDLE_NAME: &str = "my-falls.zip";

/// One fall the person saved: its manifest row (as `fallgen dataset add` reads it), its npz,
/// the file it was cut from, and its id in the store.
#[derive(Clone, Debug)]
pub struct SavedFall {
    pub id: String,
    pub origin: String,
    pub saved_ms: f64,
    pub entry: TrialEntry,
    pub npz: Vec<u8>,
}

/// The draft of the clip on screen, and the person's saved falls.
#[derive(Default)]
pub struct Labelling {
    /// The clip the draft is for (name, frames): another clip starts another draft.
    for_clip: Option<(String, usize)>,
    /// Where each phase begins, and where the last one ends (phases + 1 marks), in frames.
    pub marks: Vec<Option<usize>>,
    /// Per phase, per group: the word's index.
    pub words: Vec<Vec<usize>>,
    /// The saved falls, oldest first (once read from this browser).
    pub falls: Vec<SavedFall>,
    /// The saved falls have been asked for; they have arrived.
    pub requested: bool,
    pub loaded: bool,
    /// A clip to label has just opened: the section opens once.
    pub reveal: bool,
}

impl Labelling {
    /// A new draft for `clip`: its own phases and words where it has them (a saved fall opened
    /// again), otherwise no marks and each group's first word.
    pub fn start(&mut self, o: &Ontology, clip: &Clip) {
        let n = o.phases.len();
        self.for_clip = Some((clip.name.clone(), clip.frame_count()));
        self.marks = vec![None; n + 1];
        self.words = o.default_labels().choices;
        let same =
            clip.phases.len() == n && clip.phases.iter().zip(&o.phases).all(|(p, q)| p.phase == q.name);
        if !same {
            return;
        }
        for (i, (span, phase)) in clip.phases.iter().zip(&o.phases).enumerate() {
            self.marks[i] = Some(span.start);
            self.marks[i + 1] = Some(span.end);
            for (g, group) in phase.groups.iter().enumerate() {
                let v = span.labels.iter().find(|l| l.group == group.name);
                if let Some(k) = v.and_then(|l| group.values.iter().position(|x| x.name == l.value)) {
                    self.words[i][g] = k;
                }
            }
        }
    }

    /// Whether the draft is for `clip`.
    pub fn is_for(&self, clip: &Clip) -> bool {
        self.for_clip.as_ref().is_some_and(|(n, f)| *n == clip.name && *f == clip.frame_count())
    }

    /// The clip with the draft's phases and words, or what is still missing or wrong.
    pub fn labelled(&self, o: &Ontology, clip: &Clip) -> Result<Clip, String> {
        mine::label_clip(o, clip, &self.marks, &self.words)
    }

    /// The marks set, for the timeline, with their short names ("impact", "end").
    pub fn timeline_marks(&self, o: &Ontology) -> Vec<(timeline::Mark, String)> {
        let last = self.marks.len().saturating_sub(1);
        self.marks
            .iter()
            .enumerate()
            .filter_map(|(k, m)| {
                let begins = (k < last).then_some(k);
                let name = begins.and_then(|p| o.phases.get(p)).map_or("end".to_string(), |p| p.name.clone());
                m.map(|frame| (timeline::Mark { index: k, frame, begins }, name))
            })
            .collect()
    }
}

/// Whether a clip is one a person may label as their own: motion they opened, not the
/// performer's trials, a generated fall or the demo.
pub fn labellable(clip: &Clip) -> bool {
    matches!(clip.source, ClipSource::Imported | ClipSource::Capture)
}

fn describe(e: &JsValue) -> String {
    e.dyn_ref::<js_sys::Error>().map_or_else(|| format!("{e:?}"), |e| String::from(e.message()))
}

/// Reads one stored record; what is wrong with it when it is damaged.
fn read_record(o: &Ontology, record: &JsValue) -> Result<SavedFall, String> {
    let get = |k: &str| js_sys::Reflect::get(record, &JsValue::from_str(k)).unwrap_or(JsValue::UNDEFINED);
    let id = get("id").as_string().ok_or("it has no id")?;
    let damaged = |what: &str| format!("the saved fall '{id}' is damaged ({what})");
    let origin = get("origin").as_string().unwrap_or_default();
    let saved_ms = get("saved").as_f64().unwrap_or(0.0);
    let entry = get("entry").as_string().ok_or_else(|| damaged("no manifest row"))?;
    let entry: TrialEntry = serde_json::from_str(&entry).map_err(|e| damaged(&e.to_string()))?;
    let npz = get("npz").dyn_into::<js_sys::Uint8Array>().map_err(|_| damaged("no npz"))?.to_vec();
    // Read whole now, so a damaged one is named here and not when it is opened or downloaded.
    crate::dataset::trial_clip(o, &entry, &format!("{}.npz", entry.trial), &npz)
        .map_err(|e| damaged(&crate::error::report(&e)))?;
    Ok(SavedFall { id, origin, saved_ms, entry, npz })
}

/// Reads the saved falls from this browser, oldest first, and the damaged ones' reasons.
pub fn load(o: Ontology, inbox: Inbox, ctx: egui::Context) {
    wasm_bindgen_futures::spawn_local(async move {
        let result = async {
            let records =
                JsFuture::from(store_all().map_err(|e| describe(&e))?).await.map_err(|e| describe(&e))?;
            let records: js_sys::Array =
                records.dyn_into().map_err(|_| "the store answered no list".to_string())?;
            let mut falls = Vec::new();
            let mut damaged = Vec::new();
            for r in records.iter() {
                match read_record(&o, &r) {
                    Ok(f) => falls.push(f),
                    Err(e) => damaged.push(e),
                }
            }
            falls.sort_by(|a, b| a.saved_ms.total_cmp(&b.saved_ms));
            Ok((falls, damaged))
        }
        .await;
        loader::deliver(&inbox, &ctx, Arrival::Falls(result));
    });
}

async fn put(fall: &SavedFall) -> Result<(), String> {
    let record = js_sys::Object::new();
    let set = |k: &str, v: &JsValue| js_sys::Reflect::set(&record, &JsValue::from_str(k), v).map(|_| ());
    let entry = serde_json::to_string(&fall.entry).map_err(|e| e.to_string())?;
    set("id", &JsValue::from_str(&fall.id))
        .and_then(|()| set("origin", &JsValue::from_str(&fall.origin)))
        .and_then(|()| set("saved", &JsValue::from_f64(fall.saved_ms)))
        .and_then(|()| set("entry", &JsValue::from_str(&entry)))
        .and_then(|()| set("npz", &js_sys::Uint8Array::from(fall.npz.as_slice()).into()))
        .map_err(|e| describe(&e))?;
    let p = store_put(&fall.id, &record).map_err(|e| describe(&e))?;
    JsFuture::from(p).await.map(|_| ()).map_err(|e| describe(&e))
}

async fn remove(id: &str) -> Result<(), String> {
    let p = store_remove(id).map_err(|e| describe(&e))?;
    JsFuture::from(p).await.map(|_| ()).map_err(|e| describe(&e))
}

/// The words of a saved fall, as a preset's fragment writes them (`impact=torso.push&...`).
pub fn words_of(o: &Ontology, entry: &TrialEntry) -> String {
    o.phases
        .iter()
        .map(|p| {
            let m = entry.labels.get(&p.name);
            let v: Vec<&str> =
                p.groups.iter().filter_map(|g| m.and_then(|m| m.get(&g.name)).map(String::as_str)).collect();
            format!("{}={}", p.name, v.join("."))
        })
        .collect::<Vec<_>>()
        .join("&")
}

impl FallgenApp {
    /// The rate falls are saved at: the dataset's.
    fn save_fps(&self) -> f32 {
        self.manifest.as_ref().map_or(crate::performer::FPS, |m| m.fps)
    }

    /// What `state().labelling` says.
    pub(super) fn labelling_state(&self) -> Option<super::state::LabellingState> {
        if !labellable(&self.clip) || !self.labelling.is_for(&self.clip) {
            return None;
        }
        let o = self.ontology_of_falls();
        let words = o
            .phases
            .iter()
            .enumerate()
            .map(|(p, phase)| {
                let v: Vec<&str> = phase
                    .groups
                    .iter()
                    .enumerate()
                    .map(|(g, group)| {
                        group.values[self.labelling.words[p][g].min(group.values.len() - 1)].name.as_str()
                    })
                    .collect();
                format!("{}={}", phase.name, v.join("."))
            })
            .collect::<Vec<_>>()
            .join("&");
        Some(super::state::LabellingState {
            marks: self.labelling.marks.clone(),
            words,
            missing: self.labelling.labelled(&o, &self.clip).err(),
        })
    }

    /// Reads the saved falls once, after the first fall is on screen (or something else is).
    pub(super) fn load_falls_once(&mut self) {
        if self.labelling.requested {
            return;
        }
        self.labelling.requested = true;
        load(self.ontology_of_falls(), self.inbox.clone(), self.egui_ctx.clone());
    }

    /// The words saved falls are labelled with: the score's own (a model of the person's may
    /// have others, but the dataset's words are the performer's).
    fn ontology_of_falls(&self) -> Ontology {
        Ontology::falls()
    }

    pub(super) fn receive_falls(&mut self, result: Result<(Vec<SavedFall>, Vec<String>), String>) {
        match result {
            Ok((falls, damaged)) => {
                // Falls saved while the list loaded stay.
                let mut all = falls;
                for f in std::mem::take(&mut self.labelling.falls) {
                    if !all.iter().any(|g| g.id == f.id) {
                        all.push(f);
                    }
                }
                self.labelling.falls = all;
                if !damaged.is_empty() {
                    self.notices.push(format!(
                        "Some saved falls cannot be read and are left out (they stay in this browser): {}.",
                        damaged.join("; ")
                    ));
                }
            }
            Err(e) => self.notices.push(format!(
                "Your saved falls cannot be read from this browser ({e}); saving may not work either."
            )),
        }
        self.labelling.loaded = true;
    }

    /// The draft follows the clip on screen.
    pub(super) fn follow_clip(&mut self) {
        if !self.labelling.is_for(&self.clip) {
            let o = self.ontology_of_falls();
            self.labelling.start(&o, &self.clip);
        }
    }

    /// Sets mark `k` at frame `f` (the playhead's when None).
    pub(super) fn set_mark(&mut self, k: usize, f: Option<usize>) -> bool {
        self.follow_clip();
        if k >= self.labelling.marks.len() {
            return false;
        }
        let now = self.playback.frame(self.clip.fps).min(self.clip.frame_count() - 1);
        // The last mark is where the fall ends: past the frame it is set on.
        let at = f.unwrap_or(if k + 1 == self.labelling.marks.len() { now + 1 } else { now });
        self.labelling.marks[k] = Some(at.min(self.clip.frame_count()));
        true
    }

    /// Sets the word of `phase`'s `group`; false when the score has no such word.
    pub(super) fn set_word(&mut self, phase: &str, group: &str, value: &str) -> bool {
        self.follow_clip();
        match self.ontology_of_falls().find(phase, group, value) {
            Ok((p, g, v)) => {
                self.labelling.words[p][g] = v;
                true
            }
            Err(_) => false,
        }
    }

    /// Cuts the clip on screen to the marks (the file it came from is not touched).
    pub(super) fn trim_to_marks(&mut self) -> Result<(), String> {
        self.follow_clip();
        let o = self.ontology_of_falls();
        let labelled = self.labelling.labelled(&o, &self.clip)?;
        let (first, last) = (labelled.phases[0].start, labelled.phases[labelled.phases.len() - 1].end);
        let mut cut = labelled;
        cut.trans = cut.trans[first..last].to_vec();
        cut.rotations = cut.rotations[first..last].to_vec();
        for p in &mut cut.phases {
            p.start -= first;
            p.end -= first;
        }
        cut.name = format!("{} (trimmed)", self.clip.name);
        self.clip = cut;
        self.playback.time = 0.0;
        let o = self.ontology_of_falls();
        self.labelling.start(&o, &self.clip);
        Ok(())
    }

    /// Saves the draft as a fall of *my falls*; the saved fall's id, or why not.
    pub(super) fn save_fall(&mut self, ticket: Option<u32>) {
        self.follow_clip();
        let result = self.make_fall();
        match result {
            Ok(fall) => {
                let answer = serde_json::json!({
                    "id": fall.id,
                    "frames": fall.entry.frames,
                    "words": words_of(&self.ontology_of_falls(), &fall.entry),
                });
                // The clip on screen shows the phases it was saved with.
                if let Ok(l) = self.labelling.labelled(&self.ontology_of_falls(), &self.clip) {
                    self.clip.phases = l.phases;
                }
                // The same fall saved again (trimmed to its marks, say) is the one saved first.
                if self.labelling.falls.iter().any(|f| f.id == fall.id) {
                    if let Some(t) = ticket {
                        js_api::resolve_with(t, &answer);
                    }
                    return;
                }
                self.labelling.falls.push(fall.clone());
                let (inbox, ctx) = (self.inbox.clone(), self.egui_ctx.clone());
                wasm_bindgen_futures::spawn_local(async move {
                    match put(&fall).await {
                        Ok(()) => {
                            if let Some(t) = ticket {
                                js_api::resolve_with(t, &answer);
                            }
                        }
                        Err(e) => {
                            let why = format!(
                                "The fall could not be kept in this browser ({e}): it is in the list until the page closes; download my falls to keep it."
                            );
                            if let Some(t) = ticket {
                                js_api::reject(t, &why);
                            }
                            inbox.borrow_mut().push(Arrival::Notice(why));
                            ctx.request_repaint();
                        }
                    }
                });
            }
            Err(e) => {
                if let Some(t) = ticket {
                    js_api::reject(t, &e);
                } else {
                    self.notices.push(format!("The fall cannot be saved yet: {e}."));
                }
            }
        }
    }

    fn make_fall(&self) -> Result<SavedFall, String> {
        if !labellable(&self.clip) {
            return Err(format!(
                "only motion you opened can be labelled as your own (this is {})",
                self.clip.source.describe()
            ));
        }
        let o = self.ontology_of_falls();
        let labelled = self.labelling.labelled(&o, &self.clip)?;
        let (entry, npz) = mine::own_trial(
            &o,
            self.labelling.falls.len(),
            &labelled,
            self.body,
            self.save_fps(),
            self.clip.source.clone(),
        )
        .map_err(|e| crate::error::report(&e))?;
        // Its id from what it holds: the same fall saved twice is one fall.
        let mut all = words_of(&o, &entry).into_bytes();
        all.extend_from_slice(&npz);
        let id = format!("fall-{}", &crate::vae::weights::fnv(&all)[..10]);
        Ok(SavedFall { id, origin: self.clip.name.clone(), saved_ms: js_sys::Date::now(), entry, npz })
    }

    pub(super) fn delete_fall(&mut self, id: &str) -> bool {
        let before = self.labelling.falls.len();
        self.labelling.falls.retain(|f| f.id != id);
        if self.labelling.falls.len() == before {
            return false;
        }
        let (id, inbox, ctx) = (id.to_string(), self.inbox.clone(), self.egui_ctx.clone());
        wasm_bindgen_futures::spawn_local(async move {
            if let Err(e) = remove(&id).await {
                inbox.borrow_mut().push(Arrival::Notice(format!(
                    "The fall could not be deleted from this browser ({e}): it comes back when the page opens again."
                )));
                ctx.request_repaint();
            }
        });
        true
    }

    /// Opens a saved fall: its clip with its phases and words (a draft to label again).
    pub(super) fn open_fall(&mut self, id: &str) -> bool {
        let Some(f) = self.labelling.falls.iter().find(|f| f.id == id) else { return false };
        let o = self.ontology_of_falls();
        let name = format!("{} (my falls)", f.origin);
        let result = crate::dataset::trial_clip(&o, &f.entry, &name, &f.npz).map(|mut clip| {
            clip.name = name.clone();
            Opened { clip, notes: vec![format!("saved in my falls from {}", f.origin)] }
        });
        self.show_clip(result.map_err(loader::LoadError::from));
        true
    }

    /// *my falls* as one zip (a folder `my-falls` inside).
    pub(super) fn download_falls(&mut self, delivery: studio::Delivery) {
        let result = if self.labelling.falls.is_empty() {
            Err("there are no saved falls to download yet".to_string())
        } else {
            let trials: Vec<(TrialEntry, Vec<u8>)> =
                self.labelling.falls.iter().map(|f| (f.entry.clone(), f.npz.clone())).collect();
            let generator = format!("fallgen {} (the page's my falls)", env!("CARGO_PKG_VERSION"));
            Ok(mine::bundle(self.save_fps(), &trials, &generator))
        };
        if let Some(e) = delivery.deliver(BUNDLE_NAME, "application/zip", result) {
            self.notices.push(format!("My falls cannot be downloaded: {e}."));
        }
    }

    /// The side panel's section: the marks, the words, trim and save, and the saved falls.
    pub(super) fn labelling_section(&mut self, ui: &mut egui::Ui) {
        self.follow_clip();
        let o = self.ontology_of_falls();
        if labellable(&self.clip) {
            ui.label(
                RichText::new("scrub the timeline to where each phase begins, and mark it; the marks are on the timeline (drag them)")
                    .small()
                    .weak(),
            );
            let names = mine::mark_names(&o);
            let mut set: Option<usize> = None;
            for (k, name) in names.iter().enumerate() {
                ui.horizontal(|ui| {
                    let color =
                        if k < o.phases.len() { timeline::phase_color(k) } else { egui::Color32::WHITE };
                    if ui.button("mark here").on_hover_text(format!("{name} at the playhead")).clicked() {
                        set = Some(k);
                    }
                    ui.label(RichText::new(name).color(color));
                    if let Some(f) = self.labelling.marks[k] {
                        ui.monospace(format!("frame {f}"));
                    }
                });
            }
            if let Some(k) = set {
                self.set_mark(k, None);
            }
            for (p, phase) in o.phases.iter().enumerate() {
                ui.horizontal_wrapped(|ui| {
                    ui.label(RichText::new(&phase.name).color(timeline::phase_color(p)));
                    for (g, group) in phase.groups.iter().enumerate() {
                        let chosen = &mut self.labelling.words[p][g];
                        egui::ComboBox::from_id_salt(("label", p, g))
                            .selected_text(&group.values[(*chosen).min(group.values.len() - 1)].name)
                            .show_ui(ui, |ui| {
                                for (v, value) in group.values.iter().enumerate() {
                                    ui.selectable_value(chosen, v, &value.name);
                                }
                            })
                            .response
                            .on_hover_text(&group.name);
                    }
                });
            }
            let ready = self.labelling.labelled(&o, &self.clip);
            ui.horizontal(|ui| {
                ui.add_enabled_ui(ready.is_ok(), |ui| {
                    if ui.button("trim to the marks").clicked()
                        && let Err(e) = self.trim_to_marks()
                    {
                        self.notices.push(format!("Cannot trim: {e}."));
                    }
                    if ui.button("save to my falls").on_hover_text("kept in this browser").clicked() {
                        self.save_fall(None);
                    }
                });
            });
            match &ready {
                Ok(l) => {
                    let (a, b) = (l.phases[0].start, l.phases[l.phases.len() - 1].end);
                    ui.label(
                        RichText::new(format!(
                            "saves frames {a}-{}, {:.2} s, at {} fps",
                            b - 1,
                            (b - a) as f32 / self.clip.fps,
                            self.save_fps()
                        ))
                        .small()
                        .weak(),
                    );
                }
                Err(e) => {
                    ui.label(RichText::new(format!("to save: {e}")).small().weak());
                }
            }
        } else {
            ui.label(
                RichText::new("open a BVH or npz of your own (Motion on screen) to label it as a fall")
                    .small()
                    .weak(),
            );
        }
        ui.add_space(4.0);
        ui.strong(format!("My falls ({})", self.labelling.falls.len()));
        let (mut open, mut delete) = (None, None);
        for f in &self.labelling.falls {
            ui.horizontal(|ui| {
                if ui.small_button("open").clicked() {
                    open = Some(f.id.clone());
                }
                if ui.small_button("delete").clicked() {
                    delete = Some(f.id.clone());
                }
                ui.label(
                    RichText::new(format!("{} · {}", f.origin, words_of(&o, &f.entry).replace('&', " ")))
                        .small(),
                );
            });
        }
        if let Some(id) = open {
            self.open_fall(&id);
        }
        if let Some(id) = delete {
            self.delete_fall(&id);
        }
        ui.add_enabled_ui(!self.labelling.falls.is_empty(), |ui| {
            if ui
                .button(format!("download {BUNDLE_NAME}"))
                .on_hover_text("a dataset folder in one zip: fallgen dataset add my-falls.zip --to DIR")
                .clicked()
            {
                self.download_falls(studio::Delivery::DOWNLOAD);
            }
        });
    }
}
