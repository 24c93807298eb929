//! `groundstation steps`: the step metrics of recordings, as a table or JSON.

use super::args::StepsArgs;
use station::analysis::steps::{self, StepMetrics};

fn opt(x: Option<f64>, digits: usize, unit: &str) -> String {
    x.map_or_else(|| "—".to_owned(), |v| format!("{v:.digits$}{unit}"))
}

/// One line of the table.
fn line(m: &StepMetrics) -> String {
    let steady = match (m.steady_error_rad_s, m.steady_sd_rad_s) {
        (Some(e), Some(sd)) => format!("{e:+.3} ± {sd:.3}"),
        _ => "—".to_owned(),
    };
    format!(
        "{:>8.2}  {}  {:>6.2} → {:<6.2}  {:>7}  {:>7}  {:>8}  {:>15}  {:>7}  {:>6}  {:>8}  {:>6.2}",
        m.t_s,
        m.motor,
        m.from_rad_s,
        m.to_rad_s,
        opt(m.rise_s, 3, ""),
        opt(m.overshoot_percent, 1, ""),
        if m.settled { opt(m.settling_s, 3, "") } else { "never".to_owned() },
        steady,
        opt(m.peak_voltage_v, 2, ""),
        opt(m.clamped_s, 2, ""),
        opt(m.peak_command_v, 1, ""),
        m.iae
    )
}

pub fn run(args: &StepsArgs) -> anyhow::Result<()> {
    let mut all = Vec::new();
    for f in &station::labreport::expand(&args.files)? {
        let found = steps::of_file(f)?;
        if !args.json {
            println!("{}: {} steps", f.display(), found.len());
            println!(
                "     t s  m  from → to rad/s   rise s  over %  settle s  steady err rad/s  peak V  clamp s  peak cmd    IAE"
            );
            for m in &found {
                println!("{}", line(m));
            }
        }
        all.extend(found);
    }
    if args.json {
        #[derive(serde::Serialize)]
        struct StepsJson<'a> {
            steps: &'a [StepMetrics],
        }
        println!("{}", serde_json::to_string(&StepsJson { steps: &all })?);
    } else {
        println!(
            "Measured on the speed as recorded (the encoder's {:.4} rad/s lattice, ripple and all); settling band: 2 % \
             of the step or one encoder step, whichever is wider, held {} s; steady error over the last {} s of a step \
             held twice that; — where the data gives no figure.",
            protocol::SPEED_STEP_RAD_S,
            steps::SETTLED_FOR_S,
            steps::STEADY_S
        );
    }
    Ok(())
}
