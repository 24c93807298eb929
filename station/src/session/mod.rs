//! The station's controller: one session of connecting, sending, recording, replaying and
//! analysing. The window and the command line both drive a [`Session`]; the window only lays
//! out panels and turns their intents into calls here.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::analysis::session::DesignJob;
use crate::link::{LinkConfig, LinkHandle, Waker};
use crate::record::live::LiveRecorder;
use crate::record::replay::Timeline;
use crate::store::{LinkState, Store};

mod analysis;
mod commands;
mod compare;
mod experiment;
mod gate;
mod pending;
mod pump;
mod recording;
mod tune;

pub use crate::store::{Answers, Awaited};
pub use analysis::{ANALYSIS_METADATA, AnalysisRun, findings_metadata};
pub use compare::{CompareRun, Predicted, Triggered};
pub use gate::Gated;
pub use pending::{Pending, Work};
pub use pump::Pace;
pub use recording::{DriveModeRefused, NotStarted, RecordEnd};
use tune::PendingPrediction;

/// Everything one session holds. A new connection or a replay starts a new session: its own
/// store, recording and analysis.
pub struct Session {
    store: Store,
    link: Option<LinkHandle>,
    waker: Waker,
    /// The analysis running is of the session (not of files): its findings go into the
    /// recording when it ends.
    analysis_of_session: bool,
    config: Option<LinkConfig>,
    recorder: Option<LiveRecorder>,
    /// Where recordings go (`recordings/` under the working directory by default).
    recordings_dir: PathBuf,
    /// What became of the last recording, or of the attempt to start one.
    record_end: Option<recording::RecordEnd>,
    /// `Some` while replaying: which moment is shown.
    timeline: Option<Timeline>,
    analysis: AnalysisRun,
    /// The experiment running now (see [`crate::experiment`]).
    experiment: Option<crate::experiment::Run>,
    /// How the last experiment ended, and the sentence that says so.
    experiment_end: Option<crate::experiment::ExperimentEnd>,
    /// Whether the running experiment started the recording (and so stops it).
    experiment_recording: bool,
    /// Per motor: gains sent from the Tune panel, waiting for the next step to predict.
    pending_predictions: [Option<PendingPrediction>; 2],
    /// How a replayed MATLAB file's rows are laid out (`--layout`); guessed when `None`.
    mat_layout: Option<protocol::legacy::Layout>,
    /// The Foxglove WebSocket server, when asked for: it serves what the store takes.
    foxglove: Option<crate::foxglove::FoxgloveServer>,
    /// Why the last attempt to serve Foxglove failed, for the status bar.
    /// A replay's events, served to Foxglove as the cursor passes them.
    paced: crate::foxglove::paced::PacedReplay,
    /// The gain design running for the Tune panel, if any.
    design: Option<DesignJob>,
    /// The track a replayed recording's robot drove on, from its metadata.
    replay_track: Option<crate::line::Track>,
    /// A digit was pressed here since the last set key or `*`: a set key then means a number.
    keys_typed: bool,
    /// Every recording saved since the station started, oldest first.
    saved: Vec<PathBuf>,
    /// The last comparison of runs, running or done (it outlives a new connection).
    compare: CompareRun,
    /// The motor driver's mode as the student set it, for the recordings' metadata.
    drive_mode: Option<crate::recorded::DriveMode>,
    /// Trigger mode's predictions, each simulated once.
    kept_predictions: Vec<compare::KeptPrediction>,
    /// What gains must keep to be sent unasked.
    gate_limits: crate::analysis::gate::GateLimits,
    /// Per motor: a model given for the gate to judge by, before the session's analysis.
    gate_models: [Option<ident::MotorModel>; 2],
}

impl std::fmt::Debug for Session {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Session")
            .field("samples", &self.store.series.len())
            .field("config", &self.config)
            .field("recording", &self.recording())
            .finish_non_exhaustive()
    }
}

impl Session {
    /// What wakes the window when a background result is in (for the faces' own threads: the
    /// open dialog's listing).
    pub fn waker(&self) -> Waker {
        self.waker.clone()
    }

