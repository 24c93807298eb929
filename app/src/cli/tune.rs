//! `groundstation tune`: gains designed on the nonlinear model of this robot, next to the gains
//! in use and a linear design, and tried on the recording before anything is sent.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use anyhow::{Context, bail};
use protocol::{Command, Motor};
use station::analysis::gate::GateDecision;
use station::analysis::steps::{self, StepInput, StepMetrics};
use station::analysis::tune::{self, Gains, MotorTune, Spread, Target};
use station::experiment::plan::Plan;
use station::session::Pace;
use station::session::Session;

use super::args::{Design, TuneArgs};
use super::num;

impl Design {
    /// The design's gains for `t`; `None` where the rule has no answer on its model.
    fn of(self, t: &MotorTune) -> Option<&Gains> {
        match self {
            Design::Proposed => Some(&t.proposed),
            Design::Linear => Some(&t.linear),
            Design::Current => Some(&t.current),
            Design::Zn => t.zn.as_ref(),
            Design::Margin => t.margin.as_ref(),
        }
    }
}

/// `tune --json`: the target and each motor's designs, with what `--verify` measured.
#[derive(serde::Serialize)]
struct TuneJson<'a> {
    target: &'a Target,
    motors: Vec<Tuned<'a>>,
}

#[derive(serde::Serialize)]
struct Tuned<'a> {
    #[serde(flatten)]
    tune: &'a MotorTune,
    #[serde(skip_serializing_if = "Option::is_none")]
    verify: Option<&'a Verified>,
}

/// Predicted against measured, per motor, after --verify.
#[derive(Debug, Clone, serde::Serialize)]
struct Verified {
    kp: f64,
    ki: f64,
    /// On the extended model, from the median of the wheel's starting places.
    predicted: Option<StepMetrics>,
    /// What the prediction spans over those places.
    spread: Option<Spread>,
    /// Whether the measurement lies within the spread, give or take 2 points (or one encoder count)
    /// of overshoot and 20 % of IAE and settling time: the prediction held, whatever the phase was.
    within_prediction: Option<bool>,
    /// For the linear design: what its own first-order model promised.
    #[serde(skip_serializing_if = "Option::is_none")]
    promised_by_linear_model: Option<StepMetrics>,
    measured: Option<StepMetrics>,
}

/// Writes the chosen design's gains as a C header (`tune --export-c`).
fn export_c(
    args: &TuneArgs,
    path: &std::path::Path,
    (files, analyses): (&[std::path::PathBuf], &[station::analysis::MotorAnalysis]),
    (tuned, target): (&[MotorTune], &Target),
    measured: &[Verified],
    anti_windup: bool,
) -> anyhow::Result<()> {
    use station::c_header::{HeaderMotor, HeaderSource, c_header, header_motor};
    let chosen = chosen(args, tuned)?;
    let name = |p: &std::path::PathBuf| {
        p.file_name().map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into_owned())
    };
    let recording = args.out.as_ref().map_or_else(|| "the verification run".to_owned(), name);
    let design = format!("{:?}", args.verify_gains).to_ascii_lowercase();
    let motors: Vec<HeaderMotor> = tuned
        .iter()
        .zip(chosen)
        .enumerate()
        .filter_map(|(i, (t, g))| {
            let a = analyses.iter().find(|a| tune::wheel_of(a.motor) == t.motor)?;
            let mut m = header_motor(a, &design, (g.kp, g.ki), target);
            m.measured = measured.get(i).and_then(|v| v.measured.clone()).map(|s| (s, recording.clone()));
            Some(m)
        })
        .collect();
    let source = HeaderSource {
        command: std::env::args().collect::<Vec<_>>().join(" "),
        files: files.iter().map(name).collect(),
        anti_windup,
    };
    std::fs::write(path, c_header(&motors, &source)).with_context(|| format!("writing {}", path.display()))?;
    eprintln!("wrote {} ({} gains)", path.display(), motors.len());
    Ok(())
}

/// Sends `cmds` and waits until the robot has answered each; true when every one was confirmed.
fn send_all(session: &mut Session, pace: Pace, cmds: &[Command]) -> bool {
    session.send_and_await(cmds, Duration::from_secs(3), |s| s.pump(pace)).all_confirmed()
}

