//! The lab's Table 5 and Table 6 from the recordings: the first-order model averaged over an
//! operating range, and the PI designs on it beside the station's, each with the step it
//! predicts on the linear model and on the extended one, and the step measured where a run
//! used those gains.
//!
//! The designs, per motor:
//! - **zn**: Ziegler–Nichols open loop, the lab's Eqs 2–3 (`Kp = 0.9/μ · T/τ`, `Ti = 3τ`,
//!   `Ki = Kp/Ti`) on the averaged model;
//! - **margin**: a phase-margin design as MATLAB's `pidtune` makes it on the averaged model
//!   (continuous, 60°): the PI's zero at the crossover, the crossover where the loop keeps 60°.
//!   On the lab's Table 5 model this rule gives kp 0.54, ki 2.06, the lab's pidtune result;
//! - **simc**: the SIMC rules on the station's own first-order fit;
//! - **nonlinear**: the station's search on the extended model (dead zone, ceiling, ripple)
//!   behind the firmware's PI, clamp and anti-windup;
//! - **in_use**: the gains the closed-loop runs recorded, or the course firmware's.

use serde::Serialize;

use crate::analysis::margins::{Loop, Margins, margins};
use crate::analysis::rules::{phase_margin_design, ziegler_nichols};
use crate::analysis::steps::{StepInput, StepMetrics, steps};
use crate::analysis::tune::{self, Target};
use crate::analysis::{FIRMWARE_GAINS, MotorAnalysis, MotorModel, RunData};

use super::StepRow;

/// The lab's operating range for the averaged model: steady speeds of 9–12 rad/s.
pub const LAB_RANGE_RAD_S: [f64; 2] = [9.0, 12.0];

/// The step every design is judged on: 0 → 10 rad/s, as the lab's Table 6 runs.
pub const DESIGN_STEP: Target = Target { from_rad_s: 0.0, to_rad_s: 10.0, overshoot_pct: 5.0, settle_s: None };

/// The lab's Table 5: one motor's first-order model averaged over the runs whose steady speed
/// lies in the range.
#[derive(Debug, Clone, Serialize)]
pub struct Averaged {
    pub motor: u8,
    pub mu: f64,
    pub t_s: f64,
    pub tau_s: f64,
    pub range_rad_s: [f64; 2],
    pub runs: Vec<String>,
    /// 95 % intervals of each mean over the runs (Student's t, stopped at 0); `None` from a
    /// single run.
    pub intervals: Option<AveragedIntervals>,
}

#[derive(Debug, Clone, Serialize)]
pub struct AveragedIntervals {
    pub mu: [f64; 2],
    pub t_s: [f64; 2],
    pub tau_s: [f64; 2],
}

/// Student's t at 97.5 % for 1…10 degrees of freedom; 1.96 beyond.
fn t975(df: usize) -> f64 {
    const T: [f64; 10] = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228];
    T.get(df.wrapping_sub(1)).copied().unwrap_or(1.96)
}

fn mean_interval(x: &[f64]) -> (f64, Option<[f64; 2]>) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    if x.len() < 2 {
        return (mean, None);
    }
    let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let h = t975(x.len() - 1) * sd / n.sqrt();
    // Each of μ, T and τ is positive or zero: the interval stops at 0.
    (mean, Some([(mean - h).max(0.0), mean + h]))
}

/// Table 5 per motor over `range`: the rows (single-motor steps, as the lab averaged) whose
/// steady speed lies in it and whose tangent method read a T and a τ.
pub fn averaged(rows: &[StepRow], range: [f64; 2]) -> Vec<Averaged> {
    (1..=2u8)
        .filter_map(|motor| {
            let used: Vec<&StepRow> = rows
                .iter()
                .filter(|r| r.motor == motor && !r.combined && r.t_s.is_some() && r.tau_s.is_some())
                .filter(|r| r.omega_rad_s.abs() >= range[0] && r.omega_rad_s.abs() <= range[1])
                .collect();
            if used.is_empty() {
                return None;
            }
            let col = |f: &dyn Fn(&StepRow) -> Option<f64>| used.iter().filter_map(|r| f(r)).collect::<Vec<f64>>();
            let (mu, mu_i) = mean_interval(&col(&|r| Some(r.mu)));
            let (t_s, t_i) = mean_interval(&col(&|r| r.t_s));
            let (tau_s, tau_i) = mean_interval(&col(&|r| r.tau_s));
            let intervals = match (mu_i, t_i, tau_i) {
                (Some(mu), Some(t_s), Some(tau_s)) => Some(AveragedIntervals { mu, t_s, tau_s }),
                _ => None,
            };
            Some(Averaged {
                motor,
                mu,
                t_s,
                tau_s,
                range_rad_s: range,
                runs: used.iter().map(|r| r.file.clone()).collect(),
                intervals,
            })
        })
        .collect()
}