    /// A session with no link yet; `waker` is called from I/O threads when there is news.
    pub fn new(waker: Waker) -> Self {
        Session {
            store: Store::new(),
            link: None,
            waker,
            analysis_of_session: false,
            config: None,
            recorder: None,
            recordings_dir: "recordings".into(),
            record_end: None,
            timeline: None,
            analysis: AnalysisRun::default(),
            experiment: None,
            experiment_end: None,
            experiment_recording: false,
            pending_predictions: [None, None],
            mat_layout: None,
            foxglove: None,
            paced: Default::default(),
            design: None,
            replay_track: None,
            keys_typed: false,
            saved: Vec::new(),
            compare: CompareRun::default(),
            drive_mode: None,
            kept_predictions: Vec::new(),
            gate_limits: Default::default(),
            gate_models: [None, None],
        }
    }

    /// Serves the session (live or replayed) over the Foxglove WebSocket protocol on `addr`,
    /// from now on. Listens nowhere unless asked, and only where it is told.
    pub fn serve_foxglove(&mut self, addr: &str) -> Result<std::net::SocketAddr, crate::foxglove::FoxgloveError> {
        self.foxglove = None;
        match crate::foxglove::FoxgloveServer::start(addr) {
            Ok(s) => {
                let at = s.addr();
                self.foxglove = Some(s);
                Ok(at)
            }
            Err(e) => Err(e),
        }
    }

    /// Stops serving Foxglove; its clients are disconnected.
    pub fn stop_foxglove(&mut self) {
        self.foxglove = None;
    }

    /// Connects to a source as a new session; the previous link (and its recording) ends first.
    pub fn connect(&mut self, config: LinkConfig) {
        self.end();
        self.declare_user_signals(&config);
        self.config = Some(config.clone());
        match LinkHandle::spawn(config, self.waker.clone()) {
            Ok(h) => self.link = Some(h),
            Err(e) => self.store.link = LinkState::Failed(format!("cannot start the link thread: {e}")),
        }
    }

    /// Uses an already built link (tests drive a stepped one); the store is kept.
    pub fn attach(&mut self, link: LinkHandle, config: LinkConfig) {
        self.declare_user_signals(&config);
        self.link = Some(link);
        self.config = Some(config);
        self.timeline = None;
        self.paced = Default::default();
    }

    /// The course stream's user signals, as its layout names them (none for protocol v1).
    fn declare_user_signals(&mut self, config: &LinkConfig) {
        self.store.user.declare(config.legacy.as_ref().unwrap_or(&protocol::legacy::Layout::course()));
    }

    /// Closes the link (or the replay) and its recording; the data stays in view.
    pub fn disconnect(&mut self) {
        self.drop_experiment();
        self.stop_recording();
        self.link = None;
        self.timeline = None;
        self.paced = Default::default();
        self.store.link = LinkState::Idle;
    }

    /// Replays a recording through the same door as a live link, as a new session; the first
    /// `window_s` seconds are in view at once.
    pub fn open_replay(&mut self, path: &Path, window_s: f64) {
        self.end();
        match crate::record::replay::open_with(path, self.mat_layout.clone(), self.waker.clone()) {
            Ok(h) => self.link = Some(h),
            Err(e) => self.store.link = LinkState::Failed(format!("cannot start the replay thread: {e}")),
        }
        self.timeline = Some(Timeline { cursor_t_s: window_s, ..Timeline::default() });
        self.replay_track = crate::record::read::track_of(path);
        if let Some(layout) = crate::record::read::legacy_layout_of(path) {
            self.store.user.declare(&layout);
        }
        self.store.start_pose = crate::record::read::start_pose_of(path).unwrap_or_default();
    }

    /// Ends the session so far: recording saved, link closed, store and analysis forgotten.
    fn end(&mut self) {
        self.drop_experiment();
        self.stop_recording();
        self.link = None;
        self.timeline = None;
        self.config = None;
        self.store = Store::new();
        self.analysis = AnalysisRun::default();
        self.paced = Default::default();
        // What was said about the old session's experiment, and steps awaited in it, are not
        // the new one's ("Analyse the experiment" would analyse another file).
        self.experiment_end = None;
        self.pending_predictions = [None, None];
        self.design = None;
        self.replay_track = None;
    }

