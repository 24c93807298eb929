//! Identification experiments run from the laptop (protocol v2): a [`plan::Plan`] sent to the
//! robot by the session, recorded, and always ended safely — 0 V on every open-loop
//! motor and the references held before, each acknowledged, whether the plan finished, the
//! user aborted or a command failed. The robot's watchdog covers the case where the station
//! itself dies: a command goes out at least every [`KEEPALIVE_MS`].

pub mod plan;

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use protocol::{Command, KEEPALIVE_MS, Motor};

use crate::recorded;
use crate::store::{Awaited, LinkState, Store};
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
    /// back up); the session's `restore_references` sends the old ones on request.
    pub references_rad_s: [f32; 2],
    /// The session time (s) from the plan's first command to its end, where it sent one:
    /// what "analyse the experiment" takes out of the session.
    pub span_t_s: Option<[f64; 2]>,
    /// Each segment (the plan's phase) the run entered, with the session time it entered it:
    /// a staircase level that ended early moves the later ones earlier than the plan lays
    /// them out. Recorded (`segments` in the `experiment` metadata) for `--align segment:NAME`.
    pub segments: Vec<(String, f64)>,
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

/// The plan's metadata record once it has ended: [`metadata`] and the segments it entered, on
/// the session's clock (`name@t_s;…`, read back by [`segments_of`]).
pub fn metadata_ended(plan: &Plan, motor: Motor, outcome: &Outcome) -> BTreeMap<String, String> {
    let mut m = metadata(plan, motor);
    let segments: Vec<String> = outcome.segments.iter().map(|(n, t)| format!("{n}@{t:.3}")).collect();
    m.insert(SEGMENTS_KEY.to_owned(), segments.join(";"));
    m
}

/// The `experiment` metadata's key for the segments a run entered.
pub const SEGMENTS_KEY: &str = "segments";

/// The segments an `experiment` metadata record names (see [`metadata_ended`]); a part that
/// does not read as `name@t_s` is skipped.
pub fn segments_of(entries: &BTreeMap<String, String>) -> Vec<(String, f64)> {
    let Some(list) = entries.get(SEGMENTS_KEY) else { return Vec::new() };
    list.split(';')
        .filter_map(|part| {
            let (name, t) = part.rsplit_once('@')?;
            let t: f64 = t.trim().parse().ok()?;
            (t.is_finite() && !name.trim().is_empty()).then(|| (name.trim().to_owned(), t))
        })
        .collect()
}

/// A plan being run, a step at a time: [`Run::poll`] after every drain reads the store and
/// says what is due (commands to send, responses to record) and notices the end, so the
/// window (once a frame) and the command line (in a loop) run the same code, and the session
/// alone sends. See the module doc for how it ends.
#[derive(Debug, Clone)]
pub struct Run {
    plan: Plan,
    motor: Motor,
    /// The references before the experiment, restored after it.
    held: [f32; 2],
    /// Every command the run sent, awaited: a failure stops it, the end waits for them.
    sent: Awaited,
    next: usize,
    start_t_s: Option<f64>,
    /// The segments entered so far, with the session time of each.
    segments: Vec<(String, f64)>,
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
        restore: Awaited,
        stopped_because: Option<String>,
        references_rad_s: [f32; 2],
    },
    Done(Outcome),
}

/// What became of the last experiment, or of the last attempt to start one: kept once, typed;
/// the face that shows it makes its sentence.
#[derive(Debug, Clone, PartialEq)]
pub enum ExperimentEnd {
    /// Not started, for this reason: nothing was sent.
    Refused(Refusal),
    /// It ran, to its end or stopped early: how it ended.
    Ended { plan: plan::PlanKind, outcome: Outcome },
    /// The link was closed under it: nothing more could be sent, so the robot's watchdog
    /// stops an open-loop motor within 500 ms.
    LinkClosed { plan: plan::PlanKind },
}

/// What a poll found due, for the session to carry out: commands to send (already counted
/// into the run's batches), in order, and frequency responses to record and store.
#[derive(Debug, Clone, Default)]
pub struct Due {
    pub commands: Vec<Command>,
    pub responses: Vec<recorded::MotorFrf>,
}

/// Samples per Welch segment of the response recorded after a chirp or PRBS: `frf`'s default.
const FRF_SEGMENT: usize = 512;

/// How long the robot has to confirm the return to 0 V and its references.
const RESTORE_TIMEOUT: Duration = Duration::from_secs(3);

