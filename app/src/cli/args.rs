//! The command line's definitions: every subcommand and flag, as clap reads them. The values
//! are parsed by [`super::values`] (so a bad one is said before anything runs); what the
//! flags mean together is in [`super::hiargs`]; each command's body has its own file.

use std::net::SocketAddr;
use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};
use model::EffectsSpec;
use protocol::legacy::Layout;
use protocol::{Key, Motor};
use station::analysis::tune::Target;
use station::experiment::plan::PlanKind;

use super::values::{
    parse_four_gains, parse_gains, parse_gate, parse_key, parse_motor, parse_on_off, parse_range, parse_reference,
    parse_target,
};

/// Ground station for the TurtleBot: live plots, remote setpoints and gains.
///
/// With no command, opens the window on the built-in simulated robot.
#[derive(Parser, Debug)]
#[command(version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Cmd>,
}

// Parsed once per run: a layout naming user signals in place makes a variant large, and
// boxing it would buy nothing.
#[allow(clippy::large_enum_variant)]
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
    Experiment(ExperimentArgs),
    /// Measure every reference step of recordings: rise, overshoot, settling, steady-state
    /// error, peak voltage, time on the clamp, peak PI command, IAE.
    Steps(StepsArgs),
    /// Propose PI gains per motor, designed on the nonlinear model of this robot, with what
    /// they, the gains in use and a linear design are predicted to do. Sends nothing.
    Tune(TuneArgs),
    /// Laps of line-following runs — from the start line in the line byte, else the lap marks,
    /// else where odometry closes on itself — and each whole run in the form of the lab's
    /// Table 7: duration, mean wheel speed ω̄, r·ω̄, distance r·ω̄·T beside odometry's.
    Laps(LapsArgs),
    /// The measured frequency response from voltage to wheel speed (H1, Welch) with its
    /// coherence, 95 % band, −3 dB bandwidth and delay, from runs that excite the motor
    /// (chirp, PRBS, multisine): `experiment --plan chirp|prbs|multisine|frf-pair` records them.
    Frf(FrfArgs),
    /// Lay 2–8 runs over each other, aligned at an event (a reference step by default), with
    /// each run's step metrics side by side and each difference from the first run with the
    /// interval the true difference lies in. A run without the event is named with why; the
    /// others are still compared.
    Compare(CompareArgs),
    /// List every run in a recordings folder (MCAP, MAT, CSV): when, how long, from what, the
    /// plan, the gains, the references reached, laps; a file that cannot be read with why.
    /// Kept in an index beside the recordings, rebuilt where files changed.
    Runs(RunsArgs),
    /// The lab report's quantitative half from the recordings: the open-loop steps (Tables
    /// 2–4) with the lab's tangent method, the gap the analysis names, closed-loop pairs
    /// compared (windup, drive mode), the laps (Table 7), what was left out and why, and where
    /// every number came from. Writes DIR/report.md, DIR/report.html and a CSV per table.
    Report(ReportArgs),
    /// Stability margins (gain, phase, delay, crossover) of a PI on a first-order-plus-delay
    /// model, sampled as the robot runs the loop and continuous as MATLAB's `margin` takes it:
    /// the lab's Table 5 model and gains are `--plant 2.668,0.47,0.0636 --kp 4 --ki 10`.
    Margins(MarginsArgs),
}

