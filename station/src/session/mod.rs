//! The station's controller: one session of connecting, sending, recording, replaying and
//! analysing. The window and the command line both drive a [`Session`]; the window only lays
//! out panels and turns their intents into calls here.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::analysis::session::{DesignJob, Job, JobError, Outcome};
use crate::link::{Command, Failure, LinkConfig, LinkHandle, NotSent, Waker};
use crate::record::live::{self, LiveRecorder};
use crate::record::replay::Timeline;
use crate::store::{LinkState, Store};

mod experiment;

/// An analysis of the session: running, done, or failed.
#[derive(Debug, Default)]
pub struct AnalysisRun {
    job: Option<Job>,
    outcome: Option<Outcome>,
    error: Option<JobError>,
    /// Counts the outcomes taken, so what was computed from one is known stale.
    generation: u64,
}

impl AnalysisRun {
    pub fn running(&self) -> bool {
        self.job.is_some()
    }

    /// The last finished analysis of this session.
    pub fn outcome(&self) -> Option<&Outcome> {
        self.outcome.as_ref()
    }

    /// Which outcome this is: a new analysis, a new number.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Why the last analysis gave no report.
    pub fn error(&self) -> Option<&JobError> {
        self.error.as_ref()
    }

    /// Takes the result of a finished job; never waits.
    pub fn poll(&mut self) -> bool {
        let Some(job) = &self.job else { return false };
        let Some(result) = job.poll() else { return false };
        self.job = None;
        match result {
            Ok(o) => {
                self.outcome = Some(o);
                self.generation += 1;
                self.error = None;
            }
            Err(e) => self.error = Some(e),
        }
        true
    }
}

/// Everything one session holds. A new connection or a replay starts a new session: its own
/// store, recording and analysis.
pub struct Session {
    store: Store,
    link: Option<LinkHandle>,
    waker: Waker,
    config: Option<LinkConfig>,
    recorder: Option<LiveRecorder>,
    /// Where recordings go (`recordings/` under the working directory by default).
    recordings_dir: PathBuf,
    /// What became of the last recording, for the status line.
    record_note: Option<String>,
    /// How the last recording ended: saved (where, how much) or why not. `record_note` says
    /// the same in words for the window, and also why one did not start.
    last_recording: Option<Result<crate::record::live::Saved, crate::record::RecordError>>,
    /// `Some` while replaying: which moment is shown.
    timeline: Option<Timeline>,
    analysis: AnalysisRun,
    /// The experiment running now (see [`crate::experiment`]).
    experiment: Option<crate::experiment::Run>,
    /// How the last experiment ended, and the sentence that says so.
    last_experiment: Option<crate::experiment::Outcome>,
    experiment_note: Option<String>,
    /// Whether the running experiment started the recording (and so stops it).
    experiment_recording: bool,
    /// Per motor: gains sent from the Tune panel, waiting for the next step to predict.
    pending_predictions: [Option<PendingPrediction>; 2],
    /// How a replayed MATLAB file's rows are laid out (`--layout`); guessed when `None`.
    mat_layout: Option<protocol::legacy::Layout>,
    /// The Foxglove WebSocket server, when asked for: it serves what the store takes.
    foxglove: Option<crate::foxglove::FoxgloveServer>,
    /// Why the last attempt to serve Foxglove failed, for the status bar.
    foxglove_note: Option<String>,
    /// A replay's events, served to Foxglove as the cursor passes them.
    paced: crate::foxglove::paced::PacedReplay,
    /// The gain design running for the Tune panel, if any.
    design: Option<DesignJob>,
    /// The track a replayed recording's robot drove on, from its metadata.
    replay_track: Option<crate::line::Track>,
}

/// Commands sent together and awaited: the robot's answers are counted from the moment the
/// first went out, so a batch is answered when as many answers came as commands left.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Awaited {
    confirmed_before: u64,
    failed_before: u64,
    sent: u64,
}

/// How far the robot has answered an [`Awaited`] batch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Answers {
    pub sent: u64,
    pub confirmed: u64,
    /// Refused by the robot, given up after resends, or refused before leaving.
    pub failed: u64,
}

