//! `groundstation analyze`: runs in, the gap between simulation and robot out — baseline per
//! motor, named effects with evidence, the extended model, all scored on held-out data.
//! The maths is `ident`; this gathers runs, adds the closed-loop check, and reports.

pub mod bode;
pub(crate) mod figure;
pub mod frf;
pub mod gate;
mod json;
pub mod laps;
pub mod load;
pub mod margins;
pub mod plot;
pub mod report;
pub mod rules;
pub mod session;
pub mod sessions;
pub mod simulate;
pub mod spectrum;
pub mod steps;
pub mod target;
pub mod tune;
pub mod xy;

use ident::folds::scoreable;
use ident::{Finding, Series, Statistic, analyse_motor, closed_loop, fit_percent};
use model::Pi;
use serde_json::Value;

pub use ident::{MotorAnalysis, MotorModel};
pub use load::{AnalysisError, LoadOptions, RunData, VoltageColumn, load, load_with};

/// The firmware's gains (the lab's, as `firmware-shim` starts with them), with anti-windup on:
/// for closed-loop runs whose file does not say (CSV).
pub const FIRMWARE_GAINS: ([f32; 2], [f32; 2], bool) =
    (firmware_shim::firmware::LAB_KP, firmware_shim::firmware::LAB_KI, true);

/// Closed-loop check of one motor: reference → PI → model against the measured speed.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoopFit {
    pub motor: protocol::Wheel,
    /// `None` when no held-out part moves enough to be scored.
    pub baseline_fit_percent: Option<f64>,
    pub extended_fit_percent: Option<f64>,
}

/// The whole analysis.
#[derive(Debug, Clone)]
pub struct Report {
    pub runs: Vec<RunData>,
    /// The analysis of the runs in `analysed`: every run, or the main session's.
    pub motors: Vec<MotorAnalysis>,
    pub closed_loop: Vec<ClosedLoopFit>,
    /// The runs `motors` were analysed on, indices into `runs`.
    pub analysed: Vec<usize>,
    /// When the runs come from more than one session: each session, the main one (the
    /// largest) first, the others analysed apart. Empty for one session.
    pub sessions: Vec<SessionReport>,
}

/// One session of runs that agree with each other.
#[derive(Debug, Clone)]
pub struct SessionReport {
    /// Indices into the report's runs.
    pub runs: Vec<usize>,
    /// This session's own analysis; empty for the main session (the report's `motors`).
    pub motors: Vec<MotorAnalysis>,
    /// How it differs from the main session at the levels both held (empty for the main one).
    pub differences: Vec<sessions::Difference>,
    /// What those differences most likely mean.
    pub cause: Option<String>,
    /// Per motor, the breakaway extrapolated from the main session's, where this session's own
    /// runs cannot pin one.
    pub breakaways: Vec<sessions::Breakaway>,
}

/// Whether `run` has a usable series of `motor`: a sample period and every value present.
fn has_series(run: &RunData, motor: usize) -> bool {
    let (u, w) = (&run.voltage_v[motor], &run.speed_rad_s[motor]);
    run.dt_s().is_some() && u.iter().chain(w).all(|v| v.is_finite())
}

/// The motor's usable series in `run`: every value present.
pub(crate) fn series(run: &RunData, motor: usize) -> Option<Series> {
    if !has_series(run, motor) {
        return None;
    }
    Some(Series::new(run.dt_s()?, run.voltage_v[motor].clone(), run.speed_rad_s[motor].clone()))
}

/// Analyses the runs: when they come from more than one session (runs that settle at one
/// voltage clearly apart), the largest session is the analysis and each other session is
/// analysed apart, with how it differs (see [`sessions`]).
pub fn analyse(runs: Vec<RunData>) -> Report {
    let grouping = sessions::group(&runs);
    if grouping.sessions.len() <= 1 {
        let (motors, closed_loop) = analyse_motors(&runs);
        let analysed = (0..runs.len()).collect();
        return Report { runs, motors, closed_loop, analysed, sessions: Vec::new() };
    }
    let subset = |idx: &[usize]| idx.iter().map(|&i| runs[i].clone()).collect::<Vec<RunData>>();
    let (motors, closed_loop) = analyse_motors(&subset(&grouping.sessions[0]));
    let sessions = grouping
        .sessions
        .iter()
        .enumerate()
        .map(|(s, idx)| {
            let differences = if s == 0 { Vec::new() } else { sessions::differences(&grouping, 0, s) };
            let own = if s == 0 { Vec::new() } else { analyse_motors(&subset(idx)).0 };
            // Where this session's runs name no breakaway of their own.
            let breakaways = sessions::breakaways(&motors, &differences)
                .into_iter()
                .filter(|b| {
                    !own.iter().any(|a| {
                        tune::wheel_of(a.motor) == b.motor && a.findings.iter().any(|f| f.effect == "dead_zone")
                    })
                })
                .collect();
            SessionReport {
                runs: idx.clone(),
                motors: own,
                cause: (!differences.is_empty()).then(|| sessions::likely_cause(&differences)),
                differences,
                breakaways,
            }
        })
        .collect();
    Report { analysed: grouping.sessions[0].clone(), runs, motors, closed_loop, sessions }
}

