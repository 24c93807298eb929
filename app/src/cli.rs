//! The command line: `groundstation [gui …]` opens the window, `groundstation send …` drives the
//! robot from a script.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use clap::{ArgMatches, Args, CommandFactory, FromArgMatches, Parser, Subcommand};
use model::EffectsSpec;
use protocol::legacy::Layout;
use protocol::{Key, Motor, Params, Uplink};
use serde_json::json;

use station::link::{Command, CommandEvent, Inbound, LinkConfig, LinkHandle};
use station::session::Session;
use station::settings::{SettingsError, SourceKind, SourceSettings};
use station::store::LinkState;

/// Ground station for the TurtleBot: live plots, remote setpoints and gains.
///
/// With no command, opens the window on the built-in simulated robot.
#[derive(Parser, Debug)]
#[command(version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Cmd>,
}

#[derive(Subcommand, Debug)]
pub enum Cmd {
    /// Open the station's window on a chosen robot, or on a recording (`--replay`).
    Gui(GuiCmd),
    /// Send keys, setpoints and gains to the robot, wait for each to be confirmed, print the
    /// robot's read-back. Exits non-zero if any write was refused or not confirmed.
    Send(SendArgs),
    /// Record a session to MCAP until the duration, Ctrl-C or SIGTERM (the file is finished
    /// cleanly in every case; a killed recorder loses at most the last second).
    Record(RecordArgs),
    /// Summarise a recording: duration, messages per topic, samples, lost samples, and whether
    /// it is complete or was cut short (and how much of it was recovered).
    Info(InfoArgs),
    /// Copy every readable message of a damaged or unfinished recording into a clean, indexed one.
    Recover(RecoverArgs),
    /// Export a recording's samples as CSV, one row per sample.
    Export(ExportArgs),
    /// Convert the lab's MATLAB recordings (DataLogTest .mat files) into the station's MCAP
    /// recordings, with metadata saying where each came from and which layout was read.
    Import(ImportArgs),
    /// Fit each motor, find what the first-order model misses and why, and score the extended
    /// model on runs it was not fitted on. Each FILE is one run (MCAP or CSV).
    Analyze(AnalyzeArgs),
    /// Run an identification experiment from the laptop (protocol v2): the plan is shown,
    /// recorded, and always ended with 0 V and the references held before, confirmed.
    /// Exits 2 when the robot cannot run it (nothing is sent), 1 when it stopped early.
    Experiment(crate::experiment_cli::ExperimentArgs),
    /// Measure every reference step of recordings: rise, overshoot, settling, steady-state
    /// error, peak voltage, time on the clamp, peak PI command, IAE.
    Steps(crate::steps_cli::StepsArgs),
    /// Propose PI gains per motor, designed on the nonlinear model of this robot, with what
    /// they, the gains in use and a linear design are predicted to do. Sends nothing.
    Tune(crate::tune_cli::TuneArgs),
}

/// How to read the lab's MATLAB files, wherever a recording is opened.
#[derive(Args, Debug, Clone, Default)]
pub struct MatArgs {
    /// What a MATLAB file's second pair of rows holds: w1,w2,u1,u2 (the applied voltages, the
    /// course build) or w1,w2,r1,r2 (the wheel-speed references, the yaw-controller build).
    /// Guessed from the values when not given; the layout used is always said.
    #[arg(long, value_name = "w1,w2,u1,u2|w1,w2,r1,r2")]
    pub layout: Option<Layout>,
}

#[derive(Args, Debug, Clone)]
pub struct ImportArgs {
    /// The lab's MATLAB files (MAT v5/v7; a v7.3 file is refused with how to re-save it).
    #[arg(required = true, value_name = "FILE.mat")]
    pub files: Vec<std::path::PathBuf>,
    /// A folder (created if need be; one FILE.mcap per run), or one FILE.mcap for a single run.
    #[arg(long, value_name = "DIR|FILE.mcap")]
    pub out: std::path::PathBuf,
    #[command(flatten)]
    pub mat: MatArgs,
}

