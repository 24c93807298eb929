//! The station's window. Panels read the store and return intents; [`StationApp::apply`]
//! carries them out. The UI thread only drains the link's channel, for a few ms a frame.

pub mod analysis;
pub mod connect;
pub mod gains;
pub mod keypad;
pub mod plots;
pub mod replay;
pub mod status;

use std::sync::Arc;
use std::time::{Duration, Instant};

use egui::RichText;
use protocol::Key;
use serde::{Deserialize, Serialize};

use connect::ConnectForm;
use gains::{GainsForm, GainsState};
use keypad::KeypadState;
use plots::PlotView;
use replay::OpenDialog;
use station::link::ports::{self, PortInfo};
use station::link::{Command, Failure, LinkConfig, LinkHandle, Waker};
use station::record::live::LiveRecorder;
use station::record::replay::Timeline;
use station::store::Store;

/// What the user asked for this frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Intent {
    Key(Key),
    Send(Command),
    Connect(LinkConfig),
    Disconnect,
    RefreshPorts,
    StartRecording,
    StopRecording,
    /// Replay a recording (dialog, drag-and-drop, `gui --replay`).
    OpenReplay(std::path::PathBuf),
    ShowOpenDialog,
    /// Switch the central view between plots and analysis.
    ShowAnalysis(bool),
    /// Analyse the session so far (on its own thread).
    RunAnalysis,
}

/// What is remembered between sessions.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    pub connect: ConnectForm,
    pub window_s: Option<f64>,
}

const SETTINGS_KEY: &str = "groundstation.settings";
/// Most time a frame spends moving events from the link into the store.
const DRAIN_BUDGET: Duration = Duration::from_millis(3);

pub struct StationApp {
    pub store: Store,
    link: Option<LinkHandle>,
    waker: Waker,
    pub view: PlotView,
    pub gains: GainsForm,
    pub connect: ConnectForm,
    ports: Vec<PortInfo>,
    config: Option<LinkConfig>,
    recorder: Option<LiveRecorder>,
    /// Where recordings go (`recordings/` under the working directory by default).
    pub recordings_dir: std::path::PathBuf,
    /// The outcome of the last recording, for the status line.
    pub record_note: Option<String>,
    /// `Some` while replaying: which moment is shown.
    pub timeline: Option<Timeline>,
    pub open_dialog: OpenDialog,
    pub analysis: analysis::AnalysisState,
}

impl std::fmt::Debug for StationApp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StationApp").field("samples", &self.store.series.len()).finish_non_exhaustive()
    }
}

impl StationApp {
    /// A station with no link yet; `waker` is called from the link thread to request a repaint.
    pub fn new(waker: Waker, settings: Settings) -> Self {
        let mut view = PlotView::default();
        if let Some(w) = settings.window_s {
            view.window_s = w;
        }
        StationApp {
            store: Store::new(),
            link: None,
            waker,
            view,
            gains: GainsForm::default(),
            connect: settings.connect,
            ports: ports::list(),
            config: None,
            recorder: None,
            recordings_dir: "recordings".into(),
            record_note: None,
            timeline: None,
            open_dialog: OpenDialog::default(),
            analysis: analysis::AnalysisState::default(),
        }
    }

    /// For eframe: restores the settings and connects to `config`.
    pub fn from_creation_context(
        cc: &eframe::CreationContext<'_>,
        config: Option<LinkConfig>,
        replay: Option<std::path::PathBuf>,
    ) -> Self {
        let settings: Settings = cc.storage.and_then(|s| eframe::get_value(s, SETTINGS_KEY)).unwrap_or_default();
        let ctx = cc.egui_ctx.clone();
        let mut app = StationApp::new(Arc::new(move || ctx.request_repaint()), settings);
        let config = config.unwrap_or_else(|| LinkConfig { source: station::link::Source::demo(), legacy: None });
        app.connect.set_from(&config);
        match replay {
            Some(path) => app.open_replay(&path),
            None => app.connect_to(config),
        }
        app
    }

    /// Replays a recording through the same door as a live link; the session so far (and its
    /// recording, if any) ends first.
    pub fn open_replay(&mut self, path: &std::path::Path) {
        self.stop_recording();
        self.forget_analysis();
        self.store = Store::new();
        self.gains = GainsForm::default();
        self.config = None;
        self.link = None;
        match station::record::replay::open(path, self.waker.clone()) {
            Ok(h) => self.link = Some(h),
            Err(e) => {
                self.store.link = station::store::LinkState::Failed(format!("cannot start the replay thread: {e}"))
            }
        }
        // The first window is in view at once; the user presses Play or scrubs.
        self.timeline = Some(Timeline { cursor_t_s: self.view.window_s, ..Timeline::default() });
        self.view.follow = true;
        self.view.paused = false;
    }

    pub fn settings(&self) -> Settings {
        Settings { connect: self.connect.clone(), window_s: Some(self.view.window_s) }
    }