/// Both motors of `runs` analysed, each on its own named thread (they share nothing), and
/// their closed-loop check.
fn analyse_motors(runs: &[RunData]) -> (Vec<MotorAnalysis>, Vec<ClosedLoopFit>) {
    let per_motor: [Vec<Series>; 2] = [0, 1].map(|m| runs.iter().filter_map(|r| series(r, m)).collect());
    let motors: Vec<MotorAnalysis> = std::thread::scope(|scope| {
        let handles: Vec<_> = per_motor
            .iter()
            .enumerate()
            .map(|(m, s)| {
                std::thread::Builder::new()
                    .name(format!("analyse-motor-{}", m + 1))
                    .spawn_scoped(scope, move || analyse_motor(m, s))
            })
            .collect();
        handles
            .into_iter()
            .zip(&per_motor)
            .enumerate()
            .filter_map(|(m, (h, s))| match h {
                Ok(h) => h.join().ok().flatten(),
                // No thread to be had: do it here.
                Err(_) => analyse_motor(m, s),
            })
            .collect()
    });
    let closed_loop = motors.iter().filter_map(|a| closed_loop_fit(runs, a)).collect();
    (motors, closed_loop)
}

fn simulate_closed(model: &MotorModel, run: &RunData, motor: usize) -> Option<Vec<f64>> {
    let r = &run.reference_rad_s[motor];
    if !r.iter().all(|v| v.is_finite()) {
        return None;
    }
    let (kp, ki, aw) = run.gains.unwrap_or(FIRMWARE_GAINS);
    let mut pi = Pi::new(kp[motor], ki[motor]);
    pi.anti_windup = aw;
    Some(closed_loop::simulate(model, pi, r, run.dt_s()?).speed_rad_s)
}

/// Closed-loop fit on held-out data: each fold's models (fitted without its test run, or
/// without the last 30 %) replay that run's references; scored where they were held out.
fn closed_loop_fit(runs: &[RunData], a: &MotorAnalysis) -> Option<ClosedLoopFit> {
    // analyse_motor saw the runs that have this motor's series, in order.
    let with_series: Vec<&RunData> = runs.iter().filter(|r| series(r, a.motor).is_some()).collect();
    let (mut base, mut ext, mut n, mut any) = (0.0, 0.0, 0, false);
    for h in &a.held_out {
        let Some(run) = with_series.get(h.run).filter(|r| r.closed_loop()) else { continue };
        let (Some(b), Some(e)) =
            (simulate_closed(&h.baseline, run, a.motor), simulate_closed(&h.extended, run, a.motor))
        else {
            continue;
        };
        let range = h.segment.start..h.segment.end.min(b.len());
        let y = &run.speed_rad_s[a.motor][range.clone()];
        any = true;
        if !scoreable(y, a.floor_rad_s) {
            continue;
        }
        let err = |yh: &[f64]| y.iter().zip(&yh[range.clone()]).map(|(m, s)| m - s).collect::<Vec<f64>>();
        base += fit_percent(y, &err(&b));
        ext += fit_percent(y, &err(&e));
        n += 1;
    }
    let mean = |x: f64| (n > 0).then(|| x / f64::from(n));
    any.then(|| ClosedLoopFit {
        motor: tune::wheel_of(a.motor),
        baseline_fit_percent: mean(base),
        extended_fit_percent: mean(ext),
    })
}

/// `" (97.1 % in-sample)"` beside a held-out figure, or nothing.
pub fn in_sample_text(fit: Option<f64>) -> String {
    fit.map_or(String::new(), |v| format!(" ({v:.1} % in-sample)"))
}

/// Whether `c` is already shown as a finding or in the undecided list.
pub fn listed(a: &MotorAnalysis, c: &ident::Considered) -> bool {
    a.findings.iter().any(|f| f.effect == c.effect) || a.undecided.iter().any(|u| u.effect == c.effect)
}