#[derive(Args, Debug, Clone)]
pub struct AnalyzeArgs {
    /// Runs: MCAP recordings, the lab's MATLAB files, or CSV files with a header (t, w1, w2,
    /// u1, u2[, r1, r2] or the export's names).
    #[arg(required = true, value_name = "FILE")]
    pub files: Vec<std::path::PathBuf>,
    #[command(flatten)]
    pub mat: MatArgs,
    /// The PI gains a run without voltages ran with, to rebuild its voltages from its
    /// references (KP1,KI1,KP2,KI2). The recording's own gains come first; the course's
    /// (3.98,10,3.6,6.9) are the default.
    #[arg(long, value_name = "KP1,KI1,KP2,KI2", value_parser = parse_four_gains)]
    pub gains: Option<([f32; 2], [f32; 2])>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Also write an HTML report with PNG plots to DIR (DIR/index.html).
    #[arg(long, value_name = "DIR")]
    pub report: Option<std::path::PathBuf>,
    /// What the files' voltage columns hold: `applied` (what the motor got), `command` (the PI
    /// output before the ±6 V clamp, as some course builds log it), or `auto` (the command if
    /// any value lies beyond the clamp).
    #[arg(long, value_name = "auto|applied|command", default_value = "auto")]
    pub voltage: station::analysis::VoltageColumn,
}

#[derive(Args, Debug, Clone)]
pub struct GuiCmd {
    #[command(flatten)]
    pub gui: GuiArgs,
    /// Replay this recording (MCAP, or the lab's MATLAB file) instead of connecting (the
    /// window can connect afterwards).
    #[arg(long, value_name = "FILE.mcap|FILE.mat")]
    pub replay: Option<std::path::PathBuf>,
    #[command(flatten)]
    pub mat: MatArgs,
    /// How the window is drawn: OpenGL (glow), or wgpu (Vulkan, Metal, DirectX). On Mesa's
    /// software drivers glow costs about a third of wgpu's CPU per frame.
    #[arg(long, value_enum, default_value_t = Renderer::Glow)]
    pub renderer: Renderer,
}

#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Renderer {
    Glow,
    Wgpu,
}

#[derive(Args, Debug, Clone)]
pub struct RecordArgs {
    #[command(flatten)]
    pub gui: GuiArgs,
    /// The MCAP file to write.
    #[arg(long, value_name = "FILE.mcap")]
    pub out: std::path::PathBuf,
    /// Stop after this many seconds.
    #[arg(long, value_name = "SECS")]
    pub duration: Option<f64>,
}

#[derive(Args, Debug, Clone)]
pub struct InfoArgs {
    /// An MCAP recording, or the lab's MATLAB file.
    pub file: std::path::PathBuf,
    /// One JSON object: duration_s, topics, samples, lost_samples, complete, recovered_messages.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub mat: MatArgs,
}

#[derive(Args, Debug, Clone)]
pub struct RecoverArgs {
    pub input: std::path::PathBuf,
    pub output: std::path::PathBuf,
}

#[derive(Args, Debug, Clone)]
pub struct ExportArgs {
    /// An MCAP recording, or the lab's MATLAB file.
    pub file: std::path::PathBuf,
    /// Where to write the CSV.
    #[arg(long, value_name = "OUT.csv")]
    pub csv: std::path::PathBuf,
    #[command(flatten)]
    pub mat: MatArgs,
}