    /// What the session holds: samples, markers, the robot's answers (the store).
    pub fn store(&self) -> &Store {
        &self.store
    }

    /// Where [`start_recording`](Self::start_recording) puts its files.
    pub fn recordings_dir(&self) -> &Path {
        &self.recordings_dir
    }

    pub fn set_recordings_dir(&mut self, dir: impl Into<PathBuf>) {
        self.recordings_dir = dir.into();
    }

    /// Which moment of a replay is shown; `None` live.
    pub fn timeline(&self) -> Option<&Timeline> {
        self.timeline.as_ref()
    }

    /// Moves a replay's timeline to `timeline` (a seek, play or pause, a speed); nothing live.
    pub fn set_timeline(&mut self, timeline: Timeline) {
        if let Some(tl) = &mut self.timeline {
            *tl = timeline;
        }
    }

    /// Puts a replay's cursor at `t_s` (a seek: the plots follow the cursor again).
    pub fn seek(&mut self, t_s: f64) {
        if let Some(tl) = &mut self.timeline {
            tl.cursor_t_s = t_s;
            tl.lookahead_s = 0.0;
        }
    }

    /// Moves a playing replay on by `dt_s` of wall-clock time; true while it plays.
    pub fn advance_replay(&mut self, dt_s: f64) -> bool {
        let last_t_s = self.store.last_t_s();
        let Some(tl) = &mut self.timeline else { return false };
        if tl.playing {
            tl.advance(dt_s, last_t_s);
        }
        tl.playing
    }

    /// The experiment running now.
    pub fn experiment(&self) -> Option<&crate::experiment::Run> {
        self.experiment.as_ref()
    }

    /// How the last experiment ended (typed).
    pub fn last_experiment(&self) -> Option<&crate::experiment::Outcome> {
        match &self.experiment_end {
            Some(crate::experiment::ExperimentEnd::Ended { outcome, .. }) => Some(outcome),
            _ => None,
        }
    }

    /// What became of the last experiment, or of the last attempt to start one.
    pub fn experiment_end(&self) -> Option<&crate::experiment::ExperimentEnd> {
        self.experiment_end.as_ref()
    }

    /// How a replayed MATLAB file's rows are laid out (`--layout`); `None` guesses.
    pub fn set_mat_layout(&mut self, layout: Option<protocol::legacy::Layout>) {
        self.mat_layout = layout;
    }

    /// The Foxglove server, while one serves.
    pub fn foxglove(&self) -> Option<&crate::foxglove::FoxgloveServer> {
        self.foxglove.as_ref()
    }

    pub fn link(&self) -> Option<&LinkHandle> {
        self.link.as_ref()
    }

    pub fn link_mut(&mut self) -> Option<&mut LinkHandle> {
        self.link.as_mut()
    }

    /// The line-following track the session's robot drives on, when it is known: the built-in
    /// robot's.
    pub fn track(&self) -> Option<&crate::line::Track> {
        if self.replaying() {
            return self.replay_track.as_ref();
        }
        match &self.config()?.source {
            crate::link::Source::Sim { track, .. } => track.as_deref(),
            _ => None,
        }
    }

    pub fn config(&self) -> Option<&LinkConfig> {
        self.config.as_ref()
    }

    pub fn replaying(&self) -> bool {
        self.timeline.is_some()
    }

    /// Whether commands can go out: a live protocol-v1 link.
    pub fn can_command(&self) -> bool {
        !self.replaying() && self.link.as_ref().is_some_and(|l| !l.is_legacy())
    }

    /// The moment the panels show: the cursor in a replay, `None` (now) when live.
    pub fn shown_moment_t_s(&self) -> Option<f64> {
        self.timeline.as_ref().map(|t| t.cursor_t_s.min(self.store.last_t_s()))
    }

    /// The newest moment a replay's plots show (after a jump, half a window past the
    /// cursor); `None` live.
    pub fn shown_until_t_s(&self) -> Option<f64> {
        self.timeline.as_ref().map(|t| t.view_end_t_s(self.store.last_t_s()))
    }

