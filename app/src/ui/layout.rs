//! The window's bars and panels, each a method that lays out its part of the frame and
//! returns what the user asked for: [`StationApp::show`] is the list of them.

use egui::RichText;

use super::gains::{GainsForm, GainsState};
use super::keypad::KeypadState;
use super::{
    Intent, StationApp, analysis, compare, experiment, experiment_blocked, foxglove, gains, keypad, laps, line,
    open_dialog, path, plots, rec_ui, redraw, replay, saved_ui, status, steps, trigger, tune, xy,
};

impl StationApp {
    /// Input for the whole window: a file dropped on it, Escape while an experiment runs.
    pub(super) fn window_input(&self, ui: &egui::Ui) -> Vec<Intent> {
        let mut intents = Vec::new();
        if let Some(path) = ui.ctx().input(|i| i.raw.dropped_files.iter().map(|f| f.path().to_owned()).next()) {
            intents.push(Intent::OpenReplay(path));
        }
        if self.session.experiment().is_some() && ui.ctx().input(|i| i.key_pressed(egui::Key::Escape)) {
            intents.push(Intent::AbortExperiment);
        }
        // `L` marks a lap, live, unless a text field has the focus.
        let typing = ui.ctx().memory(|m| m.focused().is_some());
        let live = self.session.link().is_some() && !self.session.replaying();
        if live
            && !typing
            && ui
                .ctx()
                .input(|i| i.events.iter().any(|e| matches!(e, egui::Event::Text(t) if t.eq_ignore_ascii_case("l"))))
        {
            intents.push(Intent::MarkLap);
        }
        intents
    }

    /// The source form and the view's buttons; under them, while an experiment runs, ABORT.
    pub(super) fn top_bar(&mut self, ui: &mut egui::Ui) -> Vec<Intent> {
        let mut intents = Vec::new();
        let replaying = self.session.replaying();
        egui::Panel::top("connect").show(ui, |ui| {
            ui.add_space(2.0);
            // On a narrow window the view buttons take a second row rather than fall off the edge.
            let narrow = ui.available_width() < 1400.0;
            let live = self.session.link().is_some() && !replaying;
            if narrow {
                ui.horizontal(|ui| {
                    intents.extend(super::connect::connect_ui(ui, &mut self.connect, &self.ports, live))
                });
                ui.horizontal(|ui| intents.extend(self.view_buttons_ui(ui, replaying)));
            } else {
                ui.horizontal(|ui| {
                    // During a replay the form offers Connect (which ends the replay), not Disconnect.
                    intents.extend(super::connect::connect_ui(ui, &mut self.connect, &self.ports, live));
                    ui.separator();
                    intents.extend(self.view_buttons_ui(ui, replaying));
                });
            }
        });
        if let Some(run) = self.session.experiment() {
            egui::Panel::top("experiment running").show(ui, |ui| intents.extend(experiment::running_ui(ui, run)));
        }
        intents
    }

    /// The open-file dialog and the "end the live session?" question, when they are up.
    pub(super) fn dialogs(&mut self, ui: &egui::Ui) -> Vec<Intent> {
        let mut intents: Vec<Intent> =
            open_dialog::open_dialog_ui(ui.ctx(), &mut self.open_dialog).into_iter().collect();
        if let Some(path) = self.confirm_replay.clone() {
            intents.extend(self.confirm_replay_ui(ui.ctx(), &path));
        }
        if !self.gate_refused.is_empty() {
            intents.extend(super::gate::gate_ui(ui.ctx(), &self.gate_refused));
        }
        intents
    }