impl Awaited {
    /// How many commands the batch holds.
    pub fn count(&self) -> u64 {
        self.sent
    }

    /// Counts `n` more commands sent by another batch as part of this one too.
    pub fn add(&mut self, n: u64) {
        self.sent += n;
    }
}

impl Answers {
    /// Every command answered, one way or the other.
    pub fn done(&self) -> bool {
        self.confirmed + self.failed >= self.sent
    }

    /// Every command confirmed, none failed.
    pub fn all_confirmed(&self) -> bool {
        self.failed == 0 && self.confirmed >= self.sent
    }
}

/// Gains sent with a model, waiting for the next reference step of that motor.
#[derive(Debug, Clone)]
struct PendingPrediction {
    since_t_s: f64,
    /// The gain write, awaited: a step is predicted only once the robot confirmed the gains.
    sent: Awaited,
    model: ident::MotorModel,
    terms: Vec<String>,
    kp: f64,
    ki: f64,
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
    /// A session with no link yet; `waker` is called from I/O threads when there is news.
    pub fn new(waker: Waker) -> Self {
        Session {
            store: Store::new(),
            link: None,
            waker,
            config: None,
            recorder: None,
            recordings_dir: "recordings".into(),
            record_note: None,
            last_recording: None,
            timeline: None,
            analysis: AnalysisRun::default(),
            experiment: None,
            last_experiment: None,
            experiment_note: None,
            experiment_recording: false,
            pending_predictions: [None, None],
            mat_layout: None,
            foxglove: None,
            foxglove_note: None,
            paced: Default::default(),
            design: None,
            replay_track: None,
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
                self.foxglove_note = None;
                Ok(at)
            }
            Err(e) => {
                self.foxglove_note = Some(e.to_string());
                Err(e)
            }
        }
    }

    /// Stops serving Foxglove; its clients are disconnected.
    pub fn stop_foxglove(&mut self) {
        self.foxglove = None;
    }

    /// Gains `kp`, `ki` went to `motor` (the write `sent`) from a design on `model`: once the
    /// robot confirms them, the next reference step of that motor gets a prediction (stored,
    /// recorded, drawn under the step).
    fn expect_step(
        &mut self,
        motor: protocol::Wheel,
        sent: Awaited,
        model: ident::MotorModel,
        terms: Vec<String>,
        gains: (f64, f64),
    ) {
        let (kp, ki) = gains;
        if let Some(slot) = self.pending_predictions.get_mut(motor.index()) {
            *slot = Some(PendingPrediction { since_t_s: self.store.last_t_s(), sent, model, terms, kp, ki });
        }
    }

    /// Designs gains for `motor` on its fitted extended model, on a thread of its own;
    /// [`poll_design`](Self::poll_design) takes the result. `false` (nothing started) without
    /// an analysis of that motor, or while another design runs.
    pub fn propose_gains(&mut self, motor: protocol::Wheel, target: crate::analysis::tune::Target) -> bool {
        if self.design.is_some() {
            return false;
        }
        let analysed = self.analysis.outcome().and_then(|o| o.report.motors.iter().find(|a| a.motor == motor.index()));
        let Some(a) = analysed else {
            return false;
        };
        match DesignJob::start(motor, a.extended.clone(), target, self.waker.clone()) {
            Ok(job) => {
                self.design = Some(job);
                true
            }
            Err(e) => {
                self.analysis.error = Some(JobError::CannotStart { reason: e.to_string() });
                false
            }
        }
    }

    /// The motor a design runs for now.
    pub fn designing(&self) -> Option<protocol::Wheel> {
        self.design.as_ref().map(DesignJob::motor)
    }

    /// The gains of a design that has just finished, with its motor; never waits.
    pub fn poll_design(&mut self) -> Option<(protocol::Wheel, crate::analysis::tune::Gains)> {
        let result = self.design.as_ref()?.poll()?;
        let job = self.design.take()?;
        match result {
            Ok(g) => Some((job.motor(), g)),
            Err(e) => {
                self.analysis.error = Some(e);
                None
            }
        }
    }

    /// Sends gains from the Tune panel to `motor` and, when the session has a model of it,
    /// awaits its next reference step to predict it.
    pub fn send_tuned(&mut self, motor: protocol::Wheel, kp: f64, ki: f64) {
        let sent = self.send_all(&[Command::SetGains { motor: motor.into(), kp: kp as f32, ki: ki as f32 }]);
        let model = self.analysis.outcome().and_then(|o| {
            o.report
                .motors
                .iter()
                .find(|a| a.motor == motor.index())
                .map(|a| (a.extended.clone(), a.terms.iter().map(|t| t.name().to_owned()).collect::<Vec<_>>()))
        });
        if let Some((model, terms)) = model {
            self.expect_step(motor, sent, model, terms, (kp, ki));
        }
    }

    /// Predicts each awaited step once it has begun (call after each drain).
    pub fn poll_predictions(&mut self) {
        for wheel in protocol::Wheel::ALL {
            let m = wheel.index();
            let Some(p) = &self.pending_predictions[m] else { continue };
            let answers = self.answers(&p.sent);
            if answers.failed > 0 {
                // Gains the robot did not take predict nothing it will do.
                self.pending_predictions[m] = None;
                let t = self.store.last_t_s();
                self.store.note(t, format!("{}: the gains were not confirmed, so no step is predicted", wheel.label()));
                continue;
            }
            if !answers.all_confirmed() {
                continue;
            }
            let step = self.store.markers.iter().find_map(|mk| match mk.kind {
                crate::store::MarkerKind::Reference { motor, from, to } if motor == wheel && mk.t_s > p.since_t_s => {
                    Some((mk.t_s, f64::from(from), f64::from(to)))
                }
                _ => None,
            });
            let Some((t_s, from, to)) = step else { continue };
            let pred =
                crate::analysis::tune::prediction(&p.model, p.terms.clone(), wheel, (t_s, from, to), (p.kp, p.ki));
            self.pending_predictions[m] = None;
            self.take_station(crate::recorded::StationRecord::Prediction(Box::new(pred)));
        }
    }

    /// Connects to a source as a new session; the previous link (and its recording) ends first.
    pub fn connect(&mut self, config: LinkConfig) {
        self.end();
        self.config = Some(config.clone());
        match LinkHandle::spawn(config, self.waker.clone()) {
            Ok(h) => self.link = Some(h),
            Err(e) => self.store.link = LinkState::Failed(format!("cannot start the link thread: {e}")),
        }
    }

    /// Uses an already built link (tests drive a stepped one); the store is kept.
    pub fn attach(&mut self, link: LinkHandle, config: LinkConfig) {
        self.link = Some(link);
        self.config = Some(config);
        self.timeline = None;
        self.paced = Default::default();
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
        self.experiment_note = None;
        self.last_experiment = None;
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

    /// What became of the last recording (or of the attempt to start one), in words.
    pub fn record_note(&self) -> Option<&str> {
        self.record_note.as_deref()
    }

    /// How the last recording ended, typed; `None` before any ended.
    pub fn last_recording(&self) -> Option<&Result<crate::record::live::Saved, crate::record::RecordError>> {
        self.last_recording.as_ref()
    }

    /// Takes how the last recording ended, to hand its error on (the command line's end).
    pub fn take_last_recording(&mut self) -> Option<Result<crate::record::live::Saved, crate::record::RecordError>> {
        self.last_recording.take()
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

    /// The session's analysis: running, done or failed.
    pub fn analysis(&self) -> &AnalysisRun {
        &self.analysis
    }

    /// Takes a finished analysis' result; true when one came in. Never waits.
    pub fn poll_analysis(&mut self) -> bool {
        self.analysis.poll()
    }

    /// The experiment running now.
    pub fn experiment(&self) -> Option<&crate::experiment::Run> {
        self.experiment.as_ref()
    }

    /// How the last experiment ended (typed).
    pub fn last_experiment(&self) -> Option<&crate::experiment::Outcome> {
        self.last_experiment.as_ref()
    }

    /// What became of the last experiment, or why one did not start, in words.
    pub fn experiment_note(&self) -> Option<&str> {
        self.experiment_note.as_deref()
    }

    /// How a replayed MATLAB file's rows are laid out (`--layout`); `None` guesses.
    pub fn set_mat_layout(&mut self, layout: Option<protocol::legacy::Layout>) {
        self.mat_layout = layout;
    }

    /// The Foxglove server, while one serves.
    pub fn foxglove(&self) -> Option<&crate::foxglove::FoxgloveServer> {
        self.foxglove.as_ref()
    }

    /// Why the last attempt to serve Foxglove failed.
    pub fn foxglove_note(&self) -> Option<&str> {
        self.foxglove_note.as_deref()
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

    /// Sends a command; a refusal before it leaves (no link, out of limits, a replay) goes
    /// into the store's command list at once, as the robot's answers do.
    /// Marks a lap here (the `L` key, the Lap button): recorded, served and stored like the
    /// station's other records, so `laps` and a replay find it.
    pub fn mark_lap(&mut self) {
        self.take_station(crate::recorded::StationRecord::Mark(crate::recorded::Mark {
            kind: crate::recorded::MarkKind::Lap,
        }));
    }

    pub fn send(&mut self, cmd: Command) {
        let result = match (&self.link, &self.store.link) {
            // A link still opening (`Idle` with a link) takes commands: they wait for it.
            (None, _) | (Some(_), LinkState::Failed(_)) => Err(Failure::NotSent(NotSent::NotConnected)),
            (Some(_), LinkState::Lost(_)) => Err(Failure::NotSent(NotSent::LinkDown)),
            (Some(l), _) => l.send(cmd),
        };
        if let Err(f) = result {
            self.store.refused_locally(cmd, f);
        }
    }

    /// A batch to send into with [`send_awaited`](Self::send_awaited): answers from now on
    /// count for it.
    pub fn await_answers(&self) -> Awaited {
        Awaited { confirmed_before: self.store.commands_confirmed, failed_before: self.store.commands_failed, sent: 0 }
    }

    /// Sends `cmd` as part of `batch`.
    pub fn send_awaited(&mut self, batch: &mut Awaited, cmd: Command) {
        self.send(cmd);
        batch.sent += 1;
    }

    /// How far the robot has answered `batch`.
    pub fn answers(&self, batch: &Awaited) -> Answers {
        Answers {
            sent: batch.sent,
            confirmed: self.store.commands_confirmed - batch.confirmed_before,
            failed: self.store.commands_failed - batch.failed_before,
        }
    }

    /// Sends `cmds` as one batch and returns it, to await with [`answers`](Self::answers).
    pub fn send_all(&mut self, cmds: &[Command]) -> Awaited {
        let mut batch = self.await_answers();
        for c in cmds {
            self.send_awaited(&mut batch, *c);
        }
        batch
    }

    /// Sends `cmds` and runs `round` (a round of the link: a drain, a stepped robot's ticks)
    /// until each is answered or `timeout` passes; how far they were answered. The one way
    /// the command line, the experiments and verification wait for the robot.
    pub fn send_and_await(
        &mut self,
        cmds: &[Command],
        timeout: Duration,
        mut round: impl FnMut(&mut Session),
    ) -> Answers {
        let batch = self.send_all(cmds);
        let deadline = Instant::now() + timeout;
        loop {
            let answers = self.answers(&batch);
            if answers.done() || Instant::now() >= deadline {
                return answers;
            }
            round(self);
        }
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

    /// Adds a named metadata record to the recording (nothing without one).
    pub fn add_metadata(&mut self, name: &str, entries: std::collections::BTreeMap<String, String>) {
        if let Some(r) = &mut self.recorder {
            r.record_station(&crate::recorded::StationRecord::Metadata { name: name.to_owned(), entries });
        }
    }

    /// The file being recorded to, if any.
    pub fn recording(&self) -> Option<&Path> {
        self.recorder.as_ref().map(LiveRecorder::path)
    }

    /// The recording in progress: file, time since it started, size on disk.
    pub fn recording_status(&mut self) -> Option<crate::record::live::RecordingStatus> {
        self.recorder.as_mut().map(LiveRecorder::status)
    }

    /// Starts recording the session into `recordings_dir`, named by the UTC time.
    pub fn start_recording(&mut self) {
        if let Err(e) = std::fs::create_dir_all(&self.recordings_dir) {
            self.record_note = Some(format!("cannot create {}: {e}", self.recordings_dir.display()));
            return;
        }
        let path = self.recordings_dir.join(live::file_name(jiff::Timestamp::now()));
        self.start_recording_to(&path);
    }

    /// Starts recording the session into `path`.
    pub fn start_recording_to(&mut self, path: &Path) {
        let Some(config) = &self.config else {
            self.record_note = Some("connect first: a recording belongs to a session".into());
            return;
        };
        match LiveRecorder::start(path, config) {
            Ok(r) => {
                self.recorder = Some(r);
                self.record_note = None;
            }
            Err(e) => self.record_note = Some(e.to_string()),
        }
    }

    /// Stops recording: how it ended goes into [`Session::last_recording`] (typed) and
    /// `record_note` (in words).
    pub fn stop_recording(&mut self) {
        let Some(r) = self.recorder.take() else { return };
        let path = r.path().to_owned();
        let dropped = r.dropped;
        let result = r.stop().map(|messages| crate::record::live::Saved { path: path.clone(), messages, dropped });
        self.record_note = Some(match &result {
            Ok(saved) => saved.describe(),
            Err(e) => format!("recording {} failed: {e}", path.display()),
        });
        self.last_recording = Some(result);
    }

    /// The file the last recording was saved to, if it was.
    pub fn last_saved(&self) -> Option<&Path> {
        match &self.last_recording {
            Some(Ok(saved)) => Some(&saved.path),
            _ => None,
        }
    }

    /// Analyses the session so far, on its own thread.
    pub fn run_analysis(&mut self) {
        let name = match &self.store.link {
            LinkState::Replay { file, .. } => file.clone(),
            _ => "this session".to_owned(),
        };
        match Job::start(&self.store, &name, self.waker.clone()) {
            Ok(job) => {
                self.analysis.job = Some(job);
                self.analysis.error = None;
            }
            Err(e) => self.analysis.error = Some(JobError::CannotStart { reason: e.to_string() }),
        }
    }
}

impl Drop for Session {
    /// A window closed or a CLI ended mid-recording still leaves a finished, indexed file.
    fn drop(&mut self) {
        self.stop_recording();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::{Clock, Source};
    use crate::store::CommandState;
    use protocol::Key;

    /// A key pressed while the link is down is refused at once, in words, never queued for a
    /// robot that is not there.
    #[test]
    fn a_key_while_the_link_is_down_is_not_sent_and_says_so_at_once() {
        let mut s = Session::new(std::sync::Arc::new(|| {}));
        s.send(Command::Key(Key::Digit1));
        let source = Source::Sim {
            effects: model::EffectsSpec::none(),
            seed: 1,
            clock: Clock::Stepped,
            demo: false,
            track: None,
        };
        let config = LinkConfig { source, legacy: None };
        s.attach(LinkHandle::stepped(config.clone()).expect("a stepped link"), config);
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

    /// Gains the robot never took get no prediction, and the log says why.
    #[test]
    fn a_step_is_predicted_only_for_gains_the_robot_confirmed() {
        let mut s = Session::new(std::sync::Arc::new(|| {}));
        let source = Source::Sim {
            effects: model::EffectsSpec::none(),
            seed: 1,
            clock: Clock::Stepped,
            demo: false,
            track: None,
        };
        let config = LinkConfig { source, legacy: None };
        s.attach(LinkHandle::stepped(config.clone()).expect("a stepped link"), config);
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
