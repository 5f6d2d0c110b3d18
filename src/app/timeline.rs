//! The timeline under the viewport: transport buttons, speed, loop, time and frame, the clip's
//! phases as labelled coloured segments that can be scrubbed, and the labelling's marks, which
//! can be dragged.

use egui::{Align2, Color32, FontId, Sense, Stroke, StrokeKind, Ui, vec2};

use crate::motion::clip::Clip;
use crate::motion::playback::{Playback, SPEEDS};

/// Colour of the `i`-th phase of a fall.
pub fn phase_color(i: usize) -> Color32 {
    const COLORS: [Color32; 6] = [
        Color32::from_rgb(196, 84, 72),
        Color32::from_rgb(206, 160, 60),
        Color32::from_rgb(70, 130, 190),
        Color32::from_rgb(110, 170, 100),
        Color32::from_rgb(150, 100, 180),
        Color32::from_rgb(90, 160, 170),
    ];
    COLORS[i % COLORS.len()]
}

/// A labelling mark on the timeline: its index, its frame, and the phase it begins (None: where
/// the last phase ends).
#[derive(Clone, Copy, Debug)]
pub struct Mark {
    pub index: usize,
    pub frame: usize,
    pub begins: Option<usize>,
}

/// Draws the timeline; gives where its bar is (in points: CSS pixels) and a mark dragged to a
/// new frame (its index and frame).
pub fn show(
    ui: &mut Ui,
    clip: &Clip,
    playback: &mut Playback,
    marks: &[(Mark, &str)],
) -> (egui::Rect, Option<(usize, usize)>) {
    let duration = clip.duration();
    let fps = clip.fps;
    ui.horizontal(|ui| {
        if ui.button("‹").on_hover_text("previous frame (left arrow key)").clicked() {
            playback.step(-1, fps, duration);
        }
        let label = if playback.playing { "pause" } else { "play" };
        if ui.button(label).on_hover_text("play / pause (space)").clicked() {
            if playback.playing {
                playback.playing = false;
            } else {
                playback.play(duration);
            }
        }
        if ui.button("›").on_hover_text("next frame (right arrow key)").clicked() {
            playback.step(1, fps, duration);
        }
        ui.checkbox(&mut playback.looping, "loop");
        egui::ComboBox::from_id_salt("speed")
            .selected_text(format!("{}×", playback.speed))
            .width(60.0)
            .show_ui(ui, |ui| {
                for s in SPEEDS {
                    ui.selectable_value(&mut playback.speed, s, format!("{s}×"));
                }
            });
        let frame = playback.frame(fps).min(clip.frame_count() - 1);
        let phase = clip.phase_at(frame).map_or("—", |p| p.phase.as_str());
        ui.monospace(format!(
            "{:5.2} s / {:.2} s   frame {:>3} / {}   {}",
            playback.time,
            duration,
            frame,
            clip.frame_count() - 1,
            phase
        ));
    });

    let (rect, response) = ui.allocate_exact_size(vec2(ui.available_width(), 38.0), Sense::click_and_drag());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 3.0, Color32::from_gray(40));
    let x_of = |frame: f32| rect.left() + rect.width() * (frame / (clip.frame_count() - 1).max(1) as f32);
    for (i, p) in clip.phases.iter().enumerate() {
        let seg = egui::Rect::from_min_max(
            egui::pos2(x_of(p.start as f32), rect.top() + 2.0),
            egui::pos2(
                x_of(p.end.saturating_sub(1) as f32).max(x_of(p.start as f32) + 2.0),
                rect.bottom() - 2.0,
            ),
        );
        painter.rect_filled(seg, 3.0, phase_color(i).gamma_multiply(0.8));
        let values: Vec<&str> = p.labels.iter().map(|l| l.value.as_str()).collect();
        let text =
            if values.is_empty() { p.phase.clone() } else { format!("{} · {}", p.phase, values.join(" ")) };
        painter.text(
            seg.left_center() + vec2(6.0, 0.0),
            Align2::LEFT_CENTER,
            text,
            FontId::proportional(13.0),
            Color32::WHITE,
        );
    }
    // One tick a second.
    let mut s = 0.0;
    while s <= duration {
        let x = x_of(s * fps);
        painter.line_segment(
            [egui::pos2(x, rect.bottom() - 6.0), egui::pos2(x, rect.bottom())],
            Stroke::new(1.0, Color32::from_gray(200)),
        );
        s += 1.0;
    }
    let last = clip.frame_count().saturating_sub(1);
    // The phases the marks make, faint (over the phases the clip was saved with, if any: a mark
    // moved since shows).
    {
        for (m, _) in marks {
            let (Some(p), Some((next, _))) = (m.begins, marks.iter().find(|(n, _)| n.index == m.index + 1))
            else {
                continue;
            };
            if next.frame > m.frame {
                let seg = egui::Rect::from_min_max(
                    egui::pos2(x_of(m.frame.min(last) as f32), rect.top() + 2.0),
                    egui::pos2(x_of((next.frame - 1).min(last) as f32), rect.bottom() - 2.0),
                );
                painter.rect_filled(seg, 3.0, phase_color(p).gamma_multiply(0.35));
            }
        }
    }
    for (m, name) in marks {
        // An end mark is one past its phase's last frame: drawn on that frame.
        let shown = if m.begins.is_some() { m.frame } else { m.frame.saturating_sub(1) };
        let x = x_of(shown.min(last) as f32);
        let color = m.begins.map_or(Color32::WHITE, phase_color);
        painter
            .line_segment([egui::pos2(x, rect.top()), egui::pos2(x, rect.bottom())], Stroke::new(2.0, color));
        painter.add(egui::Shape::convex_polygon(
            vec![
                egui::pos2(x - 5.0, rect.top()),
                egui::pos2(x + 5.0, rect.top()),
                egui::pos2(x, rect.top() + 7.0),
            ],
            color,
            Stroke::NONE,
        ));
        painter.text(
            egui::pos2(x + 3.0, rect.bottom() - 2.0),
            Align2::LEFT_BOTTOM,
            *name,
            FontId::proportional(10.0),
            color,
        );
    }
    let head = x_of(playback.time * fps);
    painter.line_segment(
        [egui::pos2(head, rect.top()), egui::pos2(head, rect.bottom())],
        Stroke::new(2.5, Color32::WHITE),
    );
    painter.rect_stroke(rect, 3.0, Stroke::new(1.0, Color32::from_gray(90)), StrokeKind::Inside);

    // A drag that starts on a mark moves the mark; any other scrubs.
    let held = ui.scope_id().with("mark held");
    let frame_at =
        |x: f32| (((x - rect.left()) / rect.width()).clamp(0.0, 1.0) * last as f32).round() as usize;
    // Where the press began: egui starts a drag only once the pointer has moved a little.
    if response.drag_started()
        && let Some(pos) = ui.input(|i| i.pointer.press_origin())
    {
        let near = marks
            .iter()
            .map(|(m, _)| {
                let shown = if m.begins.is_some() { m.frame } else { m.frame.saturating_sub(1) };
                (m.index, (x_of(shown.min(last) as f32) - pos.x).abs())
            })
            .filter(|(_, d)| *d < 7.0)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        ui.data_mut(|d| d.insert_temp(held, near.map(|n| n.0)));
    }
    let holding: Option<usize> = ui.data(|d| d.get_temp(held)).flatten();
    let mut moved = None;
    if let Some(pos) = response.interact_pointer_pos() {
        match holding {
            Some(k) if response.dragged() => {
                let end = marks.iter().any(|(m, _)| m.index == k && m.begins.is_none());
                let f = frame_at(pos.x) + usize::from(end);
                moved = Some((k, f));
            }
            _ if response.dragged() || response.clicked() => {
                let f = ((pos.x - rect.left()) / rect.width()).clamp(0.0, 1.0);
                playback.playing = false;
                playback.seek(f * duration, duration);
            }
            _ => {}
        }
    }
    if response.drag_stopped() {
        ui.data_mut(|d| d.remove::<Option<usize>>(held));
    }
    response.on_hover_text(if marks.is_empty() {
        "click or drag to scrub"
    } else {
        "click or drag to scrub; drag a mark to move it"
    });
    (rect, moved)
}
