//! Identification experiments run from the laptop (protocol v2): a [`plan::Plan`] sent to the
//! robot through a [`Session`], recorded, and always ended safely — 0 V on every open-loop
//! motor and the references held before, each acknowledged, whether the plan finished, the
//! user aborted or a command failed. The robot's watchdog covers the case where the station
//! itself dies: a command goes out at least every [`KEEPALIVE_MS`].

pub mod plan;

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use protocol::{Command, KEEPALIVE_MS, Motor};

use crate::link::{Clock, LinkConfig, LinkHandle, Source};
use crate::recorded;
use crate::session::Session;
use crate::store::LinkState;
use plan::{Action, Plan};

/// Why an experiment cannot start; nothing has been sent.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Refusal {
    #[error("the course firmware's stream takes no commands, so it cannot run experiments")]
    Legacy,
    #[error("a replay takes no commands")]
    Replay,
    #[error("not connected: {0}")]
    NotConnected(String),
    #[error(
        "the robot did not answer Hello, so its protocol version is unknown (the course firmware never answers: its \
         stream takes no commands and cannot run experiments)"
    )]
    NoHello,
    #[error(
        "the robot's firmware speaks protocol v{robot}; open-loop experiments need v2 (SetVoltage and the watchdog): \
         reflash it with the v2 firmware-shim"
    )]
    OldRobot { robot: u16 },
    #[error("an experiment is already running")]
    AlreadyRunning,
    #[error("the recording did not start: {reason}")]
    NotRecording { reason: String },
}

/// Where a run is, for a progress bar.
#[derive(Debug, Clone, PartialEq)]
pub struct Progress {
    pub phase: String,
    pub elapsed_s: f64,
    pub total_s: f64,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The plan ran to its end (or to `stop_after_s`, as asked).
    pub completed: bool,
    /// Why it stopped early (abort, a refused command, the link).
    pub stopped_because: Option<String>,
    /// 0 V and the references it ended with ([`Outcome::references_rad_s`]) were
    /// acknowledged by the robot.
    pub restored: bool,
    pub commands_sent: u64,
    /// The references each motor had before the run (index 0 = motor 1).
    pub held_rad_s: [f32; 2],
    /// The references it ended with: those held before after a complete run, 0 on the run's
    /// motors after one stopped early (an abort wants the robot still, not the wheels spun
    /// back up); [`Session::restore_references`] sends the old ones on request.
    pub references_rad_s: [f32; 2],
}

/// How the run advances: a threaded link in real time, or a stepped simulated robot as fast
/// as it computes (robot time is the clock either way).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pace {
    Live,
    Stepped,
}

/// Checks that `session` can run `plan` before anything is sent.
pub fn preflight(session: &Session, plan: &Plan) -> Result<(), Refusal> {
    let link = session.link().ok_or_else(|| Refusal::NotConnected("no link".into()))?;
    if link.is_read_only() {
        return Err(Refusal::Replay);
    }
    if link.is_legacy() {
        return Err(Refusal::Legacy);
    }
    match &session.store().link {
        LinkState::Failed(why) | LinkState::Lost(why) => return Err(Refusal::NotConnected(why.clone())),
        LinkState::Mismatch { robot } => return Err(Refusal::OldRobot { robot: *robot }),
        _ => {}
    }
    match link.robot_protocol() {
        None => Err(Refusal::NoHello),
        Some(v) if plan.open_loop() && v < 2 => Err(Refusal::OldRobot { robot: v }),
        Some(_) => Ok(()),
    }
}

/// Waits (pumping a stepped link) until the robot has answered `Hello`, up to `timeout`.
pub fn wait_for_robot(session: &mut Session, pace: Pace, timeout: Duration) {
    let deadline = Instant::now() + timeout;
    while Instant::now() < deadline {
        step(session, pace);
        let answered = session.link().is_some_and(|l| l.robot_protocol().is_some());
        let dead = matches!(session.store().link, LinkState::Failed(_) | LinkState::Mismatch { .. });
        if (answered && session.store().params.is_some())
            || dead
            || session.store().robot.is_none() && is_legacy(session)
        {
            return;
        }
    }
}