/// The chosen design's gains for each motor; an error naming the motor where the rule has
/// no answer on its model.
fn chosen<'a>(args: &TuneArgs, tuned: &'a [MotorTune]) -> anyhow::Result<Vec<&'a Gains>> {
    tuned
        .iter()
        .map(|t| {
            args.verify_gains.of(t).with_context(|| {
                format!(
                    "{}: the {:?} design has no answer on its fitted first-order model (Ziegler–Nichols has none for \
                     a delay under a tick); nothing was sent",
                    t.motor.label(),
                    args.verify_gains
                )
            })
        })
        .collect()
}

/// The gate over the verification's gain writes, on the models just fitted and for the target
/// step; an error (nothing sent) when it refuses them.
fn gate(
    session: &mut Session,
    args: &TuneArgs,
    target: &Target,
    fitted: &[station::analysis::MotorAnalysis],
    writes: &[Command],
) -> anyhow::Result<()> {
    if let Some(limits) = args.gate.gate {
        session.set_gate_limits(limits);
    }
    for a in fitted {
        session.set_gate_model(tune::wheel_of(a.motor), a.extended.clone());
    }
    match session.gate_batch(writes, args.gate.force, Some(target)) {
        Ok(judged) => {
            for (check, decision) in judged.iter().filter(|(_, d)| *d == GateDecision::Forced) {
                eprintln!("{}", crate::words::gate(check, *decision));
            }
            Ok(())
        }
        Err(refused) => {
            session.close();
            let why: Vec<String> = refused.iter().map(|c| crate::words::gate(c, GateDecision::Refused)).collect();
            bail!("{}; nothing was sent (--force sends them anyway)", why.join("; "))
        }
    }
}

/// --verify: the chosen design's gains on the robot, the target step run and measured.
fn verify(
    args: &TuneArgs,
    target: &Target,
    tuned: &[MotorTune],
    fitted: &[station::analysis::MotorAnalysis],
) -> anyhow::Result<(Vec<Verified>, bool)> {
    let gains = chosen(args, tuned)?;
    let config = args.source.config(None)?;
    let mut session = Session::new(Arc::new(|| {}));
    let pace = session.connect_for_run(config, false).context("starting the simulated robot")?;
    session.wait_for_robot(pace, Duration::from_secs(5));
    let Some(before) = session.store().params else { bail!("the robot did not answer with its gains (Params)") };
    let writes: Vec<Command> = tuned
        .iter()
        .zip(&gains)
        .map(|(t, g)| Command::SetGains { motor: t.motor.into(), kp: g.kp as f32, ki: g.ki as f32 })
        .collect();
    gate(&mut session, args, target, fitted, &writes)?;
    if !send_all(&mut session, pace, &writes) {
        session.close();
        bail!("the robot did not confirm the gains; nothing was verified");
    }
    let both = if tuned.len() == 2 { Motor::Both } else { tuned.first().map_or(Motor::Both, |t| t.motor.into()) };
    let plan = Plan::step(target.from_rad_s, target.to_rad_s, 1.0, 3.0);
    let out = args.out.clone().unwrap_or_else(|| std::env::temp_dir().join("groundstation-verify.mcap"));
    if let Err(why) = session.start_experiment(plan, both, None, Some(&out)) {
        session.close();
        bail!("cannot run the verification step: {why}");
    }
    let never = AtomicBool::new(false);
    let outcome = session.run_experiment_to_end(pace, &never, |_| {});
    let measured = steps::of_store(session.store());
    if args.restore {
        let back: Vec<Command> = tuned
            .iter()
            .map(|t| {
                let i = t.motor.index();
                Command::SetGains { motor: t.motor.into(), kp: before.kp[i], ki: before.ki[i] }
            })
            .collect();
        if !send_all(&mut session, pace, &back) {
            eprintln!("the robot did not confirm the previous gains: check it");
        }
    }
    session.close();
    if let Some(end) = session.record_end() {
        eprintln!("{}", crate::words::recording(end));
    }
    let restored = outcome.is_some_and(|o| o.restored);
    let verified = tuned.iter().zip(gains).map(|(t, g)| verified(args, target, t, g, &measured)).collect();
    Ok((verified, restored))
}

/// What --verify measured for one motor beside what was predicted.
fn verified(args: &TuneArgs, target: &Target, t: &MotorTune, g: &Gains, measured: &[StepMetrics]) -> Verified {
    let measured = measured.iter().find(|m| m.motor == t.motor && (m.to_rad_s - target.to_rad_s).abs() < 1e-6).cloned();
    Verified {
        kp: g.kp,
        ki: g.ki,
        predicted: g.predicted.clone(),
        within_prediction: g.spread.as_ref().zip(measured.as_ref()).map(|(s, m)| s.confirms(m)),
        spread: g.spread.clone(),
        promised_by_linear_model: (args.verify_gains == Design::Linear)
            .then(|| t.linear_on_its_model.clone())
            .flatten(),
        measured,
    }
}

