//! The station's window. Panels read the store and return intents; [`StationApp::apply`]
//! carries them out. The UI thread only drains the link's channel, for a few ms a frame.

pub mod analysis;
pub mod axes;
pub mod bode;
pub mod compare;
pub mod connect;
pub mod cursors;
pub mod drive_mode;
pub mod experiment;
pub mod export;
pub mod foxglove;
pub mod gains;
pub mod gate;
mod intent;
pub mod keypad;
pub mod laps;
mod layout;
pub mod legend;
pub mod line;
pub mod memo;
pub mod open_dialog;
pub mod path;
pub mod plots;
mod record;
use record::{rec_ui, record_ui, saved_ui};
pub mod redraw;
pub mod replay;
pub mod spectrum;
pub mod status;
pub mod steps;
pub mod trigger;
pub mod tune;
pub mod xy;

use std::sync::Arc;
use std::time::Duration;

use serde::{Deserialize, Serialize};

use connect::ConnectForm;
use gains::GainsForm;
pub use intent::Intent;
use open_dialog::OpenDialog;
use plots::PlotView;
use station::link::ports::{self, PortInfo};
use station::link::{Command, LinkConfig, Waker};
use station::session::Session;
use station::settings::SourceSettings;

/// What is remembered between sessions.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    pub connect: ConnectForm,
    pub window_s: Option<f64>,
    /// At most this many repaints a second for new data, if the user chose it; otherwise
    /// [`redraw::GPU_HZ`], or [`redraw::SOFTWARE_HZ`] on a software renderer. Builds before
    /// the software pace saved their 30 Hz as `max_repaint_hz` whether chosen or not; that
    /// key is no longer read, so it cannot pin a software renderer at 30 Hz.
    pub redraw_hz: Option<f64>,
    /// What gains must keep to be sent without asking.
    pub gate: station::analysis::gate::GateLimits,
}

const SETTINGS_KEY: &str = "groundstation.settings";
/// Most time a frame spends moving events from the link into the store.
const DRAIN_BUDGET: Duration = Duration::from_millis(3);
/// A paused live view still wakes this often, only to move data into the store and the
/// recording (the link's queue holds a minute and more); it redraws on input.
const PAUSED_WAKE_MS: u64 = 5000;

/// The window: panel state (forms, plot view, dialogs) around the [`Session`] it drives.
pub struct StationApp {
    pub session: Session,
    pub view: PlotView,
    pub gains: GainsForm,
    pub line: line::LineForm,
    pub connect: ConnectForm,
    ports: Vec<PortInfo>,
    pub open_dialog: OpenDialog,
    pub analysis: analysis::AnalysisView,
    pub experiment: experiment::ExperimentForm,
    pub path: path::PathView,
    pub tune: tune::TuneForm,
    pub foxglove: foxglove::FoxgloveForm,
    pub compare: compare::CompareForm,
    pub trigger: trigger::TriggerForm,
    pub xy: xy::XyForm,
    /// When the last frame of a playing replay was drawn (egui's clock, s).
    last_play_s: Option<f64>,
    /// Why "Open folder" failed, shown in place of what was saved until the next recording.
    folder_error: Option<String>,
    /// Why the last attempt to serve Foxglove failed, for the status bar.
    foxglove_error: Option<station::foxglove::FoxgloveError>,
    /// A recording the user asked to open while live, waiting for "end the live session?".
    pub confirm_replay: Option<std::path::PathBuf>,
    /// Gains the gate refused, waiting for "send anyway?" (and the Tune panel's step, when
    /// they came from it).
    /// The gate's refusals waiting for "send anyway?": one per motor (a write to both is
    /// judged per wheel), each with the Tune panel's step when it came from there.
    pub gate_refused: Vec<(station::analysis::gate::GateCheck, Option<station::analysis::tune::Target>)>,
    /// The fewest milliseconds between repaints that new data asks for, read by the waker
    /// the link threads call: set every frame from the view (following, or paused).
    pub repaint_pace_ms: Arc<std::sync::atomic::AtomicU64>,
    pub redraw: redraw::Redraw,
}

impl std::fmt::Debug for StationApp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StationApp").field("session", &self.session).finish_non_exhaustive()
    }
}