    /// Marks a lap here (the `L` key, the Lap button): recorded, served and stored like the
    /// station's other records, so `laps` and a replay find it.
    pub fn mark_lap(&mut self) {
        self.take_station(crate::recorded::StationRecord::Mark(crate::recorded::Mark {
            kind: crate::recorded::MarkKind::Lap,
        }));
    }

    /// Moves waiting events into the store (and the recording) for at most `budget`; returns
    /// how many moved. When the budget runs out with events left, the waker is called so the
    /// caller comes back.
    pub fn drain(&mut self, budget: Duration) -> usize {
        let start = Instant::now();
        let mut n = 0;
        while let Some(e) = self.link.as_ref().and_then(LinkHandle::try_recv) {
            self.take(e);
            n += 1;
            if start.elapsed() > budget {
                (self.waker)();
                break;
            }
        }
        if let Some(link) = &self.link {
            self.store.link_queued = link.backlog().queued();
            self.store.link_dropped = link.backlog().dropped();
        }
        self.serve_replay();
        n
    }

    /// As [`drain`](Self::drain), but first waits up to `timeout` for an event: for a caller
    /// with nothing else to do (the command line).
    pub fn wait_and_drain(&mut self, timeout: Duration, budget: Duration) -> usize {
        let Some(e) = self.link.as_ref().and_then(|l| l.recv_timeout(timeout)) else { return 0 };
        self.take(e);
        1 + self.drain(budget)
    }

    fn take(&mut self, e: crate::link::Inbound) {
        if let Some(r) = &mut self.recorder {
            r.record(&e);
        }
        if self.timeline.is_some() {
            // A replay goes to Foxglove at its cursor's pace (`serve_replay`), kept whether or
            // not a server runs now, so one started later serves it all the same.
            let kept = crate::foxglove::paced::servable(&e).then(|| e.clone());
            self.store.ingest(e);
            if let Some(k) = kept {
                self.paced.push(self.store.last_t_s(), k);
            }
            return;
        }
        if let Some(f) = &mut self.foxglove {
            f.publish(&e);
        }
        self.store.ingest(e);
    }

    /// Records a measured frequency response (`/station/frf`), serves it to Foxglove and
    /// keeps it in the store, as an excitation experiment does when it ends.
    pub fn record_frequency_response(&mut self, frf: crate::recorded::MotorFrf) {
        self.take_station(crate::recorded::StationRecord::Frf(Box::new(frf)));
    }

    /// What the station itself adds (a prediction): to the recording, to Foxglove and to the
    /// store, by its own way rather than as a link event.
    fn take_station(&mut self, record: crate::recorded::StationRecord) {
        if let Some(r) = &mut self.recorder {
            r.record_station(&record);
        }
        if let Some(f) = &mut self.foxglove {
            f.publish_station(&record);
        }
        self.store.ingest_station(record);
    }

    /// Serves Foxglove the replayed events the cursor has passed since the last call.
    fn serve_replay(&mut self) {
        let (Some(tl), Some(f)) = (&self.timeline, &mut self.foxglove) else { return };
        for e in self.paced.due(tl.cursor_t_s) {
            f.publish(e);
        }
    }

    /// Ends the link in order: it says goodbye (the course firmware gets its `'B'`), its last
    /// events are stored and recorded, then the recording is finished. Waits up to a second.
    pub fn close(&mut self) {
        if let Some(link) = self.link.take() {
            for e in link.finish() {
                self.take(e);
            }
        }
        self.stop_recording();
        self.timeline = None;
        self.store.link = LinkState::Idle;
    }
}

impl Drop for Session {
    /// A window closed or a CLI ended mid-recording still leaves a finished, indexed file.
    fn drop(&mut self) {
        self.stop_recording();
    }
}