impl Run {
    /// Starts `plan` on `motor` (the session checks it can first) against a robot speaking
    /// `robot_protocol`; it ends after `stop_after_s` of it if given.
    pub fn start(
        store: &Store,
        robot_protocol: Option<u16>,
        plan: Plan,
        motor: Motor,
        stop_after_s: Option<f64>,
    ) -> Run {
        let end_s = stop_after_s.map_or(plan.duration_s, |s| s.clamp(0.0, plan.duration_s));
        let robot = robot_protocol.unwrap_or(protocol::MIN_PROTOCOL_VERSION);
        Run {
            side: plan.side_sentence(robot),
            held: store.params.map_or([0.0; 2], |p| p.reference_rad_s),
            sent: store.await_answers(),
            plan,
            motor,
            next: 0,
            start_t_s: None,
            segments: Vec::new(),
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
    fn steady_early(&self, store: &Store, plan_t: f64) -> bool {
        let Some(cur) = self.next.checked_sub(1).map(|i| self.plan.setpoints[i]) else { return false };
        let Some(min_s) = cur.until_steady_s else { return false };
        if plan_t - cur.t_s < min_s {
            return false;
        }
        let s = &store.series;
        let now = store.last_t_s();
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

    /// What is due by the robot's time in `store`: the plan's commands, the watchdog's
    /// keep-alive, the restore once it ends, and after a complete chirp or PRBS the responses
    /// to record. The commands are counted as sent: the caller sends every one, in order.
    /// [`Run::outcome`] says when it has ended.
    pub fn poll(&mut self, store: &Store) -> Due {
        let mut due = Due::default();
        match &self.state {
            RunState::Running => self.drive(store, &mut due.commands),
            RunState::Restoring { deadline, restore, stopped_because, references_rad_s } => {
                let done = store.answers(&self.sent).done();
                if done || Instant::now() >= *deadline {
                    let restored = done && store.answers(restore).failed == 0;
                    let outcome = Outcome {
                        completed: stopped_because.is_none(),
                        stopped_because: stopped_because.clone(),
                        restored,
                        commands_sent: self.sent.count(),
                        held_rad_s: self.held,
                        references_rad_s: *references_rad_s,
                        span_t_s: self.start_t_s.map(|t0| [t0, store.last_t_s()]),
                        segments: self.segments.clone(),
                    };
                    if outcome.completed {
                        due.responses = self.responses(store);
                    }
                    self.state = RunState::Done(outcome);
                }
            }
            RunState::Done(_) => {}
        }
        due
    }

    /// After a chirp or a PRBS, what they are for: each driven motor's frequency response
    /// over the run, to record (`/station/frf`) and store — for `frf-pair` one per amplitude,
    /// each with its swing. The estimate alone, without models: a few milliseconds, so the
    /// window does not wait (`frf` on the recording lays the fitted models beside it).
    fn responses(&self, store: &Store) -> Vec<recorded::MotorFrf> {
        use plan::PlanKind;
        let Some(t0) = self.start_t_s else { return Vec::new() };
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
            _ => return Vec::new(),
        };
        let mut out = Vec::new();
        for (excitation, from_t, to_t) in spans {
            let s = &store.series;
            let (from, to) = (s.t_s.partition_point(|&t| t < from_t), s.t_s.partition_point(|&t| t < to_t));
            let name = format!("{} experiment", self.plan.kind.name());
            let mut run = crate::analysis::RunData::from_store(store, name, from, None);
            run.truncate(to - from);
            let frfs = crate::analysis::bode::measure_runs(&[run], None, |m| self.motor.includes(m), FRF_SEGMENT);
            out.extend(frfs.into_iter().map(|f| recorded::MotorFrf { excitation: excitation.clone(), ..f }));
        }
        out
    }

    /// Counts `c` into `batch` and queues it to be sent.
    fn emit(batch: &mut Awaited, out: &mut Vec<Command>, c: Command) {
        batch.add(1);
        out.push(c);
    }

    fn drive(&mut self, store: &Store, out: &mut Vec<Command>) {
        let now = store.last_t_s();
        let t0 = *self.start_t_s.get_or_insert(now);
        self.elapsed_s = now - t0;
        let stop = if let Some(why) = self.abort.take() {
            Some(Some(why))
        } else if store.answers(&self.sent).failed > 0 {
            let why = store.last_failure.as_ref().map_or_else(String::new, |(c, f)| format!("{c}: {f}"));
            Some(Some(format!("a command failed ({why})")))
        } else if let LinkState::Lost(why) | LinkState::Failed(why) = &store.link {
            Some(Some(format!("the link went down ({why})")))
        } else if self.elapsed_s + self.skipped_s >= self.end_s {
            Some(None)
        } else {
            None
        };
        if let Some(stopped_because) = stop {
            let mut restore = store.await_answers();
            let references_rad_s = final_references(self.motor, self.held, stopped_because.is_some());
            for c in restore_commands(&self.plan, self.motor, references_rad_s) {
                Self::emit(&mut restore, out, c);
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
        if self.next < self.plan.setpoints.len() && self.steady_early(store, self.elapsed_s + self.skipped_s) {
            self.skipped_s = self.plan.setpoints[self.next].t_s - self.elapsed_s;
        }
        while self.next < self.plan.setpoints.len()
            && self.plan.setpoints[self.next].t_s <= self.elapsed_s + self.skipped_s
        {
            Self::emit(&mut self.sent, out, command(self.plan.setpoints[self.next].action, self.motor));
            self.last_cmd_t_s = self.elapsed_s;
            self.next += 1;
        }
        let phase = self.plan.phase_at(self.elapsed_s + self.skipped_s);
        if !phase.is_empty() && self.segments.last().is_none_or(|(name, _)| name != phase) {
            self.segments.push((phase.to_owned(), now));
        }
        if self.elapsed_s - self.last_cmd_t_s >= f64::from(KEEPALIVE_MS) / 1000.0 {
            Self::emit(&mut self.sent, out, Command::Stream(true));
            self.last_cmd_t_s = self.elapsed_s;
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
