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
pub struct Labelling {
    /// The words falls are labelled with: the score's own (a model of the person's may have
    /// others, but the dataset's words are the performer's). Parsed once.
    pub ontology: Ontology,
    /// The clip the draft is for (name, frames); `None` starts a new draft at the next frame.
    for_clip: Option<(String, usize)>,
    /// Where each phase begins, and where the last one ends (phases + 1 marks), in frames.
    pub marks: Vec<Option<usize>>,
    /// Per phase, per group: the word's index.
    pub words: Vec<Vec<usize>>,
    /// The saved fall the draft was opened from: saving replaces it.
    editing: Option<String>,
    /// The saved falls, oldest first (once read from this browser).
    pub falls: Vec<SavedFall>,
    /// Falls deleted in this page: a list that was read before the delete does not bring
    /// them back.
    deleted: Vec<String>,
    /// The saved falls have been asked for from the store.
    pub requested: bool,
    /// They have arrived (or could not be read).
    pub loaded: bool,
    /// A clip to label has just opened: the section opens once.
    pub reveal: bool,
    /// The fall whose *delete* was pressed once: a second press deletes it.
    confirm_delete: Option<String>,
}

impl Default for Labelling {
    fn default() -> Labelling {
        Labelling {
            ontology: Ontology::falls(),
            for_clip: None,
            marks: Vec::new(),
            words: Vec::new(),
            editing: None,
            falls: Vec::new(),
            deleted: Vec::new(),
            requested: false,
            loaded: false,
            reveal: false,
            confirm_delete: None,
        }
    }
}