impl StationApp {
    /// A station with no link yet; `waker` is called from the link thread to request a repaint.
    pub fn new(waker: Waker, settings: Settings) -> Self {
        let mut view = PlotView::default();
        if let Some(w) = settings.window_s {
            view.window_s = w;
        }
        let mut session = Session::new(waker);
        session.set_gate_limits(settings.gate);
        StationApp {
            session,
            view,
            gains: GainsForm::default(),
            line: line::LineForm::default(),
            connect: settings.connect,
            ports: ports::list(),
            open_dialog: OpenDialog::default(),
            analysis: analysis::AnalysisView::default(),
            experiment: experiment::ExperimentForm::default(),
            path: path::PathView::default(),
            tune: tune::TuneForm::default(),
            foxglove: foxglove::FoxgloveForm::default(),
            compare: compare::CompareForm::default(),
            trigger: trigger::TriggerForm::default(),
            xy: xy::XyForm::default(),
            last_play_s: None,
            folder_error: None,
            foxglove_error: None,
            confirm_replay: None,
            gate_refused: Vec::new(),
            repaint_pace_ms: Arc::new(std::sync::atomic::AtomicU64::new(33)),
            redraw: redraw::Redraw {
                chosen_hz: settings.redraw_hz.filter(|h| h.is_finite() && *h >= 1.0),
                software: None,
            },
        }
    }

    /// For eframe: restores the settings and connects to `config`.
    pub fn from_creation_context(
        cc: &eframe::CreationContext<'_>,
        config: Option<LinkConfig>,
        replay: Option<std::path::PathBuf>,
        mat_layout: Option<protocol::legacy::Layout>,
    ) -> Self {
        let settings: Settings = cc.storage.and_then(|s| eframe::get_value(s, SETTINGS_KEY)).unwrap_or_default();
        let ctx = cc.egui_ctx.clone();
        let pace = Arc::new(std::sync::atomic::AtomicU64::new(33));
        let paced = pace.clone();
        // New data asks for a frame no sooner than the pace allows; egui merges the requests.
        let waker: Waker = Arc::new(move || {
            ctx.request_repaint_after(Duration::from_millis(paced.load(std::sync::atomic::Ordering::Relaxed)));
        });
        let mut app = StationApp::new(waker, settings);
        app.repaint_pace_ms = pace;
        app.redraw.software = software_renderer(cc);
        if app.redraw.software.is_some() {
            // The panels' backgrounds are the window's clear colour instead (`clear_color`):
            // the same pixels, without a window's worth of shading on the CPU every frame.
            cc.egui_ctx.all_styles_mut(|s| s.visuals.panel_fill = egui::Color32::TRANSPARENT);
        }
        let config = config.unwrap_or_else(|| LinkConfig { source: station::link::Source::demo(), legacy: None });
        app.connect.source = SourceSettings::from_config(&config);
        app.session.set_mat_layout(mat_layout);
        match replay {
            Some(path) => app.apply(Intent::OpenReplay(path)),
            None => app.apply(Intent::Connect(config)),
        }
        app
    }

    pub fn settings(&self) -> Settings {
        Settings {
            connect: self.connect.clone(),
            window_s: Some(self.view.window_s),
            redraw_hz: self.redraw.chosen_hz,
            gate: self.session.gate_limits(),
        }
    }

    /// Moves waiting events into the store, for at most `DRAIN_BUDGET`, and the experiment on.
    pub fn drain(&mut self) {
        self.session.drain(DRAIN_BUDGET);
        self.session.poll_experiment();
        self.session.poll_predictions();
        if let Some((motor, g)) = self.session.poll_design() {
            self.tune.proposed(motor.index(), g.kp, g.ki);
        }
    }

