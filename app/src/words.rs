//! The sentences the faces make of the session's typed outcomes: how an experiment or a
//! recording ended, said once here for the window and the command line alike.

use station::experiment::{ExperimentEnd, Outcome};
use station::session::RecordEnd;

/// "motor 1 12.0 rad/s, motor 2 8.0 rad/s" for the references an early stop set to 0.
fn restorable(o: &Outcome) -> Option<String> {
    let changed: Vec<String> = (0..2)
        .filter(|&i| o.held_rad_s[i] != o.references_rad_s[i])
        .map(|i| format!("motor {} {:.1} rad/s", i + 1, o.held_rad_s[i]))
        .collect();
    (!changed.is_empty()).then(|| changed.join(", "))
}

/// How the last experiment ended, or why it did not start.
pub fn experiment(end: &ExperimentEnd) -> String {
    match end {
        ExperimentEnd::Refused(why) => format!("not started: {why}; nothing was sent"),
        ExperimentEnd::LinkClosed { plan } => {
            format!("{plan}: ended by closing the link; the robot's watchdog stops an open-loop motor within 500 ms")
        }
        ExperimentEnd::Ended { plan, outcome } => match (&outcome.stopped_because, outcome.restored) {
            (None, true) => format!("{plan}: ran to its end; 0 V and the references before it were confirmed"),
            (Some(why), true) => format!(
                "{plan}: stopped ({why}); 0 V and references 0 were confirmed, so the wheels stay still{}",
                restorable(outcome).map(|r| format!(" (not restored: {r}, as before it)")).unwrap_or_default()
            ),
            (why, false) => format!(
                "{plan}: {}the robot did not confirm the return to 0 V and its references: check it (its watchdog \
                 stops an open-loop motor 500 ms after the station goes quiet)",
                why.as_ref().map(|w| format!("stopped ({w}); ")).unwrap_or_default()
            ),
        },
    }
}

/// How the last recording ended (saved, or why not), or why it did not start.
pub fn recording(end: &RecordEnd) -> String {
    match end {
        RecordEnd::NotStarted(why) => why.to_string(),
        RecordEnd::Saved(saved) => saved.describe(),
        RecordEnd::Failed { path, error } => format!("recording {} failed: {error}", path.display()),
    }
}

/// A value to `digits` decimals, or "—" where there is none.
pub fn value(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "—".to_owned(), |v| format!("{v:.digits$}"))
}

/// Where a difference lies: "(+0.031 … +0.070)", an unbounded side said as such.
pub fn interval(i: &station::compare::Interval, digits: usize) -> String {
    let side = |x: Option<f64>| x.map_or_else(|| "unbounded".to_owned(), |v| format!("{v:+.digits$}"));
    match i {
        [None, None] => "(unbounded: the noise is as wide as what it measures)".to_owned(),
        [lo, hi] => format!("({} … {})", side(*lo), side(*hi)),
    }
}

/// The decimals a comparison's metric is said to: percent and volts to one, seconds and
/// rad/s to three.
pub fn metric_digits(metric: &str) -> usize {
    match metric {
        "overshoot_percent" | "peak_command_v" => 1,
        "mean_speed_m_s" => 4,
        _ => 3,
    }
}

/// A comparison's metric as a reader says it: "steady error [rad/s]" for `steady_error_rad_s`.
pub fn metric_name(metric: &str) -> &str {
    match metric {
        "rise_s" => "rise time [s]",
        "overshoot_percent" => "overshoot [%]",
        "settling_s" => "settling time [s]",
        "steady_error_rad_s" => "steady error [rad/s]",
        "iae" => "IAE [rad]",
        "peak_command_v" => "peak command [V]",
        "lap_time_s" => "lap time [s]",
        "mean_speed_m_s" => "mean speed [m/s]",
        other => other,
    }
}

/// "phase margin 61°, gain margin 17.0 dB, delay margin 38 ms", or "unstable (phase margin
/// −5°)" where the loop would not hold.
pub fn margins(m: &station::analysis::margins::Margins) -> String {
    let Some(pm) = m.phase_margin_deg else { return "no crossover: the loop's gain never reaches 1".to_owned() };
    let gm = m.gain_margin_db.map_or_else(|| "infinite".to_owned(), |g| format!("{g:.1} dB"));
    if pm < 0.0 {
        return format!("unstable (phase margin {pm:.0}°, gain margin {gm})");
    }
    let dm = m.delay_margin_s.map_or_else(String::new, |d| format!(", delay margin {:.0} ms", d * 1000.0));
    format!("phase margin {pm:.0}°, gain margin {gm}{dm}")
}

/// Below this phase margin a loop rings: what a design for 45–60° avoids.
pub const THIN_PHASE_MARGIN_DEG: f64 = 30.0;

/// Why differences measured on one run each are not the run-to-run spread.
pub const DIFFERENCE_CAVEAT: &str = "the true difference lies in the interval, given the encoder's counts and the \
                                     noise; not the run-to-run spread: repeat a step to see that";

