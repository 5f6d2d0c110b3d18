//! The score panel: a menu for each attribute group of each phase, the phase's duration, its
//! seed with re-roll and lock, the temperature, "surprise me" and the link to share. It edits
//! a preset; the app regenerates when the preset's motion changes.

use egui::{RichText, Ui};

use crate::score::ontology::Ontology;
use crate::score::preset::{Limits, Preset};

/// What the user asked for beyond editing the preset.
#[derive(Default)]
pub struct Asked {
    pub copy_link: bool,
}

/// A fresh seed from the clock and a counter (seeds only need to differ, not be secret).
pub fn fresh_seed(counter: &mut u64) -> u64 {
    *counter += 1;
    let t = super::generator::now_ms() as u64;
    let mut r = crate::rng::Rng::new(t ^ counter.wrapping_mul(0x9e37_79b9_7f4a_7c15));
    r.next_u64() % 10_000
}

/// Re-rolls the seeds that are not locked.
pub fn reroll(preset: &mut Preset, locks: &[bool], counter: &mut u64) {
    for (p, s) in preset.seeds.iter_mut().enumerate() {
        if !locks.get(p).copied().unwrap_or(false) {
            *s = fresh_seed(counter);
        }
    }
}

/// Random labels (and seeds) for the phases that are not locked.
pub fn surprise(o: &Ontology, preset: &mut Preset, locks: &[bool], counter: &mut u64) {
    let mut r = crate::rng::Rng::new(fresh_seed(counter) ^ 0x5eed);
    let labels = o.random_labels(|n| r.below(n));
    for p in 0..o.phases.len() {
        if !locks.get(p).copied().unwrap_or(false) {
            preset.labels.choices[p] = labels.choices[p].clone();
            preset.durations[p] = None;
        }
    }
    reroll(preset, locks, counter);
}

#[allow(clippy::too_many_arguments)]
/// What the score panel edits (the preset, the phases' locks, the seed counter) and what it
/// shows beside (the typical lengths, the critic's readings, whether a run is under way).
pub struct ScorePanel<'a> {
    pub ontology: &'a Ontology,
    pub preset: &'a mut Preset,
    pub locks: &'a mut Vec<bool>,
    pub seed_counter: &'a mut u64,
    pub limits: &'a Limits,
    /// Each phase's typical length for its words, seconds.
    pub typical_seconds: &'a [f32],
    /// What the critic read in the fall on screen (empty when it shows something else).
    pub readings: &'a [crate::vae::inference::PhaseReading],
    pub busy: bool,
    pub has_critic: bool,
}

impl ScorePanel<'_> {
    /// Draws the panel; says what the user asked for beyond the preset's edits.
    pub fn show(self, ui: &mut Ui) -> Asked {
        show(ui, self)
    }
}