fn is_legacy(session: &Session) -> bool {
    session.link().is_some_and(|l| l.is_legacy())
}

/// Connects `session` for a run from the command line: the built-in robot without its demo
/// script, stepped (as fast as it computes) unless `realtime`; any other source live.
pub fn connect(session: &mut Session, mut config: LinkConfig, realtime: bool) -> std::io::Result<Pace> {
    Ok(match &mut config.source {
        Source::Sim { clock, demo, .. } => {
            *demo = false;
            if realtime {
                session.connect(config);
                Pace::Live
            } else {
                *clock = Clock::Stepped;
                session.attach(LinkHandle::stepped(config.clone())?, config);
                Pace::Stepped
            }
        }
        _ => {
            session.connect(config);
            Pace::Live
        }
    })
}

/// One round of the link: a few ticks of a stepped robot, or up to 10 ms of waiting.
pub fn step(session: &mut Session, pace: Pace) {
    match pace {
        Pace::Stepped => {
            if let Some(l) = session.link_mut() {
                l.pump(5);
            }
            session.drain(Duration::from_millis(50));
        }
        Pace::Live => {
            session.wait_and_drain(Duration::from_millis(10), Duration::from_millis(50));
        }
    }
}

/// The plan's metadata record: what ran, so a recording says how it was made.
pub fn metadata(plan: &Plan, motor: Motor) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("plan".to_owned(), plan.kind.name().to_owned());
    m.insert("motor".to_owned(), motor.name().to_owned());
    m.insert("max_voltage_v".to_owned(), plan.max_voltage_v.to_string());
    m.insert("duration_s".to_owned(), format!("{:.2}", plan.duration_s));
    m.insert("phases".to_owned(), plan.phases.iter().map(|(n, t)| format!("{n}@{t:.2}")).collect::<Vec<_>>().join(";"));
    m
}

/// A plan being run, a step at a time: [`Run::poll`] after every drain sends what is due and
/// notices the end, so the window (once a frame) and the command line (in a loop) run the
/// same code. See the module doc for how it ends.
#[derive(Debug, Clone)]
pub struct Run {
    plan: Plan,
    motor: Motor,
    /// The references before the experiment, restored after it.
    held: [f32; 2],
    /// Every command the run sent, awaited: a failure stops it, the end waits for them.
    sent: crate::session::Awaited,
    next: usize,
    start_t_s: Option<f64>,
    last_cmd_t_s: f64,
    end_s: f64,
    elapsed_s: f64,
    /// Plan time skipped by levels that became steady early: plan time = elapsed + this.
    skipped_s: f64,
    abort: Option<String>,
    state: RunState,
    /// Which side makes the signal, and why (a chirp, PRBS or multisine).
    side: Option<String>,
}

#[derive(Debug, Clone)]
enum RunState {
    Running,
    /// 0 V and the final references are out; waiting for their answers until `deadline`.
    Restoring {
        deadline: Instant,
        /// The restore's own commands: none of them may fail.
        restore: crate::session::Awaited,
        stopped_because: Option<String>,
        references_rad_s: [f32; 2],
    },
    Done(Outcome),
}

/// Samples per Welch segment of the response recorded after a chirp or PRBS: `frf`'s default.
const FRF_SEGMENT: usize = 512;

/// How long the robot has to confirm the return to 0 V and its references.
const RESTORE_TIMEOUT: Duration = Duration::from_secs(3);

impl Run {
    /// Starts `plan` on `motor` (checked with [`preflight`] first); it ends after `stop_after_s`
    /// of it if given.
    pub fn start(session: &Session, plan: Plan, motor: Motor, stop_after_s: Option<f64>) -> Run {
        let end_s = stop_after_s.map_or(plan.duration_s, |s| s.clamp(0.0, plan.duration_s));
        let robot = session.link().and_then(|l| l.robot_protocol()).unwrap_or(protocol::MIN_PROTOCOL_VERSION);
        Run {
            side: plan.side_sentence(robot),
            held: session.store().params.map_or([0.0; 2], |p| p.reference_rad_s),
            sent: session.await_answers(),
            plan,
            motor,
            next: 0,
            start_t_s: None,
            last_cmd_t_s: f64::NEG_INFINITY,
            end_s,
            elapsed_s: 0.0,
            skipped_s: 0.0,
            abort: None,
            state: RunState::Running,
        }
    }

    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    pub fn motor(&self) -> Motor {
        self.motor
    }