    /// Connects to a source; the previous link (if any) is closed first.
    pub fn connect_to(&mut self, config: LinkConfig) {
        self.link = None;
        self.timeline = None;
        self.config = Some(config.clone());
        match LinkHandle::spawn(config, self.waker.clone()) {
            Ok(h) => self.link = Some(h),
            Err(e) => self.store.link = station::store::LinkState::Failed(format!("cannot start the link thread: {e}")),
        }
    }

    /// Uses an already built link (tests drive a stepped one).
    pub fn attach(&mut self, link: LinkHandle, config: LinkConfig) {
        self.link = Some(link);
        self.config = Some(config);
    }

    /// The file being recorded to, if any.
    pub fn recording(&self) -> Option<&std::path::Path> {
        self.recorder.as_ref().map(LiveRecorder::path)
    }

    fn start_recording(&mut self) {
        let Some(config) = &self.config else {
            self.record_note = Some("connect first: a recording belongs to a session".into());
            return;
        };
        if let Err(e) = std::fs::create_dir_all(&self.recordings_dir) {
            self.record_note = Some(format!("cannot create {}: {e}", self.recordings_dir.display()));
            return;
        }
        let path = self.recordings_dir.join(station::record::live::file_name(jiff::Timestamp::now()));
        match LiveRecorder::start(&path, config) {
            Ok(r) => {
                self.recorder = Some(r);
                self.record_note = None;
            }
            Err(e) => self.record_note = Some(e.to_string()),
        }
    }

    fn stop_recording(&mut self) {
        let Some(r) = self.recorder.take() else { return };
        let path = r.path().display().to_string();
        let dropped = r.dropped;
        self.record_note = Some(match r.stop() {
            Ok(n) if dropped == 0 => format!("saved {path} ({n} messages)"),
            Ok(n) => format!("saved {path} ({n} messages; {dropped} events could not be queued)"),
            Err(e) => format!("recording {path} failed: {e}"),
        });
    }

    pub fn link_mut(&mut self) -> Option<&mut LinkHandle> {
        self.link.as_mut()
    }

    /// Moves waiting events into the store, for at most `DRAIN_BUDGET`.
    pub fn drain(&mut self) {
        let Some(link) = &self.link else { return };
        let start = Instant::now();
        while let Some(e) = link.try_recv() {
            if let Some(r) = &mut self.recorder {
                r.record(&e);
            }
            self.store.ingest(e);
            if start.elapsed() > DRAIN_BUDGET {
                // More next frame; make sure there is one.
                (self.waker)();
                break;
            }
        }
    }

    pub fn apply(&mut self, intent: Intent) {
        match intent {
            Intent::Key(k) => self.send(Command::Key(k)),
            Intent::Send(c) => self.send(c),
            Intent::Connect(c) => {
                // A new session gets its own recording and its own analysis.
                self.stop_recording();
                self.forget_analysis();
                self.store = Store::new();
                self.gains = GainsForm::default();
                self.connect_to(c);
            }
            Intent::Disconnect => {
                self.stop_recording();
                self.link = None;
                self.timeline = None;
                self.store.link = station::store::LinkState::Idle;
            }
            Intent::RefreshPorts => self.ports = ports::list(),
            Intent::StartRecording => self.start_recording(),
            Intent::StopRecording => self.stop_recording(),
            Intent::OpenReplay(path) => self.open_replay(&path),
            Intent::ShowOpenDialog => self.open_dialog.show(&self.recordings_dir),
            Intent::ShowAnalysis(on) => self.analysis.show = on,
            Intent::RunAnalysis => self.run_analysis(),
        }
    }

    fn send(&mut self, cmd: Command) {
        let result = match &self.link {
            Some(l) => l.send(cmd),
            None => Err(Failure::NotSent("not connected".into())),
        };
        if let Err(f) = result {
            self.store.refused_locally(cmd, f);
        }
    }

    /// An analysis belongs to the session it was made on.
    fn forget_analysis(&mut self) {
        self.analysis.job = None;
        self.analysis.outcome = None;
        self.analysis.error = None;
    }

    fn run_analysis(&mut self) {
        let name = match &self.store.link {
            station::store::LinkState::Replay { file, .. } => file.clone(),
            _ => "this session".to_owned(),
        };
        match station::analysis::session::Job::start(&self.store, &name, self.waker.clone()) {
            Ok(job) => {
                self.analysis.job = Some(job);
                self.analysis.error = None;
            }
            Err(e) => self.analysis.error = Some(format!("cannot start the analysis thread: {e}")),
        }
    }

    /// The moment the panels show: the cursor in a replay, now when live.
    pub fn shown_moment_t_s(&self) -> Option<f64> {
        self.timeline.as_ref().map(|t| replay::shown_cursor(t, &self.store))
    }