/// How to read the lab's MATLAB files, wherever a recording is opened.
#[derive(Args, Debug, Clone, Default)]
pub struct MatArgs {
    /// What a MATLAB file's second pair of rows holds: w1,w2,u1,u2 (the applied voltages, the
    /// course build), w1,w2,r1,r2 (the wheel-speed references, the yaw-controller build) or
    /// w1,w2,line (the line sensor's byte, read as line ticks). Guessed from the values when
    /// not given; the layout used is always said.
    #[arg(long, value_name = "w1,w2,u1,u2|w1,w2,r1,r2|w1,w2,line", value_parser = super::values::parse_mat_layout)]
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
    /// u1, u2[, r1, r2] or the export's names), or folders holding them.
    #[arg(required = true, value_name = "FILE|DIR")]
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
    /// Stop after this many seconds (of the robot's time with --fast).
    #[arg(long, value_name = "SECS")]
    pub duration: Option<f64>,
    /// With the built-in robot: run it as fast as it computes instead of in real time (needs
    /// --duration; the recording's clock is the robot's, so it reads as a real-time run).
    #[arg(long, requires = "duration", conflicts_with_all = ["port", "udp"])]
    pub fast: bool,
    /// Start the robot's line follower once it answers (protocol v3): a lap run. With
    /// --base-speed and --line-k [defaults: 7.5 rad/s, K 9].
    #[arg(long)]
    pub line_follow: bool,
    /// The line follower's base speed, rad/s.
    #[arg(long, value_name = "RAD_S", requires = "line_follow")]
    pub base_speed: Option<f32>,
    /// The line follower's P gain K.
    #[arg(long, value_name = "K", requires = "line_follow")]
    pub line_k: Option<f32>,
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
    /// Put the simulated robot on a line-following track: oval, circuit-a, circuit-b,
    /// oval-dashed, or a track file (`straight M`, `arc RADIUS_M ANGLE_DEG` per line).
    #[arg(long, value_name = "NAME|FILE", conflicts_with_all = ["port", "udp"])]
    pub track: Option<String>,
    /// The motor driver's mode, recorded with every run (the lab's Forward&Coast, `FC`, or
    /// Forward&Brake, `FB`): coast or brake. On the built-in robot it also sets its driver
    /// (coast adds the coast effect), which otherwise brakes.
    #[arg(long, value_name = "coast|brake")]
    pub drive_mode: Option<station::recorded::DriveMode>,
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
    /// Protocol v3: switch the lab's line follower (the line sensor then sets both references;
    /// off stops the robot), with --base-speed and --line-k [defaults: 7.5 rad/s, K 9].
    #[arg(long = "line-follow", value_name = "on|off", value_parser = parse_on_off)]
    pub line_follow: Option<bool>,
    /// The line follower's base speed (the lab's MAXSPEED), rad/s.
    #[arg(long, value_name = "RAD_S", requires = "line_follow")]
    pub base_speed: Option<f32>,
    /// The line follower's P gain K (yaw command per unit of yaw error).
    #[arg(long, value_name = "K", requires = "line_follow")]
    pub line_k: Option<f32>,
    #[command(flatten)]
    pub gate: GateArgs,
    /// One JSON object per line instead of text.
    #[arg(long)]
    pub json: bool,
    /// How long to wait for the robot to answer Hello.
    #[arg(long, value_name = "SECS", default_value_t = 5.0)]
    pub timeout: f64,
}

/// The gate gains pass before they go to the robot.
#[derive(Args, Debug, Clone)]
pub struct GateArgs {
    /// Send gains the gate refuses (too little phase or gain margin, a predicted step that
    /// rings or sits on the clamp); the send is recorded as forced.
    #[arg(long)]
    pub force: bool,
    /// The gate's limits, over the defaults phase_margin_deg=30,gain_margin_db=6,
    /// oscillation_rad_s=0.5,clamped_s=1.5 (any subset).
    #[arg(long, value_name = "LIMITS", value_parser = parse_gate)]
    pub gate: Option<station::analysis::gate::GateLimits>,
}

#[derive(Args, Debug, Clone)]
pub struct ExperimentArgs {
    #[command(flatten)]
    pub source: SourceArgs,
    /// The plan: staircase, ramp, prbs, chirp, multisine, step-response, lab (staircase, ramp
    /// and prbs), frf-pair (the prbs at two amplitudes) or voltage-step (the lab's open-loop run:
    /// the maximum voltage held from rest). `--preview` shows what each does.
    #[arg(long, value_name = "PLAN", ignore_case = true, value_parser = super::values::plan_parser())]
    pub plan: PlanKind,
    /// Which motor: 1 (left), 2 (right) or both.
    #[arg(long, default_value = "both", value_parser = parse_motor)]
    pub motor: Motor,
    /// The highest voltage the plan applies (at most the driver's 6 V).
    #[arg(long, value_name = "V", default_value_t = 6.0)]
    pub max_voltage: f64,
    /// The recording to write.
    #[arg(long, value_name = "F.mcap", required_unless_present = "preview")]
    pub out: Option<PathBuf>,
    /// Analyse the recording afterwards and print the findings.
    #[arg(long)]
    pub analyze: bool,
    /// With --analyze: the findings as JSON.
    #[arg(long)]
    pub json: bool,
    /// With --sim: run at the robot's pace instead of as fast as the simulation goes.
    #[arg(long)]
    pub realtime: bool,
    /// End the plan early after this many seconds (0 V and the old references all the same).
    #[arg(long, value_name = "SECS")]
    pub stop_after: Option<f64>,
    /// Show the plan and exit without connecting.
    #[arg(long)]
    pub preview: bool,
}