    /// Which side makes the signal, and why: "robot-side chirp: …" or "laptop-side chirp: the
    /// robot speaks protocol v3, …"; `None` for a plan without one.
    pub fn side_sentence(&self) -> Option<&str> {
        self.side.as_deref()
    }

    /// Ends the plan at the next poll, for `why` (the user's abort).
    pub fn abort(&mut self, why: &str) {
        self.abort.get_or_insert_with(|| why.to_owned());
    }

    /// Where the run is (in plan time: levels that ended early count as done).
    pub fn progress(&self) -> Progress {
        let t = self.elapsed_s + self.skipped_s;
        let phase = match &self.state {
            RunState::Running => self.plan.phase_at(t).to_owned(),
            RunState::Restoring { stopped_because: Some(_), .. } => "returning to 0 V and references 0".to_owned(),
            RunState::Restoring { .. } => "returning to 0 V and the references".to_owned(),
            RunState::Done(_) => "done".to_owned(),
        };
        Progress { phase, elapsed_s: t, total_s: self.end_s }
    }

    /// Whether the level in force is held until steady, has been held its minimum, and the
    /// speed of every motor it drives has stopped moving: the mean of the last 0.5 s within
    /// two encoder steps (or 3 %) of the 0.5 s before.
    fn steady_early(&self, session: &Session, plan_t: f64) -> bool {
        let Some(cur) = self.next.checked_sub(1).map(|i| self.plan.setpoints[i]) else { return false };
        let Some(min_s) = cur.until_steady_s else { return false };
        if plan_t - cur.t_s < min_s {
            return false;
        }
        let s = &session.store().series;
        let now = session.store().last_t_s();
        let mean = |m: usize, from: f64, to: f64| {
            let (a, b) = (s.t_s.partition_point(|&t| t <= from), s.t_s.partition_point(|&t| t <= to));
            let v = &s.trace(crate::store::Signal::Speed(m)).values()[a..b];
            (!v.is_empty()).then(|| v.iter().map(|x| f64::from(*x)).sum::<f64>() / v.len() as f64)
        };
        (0..2).filter(|&m| self.motor.includes(m)).all(|m| {
            match (mean(m, now - 1.0, now - 0.5), mean(m, now - 0.5, now)) {
                (Some(a), Some(b)) => {
                    (b - a).abs() <= (2.0 * f64::from(protocol::SPEED_STEP_RAD_S)).max(0.03 * b.abs())
                }
                _ => false,
            }
        })
    }

    /// How it ended, once it has.
    pub fn outcome(&self) -> Option<&Outcome> {
        match &self.state {
            RunState::Done(o) => Some(o),
            _ => None,
        }
    }

    /// Sends what is due by the robot's time, feeds the watchdog, and moves on to the restore
    /// and the end; returns the outcome once it has ended.
    pub fn poll(&mut self, session: &mut Session) -> Option<&Outcome> {
        match &self.state {
            RunState::Running => self.drive(session),
            RunState::Restoring { deadline, restore, stopped_because, references_rad_s } => {
                let done = session.answers(&self.sent).done();
                if done || Instant::now() >= *deadline {
                    let restored = done && session.answers(restore).failed == 0;
                    let outcome = Outcome {
                        completed: stopped_because.is_none(),
                        stopped_because: stopped_because.clone(),
                        restored,
                        commands_sent: self.sent.count(),
                        held_rad_s: self.held,
                        references_rad_s: *references_rad_s,
                    };
                    if outcome.completed {
                        self.record_response(session);
                    }
                    self.state = RunState::Done(outcome);
                }
            }
            RunState::Done(_) => {}
        }
        self.outcome()
    }