/// A fit figure for people: `98.8 %`, or why there is none. A negative figure gets its word:
/// the model is further from the measurement than the measurement's own mean.
pub fn percent(fit: Option<f64>) -> String {
    match fit {
        None => String::from("not scored"),
        Some(v) if v < 0.0 => format!("{v:.1} % (worse than a constant: the model does not follow this motor)"),
        Some(v) => format!("{v:.1} %"),
    }
}

/// Each parameter of a finding in words with its unit: `breakaway 2.02 V (1.82–2.27)`.
pub fn parameters_text(f: &Finding) -> Vec<String> {
    f.parameters
        .iter()
        .map(|(k, v)| {
            let (word, unit) = parameter_words(k);
            let n = |x: f64| number(x, unit);
            match f.intervals.iter().find(|(n, _)| n == k) {
                Some((_, [lo, hi])) if lo != hi => format!("{word} {} ({}–{})", n(*v), number(*lo, ""), n(*hi)),
                _ => format!("{word} {}", n(*v)),
            }
        })
        .collect()
}

/// A parameter's name in words, and its unit, for `name` as ident spells it.
pub fn parameter_words(name: &str) -> (&str, &'static str) {
    match name {
        "breakaway_v" => ("breakaway", "V"),
        "max_speed_rad_s" => ("ceiling", "rad/s"),
        "knee_sharpness" => ("knee sharpness", ""),
        "amplitude_rad_s" => ("amplitude", "rad/s"),
        "order" => ("order", "per wheel revolution"),
        "frequency_hz" => ("frequency", "Hz"),
        "time_constant_s" => ("time constant", "s"),
        "percent_per_min" => ("drift", "% per minute"),
        "reverse_gain_ratio" => ("reverse gain against forward", ""),
        "creep_percent" => ("creep", "%"),
        "step_rad_s" => ("step", "rad/s"),
        "stop_time_ratio" => ("step down's time against a step up's", ""),
        "stop_time_s" => ("63 % of a step down", "s"),
        other => (other, ""),
    }
}

/// `x` to the precision a reader needs (about three significant figures; a whole number as
/// one), with its unit.
fn number(x: f64, unit: &str) -> String {
    let decimals = match x.abs() {
        a if a >= 100.0 || a.fract() == 0.0 => 0,
        a if a >= 10.0 => 1,
        a if a >= 0.1 || a == 0.0 => 2,
        _ => 4,
    };
    let sep = if unit.is_empty() { "" } else { " " };
    format!("{x:.decimals$}{sep}{unit}")
}

/// How a finding's statistic reads: `BIC −77 (n_eff 34), better on 4/4 held out (t 4.6), explains 0.36 rad/s rms > floor 0.047`.
pub fn statistic_text(s: &Statistic) -> String {
    format!(
        "BIC {:+.0} counted on {:.0} effective samples, better on {}/{} held-out folds (t = {:.1}), explains {:.3} rad/s RMS \
         against a floor of {:.3}",
        s.delta_bic, s.effective_samples, s.folds_improved, s.folds, s.t, s.explained_rms_rad_s, s.floor_rad_s
    )
}

/// Gains, time constants and delays of the two fitted motors side by side.
fn comparison(motors: &[MotorAnalysis]) -> Option<(json::ComparisonJson, String)> {
    let [a, b] = motors else { return None };
    let (ga, gb) = (a.baseline.gain_rad_s_per_v, b.baseline.gain_rad_s_per_v);
    let ratio = gb / ga;
    let text = format!(
        "Motor 2 (right) has {:.0} % of motor 1's (left) gain, a time constant of {:.2} s against {:.2} s, \
         and a delay of {:.0} ms against {:.0} ms{}.",
        ratio * 100.0,
        b.baseline.time_constant_s,
        a.baseline.time_constant_s,
        b.baseline.delay_s * 1000.0,
        a.baseline.delay_s * 1000.0,
        if (ratio - 1.0).abs() > 0.1 {
            ": unequal motors, so the same voltage drives the robot in a curve"
        } else {
            ""
        }
    );
    let json = json::ComparisonJson {
        gain_ratio_right_to_left: ratio,
        time_constant_s: [a.baseline.time_constant_s, b.baseline.time_constant_s],
        delay_s: [a.baseline.delay_s, b.baseline.delay_s],
        summary: text.clone(),
    };
    Some((json, text))
}