fn line(name: &str, g: &Gains) -> String {
    format!("  {name:<22} kp {:>7.3}  ki {:>7.3}   {}", g.kp, g.ki, metrics(g.predicted.as_ref()))
}

fn metrics(m: Option<&StepMetrics>) -> String {
    let Some(m) = m else { return "no step".into() };
    let o = |x: Option<f64>, d: usize| x.map_or_else(|| "—".to_owned(), |v| format!("{v:.d$}"));
    format!(
        "rise {} s, overshoot {} %, settling {}, IAE {:.2}, clamp {} s, peak command {} V",
        o(m.rise_s, 3),
        o(m.overshoot_percent, 1),
        if m.settled { format!("{} s", o(m.settling_s, 2)) } else { "never".into() },
        m.iae,
        o(m.clamped_s, 2),
        o(m.peak_command_v, 1)
    )
}

/// "phase margin 48° [61°], gain margin 9.1 dB [12.0 dB], delay margin 36 ms, crossover 3.5 Hz",
/// or what makes the loop unstable.
fn margins_said(s: &station::analysis::margins::Margins, c: &station::analysis::margins::Margins) -> String {
    let deg = |x: Option<f64>| x.map_or_else(|| "none".to_owned(), |v| format!("{v:.1}°"));
    let db = |x: Option<f64>| x.map_or_else(|| "infinite".to_owned(), |v| format!("{v:.1} dB"));
    let mut out = format!(
        "phase margin {} [{}], gain margin {} [{}]",
        deg(s.phase_margin_deg),
        deg(c.phase_margin_deg),
        db(s.gain_margin_db),
        db(c.gain_margin_db)
    );
    if let (Some(d), Some(f)) = (s.delay_margin_s, s.crossover_hz) {
        out.push_str(&format!(", delay margin {:.0} ms, crossover {f:.2} Hz", d * 1000.0));
    }
    if s.phase_margin_deg.is_some_and(|p| p < 0.0) {
        out.push_str(": unstable on this model as the robot samples it");
    }
    out
}

/// `groundstation margins`.
pub fn margins(args: &super::args::MarginsArgs) -> anyhow::Result<()> {
    use station::analysis::margins::{Loop, margins};
    let sampled = margins(&Loop::sampled(args.plant, args.kp, args.ki));
    let continuous = margins(&Loop::continuous(args.plant, args.kp, args.ki));
    if args.json {
        println!("{}", serde_json::json!({ "sampled": sampled, "continuous": continuous }));
        return Ok(());
    }
    let (k, t, l) = args.plant;
    println!(
        "kp {} ki {} on {k} rad/s/V, {t} s, {:.1} ms, sampled as the robot runs the loop [continuous, as MATLAB's \
         margin]:",
        args.kp,
        args.ki,
        l * 1000.0
    );
    println!("  {}", margins_said(&sampled, &continuous));
    Ok(())
}

fn text(t: &MotorTune, target: &Target) {
    println!(
        "{} — model: foptd{}{}; target: {} → {} rad/s, overshoot ≤ {} %{}",
        t.motor,
        if t.terms.is_empty() { "" } else { " + " },
        t.terms.join(" + "),
        target.from_rad_s,
        target.to_rad_s,
        target.overshoot_pct,
        target.settle_s.map(|s| format!(", settling ≤ {s} s")).unwrap_or_default()
    );
    println!("{}", line("proposed", &t.proposed));
    println!("{}", line("in use (recording)", &t.current));
    println!("{}", line("linear FOPTD (SIMC)", &t.linear));
    println!("  {:<22} the linear model itself promises: {}", "", metrics(t.linear_on_its_model.as_ref()));
    match &t.zn {
        Some(g) => println!("{}", line("Ziegler–Nichols (lab)", g)),
        None => println!("  {:<22} no finite answer: the fitted delay is under a tick", "Ziegler–Nichols (lab)"),
    }
    if let Some(g) = &t.margin {
        println!("{}", line("60° margin (pidtune)", g));
    }
    if let Some(first) = t.margins.first() {
        let (k, tc, l) = first.model;
        println!(
            "  stability margins on the fitted first-order model ({k:.3} rad/s/V, {tc:.3} s, {:.0} ms), sampled as \
             the robot runs the loop [continuous, as MATLAB's margin]:",
            l * 1000.0
        );
        for m in &t.margins {
            println!("    {:<9} kp {:.3} ki {:.3}: {}", m.design, m.kp, m.ki, margins_said(&m.sampled, &m.continuous));
        }
    }
    if !t.tried.is_empty() {
        println!("  try before send — the recording's own steps through the model:");
        for s in &t.tried {
            let f = |m: Option<&StepMetrics>| {
                m.map_or_else(
                    || "—".into(),
                    |m| {
                        format!(
                            "IAE {:.2}, overshoot {}",
                            m.iae,
                            m.overshoot_percent.map_or("—".into(), |o| format!("{o:.1} %"))
                        )
                    },
                )
            };
            println!(
                "    {:>7.2} s {:>6.2} → {:<6.2}  recorded {}  |  model, gains in use: {}  |  proposed: {}",
                s.t_s,
                s.from_rad_s,
                s.to_rad_s,
                f(Some(&s.recorded)),
                f(s.current.as_ref()),
                f(s.proposed.as_ref())
            );
        }
    }
}