    pub fn apply(&mut self, intent: Intent) {
        match intent {
            Intent::Key(k) => self.session.send(Command::Key(k)),
            Intent::Send(_)
            | Intent::SendRefusedAnyway
            | Intent::SetGateLimits(_)
            | Intent::DismissGate
            | Intent::SendTuned { .. } => self.apply_gains(intent),
            Intent::ShowOpenDialog | Intent::ShowAnalysis(_) | Intent::ShowCompare(_) | Intent::PickForCompare(_) => {
                self.apply_view(intent)
            }
            Intent::MarkLap => self.session.mark_lap(),
            Intent::Connect(c) => {
                self.session.connect(c);
                self.forget_session();
            }
            Intent::Disconnect => self.session.disconnect(),
            Intent::RefreshPorts => self.ports = ports::list(),
            Intent::StartRecording => {
                self.folder_error = None;
                self.session.start_recording();
            }
            Intent::StopRecording => {
                self.folder_error = None;
                self.session.stop_recording();
            }
            Intent::ExportHeader { gains, target } => {
                self.tune.exported = Some(match self.session.export_c_header(&gains, &target) {
                    Some(Ok(path)) => format!("wrote {}: #include it in main.c", path.display()),
                    Some(Err(e)) => format!("the header could not be written: {e}"),
                    None => "no analysis of these motors to write the header from".to_owned(),
                });
            }
            Intent::SetDriveMode(mode) => {
                // The control is fixed while recording; a change that slips through is refused.
                if let Err(refused) = self.session.set_drive_mode(mode) {
                    self.folder_error = Some(refused.to_string());
                }
            }
            Intent::OpenFolder(folder) => {
                if let Err(e) = open_folder(&folder) {
                    self.folder_error = Some(format!("cannot open {}: {e}", folder.display()));
                }
            }
            Intent::OpenReplay(path) if self.session.link().is_some() && !self.session.replaying() => {
                self.confirm_replay = Some(path);
            }
            Intent::OpenReplay(path) | Intent::OpenReplayConfirmed(path) => {
                self.confirm_replay = None;
                self.session.open_replay(&path, self.view.window_s);
                self.forget_session();
                self.view.follow = true;
                self.view.paused = false;
            }
            Intent::Compare { files, align, motor } => self.session.compare_runs(files, align, motor),
            Intent::AnalyseFiles(files) => {
                self.apply(Intent::ShowAnalysis(true));
                self.session.analyse_files(files);
            }
            Intent::RunAnalysis(scope) => {
                self.analysis.show = true;
                self.session.run_analysis(scope);
            }
            Intent::StartExperiment { plan, motor } => {
                // A refusal is said in the experiment panel (the session keeps the reason).
                let _ = self.session.start_experiment(plan, motor, None, None);
            }
            Intent::AbortExperiment => self.session.abort_experiment(),
            Intent::RestoreReferences => {
                self.session.restore_references();
            }
            Intent::ProposeGains { motor, target } => {
                self.session.propose_gains(motor, target);
            }
            Intent::Foxglove(Some(addr)) => {
                // A failure is shown beside the switch.
                self.foxglove_error = self.session.serve_foxglove(&addr).err();
            }
            Intent::Foxglove(None) => self.session.stop_foxglove(),
            Intent::MeasureSteps => {
                self.analysis.steps = Some(station::analysis::steps::of_store(self.session.store()));
            }
        }
    }

    /// Writes and the gate: gains go through it, a refusal waits for "send anyway?".
    fn apply_gains(&mut self, intent: Intent) {
        match intent {
            // Outside the firmware's limits: refused as such on the way out, before any gate.
            Intent::Send(c @ Command::SetGains { .. }) if c.check(&protocol::Limits::FIRMWARE).is_err() => {
                self.session.send(c);
            }
            Intent::Send(Command::SetGains { motor, kp, ki }) => {
                // Each wheel through the gate (a write to both is one per wheel); every refusal
                // is asked about, not only the last.
                self.gate_refused.clear();
                for wheel in protocol::Wheel::ALL.into_iter().filter(|w| motor.includes(w.index())) {
                    let gated = self.session.send_gains(wheel, f64::from(kp), f64::from(ki), false, None);
                    if gated.sent.is_none() {
                        self.gate_refused.push((gated.check, None));
                    }
                }
            }
            Intent::Send(c) => self.session.send(c),
            Intent::SendRefusedAnyway => {
                for (check, tuned) in std::mem::take(&mut self.gate_refused) {
                    match tuned {
                        Some(target) => {
                            self.session.send_tuned(check.motor, (check.kp, check.ki), &target, true);
                        }
                        None => {
                            self.session.send_gains(check.motor, check.kp, check.ki, true, None);
                        }
                    }
                }
            }
            Intent::SetGateLimits(limits) => self.session.set_gate_limits(limits),
            Intent::DismissGate => self.gate_refused.clear(),
            Intent::SendTuned { motor, kp, ki, target, force } => {
                let gated = self.session.send_tuned(motor, (kp, ki), &target, force);
                self.gate_refused = gated.sent.is_none().then_some((gated.check, Some(target))).into_iter().collect();
            }
            _ => {}
        }
    }