#[derive(Args, Debug, Clone)]
pub struct TuneArgs {
    /// Recordings (MCAP) or CSV files, as for `analyze`, or folders holding them.
    #[arg(required = true, value_name = "FILE|DIR")]
    pub files: Vec<std::path::PathBuf>,
    /// Which motor: 1 (left), 2 (right) or both.
    #[arg(long, default_value = "both", value_parser = parse_motor)]
    pub motor: Motor,
    /// settle_s=S,overshoot_pct=P,step=FROM:TO (default: fastest settling with ≤ 5 % overshoot on 0:8).
    #[arg(long, value_name = "SPEC", value_parser = parse_target)]
    pub target: Option<Target>,
    #[arg(long)]
    pub json: bool,
    /// Then apply the proposed gains on the robot (acked), run the target step (a rest, the
    /// step, back), record and measure it, and print predicted against measured.
    #[arg(long)]
    pub verify: bool,
    /// Where the robot is, for --verify.
    #[command(flatten)]
    pub source: SourceArgs,
    /// With --verify: the recording of the verification step.
    #[arg(long, value_name = "F.mcap", requires = "verify")]
    pub out: Option<std::path::PathBuf>,
    /// With --verify: the gate the gains pass before they are sent.
    #[command(flatten)]
    pub gate: GateArgs,
    /// With --verify: put the previous gains back afterwards.
    #[arg(long, requires = "verify")]
    pub restore: bool,
    /// Which design --verify tries on the robot and --export-c writes: proposed (nonlinear),
    /// linear (simc), current (in-use), zn or margin. A linear one shows how far its own
    /// model's promise is from what the robot does.
    #[arg(
        long,
        visible_alias = "design",
        value_name = "proposed|linear|current|zn|margin",
        default_value = "proposed"
    )]
    pub verify_gains: Design,
    /// Write the design's gains as a C header for the firmware: kp, ki and the back-calculation
    /// gain per motor, the anti-windup switch, where they came from (model, predicted step,
    /// margins, and the step --verify measured) and `_Static_assert`s on the firmware's limits.
    #[arg(long, value_name = "FILE.h")]
    pub export_c: Option<std::path::PathBuf>,
}

/// Which of the three designs `tune --verify` sends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Design {
    /// The station's design on the nonlinear model (also `nonlinear`).
    #[value(alias = "nonlinear")]
    Proposed,
    /// SIMC on the fitted first-order model (also `simc`).
    #[value(alias = "simc")]
    Linear,
    /// The gains in use (also `in-use`).
    #[value(alias = "in-use")]
    Current,
    /// Ziegler–Nichols open loop, the lab's Eqs 2–3, on the fitted first-order model.
    Zn,
    /// The phase-margin design pidtune makes (60°) on the fitted first-order model.
    Margin,
}

