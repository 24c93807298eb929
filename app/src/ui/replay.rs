//! The replay's timeline (play/pause, speed, scrub, jump to changes, the values at the cursor)
//! and the dialog that opens a recording.

use std::path::{Path, PathBuf};

use egui::{RichText, Ui};

use super::Intent;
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

/// The "Open recording" dialog: the recordings folder, newest first, and a path field. A
/// click opens one run; ticks pick several for the Compare view.
#[derive(Debug, Clone, Default)]
pub struct OpenDialog {
    pub open: bool,
    pub path: String,
    files: Vec<(PathBuf, String)>,
    /// The runs ticked for comparing, in the order ticked (A, B, C…).
    ticked: Vec<PathBuf>,
}

impl OpenDialog {
    pub fn show(&mut self, dir: &Path) {
        self.open = true;
        self.files = list_recordings(dir);
        self.ticked.retain(|p| self.files.iter().any(|(f, _)| f == p));
    }
}

/// Recordings in `dir` (`*.mcap`, and the lab's MATLAB `*.mat`), newest first, each with its
/// size for the list.
pub fn list_recordings(dir: &Path) -> Vec<(PathBuf, String)> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut files: Vec<(PathBuf, std::time::SystemTime, u64)> = entries
        .filter_map(Result::ok)
        .filter(|e| {
            e.path().extension().is_some_and(|x| x.eq_ignore_ascii_case("mcap") || x.eq_ignore_ascii_case("mat"))
        })
        .filter_map(|e| {
            let meta = e.metadata().ok()?;
            Some((e.path(), meta.modified().ok()?, meta.len()))
        })
        .collect();
    files.sort_by_key(|f| std::cmp::Reverse(f.1));
    files
        .into_iter()
        .map(|(p, _, len)| {
            let name = p.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
            (p, format!("{name}  ({:.1} MB)", len as f64 / 1e6))
        })
        .collect()
}

pub fn open_dialog_ui(ctx: &egui::Context, dialog: &mut OpenDialog, dir: &Path) -> Option<Intent> {
    let mut intent = None;
    let mut open = dialog.open;
    egui::Window::new("Open recording").open(&mut open).collapsible(false).show(ctx, |ui| {
        ui.label(RichText::new(format!("In {}:", dir.display())).strong());
        if dialog.files.is_empty() {
            ui.label("no recordings yet");
        }
        egui::ScrollArea::vertical().max_height(240.0).show(ui, |ui| {
            for (path, text) in &dialog.files {
                ui.horizontal(|ui| {
                    let at = dialog.ticked.iter().position(|p| p == path);
                    let mut on = at.is_some();
                    let tick = ui.checkbox(&mut on, "compare").on_hover_text("tick runs, then Compare ticked");
                    if tick.changed() {
                        match at {
                            Some(i) => drop(dialog.ticked.remove(i)),
                            None => dialog.ticked.push(path.clone()),
                        }
                    }
                    if ui.selectable_label(false, text).on_hover_text("open as a replay").clicked() {
                        intent = Some(Intent::OpenReplay(path.clone()));
                    }
                });
            }
        });
        let n = dialog.ticked.len();
        let max = station::compare::MAX_RUNS;
        let compare = ui.add_enabled((1..=max).contains(&n), egui::Button::new(format!("Compare ticked ({n})")));
        ui.horizontal(|ui| {
            if compare.on_disabled_hover_text(format!("tick 1 to {max} runs")).clicked() {
                intent = Some(Intent::PickForCompare(std::mem::take(&mut dialog.ticked)));
            }
            let analyse = ui.add_enabled(n > 0, egui::Button::new(format!("Analyse ticked ({n})")));
            if analyse.on_hover_text("Fit the models on all of them together, as `analyze` does").clicked() {
                intent = Some(Intent::AnalyseFiles(std::mem::take(&mut dialog.ticked)));
            }
        });
        ui.separator();
        ui.horizontal(|ui| {
            let label = ui.label("file").id;
            let r = ui.add(egui::TextEdit::singleline(&mut dialog.path).desired_width(320.0)).labelled_by(label);
            let enter = r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            if (ui.button("Open").clicked() || enter) && !dialog.path.trim().is_empty() {
                let path = PathBuf::from(dialog.path.trim());
                // A folder is its runs, analysed together; a file is replayed.
                intent = Some(if path.is_dir() {
                    Intent::AnalyseFiles(station::labreport::expand(std::slice::from_ref(&path)).unwrap_or_default())
                } else {
                    Intent::OpenReplay(path)
                });
            }
        });
        ui.small("A folder's runs are analysed together. Or drop an .mcap file on the window.");
    });
    dialog.open = open && intent.is_none();
    intent
}