    /// Which view is up: the open dialog, Analysis, Compare.
    fn apply_view(&mut self, intent: Intent) {
        match intent {
            Intent::ShowOpenDialog => {
                let waker = self.session.waker();
                self.open_dialog.show(self.session.recordings_dir(), waker);
            }
            Intent::ShowAnalysis(on) => {
                self.analysis.show = on;
                if on {
                    self.path.show = false;
                    self.compare.show = false;
                }
            }
            Intent::ShowCompare(on) => {
                self.compare.show = on;
                if on {
                    self.path.show = false;
                    self.analysis.show = false;
                }
            }
            Intent::PickForCompare(files) => {
                self.compare.add(files);
                self.apply(Intent::ShowCompare(true));
                if let Ok(i) = self.compare.request() {
                    self.apply(i);
                }
            }
            _ => {}
        }
    }

    /// A new session (a connection, a replay) replaced the store: what the panels kept of the
    /// old one goes with it — the step table, Tune's proposed and typed gains, the gains
    /// form, the Analysis page's zoom and scroll position. (The session itself forgets its
    /// analysis, experiment note and pending predictions.)
    fn forget_session(&mut self) {
        self.gains = GainsForm::default();
        self.tune = tune::TuneForm::default();
        let epoch = self.analysis.epoch + 1;
        self.analysis = analysis::AnalysisView { show: self.analysis.show, epoch, ..Default::default() };
    }

    /// "Open this recording and end the live session?" — the live link is not dropped unasked.
    fn confirm_replay_ui(&mut self, ctx: &egui::Context, path: &std::path::Path) -> Option<Intent> {
        let mut intent = None;
        let name = path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned());
        let recording = self.session.recording().is_some();
        let modal = egui::Modal::new(egui::Id::unique("confirm replay")).show(ctx, |ui| {
            ui.heading(format!("Open {name}?"));
            ui.label("This ends the live session: the link to the robot is closed.");
            if recording {
                ui.label("The recording in progress is finished and saved first.");
            }
            ui.horizontal(|ui| {
                if ui.button("End live session and open").clicked() {
                    intent = Some(Intent::OpenReplayConfirmed(path.to_owned()));
                }
                if ui.button("Stay live").clicked() {
                    self.confirm_replay = None;
                }
            });
        });
        if modal.should_close() && intent.is_none() {
            self.confirm_replay = None;
        }
        intent
    }

    /// Open recording, Close replay, Analysis, Path, Record.
    fn view_buttons_ui(&mut self, ui: &mut egui::Ui, replaying: bool) -> Vec<Intent> {
        let mut intents = Vec::new();
        if ui.button("Open recording").on_hover_text("Replay an MCAP or MATLAB file (or drop one here)").clicked() {
            intents.push(Intent::ShowOpenDialog);
        }
        if replaying && ui.button("Close replay").clicked() {
            intents.push(Intent::Disconnect);
        }
        let mut show = self.analysis.show;
        if ui.toggle_value(&mut show, "Analysis").on_hover_text("Why the simulation disagrees with the robot").changed()
        {
            intents.push(Intent::ShowAnalysis(show));
        }
        let mut path = self.path.show && !self.path.laps;
        if ui.toggle_value(&mut path, "Path").on_hover_text("Where the robot went (odometry)").changed() {
            self.path.show = path;
            self.path.laps = false;
            if path {
                intents.extend([Intent::ShowAnalysis(false), Intent::ShowCompare(false)]);
            }
        }
        let mut laps = self.path.show && self.path.laps;
        if ui.toggle_value(&mut laps, "Laps").on_hover_text("Lap times, and each lap against the best").changed() {
            self.path.show = laps;
            self.path.laps = laps;
            if laps {
                intents.extend([Intent::ShowAnalysis(false), Intent::ShowCompare(false)]);
            }
        }
        let mut compare = self.compare.show;
        if ui.toggle_value(&mut compare, "Compare").on_hover_text("Runs laid over each other at a step").changed() {
            intents.push(Intent::ShowCompare(compare));
        }
        if !replaying {
            ui.separator();
            intents.extend(record_ui(ui, self.session.recording().is_some()));
            let recording = self.session.recording().is_some();
            intents.extend(drive_mode::drive_mode_ui(ui, self.session.drive_mode(), recording));
        }
        intents
    }

    /// How long new data waits for a frame: 1/max rate while data is in view, five seconds
    /// (`PAUSED_WAKE_MS`) for a paused live view, which redraws on input.
    pub fn repaint_pace(&self) -> u64 {
        let live_paused = self.view.paused && !self.session.replaying();
        if live_paused { PAUSED_WAKE_MS } else { (1000.0 / self.redraw.hz()).round() as u64 }
    }

    /// Moves the replay on by this frame's time and keeps frames coming while it plays.
    fn play(&mut self, ui: &egui::Ui) {
        // The wall-clock time since the last frame, not egui's smoothed frame time: frames
        // come when they come, and 1x must be real time however few there are.
        let now_s = ui.input(|i| i.time);
        let dt_s = self.last_play_s.map_or(0.0, |t| (now_s - t).clamp(0.0, 0.25));
        let playing = self.session.advance_replay(dt_s);
        self.last_play_s = playing.then_some(now_s);
        if playing {
            ui.ctx().request_repaint_after(Duration::from_secs_f64(1.0 / self.redraw.hz()));
        }
    }

    /// The whole window, inside `ui`: the session moves on, each bar and panel adds what the
    /// user asked for, and the session applies it.
    pub fn show(&mut self, ui: &mut egui::Ui) {
        self.drain();
        self.play(ui);
        self.repaint_pace_ms.store(self.repaint_pace(), std::sync::atomic::Ordering::Relaxed);
        self.session.poll_analysis();
        self.session.poll_compare();
        let mut intents = self.window_input(ui);
        intents.extend(self.top_bar(ui));
        intents.extend(self.dialogs(ui));
        intents.extend(self.status_bar(ui));
        self.timeline_bar(ui);
        intents.extend(self.side_panel(ui));
        self.drop_hint(ui);
        intents.extend(self.central_panel(ui));
        for i in intents {
            self.apply(i);
        }
    }
}