    /// Moves the replay on by this frame's time and keeps frames coming while it plays.
    fn play(&mut self, ui: &egui::Ui) {
        let Some(tl) = &mut self.timeline else { return };
        if tl.playing {
            let dt_s = ui.input(|i| f64::from(i.stable_dt)).min(0.1);
            tl.advance(dt_s, self.store.last_t_s());
            ui.ctx().request_repaint();
        }
    }

    /// The whole window, inside `ui`.
    pub fn show(&mut self, ui: &mut egui::Ui) {
        self.drain();
        self.play(ui);
        self.analysis.poll();
        let mut intents = Vec::new();
        if let Some(path) = ui.ctx().input(|i| i.raw.dropped_files.iter().map(|f| f.path().to_owned()).next()) {
            intents.push(Intent::OpenReplay(path));
        }
        let replaying = self.timeline.is_some();
        let can_command = !replaying && self.link.as_ref().is_some_and(|l| !l.is_legacy());
        egui::Panel::top("connect").show(ui, |ui| {
            ui.add_space(2.0);
            ui.horizontal(|ui| {
                // During a replay the form offers Connect (which ends the replay), not Disconnect.
                let live = self.link.is_some() && !replaying;
                intents.extend(connect::connect_ui(ui, &mut self.connect, &self.ports, live));
                ui.separator();
                if ui.button("Open recording").on_hover_text("Replay an MCAP file (or drop one here)").clicked() {
                    intents.push(Intent::ShowOpenDialog);
                }
                if replaying && ui.button("Close replay").clicked() {
                    intents.push(Intent::Disconnect);
                }
                let mut show = self.analysis.show;
                if ui
                    .toggle_value(&mut show, "Analysis")
                    .on_hover_text("Why the simulation disagrees with the robot")
                    .changed()
                {
                    intents.push(Intent::ShowAnalysis(show));
                }
                if !replaying {
                    ui.separator();
                    intents.extend(record_ui(ui, self.recording(), self.record_note.as_deref()));
                }
            });
        });
        intents.extend(replay::open_dialog_ui(ui.ctx(), &mut self.open_dialog, &self.recordings_dir));
        egui::Panel::bottom("status").show(ui, |ui| status::status_ui(ui, &self.store));
        if let Some(tl) = &mut self.timeline {
            let window_s = self.view.window_s;
            egui::Panel::bottom("timeline").show(ui, |ui| replay::timeline_ui(ui, tl, &self.store, window_s));
        }
        let at = self.shown_moment_t_s();
        let moment = self.store.moment(at);
        if replaying {
            // The (read-only) fields show the values of the moment, not the first read-back.
            self.gains = GainsForm::default();
        }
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
                let state =
                    GainsState { params: moment.params.as_ref(), recent: &moment.commands, enabled: can_command };
                intents.extend(gains::gains_ui(ui, &mut self.gains, &state));
                if !self.store.log.is_empty() {
                    ui.separator();
                    ui.collapsing("Log", |ui| {
                        for (t, line) in self.store.log.iter().rev().filter(|l| at.is_none_or(|a| l.0 <= a)).take(20) {
                            ui.small(format!("{t:8.2} s  {line}"));
                        }
                    });
                }
            });
        });
        if ui.ctx().input(|i| !i.raw.hovered_files.is_empty()) {
            egui::Area::new(egui::Id::unique("drop_hint"))
                .anchor(egui::Align2::CENTER_CENTER, [0.0, 0.0])
                .show(ui.ctx(), |ui| ui.heading("Drop the recording to replay it"));
        }
        egui::CentralPanel::default().show(ui, |ui| {
            if self.analysis.show {
                intents.extend(analysis::analysis_ui(ui, &self.analysis, self.store.series.len()));
            } else {
                plots::plots_ui(ui, &self.store, &mut self.view, at);
            }
        });
        for i in intents {
            self.apply(i);
        }
    }
}

/// The record toggle and what became of the last recording.
fn record_ui(ui: &mut egui::Ui, recording: Option<&std::path::Path>, note: Option<&str>) -> Option<Intent> {
    let mut intent = None;
    match recording {
        Some(path) => {
            if ui.button("Stop recording").clicked() {
                intent = Some(Intent::StopRecording);
            }
            ui.colored_label(egui::Color32::from_rgb(220, 60, 60), format!("REC {}", path.display()));
        }
        None => {
            if ui.button("Record").on_hover_text("Record this session to MCAP (recordings/)").clicked() {
                intent = Some(Intent::StartRecording);
            }
            if let Some(n) = note {
                ui.small(n);
            }
        }
    }
    intent
}

impl eframe::App for StationApp {
    fn logic(&mut self, _ctx: &egui::Context, _frame: &mut eframe::Frame) {
        // Also runs while the window is hidden, so the channel never backs up.
        self.drain();
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, SETTINGS_KEY, &self.settings());
    }
}