/// Where the robot is.
#[derive(Args, Debug, Clone)]
pub struct SourceArgs {
    /// Serial device of the robot (the ST-LINK's port, e.g. /dev/ttyACM0).
    #[arg(long, value_name = "PATH", conflicts_with_all = ["udp", "sim"])]
    pub port: Option<String>,
    /// Baud rate of --port [default: 115200].
    #[arg(long, value_name = "N")]
    pub baud: Option<u32>,
    /// Listen for the robot's UDP frames on this address (the course bridge sends to port 9090).
    #[arg(long, value_name = "LISTEN", requires = "robot", conflicts_with = "sim")]
    pub udp: Option<SocketAddr>,
    /// The robot's UDP address, where commands are sent (the course bridge: 192.168.4.1).
    #[arg(long, value_name = "ADDR")]
    pub robot: Option<SocketAddr>,
    /// Use the built-in simulated robot (the default when no source is given).
    #[arg(long)]
    pub sim: bool,
    /// Effects of the simulated robot: lab, none, or a list like dead_zone,speed_ripple=0.5 [default: lab].
    #[arg(long, value_name = "lab|none|LIST")]
    pub effects: Option<EffectsSpec>,
    /// Seed of the simulated robot's noise [default: 1].
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// The simulated robot waits for commands instead of pressing its keypad on a demo script.
    #[arg(long)]
    pub no_demo: bool,
}

impl SourceArgs {
    /// The flags given, over the settings' own defaults (the window's form starts from the
    /// same ones).
    pub fn settings(&self, legacy: Option<&Layout>) -> SourceSettings {
        let mut s = SourceSettings::default();
        if let Some(path) = &self.port {
            s.kind = SourceKind::Serial;
            s.port.clone_from(path);
        } else if let (Some(listen), Some(robot)) = (self.udp, self.robot) {
            s.kind = SourceKind::Udp;
            s.udp_listen = listen.to_string();
            s.udp_robot = robot.to_string();
        }
        s.baud = self.baud.unwrap_or(s.baud);
        if let Some(e) = self.effects {
            s.effects = e.to_string();
        }
        s.seed = self.seed.unwrap_or(s.seed);
        s.demo = !self.no_demo;
        s.legacy = legacy.is_some();
        if let Some(l) = legacy {
            s.layout = l.to_string();
        }
        s
    }

    /// The link these flags describe. Clap has already checked each value, so the settings
    /// are valid; an error here would name the flag's value.
    pub fn config(&self, legacy: Option<&Layout>) -> Result<LinkConfig, SettingsError> {
        self.settings(legacy).config()
    }
}

#[derive(Args, Debug, Clone)]
pub struct GuiArgs {
    #[command(flatten)]
    pub source: SourceArgs,
    /// Read the course firmware's stream of bare floats; LAYOUT names them
    /// (w = speed, r = reference, u = voltage, c = PI command, _ = ignore; default w1,w2,u1,u2).
    #[arg(long, value_name = "LAYOUT", num_args = 0..=1, default_missing_value = "w1,w2,u1,u2")]
    pub legacy: Option<Layout>,
    /// Serve the session over the Foxglove WebSocket protocol (foxglove.websocket.v1) at
    /// ADDR, e.g. 127.0.0.1:8765, with the recording's topics and schemas. Nothing listens
    /// without it.
    #[arg(long, value_name = "ADDR")]
    pub foxglove: Option<String>,
}

impl GuiArgs {
    pub fn config(&self) -> Result<LinkConfig, SettingsError> {
        self.source.config(self.legacy.as_ref())
    }
}

#[derive(Args, Debug, Clone)]
pub struct SendArgs {
    #[command(flatten)]
    pub source: SourceArgs,
    /// Press a keypad key: 0–9, *, #, A–D (repeatable, in order).
    #[arg(long = "key", value_name = "K", value_parser = parse_key)]
    pub keys: Vec<Key>,
    /// Set a reference: left|right|both=RAD_S (repeatable).
    #[arg(long = "reference", value_name = "MOTOR=RAD_S", value_parser = parse_reference, allow_hyphen_values = true)]
    pub references: Vec<(Motor, f32)>,
    /// Set PI gains: left|right|both=KP,KI (repeatable).
    #[arg(long = "gains", value_name = "MOTOR=KP,KI", value_parser = parse_gains)]
    pub gains: Vec<(Motor, f32, f32)>,
    /// Switch the back-calculation anti-windup.
    #[arg(long = "anti-windup", value_name = "on|off", value_parser = parse_on_off)]
    pub anti_windup: Option<bool>,
    /// One JSON object per line instead of text.
    #[arg(long)]
    pub json: bool,
    /// How long to wait for the robot to answer Hello.
    #[arg(long, value_name = "SECS", default_value_t = 5.0)]
    pub timeout: f64,
}