    /// The bottom bar: the recording (or what was saved), the link's state, Foxglove, the
    /// redraw pace.
    pub(super) fn status_bar(&mut self, ui: &mut egui::Ui) -> Vec<Intent> {
        let mut intents = Vec::new();
        let replaying = self.session.replaying();
        let session = &mut self.session;
        let fox = foxglove::FoxgloveState {
            serving: session.foxglove().map(station::foxglove::FoxgloveServer::addr),
            clients: session.foxglove().map(station::foxglove::FoxgloveServer::clients).unwrap_or_default(),
            dropped: session.foxglove().map_or(0, station::foxglove::FoxgloveServer::dropped_total),
            note: self.foxglove_error.as_ref().map(ToString::to_string),
        };
        let recording = session.recording_status();
        let saved_note = self
            .folder_error
            .clone()
            .or_else(|| session.record_end().map(crate::words::recording))
            .filter(|_| !replaying);
        let (fox_form, redraw) = (&mut self.foxglove, &mut self.redraw);
        egui::Panel::bottom("status").show(ui, |ui| {
            // The recording in progress (or what was saved) first: the bar is always on
            // screen, and a row added here moves no control above it.
            if let Some(status) = &recording {
                ui.horizontal(|ui| rec_ui(ui, status));
            } else if let Some(note) = &saved_note {
                ui.horizontal(|ui| intents.extend(saved_ui(ui, note, session.last_saved())));
            }
            status::status_ui(ui, session.store());
            ui.horizontal(|ui| {
                intents.extend(foxglove::foxglove_ui(ui, fox_form, &fox));
                ui.separator();
                redraw::redraw_ui(ui, redraw);
            });
        });
        intents
    }

    /// A replay's timeline: a seek, play or speed goes to the session at once.
    pub(super) fn timeline_bar(&mut self, ui: &mut egui::Ui) {
        let Some(mut tl) = self.session.timeline().cloned() else { return };
        let window_s = self.view.window_s;
        let store = self.session.store();
        let moved =
            egui::Panel::bottom("timeline").show(ui, |ui| replay::timeline_ui(ui, &mut tl, store, window_s)).inner;
        let playing = tl.playing;
        self.session.set_timeline(tl);
        if moved && !playing {
            // Show the cursor, wherever the plots had been zoomed or dragged to.
            self.view.follow = true;
            self.view.paused = false;
        }
    }