/// One design of Table 6.
#[derive(Debug, Clone, Serialize)]
pub struct DesignRow {
    /// `zn`, `margin`, `simc`, `nonlinear` or `in_use`.
    pub design: &'static str,
    pub motor: u8,
    /// `None` where the rule has no finite answer on this model.
    pub kp: Option<f64>,
    pub ki: Option<f64>,
    /// The model the gains were designed on, in words.
    pub designed_on: String,
    /// The target step on the linear model (the averaged one, else the station's first-order
    /// fit) and on the extended model.
    pub predicted_linear: Option<StepMetrics>,
    pub predicted_extended: Option<StepMetrics>,
    /// The loop's margins on the linear model, sampled as the robot runs it.
    pub margins: Option<Margins>,
    /// The first step of a closed-loop run that used these gains.
    pub measured: Option<StepMetrics>,
    pub measured_in: Option<String>,
    pub note: Option<String>,
}

/// The measured step of a closed-loop run on `motor` whose recorded gains are `(kp, ki)`
/// (within 1 %), with the run's name: the first step like the design's (from rest to its
/// speed, within 0.5 rad/s) in any such run, else the first step of the first.
/// `Err` says why nothing was measured where runs used the gains.
fn measured(
    closed: &[(String, RunData)],
    motor: protocol::Wheel,
    gains: (f64, f64),
) -> Result<(StepMetrics, String), Option<String>> {
    let m = motor.index();
    let near = |a: f64, b: f64| (a - b).abs() <= 0.01 * b.abs().max(1e-9);
    let runs: Vec<(&String, Vec<StepMetrics>)> = closed
        .iter()
        .filter(|(_, run)| {
            run.gains.is_some_and(|(kp, ki, _)| near(f64::from(kp[m]), gains.0) && near(f64::from(ki[m]), gains.1))
        })
        .map(|(name, run)| (name, steps(&StepInput::of_run(run, motor))))
        .collect();
    let like = |s: &StepMetrics| {
        (s.from_rad_s - DESIGN_STEP.from_rad_s).abs() <= 0.5 && (s.to_rad_s - DESIGN_STEP.to_rad_s).abs() <= 0.5
    };
    let found = runs
        .iter()
        .find_map(|(name, steps)| steps.iter().find(|s| like(s)).map(|s| (s.clone(), (*name).clone())))
        .or_else(|| runs.iter().find_map(|(name, steps)| steps.first().map(|s| (s.clone(), (*name).clone()))));
    match (found, runs.first()) {
        (Some(f), _) => Ok(f),
        (None, Some((name, _))) => Err(Some(format!(
            "{name}{} ran these gains but {} no reference step to measure",
            if runs.len() > 1 { format!(" and {} more", runs.len() - 1) } else { String::new() },
            if runs.len() > 1 { "record" } else { "records" }
        ))),
        (None, None) => Err(None),
    }
}

/// A design before it is judged: its name, gains (none where the rule has no answer), the
/// model it was designed on and a note.
struct Candidate {
    design: &'static str,
    gains: Option<(f64, f64)>,
    designed_on: String,
    note: Option<String>,
}

/// Table 6 for one analysed motor: each design with its predictions and, where a run used
/// its gains, its measured step.
pub fn designs(a: &MotorAnalysis, table5: Option<&Averaged>, closed: &[(String, RunData)]) -> Vec<DesignRow> {
    let b = &a.baseline;
    let linear = match table5 {
        Some(t) => MotorModel::foptd(t.mu, t.t_s, t.tau_s),
        None => MotorModel::foptd(b.gain_rad_s_per_v, b.time_constant_s, b.delay_s),
    };
    candidates(a, table5, closed).into_iter().map(|c| judged(a, &linear, closed, c)).collect()
}