fn parse_key(s: &str) -> Result<Key, String> {
    let mut chars = s.chars();
    match (chars.next().and_then(Key::from_char), chars.next()) {
        (Some(k), None) => Ok(k),
        _ => Err(format!("“{s}” is not a key: use 0–9, *, #, A, B, C or D")),
    }
}

fn parse_motor(s: &str) -> Result<Motor, String> {
    Motor::parse(s).map_err(|e| format!("“{}” is {e}", s.trim()))
}

fn parse_number(s: &str) -> Result<f32, String> {
    let v: f32 = s.trim().parse().map_err(|_| format!("“{s}” is not a number"))?;
    if v.is_finite() { Ok(v) } else { Err(format!("“{s}” is not a finite number")) }
}

fn parse_reference(s: &str) -> Result<(Motor, f32), String> {
    let (m, v) = s.split_once('=').ok_or_else(|| format!("“{s}”: expected MOTOR=RAD_S, e.g. left=10"))?;
    Ok((parse_motor(m)?, parse_number(v)?))
}

fn parse_gains(s: &str) -> Result<(Motor, f32, f32), String> {
    let (m, v) = s.split_once('=').ok_or_else(|| format!("“{s}”: expected MOTOR=KP,KI, e.g. right=3.6,6.9"))?;
    let (kp, ki) = v.split_once(',').ok_or_else(|| format!("“{s}”: expected MOTOR=KP,KI, e.g. right=3.6,6.9"))?;
    Ok((parse_motor(m)?, parse_number(kp)?, parse_number(ki)?))
}

fn parse_four_gains(s: &str) -> Result<([f32; 2], [f32; 2]), String> {
    let v: Vec<f32> = s.split(',').map(parse_number).collect::<Result<_, _>>()?;
    match v[..] {
        [kp1, ki1, kp2, ki2] => Ok(([kp1, kp2], [ki1, ki2])),
        _ => Err(format!("“{s}”: expected four numbers KP1,KI1,KP2,KI2, e.g. 3.98,10,3.6,6.9")),
    }
}

fn parse_on_off(s: &str) -> Result<bool, String> {
    match s {
        "on" | "true" | "1" => Ok(true),
        "off" | "false" | "0" => Ok(false),
        _ => Err(format!("“{s}”: use on or off")),
    }
}

impl SendArgs {
    /// The writes in the order they were given on the command line.
    fn commands(&self, matches: &ArgMatches) -> Vec<Command> {
        let mut ordered: Vec<(usize, Command)> = Vec::new();
        let idx = |id: &str| matches.indices_of(id).map(Iterator::collect::<Vec<_>>).unwrap_or_default();
        ordered.extend(idx("keys").into_iter().zip(&self.keys).map(|(i, &k)| (i, Command::Key(k))));
        ordered.extend(
            idx("references")
                .into_iter()
                .zip(&self.references)
                .map(|(i, &(motor, rad_s))| (i, Command::SetReference { motor, rad_s })),
        );
        ordered.extend(
            idx("gains")
                .into_iter()
                .zip(&self.gains)
                .map(|(i, &(motor, kp, ki))| (i, Command::SetGains { motor, kp, ki })),
        );
        if let Some(on) = self.anti_windup {
            ordered.push((idx("anti_windup").first().copied().unwrap_or(usize::MAX), Command::SetAntiWindup(on)));
        }
        ordered.sort_by_key(|(i, _)| *i);
        ordered.into_iter().map(|(_, c)| c).collect()
    }
}