impl Report {
    /// Each disagreement between `a`'s runs in words, the runs by name.
    pub fn disagreements(&self, a: &MotorAnalysis) -> Vec<String> {
        // analyse_motor saw the analysed runs that have this motor's series, in order.
        let names: Vec<&str> = self
            .analysed
            .iter()
            .map(|&i| &self.runs[i])
            .filter(|r| has_series(r, a.motor))
            .map(|r| r.name.as_str())
            .collect();
        let name = |i: usize| names.get(i).copied().unwrap_or("?");
        a.disagreements.iter().map(|d| d.sentence(a.motor, d.runs.map(name))).collect()
    }

    pub fn validation(&self) -> &'static str {
        self.motors.first().map_or("time-split", |m| m.validation.name())
    }

    /// The `--json` object (keys as the issue names them, plus `comparison`, `closed_loop`,
    /// `residuals` and the tangent estimates).
    pub fn to_json(&self) -> Value {
        serde_json::to_value(self.json()).unwrap_or_default()
    }

    /// The same as readable text.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut out = String::new();
        let _ = writeln!(out, "{} run(s), fit figures by {} validation:", self.runs.len(), self.validation());
        for r in &self.runs {
            let lp = if r.closed_loop() { "closed loop" } else { "open loop" };
            let _ = writeln!(out, "  {}: {} samples, {:.1} s, {lp}", r.name, r.t_s.len(), r.duration_s());
            if let Some(n) = &r.note {
                let _ = writeln!(out, "    note: {n}");
            }
        }
        self.write_sessions(&mut out);
        for a in &self.motors {
            self.write_motor(&mut out, a);
        }
        self.write_other_sessions(&mut out);
        for c in &self.closed_loop {
            let _ = writeln!(
                out,
                "\nMotor {} in closed loop (reference -> PI -> model): baseline fit {}, extended {}",
                c.motor.number(),
                percent(c.baseline_fit_percent),
                percent(c.extended_fit_percent)
            );
        }
        if let Some((_, text)) = comparison(&self.motors) {
            let _ = writeln!(out, "\n{text}");
        }
        out
    }

    /// The run names of session `s`.
    pub fn session_names(&self, s: &SessionReport) -> Vec<&str> {
        s.runs.iter().map(|&i| self.runs[i].name.as_str()).collect()
    }

    /// Which runs went to which session, by what rule, and how the sessions differ.
    fn write_sessions(&self, out: &mut String) {
        use std::fmt::Write;
        if self.sessions.is_empty() {
            return;
        }
        let _ = writeln!(
            out,
            "\nThese runs come from {} sessions ({}). The analysis below is of session 1; each other session is \
             analysed apart after it.",
            self.sessions.len(),
            sessions::RULE
        );
        for (i, s) in self.sessions.iter().enumerate() {
            let _ = writeln!(out, "  session {}: {}", i + 1, self.session_names(s).join(", "));
            for d in &s.differences {
                let _ = writeln!(
                    out,
                    "    motor {} at {:.1} V: {:.1} rad/s against {:.1} in session 1, ×{:.2} ({:.2}–{:.2})",
                    d.motor.number(),
                    d.voltage_v,
                    d.this_rad_s,
                    d.main_rad_s,
                    d.ratio,
                    d.ratio_interval[0],
                    d.ratio_interval[1]
                );
            }
            if let Some(c) = &s.cause {
                let _ = writeln!(out, "    likely: {c}");
            }
            for b in &s.breakaways {
                let _ = writeln!(
                    out,
                    "    motor {} breakaway ≈ {:.2} V ({:.2}–{:.2} V), extrapolated from session 1's and the speeds \
                     both reached at {:.1} V: {:.2} V if the battery was lower, {:.2} V if the friction was higher \
                     (this session's runs hold one level and pin none of their own)",
                    b.motor.number(),
                    b.breakaway_v,
                    b.interval_v[0],
                    b.interval_v[1],
                    b.voltage_v,
                    b.if_battery_v,
                    b.if_friction_v
                );
            }
        }
    }

    /// Each session but the main one: its own findings and undecided, per motor.
    fn write_other_sessions(&self, out: &mut String) {
        use std::fmt::Write;
        for (i, s) in self.sessions.iter().enumerate().skip(1) {
            let _ = writeln!(out, "\nSession {} alone ({}):", i + 1, self.session_names(s).join(", "));
            for a in &s.motors {
                let _ = writeln!(
                    out,
                    "  Motor {} baseline: gain {:.3} rad/s/V, T {:.3} s, delay {:.0} ms",
                    a.motor + 1,
                    a.baseline.gain_rad_s_per_v,
                    a.baseline.time_constant_s,
                    a.baseline.delay_s * 1000.0
                );
                write_verdicts(out, a);
            }
        }
    }

    /// One motor's part of [`to_text`](Self::to_text): its baseline, residuals, verdicts and
    /// extended model.
    fn write_motor(&self, out: &mut String, a: &MotorAnalysis) {
        use std::fmt::Write;
        let b = &a.baseline;
        let _ = writeln!(
            out,
            "\nMotor {} baseline (first order plus delay): gain {:.3} rad/s/V, T {:.3} s, delay {:.0} ms, fit {}{}",
            a.motor + 1,
            b.gain_rad_s_per_v,
            b.time_constant_s,
            b.delay_s * 1000.0,
            percent(a.baseline_fit_percent),
            in_sample_text(a.baseline_in_sample_percent)
        );
        if let Some(why) = a.unscored.as_ref().or(a.fit_gap.as_ref()) {
            let _ = writeln!(out, "  ({why})");
        }
        if let Some(t) = &a.tangent {
            let _ = writeln!(
                out,
                "  lab's tangent method: gain {:.3} rad/s/V, T {:.3} s, delay {:.0} ms",
                t.gain_rad_s_per_v,
                t.time_constant_s,
                t.delay_s * 1000.0
            );
        }
        let r = &a.residuals_before;
        let _ = writeln!(
            out,
            "  residuals: {:.3} rad/s rms, {}; {:.0} % of autocorrelation lags outside the 99 % bounds, so the {} \
             samples count as {:.0} independent ones; the measurement resolves {:.3} rad/s rms",
            r.rms_rad_s,
            if r.ljung_box_rejects_white { "not white (Ljung-Box)" } else { "white (Ljung-Box)" },
            r.autocorrelation_outside * 100.0,
            a.samples,
            a.effective_samples,
            a.floor_rad_s
        );
        for d in self.disagreements(a) {
            let _ = writeln!(out, "  ! {d}");
        }
        write_verdicts(out, a);
        let terms = a.term_labels();
        let _ = writeln!(
            out,
            "  extended model: foptd{}{} -> fit {}{}",
            if terms.is_empty() { "" } else { " + " },
            terms.join(" + "),
            percent(a.extended_fit_percent),
            in_sample_text(a.extended_in_sample_percent)
        );
    }
}