/// The five designs before they are judged, in the lab's order.
fn candidates(a: &MotorAnalysis, table5: Option<&Averaged>, closed: &[(String, RunData)]) -> Vec<Candidate> {
    let b = &a.baseline;
    let lin = match table5 {
        Some(t) => (t.mu, t.t_s, t.tau_s),
        None => (b.gain_rad_s_per_v, b.time_constant_s, b.delay_s),
    };
    let linear_name = if table5.is_some() { "the averaged model (Table 5)" } else { "the station's first-order fit" };
    let on_linear = format!("{linear_name} ({:.2} rad/s/V, {:.2} s, {:.0} ms)", lin.0, lin.1, lin.2 * 1000.0);
    let fit = format!(
        "the station's first-order fit ({:.2} rad/s/V, {:.2} s, {:.0} ms)",
        b.gain_rad_s_per_v,
        b.time_constant_s,
        b.delay_s * 1000.0
    );
    let in_use_recorded = closed.iter().find_map(|(_, r)| r.gains);
    let in_use = in_use_recorded.unwrap_or(FIRMWARE_GAINS);
    let zn_note = table5.filter(|t| t.tau_s < 0.5 * model::PERIOD_S).map(|t| {
        format!(
            "τ = {:.0} ms: the speed moves within a tick of the step, so Kp = 0.9/μ·T/τ has no finite answer",
            t.tau_s * 1000.0
        )
    });
    let nonlinear = tune::design(&a.extended, &DESIGN_STEP);
    let c = |design, gains, designed_on, note| Candidate { design, gains, designed_on, note };
    vec![
        c(
            "zn",
            ziegler_nichols(lin.0, lin.1, lin.2),
            on_linear.clone(),
            zn_note.or_else(|| table5.is_none().then(|| "no averaged model: on the station's fit".to_owned())),
        ),
        c("margin", phase_margin_design(lin, 60.0), on_linear, None),
        c("simc", Some(crate::analysis::rules::simc(b)), fit, None),
        c("nonlinear", Some((nonlinear.kp, nonlinear.ki)), format!("the extended model ({})", extended_terms(a)), None),
        c(
            "in_use",
            Some((f64::from(in_use.0[a.motor]), f64::from(in_use.1[a.motor]))),
            "—".to_owned(),
            in_use_recorded.is_none().then(|| "not in the files: the course firmware's gains".to_owned()),
        ),
    ]
}

/// One design judged: its steps predicted on the linear and the extended model, its margins,
/// its measured step, and its notes (the firmware's limits, why nothing was measured).
fn judged(a: &MotorAnalysis, linear: &MotorModel, closed: &[(String, RunData)], c: Candidate) -> DesignRow {
    let wheel = tune::wheel_of(a.motor);
    let gains = c.gains;
    let predict = |model: &MotorModel| gains.and_then(|(kp, ki)| tune::predict(model, kp, ki, &DESIGN_STEP));
    let (found, unmeasured) = match gains.map_or(Err(None), |g| measured(closed, wheel, g)) {
        Ok(f) => (Some(f), None),
        // The gains in use are the ones a student expects to see measured.
        Err(None) if c.design == "in_use" => (None, Some("no closed-loop run to measure them on".to_owned())),
        Err(why) => (None, why),
    };
    let limits = protocol::Limits::FIRMWARE;
    let outside = gains
        .filter(|(kp, ki)| *kp > f64::from(limits.kp.1) || *ki > f64::from(limits.ki.1) || *kp < 0.0 || *ki < 0.0)
        .map(|_| format!("outside the firmware's limits (kp ≤ {}, ki ≤ {})", limits.kp.1, limits.ki.1));
    let notes: Vec<String> = [c.note, outside, unmeasured].into_iter().flatten().collect();
    let lin = (linear.gain_rad_s_per_v, linear.time_constant_s, linear.delay_s);
    DesignRow {
        design: c.design,
        motor: wheel.number(),
        kp: gains.map(|g| g.0),
        ki: gains.map(|g| g.1),
        designed_on: c.designed_on,
        predicted_linear: predict(linear),
        predicted_extended: predict(&a.extended),
        margins: gains.map(|(kp, ki)| margins(&Loop::sampled(lin, kp, ki))),
        measured: found.as_ref().map(|f| f.0.clone()),
        measured_in: found.map(|f| f.1),
        note: (!notes.is_empty()).then(|| notes.join("; ")),
    }
}

