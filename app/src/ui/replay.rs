//! The replay's timeline (play/pause, speed, scrub, jump to changes, the values at the cursor);
//! the dialog that opens a recording is [`super::open_dialog`].

use egui::{RichText, Ui};

use station::record::replay::{SPEEDS, Timeline, is_jump_target};
use station::store::{Signal, Store};

/// The cursor as shown: never past the data loaded so far.
pub fn shown_cursor(timeline: &Timeline, store: &Store) -> f64 {
    timeline.cursor_t_s.min(store.last_t_s())
}

/// The values at the cursor, as one line: what the plots end on.
pub fn readout(store: &Store, t_s: f64) -> String {
    let mut out = format!("t {t_s:.2} s");
    for s in Signal::ALL {
        if let Some(v) = store.series.value_at(s, t_s).filter(|v| v.is_finite()) {
            out.push_str(&format!("  {} {v:.2}", s.label()));
        }
    }
    out
}

/// Previous change, Next change and the jump-to list: where the user asked to jump, if anywhere.
fn jump_controls(ui: &mut Ui, timeline: &Timeline, store: &Store) -> Option<f64> {
    let mut jumped = None;
    if ui.button("Previous change").clicked()
        && let Some(m) = timeline.neighbour(&store.markers, false)
    {
        jumped = Some(m.t_s);
    }
    if ui.button("Next change").clicked()
        && let Some(m) = timeline.neighbour(&store.markers, true)
    {
        jumped = Some(m.t_s);
    }
    let jump_label = ui.label("jump to").id;
    let mut jump = None;
    egui::ComboBox::from_id_salt("replay_jump")
        .selected_text(format!("{} changes", store.markers.iter().filter(|m| is_jump_target(m)).count()))
        .show_ui(ui, |ui| {
            for m in store.markers.iter().filter(|m| is_jump_target(m)) {
                if ui.selectable_label(false, format!("{:8.2} s  {}", m.t_s, m.kind.describe())).clicked() {
                    jump = Some(m.t_s);
                }
            }
        })
        .response
        .labelled_by(jump_label);
    jump.or(jumped)
}

/// The timeline row; returns true when the user moved the cursor (a jump or a seek), so the
/// plots follow it again even if they were zoomed or dragged elsewhere.
pub fn timeline_ui(ui: &mut Ui, timeline: &mut Timeline, store: &Store, window_s: f64) -> bool {
    let end = store.last_t_s();
    let before = timeline.cursor_t_s;
    // The change last jumped to, so the row can say where it is while the cursor stays put.
    let jumped_id = egui::Id::unique("replay_jumped_to");
    let mut jumped: Option<f64> = None;
    ui.horizontal(|ui| {
        let play = if timeline.playing { "Pause replay" } else { "Play" };
        if ui.button(play).clicked() {
            timeline.toggle_play(end);
        }
        let speed_label = ui.label("speed").id;
        egui::ComboBox::from_id_salt("replay_speed")
            .selected_text(format!("{}x", timeline.speed))
            .show_ui(ui, |ui| {
                for s in SPEEDS {
                    ui.selectable_value(&mut timeline.speed, s, format!("{s}x"));
                }
            })
            .response
            .labelled_by(speed_label);
        if let Some(t) = jump_controls(ui, timeline, store) {
            jumped = Some(t);
        }
        if let Some(t) = jumped {
            timeline.jump_to(t, window_s, end);
            ui.data_mut(|d| d.insert_temp(jumped_id, t));
        }
    });
    ui.horizontal(|ui| {
        let mut t = shown_cursor(timeline, store);
        let label = ui.label("position").id;
        ui.spacing_mut().slider_width = (ui.available_width() - 120.0).max(100.0);
        let shown = t;
        let r = ui.add(egui::Slider::new(&mut t, 0.0..=end.max(0.01)).suffix(" s").max_decimals(2)).labelled_by(label);
        // Only a move by the user seeks: the slider may round the value it shows (to 2
        // decimals) or re-clamp it while the file is still loading, and that must not move
        // the cursor.
        if r.changed() && (t - shown).abs() > 0.005 {
            timeline.seek(t, end);
        }
    });
    // One line, so the panel does not grow and shrink as the values' widths change.
    let line = readout(store, shown_cursor(timeline, store));
    ui.add(egui::Label::new(RichText::new(&line).monospace()).truncate()).on_hover_text(line);
    // Said while the cursor stays where the jump put it: on the change, the panels showing
    // the robot then, the plots running on past it.
    let last_jump: Option<f64> = ui.data(|d| d.get_temp(jumped_id));
    if let Some(t) = last_jump {
        if timeline.lookahead_s > 0.0 && (timeline.cursor_t_s - t.min(end)).abs() < 1e-6 {
            let past = timeline.view_end_t_s(end) - timeline.cursor_t_s;
            ui.small(format!(
                "the cursor is on the change at {t:.2} s: the panels show the robot then, the plots {past:.2} s past it"
            ));
        } else {
            ui.data_mut(|d| d.remove::<f64>(jumped_id));
        }
    }
    timeline.cursor_t_s != before
}