    /// After a chirp or a PRBS, what they are for: each driven motor's frequency response
    /// over the run, recorded (`/station/frf`) and stored — for `frf-pair` one per amplitude,
    /// each with its swing. The estimate alone, without models: a few milliseconds, so the
    /// window does not wait (`frf` on the recording lays the fitted models beside it).
    fn record_response(&self, session: &mut Session) {
        use plan::PlanKind;
        let Some(t0) = self.start_t_s else { return };
        // (phase, its start and end in session time, its working point and swing)
        let spans: Vec<(Option<recorded::Excitation>, f64, f64)> = match self.plan.kind {
            PlanKind::Chirp | PlanKind::Prbs | PlanKind::Multisine => vec![(None, t0, f64::INFINITY)],
            PlanKind::FrfPair => self
                .plan
                .phases
                .iter()
                .enumerate()
                .zip(plan::PAIR_AMPLITUDES)
                .map(|((i, (name, start)), share)| {
                    let end = self.plan.phases.get(i + 1).map_or(f64::INFINITY, |p| t0 + p.1);
                    let max = self.plan.max_voltage_v;
                    let e = recorded::Excitation {
                        phase: name.clone(),
                        offset_v: plan::PAIR_CENTRE * max,
                        amplitude_v: share * max,
                    };
                    (Some(e), t0 + start, end)
                })
                .collect(),
            _ => return,
        };
        for (excitation, from_t, to_t) in spans {
            let store = session.store();
            let s = &store.series;
            let (from, to) = (s.t_s.partition_point(|&t| t < from_t), s.t_s.partition_point(|&t| t < to_t));
            let name = format!("{} experiment", self.plan.kind.name());
            let mut run = crate::analysis::RunData::from_store(store, name, from, None);
            run.truncate(to - from);
            let frfs = crate::analysis::bode::measure_runs(&[run], None, |m| self.motor.includes(m), FRF_SEGMENT);
            for f in frfs {
                session.record_frequency_response(recorded::MotorFrf { excitation: excitation.clone(), ..f });
            }
        }
    }

    fn drive(&mut self, session: &mut Session) {
        let now = session.store().last_t_s();
        let t0 = *self.start_t_s.get_or_insert(now);
        self.elapsed_s = now - t0;
        let stop = if let Some(why) = self.abort.take() {
            Some(Some(why))
        } else if session.answers(&self.sent).failed > 0 {
            let why = session.store().last_failure.as_ref().map_or_else(String::new, |(c, f)| format!("{c}: {f}"));
            Some(Some(format!("a command failed ({why})")))
        } else if let LinkState::Lost(why) | LinkState::Failed(why) = &session.store().link {
            Some(Some(format!("the link went down ({why})")))
        } else if self.elapsed_s + self.skipped_s >= self.end_s {
            Some(None)
        } else {
            None
        };
        if let Some(stopped_because) = stop {
            let mut restore = session.await_answers();
            let references_rad_s = final_references(self.motor, self.held, stopped_because.is_some());
            for c in restore_commands(&self.plan, self.motor, references_rad_s) {
                session.send_awaited(&mut restore, c);
                self.sent.add(1);
            }
            self.state = RunState::Restoring {
                deadline: Instant::now() + RESTORE_TIMEOUT,
                restore,
                stopped_because,
                references_rad_s,
            };
            return;
        }
        if self.next < self.plan.setpoints.len() && self.steady_early(session, self.elapsed_s + self.skipped_s) {
            self.skipped_s = self.plan.setpoints[self.next].t_s - self.elapsed_s;
        }
        while self.next < self.plan.setpoints.len()
            && self.plan.setpoints[self.next].t_s <= self.elapsed_s + self.skipped_s
        {
            session.send_awaited(&mut self.sent, command(self.plan.setpoints[self.next].action, self.motor));
            self.last_cmd_t_s = self.elapsed_s;
            self.next += 1;
        }
        if self.elapsed_s - self.last_cmd_t_s >= f64::from(KEEPALIVE_MS) / 1000.0 {
            session.send_awaited(&mut self.sent, Command::Stream(true));
            self.last_cmd_t_s = self.elapsed_s;
        }
    }
}

