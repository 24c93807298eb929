//! `groundstation tune`: gains designed on the nonlinear model of this robot, next to the gains
//! in use and a linear design, and tried on the recording before anything is sent.

use anyhow::bail;
use clap::Args;
use protocol::Motor;
use station::analysis::steps::{StepInput, StepMetrics};
use station::analysis::tune::{self, Gains, MotorTune, Target};

#[derive(Args, Debug, Clone)]
pub struct TuneArgs {
    /// Recordings (MCAP) or CSV files, as for `analyze`.
    #[arg(required = true, value_name = "FILE")]
    pub files: Vec<std::path::PathBuf>,
    /// Which motor: 1 (left), 2 (right) or both.
    #[arg(long, default_value = "both", value_parser = |s: &str| Motor::parse(s).map_err(|e| e.to_string()))]
    pub motor: Motor,
    /// settle_s=S,overshoot_pct=P,step=FROM:TO (default: fastest settling with ≤ 5 % overshoot on 0:8).
    #[arg(long, value_name = "SPEC", value_parser = tune::parse_target)]
    pub target: Option<Target>,
    #[arg(long)]
    pub json: bool,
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

fn text(t: &MotorTune, target: &Target) {
    println!(
        "Motor {} — model: foptd{}{}; target: {} → {} rad/s, overshoot ≤ {} %{}",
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
    let runs = args.files.iter().map(|f| station::analysis::load(f)).collect::<Result<Vec<_>, _>>()?;
    let first = runs[0].clone();
    let report = station::analysis::analyse(runs);
    if report.motors.is_empty() {
        bail!("no motor's voltage varies in these runs: nothing to fit a model on");
    }
    let gains = first.gains.unwrap_or(([3.98, 3.6], [10.0, 6.9], true));
    let mut out = Vec::new();
    for a in report.motors.iter().filter(|a| args.motor.includes(a.motor)) {
        let m = a.motor;
        let recorded = first.reference_rad_s[m].iter().any(|r| r.is_finite()).then(|| StepInput {
            motor: m,
            t_s: &first.t_s,
            speed_rad_s: &first.speed_rad_s[m],
            reference_rad_s: &first.reference_rad_s[m],
            voltage_v: &first.voltage_v[m],
            command_v: None,
        });
        // The f32 as the decimal it was typed as (3.98, not 3.9800000190734863).
        let dec = |x: f32| x.to_string().parse::<f64>().unwrap_or(f64::from(x));
        out.push(tune::tune_motor(a, (dec(gains.0[m]), dec(gains.1[m])), &target, recorded.as_ref()));
    }
    if args.json {
        println!("{}", serde_json::json!({ "target": target, "motors": out }));
    } else {
        for t in &out {
            text(t, &target);
        }
        println!(
            "Designed on the nonlinear closed loop: the extended model behind the firmware's PI (±6 V clamp, \
             back-calculation anti-windup) fed the encoder's whole counts; nothing was sent to the robot."
        );
    }
    Ok(())
}