/// Every effect's verdict for one motor, in words: found (with its evidence), undecided (with
/// the experiment that would decide it) or not seen, so that none goes unmentioned.
fn write_verdicts(out: &mut String, a: &MotorAnalysis) {
    use std::fmt::Write;
    if a.findings.is_empty() {
        let _ = writeln!(out, "  nothing found beyond noise");
    }
    for f in &a.findings {
        let why = f.statistic.map_or(String::new(), |s| format!("\n    ({})", statistic_text(&s)));
        let _ = writeln!(
            out,
            "  * {} ({}): fit {} -> {}\n    {}{why}",
            f.effect,
            parameters_text(f).join(", "),
            percent(f.fit_before_percent),
            percent(f.fit_after_percent),
            f.evidence
        );
    }
    for u in &a.undecided {
        let _ = writeln!(out, "  ? {} undecided: {}.\n    To decide: {}.", u.effect, u.reason, u.suggestion);
    }
    // The rest of the catalogue, so that no effect goes unmentioned.
    for c in a.considered.iter().filter(|c| !listed(a, c)) {
        match &c.suggestion {
            Some(s) => {
                let _ = writeln!(out, "  ? {} undecided: {}.\n    To decide: {s}.", c.effect, c.reason);
            }
            None => {
                let _ = writeln!(out, "  - {} not seen: {}.", c.effect, c.reason);
            }
        }
    }
}

#[cfg(test)]
mod words_tests {
    use super::*;

    #[test]
    fn parameters_are_said_in_words_with_units() {
        let f = Finding {
            effect: "dead_zone",
            parameters: vec![("breakaway_v", 2.0213), ("order", 1.0), ("percent_per_min", 1.234)],
            intervals: vec![("breakaway_v", [1.8234, 2.2671]), ("order", [1.0, 1.0])],
            evidence: String::new(),
            fit_before_percent: None,
            fit_after_percent: None,
            statistic: None,
        };
        assert_eq!(
            parameters_text(&f),
            ["breakaway 2.02 V (1.82–2.27 V)", "order 1 per wheel revolution", "drift 1.23 % per minute"]
        );
    }
}