    /// The controls on the right: keypad, gains, Tune, Experiment, the robot's log.
    pub(super) fn side_panel(&mut self, ui: &mut egui::Ui) -> Vec<Intent> {
        let mut intents = Vec::new();
        let replaying = self.session.replaying();
        let can_command = self.session.can_command();
        let at = self.session.shown_moment_t_s();
        if replaying {
            // The (read-only) fields show the values of the moment, not the first read-back.
            self.gains = GainsForm::default();
        }
        let on_track = self.session.track().is_some();
        let store = self.session.store();
        let moment = store.moment(at);
        egui::Panel::right("controls").resizable(true).default_size(330.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                if replaying {
                    ui.label(RichText::new("Replay: the panels show the robot as it was at the cursor.").italics());
                }
                let keypad = KeypadState {
                    entry: moment.params.map(|p| p.entry),
                    last_ack: moment.last_ack,
                    enabled: can_command,
                };
                intents.extend(keypad::keypad_ui(ui, &keypad));
                ui.separator();
                let state = GainsState {
                    params: moment.params.as_ref(),
                    recent: &moment.commands,
                    enabled: can_command,
                    line_following: store.line.params.is_some_and(|p| p.following),
                };
                intents.extend(gains::gains_ui(ui, &mut self.gains, &state));
                ui.separator();
                intents.extend(line_section(ui, &mut self.line, store, &moment, at, can_command, on_track));
                let tune_state = tune::TuneState {
                    motors: self.session.analysis().outcome().map(|o| o.report.motors.as_slice()),
                    params: store.params.as_ref(),
                    can_send: can_command,
                    store,
                    designing: self.session.designing(),
                    model_generation: self.session.analysis().generation(),
                };
                egui::CollapsingHeader::new("Tune").default_open(false).show(ui, |ui| {
                    intents.extend(tune::tune_ui(ui, &mut self.tune, &tune_state));
                    intents.extend(super::gate::limits_ui(ui, self.session.gate_limits()));
                });
                if let Some(v) = self.session.link().and_then(|l| l.robot_protocol()) {
                    self.experiment.robot_protocol = v;
                }
                let blocked = experiment_blocked(&self.session, self.experiment.plan());
                let note = self.session.experiment_end().map(crate::words::experiment);
                let state = experiment::ExperimentState {
                    running: self.session.experiment(),
                    blocked: blocked.as_deref(),
                    note: note.as_deref(),
                    restorable: self.session.restorable_references(),
                    segments: match self.session.experiment_end() {
                        Some(station::experiment::ExperimentEnd::Ended { outcome, .. }) => &outcome.segments,
                        _ => &[],
                    },
                };
                egui::CollapsingHeader::new("Experiment").default_open(false).show(ui, |ui| {
                    intents.extend(experiment::experiment_ui(ui, &mut self.experiment, &state));
                });
                if !store.log.is_empty() {
                    ui.separator();
                    ui.collapsing("Log", |ui| {
                        for (t, line) in store.log.iter().rev().filter(|l| at.is_none_or(|a| l.0 <= a)).take(20) {
                            ui.small(format!("{t:8.2} s  {line}"));
                        }
                    });
                }
            });
        });
        intents
    }

    /// "Drop the recording to replay it" while a file is dragged over the window.
    pub(super) fn drop_hint(&self, ui: &egui::Ui) {
        if ui.ctx().input(|i| !i.raw.hovered_files.is_empty()) {
            egui::Area::new(egui::Id::unique("drop_hint"))
                .anchor(egui::Align2::CENTER_CENTER, [0.0, 0.0])
                .show(ui.ctx(), |ui| ui.heading("Drop the recording to replay it"));
        }
    }

    /// The middle: the Analysis page, the path, or the plots.
    pub(super) fn central_panel(&mut self, ui: &mut egui::Ui) -> Vec<Intent> {
        let mut intents = Vec::new();
        let at = self.session.shown_moment_t_s();
        egui::CentralPanel::default().show(ui, |ui| {
            if !self.compare.show && !self.analysis.show && !self.path.show {
                match self.view.mode {
                    plots::Mode::Trigger => {
                        plots::controls_ui(ui, &mut self.view);
                        trigger::trigger_ui(ui, &mut self.trigger, &mut self.session);
                        return;
                    }
                    plots::Mode::Xy => {
                        plots::controls_ui(ui, &mut self.view);
                        xy::xy_ui(ui, &mut self.xy, &self.view, &self.session);
                        return;
                    }
                    plots::Mode::Time => {}
                }
            }
            let store = self.session.store();
            if self.compare.show {
                intents.extend(compare::compare_ui(ui, &mut self.compare, &self.session));
            } else if self.analysis.show {
                intents.extend(steps::steps_ui(ui, self.analysis.steps.as_deref()));
                let ab = match (self.view.cursors.a_t_s, self.view.cursors.b_t_s) {
                    (Some(a), Some(b)) => Some([a.min(b), a.max(b)]),
                    _ => None,
                };
                intents.extend(analysis::analysis_ui(ui, &mut self.analysis, &self.session, store.series.len(), ab));
            } else if self.path.show && self.path.laps {
                laps::laps_ui(ui, &self.session, at, &mut self.path.laps_shown, &mut self.path.laps_exported);
            } else if self.path.show {
                path::path_ui(ui, store, &mut self.path, at, self.session.track());
            } else {
                plots::plots_ui(ui, &self.session, &mut self.view, at);
            }
        });
        intents
    }
}

/// The line follower, for a robot that speaks v3 or a session that has its ticks; open from
/// the start for a robot on a track, or a session that followed a line.
fn line_section(
    ui: &mut egui::Ui,
    form: &mut line::LineForm,
    store: &station::store::Store,
    moment: &station::store::Moment,
    at: Option<f64>,
    can_command: bool,
    on_track: bool,
) -> Vec<Intent> {
    let v3 = store.robot.as_ref().is_some_and(|r| r.protocol >= 3);
    let has_line = !store.line.series.is_empty() || store.line.params.is_some();
    if !(v3 || has_line) {
        return Vec::new();
    }
    let open_line = !store.line.series.is_empty() || on_track;
    let state = line::LineState {
        params: store.line.params,
        now: at.map_or_else(
            || store.line.series.t_s.last().and_then(|&t| store.line.series.at(t)),
            |t| store.line.series.at(t),
        ),
        series: &store.line.series,
        at_t_s: at,
        recent: &moment.commands,
        enabled: can_command,
        last_lap_mark: {
            let marks = store.lap_marks();
            marks.last().map(|t| (marks.len(), *t))
        },
    };
    let mut intents = Vec::new();
    egui::CollapsingHeader::new("Line follower").default_open(open_line).show(ui, |ui| {
        intents.extend(line::line_ui(ui, form, &state));
    });
    ui.separator();
    intents
}