impl Labelling {
    /// A new draft for `clip`: its own phases and words where it has them (a saved fall opened
    /// again), otherwise no marks and each group's first word.
    pub fn start(&mut self, clip: &Clip) {
        let o = &self.ontology;
        let n = o.phases.len();
        self.for_clip = Some((clip.name.clone(), clip.frame_count()));
        self.editing = None;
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

    /// The next frame starts a new draft (another clip is on screen).
    pub fn forget(&mut self) {
        self.for_clip = None;
    }

    /// Whether the draft is for `clip`.
    pub fn is_for(&self, clip: &Clip) -> bool {
        self.for_clip.as_ref().is_some_and(|(n, f)| *n == clip.name && *f == clip.frame_count())
    }

    /// The draft's phases with their words on `clip`, or what is still missing or wrong.
    pub fn phases(&self, clip: &Clip) -> Result<Vec<crate::motion::clip::PhaseSpan>, String> {
        mine::marked_phases(&self.ontology, clip.frame_count(), clip.fps, &self.marks, &self.words)
    }

    /// The clip with the draft's phases and words, or what is still missing or wrong.
    pub fn labelled(&self, clip: &Clip) -> Result<Clip, String> {
        mine::label_clip(&self.ontology, clip, &self.marks, &self.words)
    }

    /// The marks set, for the timeline, with their short names ("impact", "end").
    pub fn timeline_marks(&self) -> Vec<(timeline::Mark, String)> {
        let o = &self.ontology;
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
    // Read whole now (its npz, its phases, its words), so a damaged one is named here and not
    // when it is opened or downloaded.
    crate::dataset::trial_clip(o, &entry, &format!("{}.npz", entry.trial), &npz)
        .map_err(|e| damaged(&crate::error::report(&e)))?;
    crate::dataset::entry_labels(o, &entry).map_err(|e| damaged(&crate::error::report(&e)))?;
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
/// (A saved fall's words were checked when it was read or made: empty only if they were not.)
pub fn words_of(o: &Ontology, entry: &TrialEntry) -> String {
    crate::dataset::entry_labels(o, entry).map(|l| o.describe(&l)).unwrap_or_default()
}

impl FallgenApp {
    /// The rate falls are saved at: the dataset's.
    fn save_fps(&self) -> f32 {
        self.manifest.as_ref().map_or(crate::performer::FPS, |m| m.fps)
    }

    /// What `state().labelling` says.
    pub(super) fn labelling_state(&self) -> Option<super::state::LabellingState> {
        let l = &self.labelling;
        if !labellable(&self.clip) || !l.is_for(&self.clip) {
            return None;
        }
        Some(super::state::LabellingState {
            marks: l.marks.clone(),
            words: l.ontology.describe(&crate::score::ontology::LabelSet { choices: l.words.clone() }),
            missing: l.phases(&self.clip).err(),
            editing: l.editing.clone(),
        })
    }

    /// Reads the saved falls once, after the first fall is on screen (or something else is).
    pub(super) fn load_falls_once(&mut self) {
        if self.labelling.requested {
            return;
        }
        self.labelling.requested = true;
        load(self.labelling.ontology.clone(), self.inbox.clone(), self.egui_ctx.clone());
    }

    pub(super) fn receive_falls(&mut self, result: Result<(Vec<SavedFall>, Vec<String>), String>) {
        match result {
            Ok((falls, damaged)) => {
                // Falls saved while the list loaded stay; falls deleted since do not come back.
                let l = &mut self.labelling;
                let mut all: Vec<SavedFall> =
                    falls.into_iter().filter(|f| !l.deleted.contains(&f.id)).collect();
                for f in std::mem::take(&mut l.falls) {
                    if !all.iter().any(|g| g.id == f.id) {
                        all.push(f);
                    }
                }
                l.falls = all;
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
            self.labelling.start(&self.clip);
        }
    }

    /// Sets mark `k` at frame `f` (the playhead's when None); false when there is no mark `k`.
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
        match self.labelling.ontology.find(phase, group, value) {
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
        let mut cut = self.labelling.labelled(&self.clip)?;
        let (first, last) = (cut.phases[0].start, cut.phases[cut.phases.len() - 1].end);
        cut.trans = cut.trans[first..last].to_vec();
        cut.rotations = cut.rotations[first..last].to_vec();
        for p in &mut cut.phases {
            p.start -= first;
            p.end -= first;
        }
        if !cut.name.ends_with(" (trimmed)") {
            cut.name = format!("{} (trimmed)", cut.name);
        }
        // Still the saved fall it was opened from, if it was one.
        let editing = self.labelling.editing.take();
        self.clip = cut;
        self.playback.time = 0.0;
        self.labelling.start(&self.clip);
        self.labelling.editing = editing;
        Ok(())
    }

    /// Saves the draft as a fall of *my falls* (in place of the saved fall it was opened from,
    /// unless `as_new`); answers the ticket with its id, or why not.
    pub(super) fn save_fall(&mut self, ticket: Option<u32>, as_new: bool) {
        self.follow_clip();
        let fall = match self.make_fall() {
            Ok(f) => f,
            Err(e) => {
                match ticket {
                    Some(t) => js_api::reject(t, &e),
                    None => self.notices.push(format!("The fall cannot be saved yet: {e}.")),
                }
                return;
            }
        };
        let answer = serde_json::json!({
            "id": fall.id,
            "frames": fall.entry.frames,
            "words": words_of(&self.labelling.ontology, &fall.entry),
        });
        // The clip on screen shows the phases it was saved with.
        if let Ok(phases) = self.labelling.phases(&self.clip) {
            self.clip.phases = phases;
        }
        let l = &mut self.labelling;
        // An opened saved fall is saved over unless asked otherwise; a new draft always adds.
        let replaced = if as_new { None } else { l.editing.clone().filter(|old| *old != fall.id) };
        let exists = l.falls.iter().any(|f| f.id == fall.id);
        let old_at = replaced.as_ref().and_then(|old| l.falls.iter().position(|f| f.id == *old));
        match (old_at, exists) {
            (Some(i), true) => {
                l.falls.remove(i);
            }
            // In the old one's place, with the file it came from.
            (Some(i), false) => l.falls[i] = SavedFall { origin: l.falls[i].origin.clone(), ..fall.clone() },
            (None, true) => {}
            (None, false) => l.falls.push(fall.clone()),
        }
        if let Some(old) = &replaced {
            l.deleted.push(old.clone());
        }
        if l.editing.is_some() {
            l.editing = Some(fall.id.clone());
        }
        let kept = l.falls.iter().find(|f| f.id == fall.id).cloned().unwrap_or(fall);
        let (inbox, ctx) = (self.inbox.clone(), self.egui_ctx.clone());
        // Written every time, so that a save the store refused before is tried again.
        wasm_bindgen_futures::spawn_local(async move {
            let result = match put(&kept).await {
                Ok(()) => match replaced {
                    Some(old) => remove(&old).await,
                    None => Ok(()),
                },
                Err(e) => Err(e),
            };
            match result {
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

    fn make_fall(&self) -> Result<SavedFall, String> {
        if !labellable(&self.clip) {
            return Err(format!(
                "only motion you opened can be labelled as your own (this is {})",
                self.clip.source.describe()
            ));
        }
        let o = &self.labelling.ontology;
        let labelled = self.labelling.labelled(&self.clip)?;
        let (entry, npz) =
            mine::own_trial(o, 0, &labelled, self.body, self.save_fps(), self.clip.source.clone())
                .map_err(|e| crate::error::report(&e))?;
        // Its id from all it holds (the words, the phases, the body, the motion): the same fall
        // saved twice is one fall, and one marked otherwise is another.
        let mut all = serde_json::to_vec(&entry).map_err(|e| e.to_string())?;
        all.extend_from_slice(&npz);
        let id = format!("fall-{}", &crate::vae::weights::fnv(&all)[..10]);
        Ok(SavedFall {
            id,
            origin: self.clip.name.trim_end_matches(" (trimmed)").trim_end_matches(" (my falls)").to_string(),
            saved_ms: js_sys::Date::now(),
            entry,
            npz,
        })
    }

    pub(super) fn delete_fall(&mut self, id: &str) -> bool {
        let l = &mut self.labelling;
        let before = l.falls.len();
        l.falls.retain(|f| f.id != id);
        if l.falls.len() == before {
            return false;
        }
        l.deleted.push(id.to_string());
        if l.editing.as_deref() == Some(id) {
            l.editing = None;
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

    /// Opens a saved fall: its clip with its phases and words, a draft that saving replaces it
    /// with.
    pub(super) fn open_fall(&mut self, id: &str) -> bool {
        let Some(f) = self.labelling.falls.iter().find(|f| f.id == id) else { return false };
        let name = format!("{} (my falls)", f.origin);
        let result =
            crate::dataset::trial_clip(&self.labelling.ontology, &f.entry, &name, &f.npz).map(|mut clip| {
                clip.name = name.clone();
                Opened { clip, notes: vec![format!("saved in my falls from {}", f.origin)] }
            });
        let opened = result.is_ok();
        self.show_clip(result.map_err(loader::LoadError::from));
        if opened {
            self.labelling.start(&self.clip);
            self.labelling.editing = Some(id.to_string());
        }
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
        if labellable(&self.clip) {
            self.draft_controls(ui);
        } else {
            ui.label(
                RichText::new("open a BVH or npz of your own (Motion on screen) to label it as a fall")
                    .small()
                    .weak(),
            );
        }
        ui.add_space(4.0);
        let title = if self.labelling.loaded {
            format!("My falls ({})", self.labelling.falls.len())
        } else {
            "My falls (reading…)".to_string()
        };
        ui.strong(title);
        let (mut open, mut delete) = (None, None);
        let l = &self.labelling;
        for f in &l.falls {
            ui.horizontal(|ui| {
                if ui.small_button("open").clicked() {
                    open = Some(f.id.clone());
                }
                let sure = l.confirm_delete.as_deref() == Some(f.id.as_str());
                let button = ui.small_button(if sure { "delete: sure?" } else { "delete" });
                if button.on_hover_text("twice: it is gone from this browser").clicked() {
                    delete = Some((f.id.clone(), sure));
                }
                let words = words_of(&l.ontology, &f.entry).replace('&', " ");
                let editing = if l.editing.as_deref() == Some(f.id.as_str()) { " (open)" } else { "" };
                ui.label(RichText::new(format!("{}{editing} · {words}", f.origin)).small());
            });
        }
        if let Some(id) = open {
            self.open_fall(&id);
        }
        match delete {
            Some((id, true)) => {
                self.labelling.confirm_delete = None;
                self.delete_fall(&id);
            }
            Some((id, false)) => self.labelling.confirm_delete = Some(id),
            None => {}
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

    /// The marks, the words, trim and save, for a clip to label.
    fn draft_controls(&mut self, ui: &mut egui::Ui) {
        ui.label(
            RichText::new(
                "scrub the timeline to where each phase begins, and mark it; the marks are on the timeline (drag them)",
            )
            .small()
            .weak(),
        );
        let names = mine::mark_names(&self.labelling.ontology);
        let phase_count = self.labelling.ontology.phases.len();
        let mut set: Option<usize> = None;
        for (k, name) in names.iter().enumerate() {
            ui.horizontal(|ui| {
                let color = if k < phase_count { timeline::phase_color(k) } else { egui::Color32::WHITE };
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
        let l = &mut self.labelling;
        for (p, phase) in l.ontology.phases.iter().enumerate() {
            ui.horizontal_wrapped(|ui| {
                ui.label(RichText::new(&phase.name).color(timeline::phase_color(p)));
                for (g, group) in phase.groups.iter().enumerate() {
                    let chosen = &mut l.words[p][g];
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
        let ready = self.labelling.phases(&self.clip);
        let (mut trim, mut save, mut as_new) = (false, false, false);
        let editing = self.labelling.editing.is_some();
        ui.horizontal_wrapped(|ui| {
            ui.add_enabled_ui(ready.is_ok(), |ui| {
                trim = ui.button("trim to the marks").clicked();
                let what = if editing { "save over the saved fall" } else { "save to my falls" };
                save = ui.button(what).on_hover_text("kept in this browser").clicked();
                if editing {
                    as_new = ui.button("save as a new fall").clicked();
                }
            });
        });
        if trim && let Err(e) = self.trim_to_marks() {
            self.notices.push(format!("Cannot trim: {e}."));
        }
        if save || as_new {
            self.save_fall(None, as_new);
        }
        let note = match &ready {
            Ok(phases) => {
                let (a, b) = (phases[0].start, phases[phases.len() - 1].end);
                format!(
                    "saves frames {a}-{}, {:.2} s, at {} fps",
                    b - 1,
                    (b - a) as f32 / self.clip.fps,
                    self.save_fps()
                )
            }
            Err(e) => format!("to save: {e}"),
        };
        ui.label(RichText::new(note).small().weak());
    }
}