fn extended_terms(a: &MotorAnalysis) -> String {
    let terms = a.term_labels();
    if terms.is_empty() { "first order".to_owned() } else { format!("first order + {}", terms.join(" + ")) }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed-loop run of the lab robot under `gains`, 0 → 10 rad/s at 1 s; with its
    /// references, or without them (as the lab's MATLAB files).
    fn pi_run(gains: (f32, f32), references: bool) -> RunData {
        let mut robot = model::SimRobot::new(model::RobotConfig::lab(2));
        let mut pi = model::Pi::new(gains.0, gains.1);
        let n = 400;
        let (mut w, mut u, mut r) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut speed = [0.0f32; 2];
        for k in 0..n {
            let reference = if k >= 100 { 10.0 } else { 0.0 };
            let v = pi.step(reference, speed[0], 0.01).voltage_v;
            (w[k], u[k], r[k]) = (f64::from(speed[0]), f64::from(v), f64::from(reference));
            speed = robot.step([v, 0.0]);
        }
        let t = (0..n).map(|k| k as f64 * 0.01).collect();
        let refs = if references { r } else { vec![f64::NAN; n] };
        let mut run = RunData::from_columns("pi", t, [w, vec![0.0; n]], [u, vec![0.0; n]], [refs, vec![f64::NAN; n]]);
        run.gains = Some(([gains.0, 3.6], [gains.1, 6.9], true));
        run
    }

    #[test]
    fn a_design_is_measured_on_the_run_that_used_its_gains_or_says_why_not() {
        let closed = vec![("pi.csv".to_owned(), pi_run((3.98, 10.0), true))];
        let (step, file) = measured(&closed, protocol::Wheel::Left, (3.98, 10.0)).unwrap();
        assert_eq!(file, "pi.csv");
        assert_eq!((step.from_rad_s, step.to_rad_s), (0.0, 10.0));
        assert!(step.settled, "{step:?}");
        assert_eq!(measured(&closed, protocol::Wheel::Left, (2.0, 5.0)).unwrap_err(), None, "no run used them");
        let bare = vec![("pi.mat".to_owned(), pi_run((3.98, 10.0), false))];
        let why = measured(&bare, protocol::Wheel::Left, (3.98, 10.0)).unwrap_err().unwrap();
        assert!(why.contains("pi.mat") && why.contains("no reference step"), "{why}");
    }

    #[test]
    fn the_averaged_model_takes_the_runs_in_range_with_intervals() {
        let row = |file: &str, motor: u8, omega: f64, mu: f64, t: f64, tau: f64| StepRow {
            file: file.into(),
            motor,
            combined: false,
            drive_mode: None,
            input_v: omega / mu,
            omega_rad_s: omega,
            mu,
            t_s: Some(t),
            tau_s: Some(tau),
            span_s: [1.0, 9.0],
            fit: None,
            note: None,
            built_in: None,
        };
        let rows = [
            row("a", 1, 9.0, 2.6, 0.45, 0.01),
            row("b", 1, 10.3, 2.7, 0.49, 0.02),
            row("c", 1, 12.0, 2.8, 0.47, 0.03),
            row("d", 1, 4.6, 1.5, 0.30, 0.01),
            row("e", 2, 11.8, 4.0, 0.58, 0.02),
        ];
        let avg = averaged(&rows, LAB_RANGE_RAD_S);
        assert_eq!(avg.len(), 2);
        assert_eq!(avg[0].runs, ["a", "b", "c"], "4.6 rad/s is outside 9–12");
        assert!((avg[0].mu - 2.7).abs() < 1e-9 && (avg[0].t_s - 0.47).abs() < 1e-9);
        let i = avg[0].intervals.as_ref().unwrap();
        // sd 0.1 over 3 runs: ± 4.303 · 0.1/√3.
        assert!((i.mu[1] - 2.7 - 4.303 * 0.1 / 3f64.sqrt()).abs() < 1e-6, "{:?}", i.mu);
        assert!(avg[1].intervals.is_none(), "one run gives no interval");
    }
}
