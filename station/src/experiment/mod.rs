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
    /// 0 V and the old references were acknowledged by the robot.
    pub restored: bool,
    pub commands_sent: u64,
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
    match &session.store.link {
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
        let dead = matches!(session.store.link, LinkState::Failed(_) | LinkState::Mismatch { .. });
        if (answered && session.store.params.is_some()) || dead || session.store.robot.is_none() && is_legacy(session) {
            return;
        }
    }
}

fn is_legacy(session: &Session) -> bool {
    session.link().is_some_and(|l| l.is_legacy())
}

/// One round of the link: a few ticks of a stepped robot, or up to 10 ms of waiting.
fn step(session: &mut Session, pace: Pace) {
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

/// Runs `plan` on `motor` until it ends, `abort` is set, `stop_after_s` of it has run, or a
/// command fails; then brings the robot back (see the module doc). `progress` hears each round.
pub fn run(
    session: &mut Session,
    plan: &Plan,
    motor: Motor,
    pace: Pace,
    abort: &AtomicBool,
    stop_after_s: Option<f64>,
    mut progress: impl FnMut(&Progress),
) -> Outcome {
    let held = session.store.params.map_or([0.0; 2], |p| p.reference_rad_s);
    let base = (session.store.commands_confirmed, session.store.commands_failed);
    let mut sent = 0u64;
    let mut next = 0;
    let mut start_t_s = None;
    let mut last_cmd_t_s = f64::NEG_INFINITY;
    let end_s = stop_after_s.map_or(plan.duration_s, |s| s.min(plan.duration_s));
    let mut stopped_because = None;
    loop {
        step(session, pace);
        let now = session.store.last_t_s();
        let t0 = *start_t_s.get_or_insert(now);
        let elapsed = now - t0;
        if abort.load(Ordering::SeqCst) {
            stopped_because = Some("aborted".to_owned());
            break;
        }
        if session.store.commands_failed > base.1 {
            let why = session.store.last_failure.as_ref().map_or_else(String::new, |(c, f)| format!("{c}: {f}"));
            stopped_because = Some(format!("a command failed ({why})"));
            break;
        }
        if let LinkState::Lost(why) | LinkState::Failed(why) = &session.store.link {
            stopped_because = Some(format!("the link went down ({why})"));
            break;
        }
        if elapsed >= end_s {
            break;
        }
        while next < plan.setpoints.len() && plan.setpoints[next].t_s <= elapsed {
            session.send(command(plan.setpoints[next].action, motor));
            sent += 1;
            last_cmd_t_s = elapsed;
            next += 1;
        }
        if elapsed - last_cmd_t_s >= f64::from(KEEPALIVE_MS) / 1000.0 {
            session.send(Command::Stream(true));
            sent += 1;
            last_cmd_t_s = elapsed;
        }
        progress(&Progress { phase: plan.phase_at(elapsed).to_owned(), elapsed_s: elapsed, total_s: end_s });
    }
    let completed = stopped_because.is_none();
    let failed_before_restore = session.store.commands_failed;
    for c in restore_commands(plan, motor, held) {
        session.send(c);
        sent += 1;
    }
    let restored = wait_answered(session, pace, base, sent, Duration::from_secs(3))
        && session.store.commands_failed == failed_before_restore;
    Outcome { completed, stopped_because, restored, commands_sent: sent }
}

/// 0 V on the experiment's motor(s) (if it ran open loop), then the references held before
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

/// Waits until every command sent since `base` has ended (confirmed or failed).
fn wait_answered(session: &mut Session, pace: Pace, base: (u64, u64), sent: u64, timeout: Duration) -> bool {
    let deadline = Instant::now() + timeout;
    loop {
        let done = session.store.commands_confirmed - base.0 + session.store.commands_failed - base.1;
        if done >= sent {
            return true;
        }
        if Instant::now() >= deadline {
            return false;
        }
        step(session, pace);
    }
}

fn command(action: Action, motor: Motor) -> Command {
    match action {
        Action::Voltage(voltage_v) => Command::SetVoltage { motor, voltage_v },
        Action::Reference(rad_s) => Command::SetReference { motor, rad_s },
    }
}