fn show(ui: &mut Ui, panel: ScorePanel<'_>) -> Asked {
    let ScorePanel {
        ontology: o,
        preset,
        locks,
        seed_counter: counter,
        limits,
        typical_seconds,
        readings,
        busy,
        has_critic,
    } = panel;
    let mut asked = Asked::default();
    locks.resize(o.phases.len(), false);
    ui.spacing_mut().slider_width = 92.0;
    ui.horizontal(|ui| {
        ui.strong("Score");
        if busy {
            ui.spinner();
            ui.label(RichText::new("generating…").small().weak());
        }
    });
    for (p, phase) in o.phases.iter().enumerate() {
        ui.add_space(4.0);
        ui.horizontal(|ui| {
            ui.add_sized(
                [86.0, 18.0],
                egui::Label::new(
                    RichText::new(format!("• {}", phase.name))
                        .strong()
                        .color(super::timeline::phase_color(p)),
                ),
            );
            ui.label(RichText::new(format!("seed {}", preset.seeds[p])).small().monospace());
            if ui.small_button("re-roll").on_hover_text("a new seed for this phase").clicked() {
                preset.seeds[p] = fresh_seed(counter);
            }
            let lock = if locks[p] { "locked" } else { "lock" };
            if ui
                .selectable_label(locks[p], lock)
                .on_hover_text("lock: keep this phase when re-rolling or surprising")
                .clicked()
            {
                locks[p] = !locks[p];
            }
        });
        for (g, group) in phase.groups.iter().enumerate() {
            let current = &mut preset.labels.choices[p][g];
            ui.horizontal(|ui| {
                ui.add_sized([86.0, 18.0], egui::Label::new(group.name.replace('_', " ")));
                egui::ComboBox::from_id_salt(("group", p, g))
                    .width(130.0)
                    .selected_text(group.values[*current].display())
                    .show_ui(ui, |ui| {
                        for (v, value) in group.values.iter().enumerate() {
                            let r = ui.selectable_value(current, v, value.display());
                            if !value.description.is_empty() {
                                r.on_hover_text(&value.description);
                            }
                        }
                    });
            });
        }
        if let Some(r) = readings.iter().find(|r| r.phase == p) {
            reading_line(ui, phase, r);
        }
        let typical = typical_seconds.get(p).copied().unwrap_or(1.0);
        let mut auto = preset.durations[p].is_none();
        let mut seconds = preset.durations[p].unwrap_or(typical);
        ui.horizontal(|ui| {
            ui.add_sized([86.0, 18.0], egui::Label::new("duration"));
            let slider = ui.add_enabled(
                !auto,
                egui::Slider::new(&mut seconds, limits.duration.0..=limits.duration.1)
                    .suffix(" s")
                    .max_decimals(1),
            );
            if ui
                .checkbox(&mut auto, "auto")
                .on_hover_text("the data's typical length for these words")
                .changed()
                || slider.changed()
            {
                preset.durations[p] = if auto { None } else { Some((seconds * 10.0).round() / 10.0) };
            }
        });
    }
    ui.add_space(4.0);
    ui.horizontal(|ui| {
        ui.add_sized([86.0, 18.0], egui::Label::new("temperature"))
            .on_hover_text("0: the typical fall for these words; 1: as varied as the data; above: wilder");
        ui.add(
            // Steps of 0.01: the precision a link writes, so the link gives back this fall.
            egui::Slider::new(&mut preset.temperature, limits.temperature.0..=limits.temperature.1)
                .step_by(0.01)
                .max_decimals(2),
        );
    });
    ui.horizontal(|ui| {
        ui.add_sized([86.0, 18.0], egui::Label::new("candidates")).on_hover_text(
            "draw this many candidates for each phase and keep the one the critic reads best as its words \
             (1: plain sampling; each candidate costs one more run of the phase's decoder)",
        );
        ui.add_enabled_ui(has_critic, |ui| {
            for k in [1, 2, 4, 8] {
                if ui.selectable_label(preset.pick == k, k.to_string()).clicked() {
                    preset.pick = k;
                }
            }
        });
    });
    ui.horizontal(|ui| {
        if ui.button("re-roll").on_hover_text("new seeds for the unlocked phases").clicked() {
            reroll(preset, locks, counter);
        }
        if ui.button("surprise me").on_hover_text("random words for the unlocked phases").clicked() {
            surprise(o, preset, locks, counter);
        }
        if ui.button("copy link").on_hover_text("a link that opens this very fall").clicked() {
            asked.copy_link = true;
        }
    });
    asked
}

/// "reads as asked", or what the reader reads instead, for one phase.
fn reading_line(ui: &mut Ui, phase: &crate::score::ontology::Phase, r: &crate::vae::inference::PhaseReading) {
    let misread: Vec<String> = r
        .asked
        .iter()
        .zip(&r.read)
        .enumerate()
        .filter(|(_, (a, b))| a != b)
        .filter_map(|(g, (&a, &b))| {
            let group = phase.groups.get(g)?;
            Some(format!("{} (asked {})", group.values.get(b)?.display(), group.values.get(a)?.display()))
        })
        .collect();
    let confidence = r.confidence.iter().copied().fold(1.0f32, f32::min);
    ui.horizontal(|ui| {
        ui.add_sized([86.0, 16.0], egui::Label::new(RichText::new("reads as").small().weak()));
        let text = if misread.is_empty() {
            RichText::new(format!("asked ({:.0}%)", confidence * 100.0))
                .small()
                .color(egui::Color32::from_rgb(140, 210, 140))
        } else {
            RichText::new(misread.join(", ")).small().color(egui::Color32::from_rgb(255, 190, 120))
        };
        ui.label(text).on_hover_text(
            "what a small network trained on the dataset's phases, one the model never learnt from, reads \
             in this phase of the generated fall from its joints' paths; the percentage is its confidence in \
             the least sure of the asked words",
        );
    });
}
