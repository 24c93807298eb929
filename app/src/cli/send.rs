//! `groundstation send`: writes to the robot from a script, each confirmed, then the robot's
//! read-back. It drives a [`Session`] like every other face; the lines it prints are
//! serialised from the types below.

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::bail;
use clap::ArgMatches;
use protocol::Params;
use serde::Serialize;
use station::analysis::gate::{GateCheck, GateDecision};
use station::link::Command;
use station::session::Session;
use station::store::{CommandState, LinkState};

use super::args::SendArgs;
use super::num;

/// A line of `--json` output.
#[derive(Debug, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
enum Event<'a> {
    Hello {
        firmware: &'a str,
        protocol: u16,
        period_us: u32,
    },
    Ack {
        seq: Option<u16>,
        status: &'static str,
        attempts: u8,
        command: CommandJson,
    },
    Failed {
        seq: Option<u16>,
        reason: String,
        command: CommandJson,
    },
    Params {
        kp: [f64; 2],
        ki: [f64; 2],
        reference_rad_s: [f64; 2],
        anti_windup: bool,
        entry: i32,
    },
    LineParams {
        following: bool,
        base_speed_rad_s: f64,
        k: f64,
    },
    /// The gate's judgement of a gain write, before anything of the batch is sent.
    Gate {
        decision: GateDecision,
        sentence: String,
        check: &'a GateCheck,
    },
}