#[derive(Args, Debug, Clone)]
pub struct StepsArgs {
    /// Recordings (MCAP) or CSV files with reference columns (r1, r2), or folders holding them.
    #[arg(required = true, value_name = "FILE|DIR")]
    pub files: Vec<std::path::PathBuf>,
    /// Print `{"steps": [...]}` instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug, Clone)]
pub struct LapsArgs {
    /// Recordings (MCAP), the lab's MATLAB files, or CSV files, or folders holding them.
    #[arg(required = true, value_name = "FILE|DIR")]
    pub files: Vec<PathBuf>,
    #[command(flatten)]
    pub mat: MatArgs,
    /// Print `{"runs": [...]}` instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug, Clone)]
pub struct FrfArgs {
    /// Runs: MCAP recordings, the lab's MATLAB files, or CSV files (their segments are
    /// averaged), or folders holding them.
    #[arg(required = true, value_name = "FILE|DIR")]
    pub files: Vec<PathBuf>,
    /// Which motor: 1 (left), 2 (right) or both.
    #[arg(long, default_value = "both", value_parser = parse_motor)]
    pub motor: Motor,
    /// Samples per Welch segment (a longer one resolves lower frequencies, with fewer averages).
    #[arg(long, value_name = "N", default_value_t = 512)]
    pub segment: usize,
    #[command(flatten)]
    pub mat: MatArgs,
    #[arg(long)]
    pub json: bool,
    /// Also write the response as CSV (one row per motor and frequency, the models beside it).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Also write an HTML page with the Bode plots (magnitude with its band, phase, coherence).
    #[arg(long, value_name = "DIR")]
    pub report: Option<PathBuf>,
}

#[derive(Args, Debug, Clone)]
pub struct CompareArgs {
    /// Runs: MCAP recordings, the lab's MATLAB files, or CSV files; 1 to 8. `FILE@ALIGN`
    /// aligns that run at its own event (`run.mcap@step:2`: a second part of one run).
    #[arg(required = true, value_name = "FILE[@ALIGN]")]
    pub files: Vec<String>,
    /// Where the runs line up: step[:N] (the N-th reference change; in a run without
    /// references the voltage leaving rest), trigger:TRACE>VALUE or trigger:TRACE<VALUE (the
    /// first crossing of speed, reference, voltage or command), offset:S (a shift by hand),
    /// gain[:N] (the N-th confirmed gain change, measured on the step after it),
    /// segment:NAME (the start of an experiment's segment, as `segment:ramp reverse`), lap[:N]
    /// (the N-th lap's start, as `laps` finds it; the traces laid on the distance from it).
    #[arg(long, value_name = "step[:N]|trigger:TRACE>VALUE|offset:S|gain[:N]|segment:NAME|lap[:N]", default_value = "step", value_parser = super::values::parse_align)]
    pub align: station::compare::Align,
    /// Which motor: 1 (left) or 2 (right).
    #[arg(long, default_value = "1", value_name = "1|2", value_parser = super::values::parse_wheel)]
    pub motor: protocol::Wheel,
    #[command(flatten)]
    pub mat: MatArgs,
    /// Print the comparison as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write the aligned traces as CSV: t relative to the alignment, one column per run
    /// and trace, named with its unit.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Also predict each run: the extended model `analyze` fits on these runs (each run's own
    /// session's where they come from several), driven as the run was (its gains, anti-windup
    /// and references; an open-loop run's voltages), measured at the same point.
    #[arg(long)]
    pub predict: bool,
    /// Also write the comparison into DIR: `compare.md` (the table and the figure), `compare.png`
    /// (speed and voltage of every run, as the Compare view first shows them) and `compare.csv`
    /// (each run's samples over that span).
    #[arg(long, value_name = "DIR")]
    pub report: Option<PathBuf>,
}

#[derive(Args, Debug, Clone)]
pub struct MarginsArgs {
    /// The model: gain rad/s/V, time constant s, delay s.
    #[arg(long, value_name = "K,T,L", value_parser = super::values::parse_plant)]
    pub plant: (f64, f64, f64),
    #[arg(long)]
    pub kp: f64,
    #[arg(long)]
    pub ki: f64,
    /// Print `{"sampled": {…}, "continuous": {…}}` instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug, Clone)]
pub struct ReportArgs {
    /// Recordings (MCAP, the lab's MATLAB files, CSV), or folders holding them.
    #[arg(required = true, value_name = "FILE|DIR")]
    pub files: Vec<PathBuf>,
    /// Where to write report.md, report.html and the tables' CSV files.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    #[command(flatten)]
    pub mat: MatArgs,
    /// The PI gains the closed-loop runs ran with where the file does not say (the lab's
    /// MATLAB files and CSV do not), KP1,KI1,KP2,KI2: their steps are then measured against
    /// the design of those gains, and the provenance says the gains were given.
    #[arg(long, value_name = "KP1,KI1,KP2,KI2", value_parser = parse_four_gains)]
    pub gains: Option<([f32; 2], [f32; 2])>,
    /// The steady speeds the averaged model (Table 5) is taken over, rad/s, as the lab chose.
    #[arg(long, value_name = "LO:HI", default_value = "9:12", value_parser = parse_range)]
    pub range: [f64; 2],
    /// Also print the tables as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug, Clone)]
pub struct RunsArgs {
    /// The recordings folder (default: `recordings`, where the window and `experiment` save).
    #[arg(value_name = "DIR", default_value = "recordings")]
    pub dir: PathBuf,
    /// Print `{"dir", "runs": [...], "index": {...}}` instead of a table.
    #[arg(long)]
    pub json: bool,
}