/// Runs the session's experiment to its end on the calling thread (the command line): a round
/// of the link, then a poll, until it ends; `abort` stops it; `progress` hears each round.
pub fn run_to_end(
    session: &mut Session,
    pace: Pace,
    abort: &AtomicBool,
    mut progress: impl FnMut(&Progress),
) -> Option<Outcome> {
    loop {
        step(session, pace);
        if abort.load(Ordering::SeqCst) {
            session.abort_experiment();
        }
        session.poll_experiment();
        match session.experiment() {
            Some(run) => progress(&run.progress()),
            None => return session.last_experiment().cloned(),
        }
    }
}

/// The references a run ends with: those `held` before it after a complete run; 0 on the
/// run's motors after one `stopped_early` (the user's abort, a refused command, the link), so
/// the wheels stay still rather than spin back up to a speed set long ago.
pub fn final_references(motor: Motor, held: [f32; 2], stopped_early: bool) -> [f32; 2] {
    core::array::from_fn(|i| if stopped_early && motor.includes(i) { 0.0 } else { held[i] })
}

/// 0 V on the experiment's motor(s) (if it ran open loop), then the references `held`
/// (which close the loop again).
pub fn restore_commands(plan: &Plan, motor: Motor, held: [f32; 2]) -> Vec<Command> {
    let mut out = Vec::new();
    if plan.open_loop() {
        out.push(Command::SetVoltage { motor, voltage_v: 0.0 });
    }
    for (i, m) in [Motor::Left, Motor::Right].into_iter().enumerate() {
        if motor.includes(i) {
            out.push(Command::SetReference { motor: m, rad_s: held[i] });
        }
    }
    out
}