/// Parses the command line; returns the CLI and the raw matches (for argument order).
pub fn parse() -> (Cli, ArgMatches) {
    let matches = Cli::command().get_matches();
    match Cli::from_arg_matches(&matches) {
        Ok(cli) => (cli, matches),
        Err(e) => e.exit(),
    }
}

/// An `f32` as the shortest decimal that reads back as it (3.98, not 3.9800000190734863).
/// An error and its causes, each said once: a cause whose text the message already holds (a
/// library error that prints its source, under a context that repeats it) is left out.
pub fn describe(e: &anyhow::Error) -> String {
    let mut out = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !out.contains(&c) {
            out.push_str(": ");
            out.push_str(&c);
        }
    }
    out
}

pub(crate) fn num(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(f64::from(x))
}

fn params_json(p: &Params) -> serde_json::Value {
    json!({
        "event": "params",
        "kp": p.kp.map(num),
        "ki": p.ki.map(num),
        "reference_rad_s": p.reference_rad_s.map(num),
        "anti_windup": p.anti_windup,
        "entry": p.entry,
    })
}

fn command_json(c: &Command) -> serde_json::Value {
    match *c {
        Command::Key(k) => json!({"type": "key", "key": k.as_char().to_string()}),
        Command::SetReference { motor, rad_s } => {
            json!({"type": "reference", "motor": motor.name(), "rad_s": num(rad_s)})
        }
        Command::SetGains { motor, kp, ki } => {
            json!({"type": "gains", "motor": motor.name(), "kp": num(kp), "ki": num(ki)})
        }
        Command::Stream(on) => json!({"type": "stream", "on": on}),
        Command::SetAntiWindup(on) => json!({"type": "anti_windup", "on": on}),
        Command::SetVoltage { motor, voltage_v } => {
            json!({"type": "voltage", "motor": motor.name(), "voltage_v": num(voltage_v)})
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
    let config = args.source.config(None)?;
    let link = LinkHandle::spawn(config, std::sync::Arc::new(|| {})).context("starting the link")?;
    let out = |line: serde_json::Value, text: String| {
        if args.json {
            println!("{line}");
        } else {
            println!("{text}");
        }
    };

    // Wait for the robot to introduce itself, so writes go to a robot that listens.
    let deadline = Instant::now() + Duration::from_secs_f64(args.timeout.max(0.1));
    let mut params: Option<Params> = None;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            bail!("the robot did not answer Hello within {} s", args.timeout);
        }
        match link.recv_timeout(left) {
            Some(Inbound::OpenFailed { reason }) => bail!("cannot open the link: {reason}"),
            Some(Inbound::ProtocolMismatch { robot }) => {
                bail!("the robot speaks protocol v{robot}, this station v{}", protocol::PROTOCOL_VERSION)
            }
            Some(Inbound::Uplink { msg: Uplink::Hello { protocol, firmware, period_us }, .. }) => {
                out(
                    json!({"event": "hello", "firmware": firmware.as_str(), "protocol": protocol, "period_us": period_us}),
                    format!("robot: {firmware}, protocol v{protocol}, {} ms loop", f64::from(period_us) / 1000.0),
                );
                break;
            }
            _ => {}
        }
    }

    for c in &commands {
        link.send(*c).map_err(|f| anyhow::anyhow!("{c}: {f}"))?;
    }
    let mut pending = commands.len();
    let mut failures = 0;
    let mut settle: Option<Instant> = None;
    loop {
        // After the last answer, a moment more for the Params that follows it.
        let timeout = match settle {
            Some(until) => match until.saturating_duration_since(Instant::now()) {
                t if t.is_zero() => break,
                t => t,
            },
            None => Duration::from_secs(5),
        };
        let Some(event) = link.recv_timeout(timeout) else {
            if settle.is_some() || pending == 0 {
                break;
            }
            bail!("the link went quiet with {pending} writes unanswered");
        };
        match event {
            Inbound::Uplink { msg: Uplink::Params(p), .. } => {
                params = Some(p);
                if pending == 0 {
                    break;
                }
            }
            Inbound::Command(CommandEvent::Sent { seq, cmd, attempt }) if attempt > 1 && !args.json => {
                eprintln!("#{seq} {cmd}: no ack yet, resending ({attempt}. try)");
            }
            Inbound::Command(CommandEvent::Confirmed { seq, cmd, attempts }) => {
                pending -= 1;
                let mut j = json!({"event": "ack", "seq": seq, "status": "ok", "attempts": attempts});
                j["command"] = command_json(&cmd);
                out(
                    j,
                    format!(
                        "#{seq} {cmd}: ok{}",
                        if attempts > 1 { format!(" (after {attempts} tries)") } else { String::new() }
                    ),
                );
            }
            Inbound::Command(CommandEvent::Failed { seq, cmd, failure }) => {
                pending -= 1;
                failures += 1;
                let mut j = json!({"event": "failed", "seq": seq, "reason": failure.to_string()});
                j["command"] = command_json(&cmd);
                out(j, format!("#{} {cmd}: {failure}", seq.map_or_else(|| "–".into(), |s| s.to_string())));
            }
            Inbound::Lost { reason } if pending > 0 => eprintln!("link lost: {reason}"),
            _ => {}
        }
        if pending == 0 && settle.is_none() {
            settle = Some(Instant::now() + Duration::from_millis(300));
        }
    }
    match params {
        Some(p) => out(
            params_json(&p),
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
    link.close();
    Ok(if failures == 0 { 0 } else { 1 })
}

/// `groundstation record`.
pub fn record(args: &RecordArgs) -> anyhow::Result<()> {
    use std::sync::atomic::{AtomicBool, Ordering};
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst)).context("installing the Ctrl-C/SIGTERM handler")?;
    let mut session = Session::new(std::sync::Arc::new(|| {}));
    if let Some(addr) = &args.gui.foxglove {
        let at = session.serve_foxglove(addr)?;
        eprintln!("serving Foxglove on ws://{at} (foxglove.websocket.v1)");
    }
    session.connect(args.gui.config()?);
    session.start_recording_to(&args.out);
    if session.recording().is_none() {
        bail!("{}", session.record_note.take().unwrap_or_else(|| "the recording did not start".into()));
    }
    let end = args.duration.map(|s| Instant::now() + Duration::from_secs_f64(s.max(0.0)));
    eprintln!("recording to {} (Ctrl-C to stop)", args.out.display());
    let mut state = session.store.link.clone();
    while !stop.load(Ordering::SeqCst) && end.is_none_or(|e| Instant::now() < e) {
        session.wait_and_drain(Duration::from_millis(50), Duration::from_millis(20));
        if session.store.link == state {
            continue;
        }
        state = session.store.link.clone();
        match &state {
            LinkState::Failed(reason) => bail!("cannot open the link: {reason}"),
            LinkState::Lost(reason) => eprintln!("link lost ({reason}); reconnecting, still recording"),
            LinkState::Mismatch { robot } => {
                eprintln!("the robot speaks protocol v{robot}, this station v{}", protocol::PROTOCOL_VERSION);
            }
            _ => {}
        }
    }
    session.close();
    if let Some(f) = session.foxglove.take() {
        for c in f.clients() {
            eprintln!("foxglove client {}: {} messages sent, {} dropped (too slow)", c.peer, c.sent, c.dropped);
        }
        eprintln!("foxglove: {} messages dropped for slow clients in all", f.dropped_total());
    }
    let samples = session.store.series.len();
    match session.last_recording.take() {
        Some(Ok(saved)) => eprintln!("{}, {samples} samples", saved.describe()),
        Some(Err(e)) => return Err(anyhow::Error::new(e).context(format!("recording {}", args.out.display()))),
        None => bail!("the recording ended without a word"),
    }
    Ok(())
}

