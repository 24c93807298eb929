//! `groundstation experiment`: runs an identification plan on the robot from the laptop, with
//! a preview first, a progress line while it runs, and a safe end in every case.

use std::io::Write;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use anyhow::{Context, bail};
use protocol::Motor;
use station::experiment::plan::{Action, Plan};
use station::session::Session;

use super::args::{AnalyzeArgs, ExperimentArgs};

/// The plan as a table: each phase, when it starts, its levels.
fn preview(plan: &Plan, motor: Motor) -> String {
    let mut out = format!(
        "plan {} on motor {} up to {} V: {} ({:.0} s, {} commands)\n",
        plan.kind,
        motor.name(),
        plan.max_voltage_v,
        plan.kind.purpose(),
        plan.duration_s,
        plan.setpoints.len()
    );
    out.push_str(&format!("  {:<20} {:>8} {:>8}   levels\n", "phase", "start s", "length s"));
    for (i, (name, start)) in plan.phases.iter().enumerate() {
        let end = plan.phases.get(i + 1).map_or(plan.duration_s, |p| p.1);
        let actions: Vec<Action> = plan.setpoints.iter().filter(|s| s.phase == i).map(|s| s.action).collect();
        let (lo, hi) = actions.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), act| {
            let (l, h) = act.range();
            (a.min(f64::from(l)), b.max(f64::from(h)))
        });
        let unit = if plan.open_loop() { "V" } else { "rad/s" };
        let generated = actions.iter().find_map(|a| match a {
            Action::Excite(e) => Some(format!(", a {} generated on the robot", e.waveform.name())),
            _ => None,
        });
        out.push_str(&format!(
            "  {name:<20} {start:>8.1} {:>8.1}   {} changes, {:.2} to {:.2} {unit}{}\n",
            end - start,
            actions.len(),
            lo + 0.0,
            hi + 0.0,
            generated.unwrap_or_default()
        ));
    }
    out
}

/// `groundstation experiment`; returns the exit code (2: refused before anything was sent).
pub fn run(args: &ExperimentArgs) -> anyhow::Result<i32> {
    if !(args.max_voltage.is_finite() && args.max_voltage > 0.0 && args.max_voltage <= 6.0) {
        bail!("--max-voltage {} is outside the motor driver's 0-6 V; nothing was sent", args.max_voltage);
    }
    let plan = Plan::new(args.plan, args.max_voltage);
    let kind = plan.kind;
    eprint!("{}", preview(&plan, args.motor));
    let Some(out) = args.out.as_ref().filter(|_| !args.preview) else {
        return Ok(0);
    };
    let abort = Arc::new(AtomicBool::new(false));
    let flag = abort.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst)).context("installing the Ctrl-C/SIGTERM handler")?;

    let config = args.source.config(None)?;
    let mut session = Session::new(Arc::new(|| {}));
    session.set_drive_mode(args.source.drive_mode)?;
    let pace = session.connect_for_run(config, args.realtime).context("starting the simulated robot")?;
    session.wait_for_robot(pace, Duration::from_secs(5));
    if let Err(why) = session.start_experiment(plan.clone(), args.motor, args.stop_after, Some(out)) {
        eprintln!("groundstation: {why}; nothing was sent");
        session.close();
        return Ok(2);
    }
    if let Some(run) = session.experiment() {
        if let Some(side) = run.side_sentence() {
            eprintln!("{side}");
        }
        if run.plan() != &plan {
            eprint!("{}", preview(run.plan(), args.motor));
        }
    }
    let mut last_print = -1.0;
    let outcome = session.run_experiment_to_end(pace, &abort, |p| {
        if p.elapsed_s - last_print >= 1.0 {
            last_print = p.elapsed_s;
            let done = (p.elapsed_s / p.total_s).clamp(0.0, 1.0);
            let bar: String = (0..30).map(|i| if f64::from(i) < done * 30.0 { '#' } else { '.' }).collect();
            eprint!(
                "\r[{bar}] {:>5.1}/{:.0} s  {:<20} {:.0} s left ",
                p.elapsed_s,
                p.total_s,
                p.phase,
                (p.total_s - p.elapsed_s).max(0.0)
            );
            let _ = std::io::stderr().flush();
        }
    });
    eprintln!();
    if let Some(end) = session.record_end() {
        eprintln!("{}", crate::words::recording(end));
    }
    let saved = matches!(session.last_recording(), Some(Ok(_)));
    if let Some(end) = session.experiment_end() {
        eprintln!("{}", crate::words::experiment(end));
    }
    if kind == station::experiment::plan::PlanKind::FrfPair {
        // What the pair is for: how the gain depends on the amplitude, and why.
        for line in station::analysis::bode::pair_summary(session.store()) {
            println!("{line}");
        }
    }
    session.close();
    let Some(outcome) = outcome else { bail!("the experiment ended without an outcome") };
    if args.analyze && saved {
        let analyze = AnalyzeArgs {
            files: vec![out.clone()],
            json: args.json,
            report: None,
            voltage: station::analysis::VoltageColumn::Auto,
            mat: crate::cli::MatArgs::default(),
            gains: None,
        };
        super::analyze::analyze(&analyze)?;
    }
    Ok(if outcome.completed && outcome.restored { 0 } else { 1 })
}

#[cfg(test)]
mod tests {
    use super::*;
    use station::experiment::plan::PlanKind;

    #[test]
    fn the_preview_names_every_phase_with_its_length() {
        let p = Plan::new(PlanKind::Lab, 6.0);
        let text = preview(&p, Motor::Both);
        for (name, _) in &p.phases {
            assert!(text.contains(name.as_str()), "{text}");
        }
        assert!(text.contains("staircase forward") && text.contains("0.00 to 6.00 V"), "{text}");
    }
}