fn command(action: Action, motor: Motor) -> Command {
    match action {
        Action::Voltage(voltage_v) => Command::SetVoltage { motor, voltage_v },
        Action::Reference(rad_s) => Command::SetReference { motor, rad_s },
        Action::Excite(excitation) => Command::Excite { motor, excitation },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::{Clock, LinkConfig, LinkHandle, Source};
    use model::EffectsSpec;

    fn session() -> Session {
        let source =
            Source::Sim { effects: EffectsSpec::lab(), seed: 9, clock: Clock::Stepped, demo: false, track: None };
        let config = LinkConfig { source, legacy: None };
        let mut s = Session::new(std::sync::Arc::new(|| {}));
        s.attach(LinkHandle::stepped(config.clone()).unwrap(), config);
        s.set_recordings_dir(std::env::temp_dir().join(format!("gs-exp-unit-{}", std::process::id())));
        wait_for_robot(&mut s, Pace::Stepped, Duration::from_secs(5));
        s
    }

    /// Pumps the stepped robot until `done` holds (at most a few seconds of robot time).
    fn pump_until(s: &mut Session, done: impl Fn(&Session) -> bool) {
        for _ in 0..400 {
            if done(s) {
                return;
            }
            step(s, Pace::Stepped);
        }
        panic!("the robot never got there: {:?}", s.store().params);
    }

    /// An abort leaves the robot still: 0 V, then references 0 on the run's motor (not the
    /// 8 rad/s held before, which would spin the wheel straight back up); the other motor
    /// keeps its reference; the old one goes back only when asked.
    #[test]
    fn an_abort_ends_with_references_zero_and_restoring_is_asked_for() {
        let mut s = session();
        s.send(Command::SetReference { motor: Motor::Both, rad_s: 8.0 });
        pump_until(&mut s, |s| s.store().params.is_some_and(|p| p.reference_rad_s == [8.0, 8.0]));
        s.start_experiment(Plan::new(plan::PlanKind::Ramp, 3.0), Motor::Left, None, None).unwrap();
        for _ in 0..20 {
            step(&mut s, Pace::Stepped);
            s.poll_experiment();
        }
        s.abort_experiment();
        let never = AtomicBool::new(false);
        let outcome = run_to_end(&mut s, Pace::Stepped, &never, |_| {}).unwrap();
        assert!(!outcome.completed && outcome.restored, "{outcome:?}");
        assert_eq!(outcome.references_rad_s, [0.0, 8.0]);
        assert_eq!(outcome.held_rad_s, [8.0, 8.0]);
        pump_until(&mut s, |s| s.store().params.is_some_and(|p| p.reference_rad_s == [0.0, 8.0]));
        let note = s.experiment_note().unwrap_or_default().to_owned();
        assert!(note.contains("references 0") && note.contains("motor 1 8.0 rad/s"), "{note}");
        assert_eq!(s.restorable_references(), Some([8.0, 8.0]));
        assert!(s.restore_references());
        pump_until(&mut s, |s| s.store().params.is_some_and(|p| p.reference_rad_s == [8.0, 8.0]));
        assert_eq!(s.restorable_references(), None, "restored once, nothing left to restore");
        assert!(!s.restore_references());
        let _ = std::fs::remove_dir_all(s.recordings_dir());
    }

    /// Typed outcomes (#22): a second start is refused as such, and the recording the run
    /// made ends as a typed `Saved` the command line checks, not a sentence it parses.
    #[test]
    fn a_second_start_is_refused_and_the_recording_ends_typed() {
        let mut s = session();
        s.start_experiment(Plan::new(plan::PlanKind::Ramp, 2.0), Motor::Left, None, None).unwrap();
        let again = s.start_experiment(Plan::new(plan::PlanKind::Ramp, 2.0), Motor::Left, None, None);
        assert!(matches!(again, Err(Refusal::AlreadyRunning)), "{again:?}");
        s.abort_experiment();
        let never = AtomicBool::new(false);
        run_to_end(&mut s, Pace::Stepped, &never, |_| {}).unwrap();
        match s.last_recording() {
            Some(Ok(saved)) => {
                assert!(saved.messages > 0 && saved.path.exists(), "{saved:?}");
                assert_eq!(s.last_saved(), Some(saved.path.as_path()));
            }
            other => panic!("{other:?}"),
        }
        let _ = std::fs::remove_dir_all(s.recordings_dir());
    }

    /// The staircase moves on once a level is steady (after 1.5 s), so the run is shorter
    /// than its 3 s-per-level bound, every level still held its minimum, and the end is safe.
    #[test]
    fn staircase_levels_end_once_steady_but_not_before_their_minimum() {
        let mut s = session();
        let plan = Plan::new(plan::PlanKind::Staircase, 3.0);
        let bound_s = plan.duration_s;
        s.start_experiment(plan, Motor::Left, None, None).unwrap();
        let start = s.store().last_t_s();
        let never = AtomicBool::new(false);
        let outcome = run_to_end(&mut s, Pace::Stepped, &never, |_| {}).unwrap();
        assert!(outcome.completed && outcome.restored, "{outcome:?}");
        let took_s = s.store().last_t_s() - start;
        assert!(took_s < 0.9 * bound_s, "{took_s} s of at most {bound_s}");
        // Level changes on the wire: every non-zero level lasted at least 1.5 s.
        let u = s.store().series.trace(crate::store::Signal::Voltage(0)).values();
        let t = &s.store().series.t_s;
        let mut runs: Vec<(f32, f64)> = Vec::new();
        for (k, v) in u.iter().enumerate() {
            match runs.last_mut() {
                Some((lv, len)) if lv == v => *len += t[k] - t[k.saturating_sub(1)],
                _ => runs.push((*v, 0.0)),
            }
        }
        // The plan's levels (multiples of 0.25 V), not the PI's output once the loop closed.
        let levels: Vec<&(f32, f64)> = runs.iter().filter(|(v, _)| *v != 0.0 && (v * 4.0).fract() == 0.0).collect();
        assert_eq!(levels.len(), 24, "12 levels each way: {runs:?}");
        assert!(levels.iter().all(|(_, len)| *len >= plan::STAIR_MIN_HOLD_S - 0.05), "{levels:?}");
        let _ = std::fs::remove_dir_all(s.recordings_dir());
    }
}