/// The renderer's name if it draws on the CPU, so the redraw pace can suit it.
fn software_renderer(cc: &eframe::CreationContext<'_>) -> Option<String> {
    use eframe::glow::HasContext as _;
    let name = if let Some(gl) = &cc.gl {
        // SAFETY: a plain string query on the context eframe made current for this call.
        unsafe { gl.get_parameter_string(eframe::glow::RENDERER) }
    } else if let Some(state) = &cc.wgpu_render_state {
        let info = state.adapter.get_info();
        if info.device_type == eframe::wgpu::DeviceType::Cpu {
            return Some(info.name);
        }
        info.name
    } else {
        return None;
    };
    redraw::is_software(&name).then_some(name)
}

/// Why an experiment cannot start now, in words (`None`: it can).
fn experiment_blocked(session: &Session, plan: &station::experiment::plan::Plan) -> Option<String> {
    if session.experiment().is_some() {
        return Some("an experiment is running".into());
    }
    session.preflight(plan).err().map(|e| e.to_string())
}

/// Opens `folder` in the desktop's file manager.
fn open_folder(folder: &std::path::Path) -> std::io::Result<()> {
    let opener = if cfg!(target_os = "macos") {
        "open"
    } else if cfg!(target_os = "windows") {
        "explorer"
    } else {
        "xdg-open"
    };
    std::process::Command::new(opener).arg(folder).spawn().map(drop)
}

impl eframe::App for StationApp {
    fn logic(&mut self, _ctx: &egui::Context, _frame: &mut eframe::Frame) {
        // Also runs while the window is hidden, so the channel never backs up.
        self.drain();
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
        frame_rate_log(ui.ctx());
    }

    /// The panels' own colour, so a software renderer can leave them unfilled.
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        let theme = if visuals.dark_mode { egui::Visuals::dark() } else { egui::Visuals::light() };
        theme.panel_fill.to_normalized_gamma_f32()
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, SETTINGS_KEY, &self.settings());
    }
}

/// With `GROUNDSTATION_FPS=1`, prints the frames drawn per second to stderr every 5 s: how the
/// README's CPU figures were checked against the redraw pace.
fn frame_rate_log(ctx: &egui::Context) {
    use std::sync::atomic::{AtomicU64, Ordering};
    static FRAMES: AtomicU64 = AtomicU64::new(0);
    static SINCE_MS: AtomicU64 = AtomicU64::new(0);
    if std::env::var_os("GROUNDSTATION_FPS").is_none() {
        return;
    }
    let now_ms = (ctx.input(|i| i.time) * 1000.0) as u64;
    let n = FRAMES.fetch_add(1, Ordering::Relaxed) + 1;
    let since = SINCE_MS.load(Ordering::Relaxed);
    if now_ms >= since + 5000 {
        eprintln!("groundstation: {:.1} frames/s", n as f64 * 1000.0 / (now_ms - since) as f64);
        FRAMES.store(0, Ordering::Relaxed);
        SINCE_MS.store(now_ms, Ordering::Relaxed);
    }
}