/// `groundstation info`.
pub fn info(args: &InfoArgs) -> anyhow::Result<()> {
    let (info, _) = station::record::read::info_with(&args.file, args.mat.layout.as_ref())?;
    if args.json {
        println!("{}", serde_json::to_string(&info)?);
        return Ok(());
    }
    println!("{}", args.file.display());
    println!("  duration  {:.2} s", info.duration_s);
    println!("  samples   {} ({} lost)", info.samples, info.lost_samples);
    if let Some(how) = &info.imported {
        println!("  imported  {how}");
    }
    for (topic, n) in &info.topics {
        println!("  {topic:<16} {n}");
    }
    if info.complete {
        println!("  complete");
    } else {
        println!(
            "  INCOMPLETE: {} messages recovered{}; `groundstation recover` writes a clean copy",
            info.recovered_messages,
            info.damage.as_ref().map(|d| format!(" (stopped at: {d})")).unwrap_or_default()
        );
    }
    Ok(())
}

/// `groundstation recover`.
pub fn recover(args: &RecoverArgs) -> anyhow::Result<()> {
    let n = station::record::read::recover(&args.input, &args.output)?;
    eprintln!("wrote {} with {n} messages", args.output.display());
    Ok(())
}

/// `groundstation export --csv`.
pub fn export(args: &ExportArgs) -> anyhow::Result<()> {
    let (info, store) = station::record::read::info_with(&args.file, args.mat.layout.as_ref())?;
    if let Some(how) = &info.imported {
        eprintln!("read {how}");
    }
    if !info.complete {
        eprintln!(
            "{} is incomplete: exporting the {} messages that could be read",
            args.file.display(),
            info.recovered_messages
        );
    }
    let file = std::fs::File::create(&args.csv).with_context(|| format!("creating {}", args.csv.display()))?;
    let n = store.series.len();
    let bar = indicatif::ProgressBar::new(n as u64);
    if n < 100_000 {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let written = station::record::export::csv(&store, std::io::BufWriter::new(file), |i| bar.set_position(i as u64))
        .with_context(|| format!("writing {}", args.csv.display()))?;
    bar.finish_and_clear();
    debug_assert_eq!(written, n);
    eprintln!("wrote {} ({n} samples)", args.csv.display());
    Ok(())
}

/// `groundstation import`: every run converted, or a sentence naming the file that was not.
/// Exits 1 (through the error) when any file failed, after converting the rest.
pub fn import(args: &ImportArgs) -> anyhow::Result<()> {
    let results = station::record::mat::import(&args.files, &args.out, args.mat.layout.as_ref())?;
    let mut failed = 0;
    for r in results {
        match r {
            Ok(i) => eprintln!("{} -> {} ({} samples); {}", i.from.display(), i.to.display(), i.samples, i.note),
            Err(e) => {
                failed += 1;
                eprintln!("{e}");
            }
        }
    }
    if failed > 0 {
        bail!("{failed} of the {} files could not be converted (see above); the others were", args.files.len());
    }
    Ok(())
}

pub fn analyze(args: &AnalyzeArgs) -> anyhow::Result<()> {
    let options = station::analysis::LoadOptions {
        mat_layout: args.mat.layout.clone(),
        gains: args.gains.map(|(kp, ki)| (kp, ki, true)),
    };
    let mut runs =
        args.files.iter().map(|f| station::analysis::load_with(f, &options)).collect::<Result<Vec<_>, _>>()?;
    for r in &mut runs {
        r.interpret_voltage(args.voltage);
    }
    let report = station::analysis::analyse(runs);
    if report.motors.is_empty() {
        anyhow::bail!("no motor's voltage varies in these runs: nothing to identify");
    }
    if args.json {
        println!("{}", report.to_json());
    } else {
        print!("{}", report.to_text());
    }
    if let Some(dir) = &args.report {
        let page = station::analysis::report::write(&report, dir)?;
        eprintln!("report: {}", page.display());
    }
    Ok(())
}