pub fn run(args: &TuneArgs) -> anyhow::Result<()> {
    let target = args.target.unwrap_or_default();
    let files = station::labreport::expand(&args.files)?;
    let runs = files.iter().map(|f| station::analysis::load(f)).collect::<Result<Vec<_>, _>>()?;
    let first = runs[0].clone();
    let report = station::analysis::analyse(runs);
    if report.motors.is_empty() {
        bail!("no motor's voltage varies in these runs: nothing to fit a model on");
    }
    let gains = first.gains.unwrap_or(station::analysis::FIRMWARE_GAINS);
    let mut out = Vec::new();
    for a in report.motors.iter().filter(|a| args.motor.includes(a.motor)) {
        let m = a.motor;
        let recorded = first.reference_rad_s[m]
            .iter()
            .any(|r| r.is_finite())
            .then(|| StepInput::of_run(&first, tune::wheel_of(m)));
        out.push(tune::tune_motor(a, (num(gains.0[m]), num(gains.1[m])), &target, recorded.as_ref()));
    }
    let verified = if args.verify { Some(verify(args, &target, &out, &report.motors)?) } else { None };
    if let Some(path) = &args.export_c {
        let measured = verified.as_ref().map(|(v, _)| v.as_slice()).unwrap_or_default();
        let anti_windup = first.gains.is_none_or(|g| g.2);
        export_c(args, path, (&files, &report.motors), (&out, &target), measured, anti_windup)?;
    }
    if args.json {
        let checks = verified.as_ref().map(|(v, _)| v.as_slice()).unwrap_or_default();
        let motors = out.iter().enumerate().map(|(i, tune)| Tuned { tune, verify: checks.get(i) }).collect();
        println!("{}", serde_json::to_string(&TuneJson { target: &target, motors })?);
    } else {
        for t in &out {
            text(t, &target);
        }
        if let Some((v, _)) = &verified {
            for (t, v) in out.iter().zip(v) {
                println!("{} on the robot with kp {:.3} ki {:.3}:", t.motor, v.kp, v.ki);
                println!("  predicted  {}", metrics(v.predicted.as_ref()));
                if let Some(p) = &v.promised_by_linear_model {
                    println!("  promised   {} (by the linear model)", metrics(Some(p)));
                }
                if let Some(s) = &v.spread {
                    println!("  over {} places on the wheel: {}", s.phases, s.describe());
                }
                println!("  measured   {}", metrics(v.measured.as_ref()));
                match v.within_prediction {
                    Some(true) => println!("  the measurement is within the prediction"),
                    Some(false) => println!("  the measurement is OUTSIDE the prediction: the model misses this robot"),
                    None => {}
                }
            }
        }
        println!(
            "Designed on the nonlinear closed loop: the extended model behind the firmware's PI (±6 V clamp, \
             back-calculation anti-windup) fed the encoder's whole counts, with the model's ripple from {} places on the wheel \
             (where the wheel stands at the step moves a ripple's peak onto the overshoot or off it). Each prediction is the \
             median place; a proposal meets the target from all of them.{}",
            tune::RIPPLE_PHASES,
            if verified.is_some() { "" } else { " Nothing was sent to the robot." }
        );
    }
    if let Some((_, false)) = verified {
        eprintln!("the verification step did not end with its references confirmed: check the robot");
    }
    Ok(())
}