/// Attaches a stepped link to the built-in robot with `effects`: nothing runs until pumped.
/// For the session's tests.
#[cfg(test)]
pub(super) fn attach_stepped(s: &mut Session, effects: model::EffectsSpec) {
    let source =
        crate::link::Source::Sim { effects, seed: 1, clock: crate::link::Clock::Stepped, demo: false, track: None };
    let config = LinkConfig { source, legacy: None };
    s.attach(LinkHandle::stepped(config.clone()).expect("a stepped link"), config);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::{Command, Failure, NotSent};
    use crate::session::Pace;
    use crate::store::CommandState;
    use protocol::Key;

    fn attach_stepped(s: &mut Session) {
        super::attach_stepped(s, model::EffectsSpec::none());
    }

    /// A key pressed while the link is down is refused at once, in words, never queued for a
    /// robot that is not there.
    #[test]
    fn a_key_while_the_link_is_down_is_not_sent_and_says_so_at_once() {
        let mut s = Session::new(std::sync::Arc::new(|| {}));
        s.send(Command::Key(Key::Digit1));
        attach_stepped(&mut s);
        s.store.link = LinkState::Lost("unplugged".into());
        s.send(Command::Key(Key::Digit2));
        let said: Vec<String> = s
            .store
            .commands
            .iter()
            .map(|c| match &c.state {
                CommandState::Failed(f) => f.to_string(),
                other => format!("{other:?}"),
            })
            .collect();
        assert_eq!(said, ["not sent: not connected", "not sent: not connected: the link is down, reconnecting"]);
    }

    /// A set key with nothing typed is refused in words before it reaches the robot (it would
    /// set 0 and stop the motor); a number typed, `0` included, is sent and set.
    #[test]
    fn a_set_key_with_nothing_typed_is_not_sent_and_a_typed_number_is() {
        let mut s = Session::new(std::sync::Arc::new(|| {}));
        attach_stepped(&mut s);
        s.wait_for_robot(Pace::Stepped, std::time::Duration::from_secs(5));
        let press = |s: &mut Session, keys: &[Key]| {
            for k in keys {
                s.send(Command::Key(*k));
            }
            for _ in 0..20 {
                s.pump(Pace::Stepped);
            }
        };
        let last = |s: &Session| s.store.commands.back().map(|c| c.state.clone());
        let right = |s: &Session| s.store.params.map(|p| p.reference_rad_s[1]);
        press(&mut s, &[Key::Digit7, Key::C]);
        assert_eq!(right(&s), Some(7.0), "a typed number is set");
        press(&mut s, &[Key::C]);
        match last(&s) {
            Some(CommandState::Failed(f)) => {
                assert_eq!(
                    f.to_string(),
                    "not sent: nothing typed: type a number first (`0` then `C` sets 0 on purpose)"
                )
            }
            other => panic!("C with nothing typed was not refused: {other:?}"),
        }
        assert_eq!(right(&s), Some(7.0), "and motor 2 keeps its reference");
        press(&mut s, &[Key::Digit3, Key::Star, Key::Hash]);
        let hash_refused = s.store.commands.iter().any(|c| {
            c.cmd == Command::Key(Key::Hash)
                && matches!(c.state, CommandState::Failed(Failure::NotSent(NotSent::NothingTyped { key: '#' })))
        });
        assert!(hash_refused, "`*` clears what was typed: {:?}", s.store.commands);
        press(&mut s, &[Key::Digit0, Key::C]);
        assert_eq!(right(&s), Some(0.0), "`0` then C sets 0 on purpose");
    }

    /// Gains the robot never took get no prediction, and the log says why.
    #[test]
    fn a_step_is_predicted_only_for_gains_the_robot_confirmed() {
        let mut s = Session::new(std::sync::Arc::new(|| {}));
        attach_stepped(&mut s);
        // kp 60 is past the firmware's limit: refused before it leaves.
        let refused = s.send_all(&[Command::SetGains { motor: protocol::Motor::Left, kp: 60.0, ki: 1.0 }]);
        let model = ident::MotorModel::foptd(2.0, 0.4, 0.0);
        s.expect_step(protocol::Wheel::Left, refused, model, Vec::new(), (60.0, 1.0));
        s.poll_predictions();
        assert!(s.pending_predictions[0].is_none(), "nothing awaited for gains that were refused");
        assert!(s.store.log.iter().any(|(_, l)| l.contains("not confirmed")), "{:?}", s.store.log);
        assert!(s.store.predictions.is_empty());
    }
}