/// One limit gains break, naming the margin and the limit: "the phase margin would be 12°
/// (the limit is 30°)".
fn breach(b: &station::analysis::gate::Breach) -> String {
    use station::analysis::gate::Breach;
    match *b {
        Breach::PhaseMargin { phase_margin_deg, limit_deg } => {
            format!("the phase margin would be {phase_margin_deg:.0}° (the limit is {limit_deg:.0}°)")
        }
        Breach::GainMargin { gain_margin_db, limit_db } => {
            format!("the gain margin would be {gain_margin_db:.1} dB (the limit is {limit_db:.0} dB)")
        }
        Breach::NoCrossover => "the loop's gain would never fall to 1 below the sampling's limit".to_owned(),
        Breach::Oscillates { sd_rad_s, limit_rad_s } => format!(
            "the predicted speed keeps swinging by {sd_rad_s:.2} rad/s after the step (the limit is {limit_rad_s:.2})"
        ),
        Breach::Buzzes { sd_v, limit_v } => format!(
            "the predicted voltage keeps swinging by {sd_v:.1} V after the step, the loop buzzing on the clamp (the \
             limit is {limit_v:.1} V)"
        ),
        Breach::Clamped { clamped_s, limit_s } => {
            format!("the predicted step holds the ±6 V clamp for {clamped_s:.1} s (the limit is {limit_s:.1} s)")
        }
        Breach::NoStep => "the predicted speed makes no step to measure".to_owned(),
    }
}

/// The gate's judgement in one sentence: "motor 1: kp 8, ki 10 not sent: the phase margin
/// would be 4° (the limit is 30°), on the built-in model of the lab's robot".
pub fn gate(check: &station::analysis::gate::GateCheck, decision: station::analysis::gate::GateDecision) -> String {
    use station::analysis::gate::{GateDecision, GateModel};
    let on = match check.model {
        GateModel::Fitted => "on the model the analysis fitted to this robot",
        GateModel::BuiltIn => "on the built-in model of the lab's robot (no fit of this robot yet)",
    };
    // The gains as typed: a write carries f32, whose widening shows digits nobody typed.
    let typed = |x: f64| (x * 1e4).round() / 1e4;
    let gains = format!("{}: kp {}, ki {}", check.motor.label(), typed(check.kp), typed(check.ki));
    let why = check.breaches.iter().map(breach).collect::<Vec<_>>().join("; ");
    let step = format!("from {:.0} to {:.0} rad/s", check.step_rad_s.0, check.step_rad_s.1);
    match decision {
        GateDecision::Sent => format!("{gains} sent: {}, {on}, for a step {step}", margins(&check.margins)),
        GateDecision::Refused => format!("{gains} not sent: {why}, {on}, for a step {step}"),
        GateDecision::Forced => format!("{gains} sent anyway: {why}, {on}, for a step {step}"),
    }
}

/// The runs' drive modes, where they differ: a difference after a step down may be the driver's.
pub fn drive_modes(c: &station::compare::Comparison) -> Option<String> {
    (!c.drive_modes_differ.is_empty()).then(|| {
        let each: Vec<String> = c.drive_modes_differ.iter().map(|(run, m)| format!("{run} {}", m.label())).collect();
        format!(
            "The runs were made in different drive modes ({}): a difference after a step down may be the driver's (a \
             coasting wheel runs down slower), not the tuning's.",
            each.join(", ")
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use station::experiment::Refusal;
    use station::experiment::plan::PlanKind;

    /// The refusal is one sentence naming each margin and its limit, the model and the step;
    /// gains carried as f32 read as typed.
    #[test]
    fn the_gate_says_what_it_refused_and_why_in_one_sentence() {
        use station::analysis::gate::{self, GateDecision, GateLimits, GateModel};
        let w = protocol::Wheel::Left;
        let kp = f64::from(8.2f32);
        let target = station::analysis::tune::Target::default();
        let c = gate::check(w, &gate::built_in(w), GateModel::BuiltIn, (kp, 10.0), &target, &GateLimits::default());
        let said = gate(&c, GateDecision::Refused);
        assert!(said.starts_with("motor 1 (left): kp 8.2, ki 10 not sent: the phase margin would be "), "{said}");
        assert!(said.contains("(the limit is 30°); the gain margin would be"), "{said}");
        assert!(
            said.contains("on the built-in model of the lab's robot") && said.ends_with("from 0 to 8 rad/s"),
            "{said}"
        );
        assert_eq!(said.matches(". ").count(), 0, "one sentence: {said}");
        assert!(gate(&c, GateDecision::Forced).contains("sent anyway: the phase margin"));
    }

    fn outcome(stopped: Option<&str>, restored: bool) -> Outcome {
        Outcome {
            completed: stopped.is_none(),
            stopped_because: stopped.map(str::to_owned),
            restored,
            commands_sent: 12,
            held_rad_s: [8.0, 8.0],
            references_rad_s: if stopped.is_some() { [0.0, 8.0] } else { [8.0, 8.0] },
            span_t_s: Some([1.0, 21.0]),
            segments: Vec::new(),
        }
    }

    #[test]
    fn each_ending_is_said_with_what_the_student_must_know() {
        let plan = PlanKind::Ramp;
        let ended = |o| experiment(&ExperimentEnd::Ended { plan, outcome: o });
        assert!(ended(outcome(None, true)).contains("ran to its end"));
        let aborted = ended(outcome(Some("aborted"), true));
        assert!(aborted.contains("references 0") && aborted.contains("motor 1 8.0 rad/s"), "{aborted}");
        assert!(!aborted.contains("motor 2"), "motor 2 kept its reference: {aborted}");
        assert!(ended(outcome(Some("aborted"), false)).contains("did not confirm the return to 0 V"));
        assert!(experiment(&ExperimentEnd::Refused(Refusal::Legacy)).ends_with("nothing was sent"));
        assert!(experiment(&ExperimentEnd::LinkClosed { plan }).contains("watchdog"));
        let not = recording(&RecordEnd::NotStarted(station::session::NotStarted::NotConnected));
        assert_eq!(not, "connect first: a recording belongs to a session");
    }
}
