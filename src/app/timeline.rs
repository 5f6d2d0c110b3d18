//! The timeline under the viewport: transport buttons, speed, loop, time and frame, and the
//! clip's phases as labelled coloured segments that can be scrubbed.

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

pub fn show(ui: &mut Ui, clip: &Clip, playback: &mut Playback) {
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
    let head = x_of(playback.time * fps);
    painter.line_segment(
        [egui::pos2(head, rect.top()), egui::pos2(head, rect.bottom())],
        Stroke::new(2.5, Color32::WHITE),
    );
    painter.rect_stroke(rect, 3.0, Stroke::new(1.0, Color32::from_gray(90)), StrokeKind::Inside);

    if let Some(pos) = response.interact_pointer_pos()
        && (response.dragged() || response.clicked())
    {
        let f = ((pos.x - rect.left()) / rect.width()).clamp(0.0, 1.0);
        playback.playing = false;
        playback.seek(f * duration, duration);
    }
    response.on_hover_text("click or drag to scrub");
}