/// A write, as `--json` names it.
#[derive(Debug, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
enum CommandJson {
    Key { key: String },
    Reference { motor: &'static str, rad_s: f64 },
    Gains { motor: &'static str, kp: f64, ki: f64 },
    Stream { on: bool },
    AntiWindup { on: bool },
    Voltage { motor: &'static str, voltage_v: f64 },
    LineFollow { following: bool, base_speed_rad_s: f64, k: f64 },
    Excite { motor: &'static str, waveform: &'static str, offset_v: f64, amplitude_v: f64, duration_s: f64 },
}

impl From<&Command> for CommandJson {
    fn from(c: &Command) -> Self {
        match *c {
            Command::Key(k) => CommandJson::Key { key: k.as_char().to_string() },
            Command::SetReference { motor, rad_s } => CommandJson::Reference { motor: motor.name(), rad_s: num(rad_s) },
            Command::SetGains { motor, kp, ki } => CommandJson::Gains { motor: motor.name(), kp: num(kp), ki: num(ki) },
            Command::Stream(on) => CommandJson::Stream { on },
            Command::SetAntiWindup(on) => CommandJson::AntiWindup { on },
            Command::SetVoltage { motor, voltage_v } => {
                CommandJson::Voltage { motor: motor.name(), voltage_v: num(voltage_v) }
            }
            Command::SetLineFollow { following, base_speed_rad_s, k } => {
                CommandJson::LineFollow { following, base_speed_rad_s: num(base_speed_rad_s), k: num(k) }
            }
            Command::Excite { motor, excitation: e } => CommandJson::Excite {
                motor: motor.name(),
                waveform: e.waveform.name(),
                offset_v: num(e.offset_v),
                amplitude_v: num(e.amplitude_v),
                duration_s: num(e.waveform.duration_s()),
            },
        }
    }
}

impl Event<'_> {
    fn params(p: &Params) -> Event<'static> {
        Event::Params {
            kp: p.kp.map(num),
            ki: p.ki.map(num),
            reference_rad_s: p.reference_rad_s.map(num),
            anti_windup: p.anti_windup,
            entry: p.entry,
        }
    }
}

/// Prints `event` as a JSON line with `--json`, else `text`.
fn out(json: bool, event: &Event<'_>, text: String) {
    if json {
        println!("{}", serde_json::to_string(event).unwrap_or_default());
    } else {
        println!("{text}");
    }
}

/// Waits until the robot has introduced itself (or the link cannot open).
fn await_hello(session: &mut Session, timeout_s: f64) -> anyhow::Result<()> {
    let deadline = Instant::now() + Duration::from_secs_f64(timeout_s.max(0.1));
    loop {
        match &session.store().link {
            LinkState::Failed(reason) => bail!("cannot open the link: {reason}"),
            LinkState::Mismatch { robot } => {
                bail!("the robot speaks protocol v{robot}, this station v{}", protocol::PROTOCOL_VERSION)
            }
            _ if session.store().robot.is_some() => return Ok(()),
            _ if Instant::now() >= deadline => bail!("the robot did not answer Hello within {timeout_s} s"),
            _ => {}
        }
        session.wait_and_drain(Duration::from_millis(20), Duration::from_millis(20));
    }
}

/// What has been said of each of the batch's writes: the attempts reported, and whether its
/// answer was printed.
#[derive(Debug, Default, Clone, Copy)]
struct Said {
    attempts: u8,
    answered: bool,
}

/// Prints what changed in the batch's writes (those recorded from index `first` on).
fn report(session: &Session, first: usize, said: &mut Vec<Said>, json: bool) {
    let records = session.store().commands.iter().skip(first);
    for (i, r) in records.enumerate() {
        if said.len() <= i {
            said.push(Said::default());
        }
        let s = &mut said[i];
        let seq = r.seq.map_or_else(|| "–".to_owned(), |q| q.to_string());
        match &r.state {
            CommandState::Sending { attempt } if *attempt > 1 && *attempt > s.attempts && !json => {
                s.attempts = *attempt;
                eprintln!("#{seq} {}: no ack yet, resending ({attempt}. try)", r.cmd);
            }
            CommandState::Confirmed { attempts } if !s.answered => {
                s.answered = true;
                let event = Event::Ack { seq: r.seq, status: "ok", attempts: *attempts, command: (&r.cmd).into() };
                let tries = if *attempts > 1 { format!(" (after {attempts} tries)") } else { String::new() };
                out(json, &event, format!("#{seq} {}: ok{tries}", r.cmd));
            }
            CommandState::Failed(f) if !s.answered => {
                s.answered = true;
                let event = Event::Failed { seq: r.seq, reason: f.to_string(), command: (&r.cmd).into() };
                out(json, &event, format!("#{seq} {}: {f}", r.cmd));
            }
            _ => {}
        }
    }
}

/// `groundstation send`: returns the process exit code.
pub fn send(args: &SendArgs, matches: &ArgMatches) -> anyhow::Result<i32> {
    let commands = args.commands(matches);
    for c in &commands {
        if let Err(e) = c.check(&protocol::Limits::FIRMWARE) {
            bail!("{c}: {e}; nothing was sent");
        }
    }
    let mut session = Session::new(Arc::new(|| {}));
    session.connect(args.source.config(None)?);
    await_hello(&mut session, args.timeout)?;
    if let Some(r) = &session.store().robot {
        let text =
            format!("robot: {}, protocol v{}, {} ms loop", r.firmware, r.protocol, f64::from(r.period_us) / 1000.0);
        out(args.json, &Event::Hello { firmware: &r.firmware, protocol: r.protocol, period_us: r.period_us }, text);
    }

    gate(&mut session, args, &commands)?;

    // Each write is answered (or given up on by the link's resends) well within this.
    let timeout = Duration::from_secs(5) + Duration::from_secs(2) * commands.len() as u32;
    let first = session.store().commands.len();
    let mut said = Vec::new();
    let mut lost_said = false;
    let answers = session.send_and_await(&commands, timeout, |s| {
        s.wait_and_drain(Duration::from_millis(20), Duration::from_millis(20));
        report(s, first, &mut said, args.json);
        if let LinkState::Lost(reason) = &s.store().link
            && !std::mem::replace(&mut lost_said, true)
        {
            eprintln!("link lost: {reason}");
        }
    });
    report(&session, first, &mut said, args.json);
    let mut failures = answers.failed;
    if !answers.done() {
        let unanswered = answers.sent - answers.confirmed - answers.failed;
        session.close();
        bail!("the link went quiet with {unanswered} writes unanswered");
    }

    failures += read_back(&mut session, &commands, args.json);
    session.close();
    Ok(if failures == 0 { 0 } else { 1 })
}

/// The gate over the batch's gain writes: each judgement said; refused gains stop the whole
/// batch before anything is sent, unless `--force`.
fn gate(session: &mut Session, args: &SendArgs, commands: &[Command]) -> anyhow::Result<()> {
    if let Some(limits) = args.gate.gate {
        session.set_gate_limits(limits);
    }
    let say = |check: &GateCheck, decision: GateDecision| {
        let sentence = crate::words::gate(check, decision);
        out(args.json, &Event::Gate { decision, sentence: sentence.clone(), check }, sentence);
    };
    match session.gate_batch(commands, args.gate.force, None) {
        Ok(judged) => {
            for (check, decision) in &judged {
                say(check, *decision);
            }
            Ok(())
        }
        Err(refused) => {
            if args.json {
                for check in &refused {
                    say(check, GateDecision::Refused);
                }
            }
            session.close();
            let why: Vec<String> = refused.iter().map(|c| crate::words::gate(c, GateDecision::Refused)).collect();
            bail!("{}; nothing was sent (--force sends them anyway)", why.join("; "))
        }
    }
}

/// Says the robot's read-back after the batch (its `Params`, and its `LineParams` when the
/// batch wrote to the line follower); how many of them never came.
fn read_back(session: &mut Session, commands: &[Command], json: bool) -> u64 {
    let mut failures = 0;
    // After the last answer, a moment more for the Params that follows it.
    let params_before = session.store().history.params.len();
    let settle = Instant::now() + Duration::from_millis(300);
    while session.store().history.params.len() == params_before && Instant::now() < settle {
        session.wait_and_drain(Duration::from_millis(20), Duration::from_millis(20));
    }
    match session.store().params {
        Some(p) => out(
            json,
            &Event::params(&p),
            format!(
                "read-back: motor 1 kp {} ki {} reference {} rad/s · motor 2 kp {} ki {} reference {} rad/s · anti-windup {} · pending {}",
                p.kp[0],
                p.ki[0],
                p.reference_rad_s[0],
                p.kp[1],
                p.ki[1],
                p.reference_rad_s[1],
                if p.anti_windup { "on" } else { "off" },
                p.entry
            ),
        ),
        None => {
            eprintln!("no read-back (Params) received");
            failures += 1;
        }
    }
    let line_written = commands.iter().any(|c| matches!(c, Command::SetLineFollow { .. }));
    // The line follower's read-back is said when the batch wrote to it, as `Params` is always.
    match session.store().line.params.filter(|_| line_written) {
        Some(l) => out(
            json,
            &Event::LineParams { following: l.following, base_speed_rad_s: num(l.base_speed_rad_s), k: num(l.k) },
            format!(
                "line follower: {} · base speed {} rad/s · K {}",
                if l.following { "following" } else { "off" },
                l.base_speed_rad_s,
                l.k
            ),
        ),
        None if line_written => {
            eprintln!("no read-back of the line follower (LineParams) received");
            failures += 1;
        }
        None => {}
    }
    failures
}
