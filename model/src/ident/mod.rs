//! Identification and gap analysis: fit the baseline (first order plus delay) on simulation
//! error, find what it gets wrong, name the cause from a catalogue of effects, add the missing
//! terms, and score every model on data it was not fitted on.
//!
//! A term is accepted when it lowers BIC clearly *and* improves the validation fit on most
//! held-out runs; candidates compete, so look-alikes (an angle-locked ripple and one at a fixed
//! time frequency, a ceiling and a gain drift) are told apart by which explains the data.

pub mod closed_loop;
pub mod experiment;
pub mod fit;
pub mod sim;
pub mod stats;

use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;

pub use fit::Term;
use fit::{Data, fit as fit_model, fit_baseline, sse, with_term};
pub use sim::{MotorModel, Ripple, Segment, Series, fit_percent};

/// BIC must fall by at least this much for a term to be considered: "very strong" evidence
/// (Kass & Raftery), so noise alone does not add terms.
const BIC_MARGIN: f64 = 10.0;
/// Most terms one motor can collect.
const MAX_TERMS: usize = 4;
/// Nelder–Mead budgets: a fit from scratch, a refit per validation fold (warm started).
const SCREEN_EVALS: usize = 150;
/// Runs the candidates are ranked on.
const SCREEN_RUNS: usize = 4;
const FIT_EVALS: usize = 200;
const FOLD_EVALS: usize = 120;

/// How fit figures were obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Validation {
    /// Fitted on all runs but one, scored on that one, averaged over runs.
    LeaveOneRunOut,
    /// One run: fitted on its first 70 %, scored on the rest.
    TimeSplit,
}

impl Validation {
    pub fn name(self) -> &'static str {
        match self {
            Validation::LeaveOneRunOut => "leave-one-run-out",
            Validation::TimeSplit => "time-split",
        }
    }
}

/// One fold: what to fit on and what to score on (`run`: index of the test run).
#[derive(Debug, Clone)]
struct Fold<'a> {
    train: Vec<(&'a Series, Segment)>,
    test: (&'a Series, Segment),
    run: usize,
}

/// The models fitted without one fold's test data, and where that data is: for scoring
/// anything else (the closed loop, the residuals) on data the models did not see.
#[derive(Debug, Clone, PartialEq)]
pub struct HeldOut {
    /// Index into the runs given to [`analyse_motor`].
    pub run: usize,
    pub segment: Segment,
    pub baseline: MotorModel,
    pub extended: MotorModel,
}

fn whole(s: &Series) -> Segment {
    Segment { start: 0, end: s.len() }
}

fn folds(runs: &[Series]) -> (Validation, Vec<Fold<'_>>) {
    if runs.len() >= 2 {
        let folds = (0..runs.len())
            .map(|k| Fold {
                train: runs.iter().enumerate().filter(|(i, _)| *i != k).map(|(_, s)| (s, whole(s))).collect(),
                test: (&runs[k], whole(&runs[k])),
                run: k,
            })
            .collect();
        return (Validation::LeaveOneRunOut, folds);
    }
    let Some(s) = runs.first() else { return (Validation::TimeSplit, Vec::new()) };
    let split = s.len() * 7 / 10;
    let fold = Fold {
        train: alloc::vec![(s, Segment { start: 0, end: split })],
        test: (s, Segment { start: split, end: s.len() }),
        run: 0,
    };
    (Validation::TimeSplit, alloc::vec![fold])
}

/// A named effect with its parameters, evidence, and the validation fit it was worth.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// Catalogue name (`dead_zone`, …, `quantization`; `periodic_disturbance` for the look-alike).
    pub effect: &'static str,
    pub parameters: Vec<(&'static str, f64)>,
    /// One plain sentence.
    pub evidence: String,
    pub fit_before_percent: f64,
    pub fit_after_percent: f64,
    /// The test statistic: how far the term lowered BIC (on all fitting data), and on how many
    /// held-out folds it improved the fit. `None` for quantization, which is read off the data.
    pub statistic: Option<Statistic>,
}

/// Why a term was accepted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Statistic {
    pub delta_bic: f64,
    pub folds_improved: usize,
    pub folds: usize,
}

/// Residual diagnostics of a model on its validation data.
#[derive(Debug, Clone, PartialEq)]
pub struct Residuals {
    /// Share of autocorrelation lags 1..=25 outside the 99 % bound.
    pub autocorrelation_outside: f64,
    /// Share of input cross-correlation lags 0..=25 outside the 99 % bound.
    pub cross_correlation_outside: f64,
    pub ljung_box_q: f64,
    pub ljung_box_rejects_white: bool,
    /// Residual amplitude (rad/s) per ripple order against wheel angle, orders 1..=8.
    pub angle_spectrum: Vec<(f64, f64)>,
    /// Residual amplitude (rad/s) per frequency in time, 0.1..=10 Hz: a peak here that the
    /// angle spectrum lacks is a vibration, not the wheel.
    pub time_spectrum: Vec<(f64, f64)>,
    pub rms_rad_s: f64,
}

/// Everything found about one motor.
#[derive(Debug, Clone, PartialEq)]
pub struct MotorAnalysis {
    /// 0 = motor 1 (left).
    pub motor: usize,
    pub validation: Validation,
    pub baseline: MotorModel,
    pub baseline_fit_percent: f64,
    /// The lab's tangent-method estimate on the first run's steps, where it has steps.
    pub tangent: Option<MotorModel>,
    pub findings: Vec<Finding>,
    pub extended: MotorModel,
    pub terms: Vec<Term>,
    pub extended_fit_percent: f64,
    /// Per held-out run (or the held-out 30 %): baseline and extended fit.
    pub fold_fits: Vec<(f64, f64)>,
    /// Per fold, the models fitted without its test data.
    pub held_out: Vec<HeldOut>,
    pub residuals_before: Residuals,
    pub residuals_after: Residuals,
}

fn param_count(terms: &[Term], runs: usize) -> usize {
    3 + terms
        .iter()
        .map(|t| match t {
            Term::SpeedRipple | Term::TimeRipple => 1 + 2 * runs,
            _ => 1,
        })
        .sum::<usize>()
}

fn bic(m: &MotorModel, terms: &[Term], data: &Data<'_>, runs: usize) -> f64 {
    let (e, n) = sse(m, data, &mut Vec::new());
    let n = n.max(1) as f64;
    n * libm::log((e / n).max(1e-300)) + param_count(terms, runs) as f64 * libm::log(n)
}

/// Validation fit per fold of `terms`, each fold refitted from `full`, with the fold's model.
fn fold_scores(full: &MotorModel, terms: &[Term], folds: &[Fold<'_>]) -> Vec<(f64, MotorModel)> {
    let mut scratch = Vec::new();
    folds
        .iter()
        .map(|f| {
            // Each fold holds out one run of many: its optimum is next to the full fit's, so
            // the warm start needs fewer steps the more folds there are.
            let evals = (FOLD_EVALS * 4 / folds.len().max(1)).clamp(25, FOLD_EVALS);
            let m = fit_model(full, terms, &f.train, evals);
            let (s, seg) = f.test;
            let r = sim::residual(&m, s, seg, true, &mut scratch);
            (fit_percent(&s.speed_rad_s[seg.start..seg.end], &r), m)
        })
        .collect()
}

fn fits(scored: &[(f64, MotorModel)]) -> Vec<f64> {
    scored.iter().map(|x| x.0).collect()
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() { 0.0 } else { v.iter().sum::<f64>() / v.len() as f64 }
}

/// Whether a motor's voltage varies enough in a run to say anything about the motor.
pub fn voltage_varies(voltage_v: &[f64]) -> bool {
    let n = voltage_v.len();
    if n < 50 {
        return false;
    }
    let m = mean(voltage_v);
    let var = voltage_v.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n as f64;
    libm::sqrt(var) > 0.05
}

/// Analyses one motor over its runs (each a [`Series`]); `None` without usable data.
pub fn analyse_motor(motor: usize, runs: &[Series]) -> Option<MotorAnalysis> {
    let kept: Vec<usize> = (0..runs.len()).filter(|&i| voltage_varies(&runs[i].voltage_v)).collect();
    let runs: Vec<Series> = kept.iter().map(|&i| runs[i].clone()).collect();
    if runs.is_empty() {
        return None;
    }
    let (validation, folds) = folds(&runs);
    let all: Vec<(&Series, Segment)> = match validation {
        Validation::LeaveOneRunOut => runs.iter().map(|s| (s, whole(s))).collect(),
        // With one run the selection itself sees only the fitting part.
        Validation::TimeSplit => folds.iter().flat_map(|f| f.train.iter().copied()).collect(),
    };
    // Candidates are ranked on at most four runs (spread over the set), then the chosen one
    // is fitted and judged on everything; the baseline is found the same way.
    let step = all.len().div_ceil(SCREEN_RUNS);
    let sample: Vec<(&Series, Segment)> = all.iter().step_by(step.max(1)).copied().collect();
    let baseline = fit_baseline(&sample);
    let baseline = if sample.len() < all.len() { fit_model(&baseline, &[], &all, FIT_EVALS) } else { baseline };
    let baseline_folds = fold_scores(&baseline, &[], &folds);
    let baseline_scores = fits(&baseline_folds);
    let baseline_fit = mean(&baseline_scores);

    let chosen = select_terms(motor, &baseline, &baseline_folds, &all, &sample, &folds);
    let scores = fits(&chosen.folds);
    let extended_folds = chosen.folds;
    let (terms, model, mut findings) = (chosen.terms, chosen.model, chosen.findings);
    if let Some(q) = quantization_step(&runs) {
        findings.push(quantization_finding(motor, q, mean(&scores)));
    }
    let extended_fit = mean(&scores);
    let fold_fits = baseline_scores.iter().copied().zip(scores.iter().copied()).collect();
    let held_out: Vec<HeldOut> = folds
        .iter()
        .zip(baseline_folds.iter().zip(&extended_folds))
        .map(|(f, (b, e))| HeldOut {
            run: kept[f.run],
            segment: f.test.1,
            baseline: b.1.clone(),
            extended: e.1.clone(),
        })
        .collect();
    let (s0, seg0) = folds.first().map_or((&runs[0], whole(&runs[0])), |f| f.test);
    let (b0, e0) = held_out.first().map_or((&baseline, &model), |h| (&h.baseline, &h.extended));
    Some(MotorAnalysis {
        motor,
        validation,
        residuals_before: residuals(b0, s0, seg0),
        residuals_after: residuals(e0, s0, seg0),
        held_out,
        tangent: runs.iter().find_map(stats::tangent_method),
        baseline,
        baseline_fit_percent: baseline_fit,
        findings,
        extended: model,
        terms,
        extended_fit_percent: extended_fit,
        fold_fits,
    })
}

/// What forward selection settled on: the terms, the model, each fold's refit and score.
struct Chosen {
    terms: Vec<Term>,
    model: MotorModel,
    folds: Vec<(f64, MotorModel)>,
    findings: Vec<Finding>,
}

/// Forward selection from the baseline: each round ranks every remaining term on `sample`,
/// refits the best (or the runner-up) on `all`, and keeps it only if BIC falls by
/// [`BIC_MARGIN`] and most folds fit better.
fn select_terms(
    motor: usize,
    baseline: &MotorModel,
    baseline_folds: &[(f64, MotorModel)],
    all: &Data<'_>,
    sample: &Data<'_>,
    folds: &[Fold<'_>],
) -> Chosen {
    let n_runs = all.len();
    let mut chosen =
        Chosen { terms: Vec::new(), model: baseline.clone(), folds: baseline_folds.to_vec(), findings: Vec::new() };
    let mut current_bic = bic(baseline, &[], all, n_runs);
    while chosen.terms.len() < MAX_TERMS {
        let (terms, model) = (&chosen.terms, &chosen.model);
        let sample_bic = bic(model, terms, sample, sample.len());
        let mut candidates: Vec<(f64, Term, MotorModel)> = Term::ALL
            .iter()
            .filter(|t| !terms.contains(t))
            .filter(|t| **t != Term::DirectionAsymmetry || has_both_directions(all))
            .map(|&t| {
                let mut with: Vec<Term> = terms.clone();
                with.push(t);
                let m = screen(model, t, &with, sample);
                (bic(&m, &with, sample, sample.len()), t, m)
            })
            .filter(|(b, _, _)| *b < sample_bic - BIC_MARGIN)
            .collect();
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
        let scores = fits(&chosen.folds);
        let mut accepted = false;
        // The best by BIC first; a runner-up only if the best fails validation.
        for (_, t, m) in candidates.into_iter().take(2) {
            let mut with = chosen.terms.clone();
            with.push(t);
            let m = fit_model(&m, &with, all, FIT_EVALS);
            let b = bic(&m, &with, all, n_runs);
            // The term itself must carry the gain: a refit can also polish the other
            // parameters, and that alone must not put a name on the data.
            let own = bic(&neutral(&m, t), &chosen.terms, all, n_runs) - b;
            if b >= current_bic - BIC_MARGIN || own < BIC_MARGIN {
                continue;
            }
            let new_folds = fold_scores(&m, &with, folds);
            let new_scores = fits(&new_folds);
            let wins = new_scores.iter().zip(&scores).filter(|(n, o)| n > o).count();
            if 2 * wins > folds.len() {
                let mut f = finding(motor, t, &m, mean(&scores), mean(&new_scores));
                f.statistic = Some(Statistic { delta_bic: b - current_bic, folds_improved: wins, folds: folds.len() });
                chosen.findings.push(f);
                chosen.terms = with;
                chosen.model = m;
                chosen.folds = new_folds;
                current_bic = b;
                accepted = true;
                break;
            }
        }
        if !accepted {
            break;
        }
    }
    chosen
}

/// `m` with term `t` switched off, everything else as fitted.
fn neutral(m: &MotorModel, t: Term) -> MotorModel {
    let mut m = m.clone();
    match t {
        Term::DeadZone => m.threshold_v = 0.0,
        Term::Saturation => m.max_speed_rad_s = f64::INFINITY,
        Term::SpeedRipple => m.ripple = None,
        Term::SecondPole => m.second_pole_s = 0.0,
        Term::GainDrift => m.drift_percent_per_min = 0.0,
        Term::DirectionAsymmetry => m.reverse_gain_ratio = 1.0,
        Term::TimeRipple => m.disturbance = None,
    }
    m
}

fn quantization_finding(motor: usize, step_rad_s: f64, fit: f64) -> Finding {
    Finding {
        effect: "quantization",
        parameters: alloc::vec![("step_rad_s", step_rad_s)],
        evidence: format!(
            "Motor {}'s speeds sit on a lattice of {step_rad_s:.4} rad/s (one encoder count per sample period): \
             below that step no model can follow the measurement.",
            motor + 1
        ),
        fit_before_percent: fit,
        fit_after_percent: fit,
        statistic: None,
    }
}

/// A quick fit of one candidate term. The second pole trades off against the delay, so it
/// starts from a few splits of the baseline's delay and keeps the best.
fn screen(model: &MotorModel, t: Term, with: &[Term], all: &Data<'_>) -> MotorModel {
    let start = with_term(model, t, all);
    if t != Term::SecondPole {
        return fit_model(&start, with, all, SCREEN_EVALS);
    }
    let mut scratch = Vec::new();
    [0.01, 0.03, 0.08]
        .iter()
        .map(|&tau2| {
            let init = MotorModel { second_pole_s: tau2, delay_s: (model.delay_s - tau2).max(0.0), ..start.clone() };
            let m = fit_model(&init, with, all, SCREEN_EVALS);
            (sse(&m, all, &mut scratch).0, m)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map_or(start, |(_, m)| m)
}

fn has_both_directions(data: &Data<'_>) -> bool {
    let any =
        |pred: fn(f64) -> bool| data.iter().any(|(s, seg)| s.voltage_v[seg.start..seg.end].iter().any(|v| pred(*v)));
    any(|v| v > 0.5) && any(|v| v < -0.5)
}

/// The lattice every run's speeds sit on, if they all share one.
fn quantization_step(runs: &[Series]) -> Option<f64> {
    let steps: Vec<f64> = runs.iter().map(|s| stats::lattice_step(&s.speed_rad_s)).collect::<Option<Vec<_>>>()?;
    let q = steps.first().copied()?;
    steps.iter().all(|s| (s - q).abs() < 0.01 * q).then_some(mean(&steps))
}

fn residuals(m: &MotorModel, s: &Series, seg: Segment) -> Residuals {
    let r = sim::residual(m, s, seg, true, &mut Vec::new());
    let n = r.len();
    let bound = stats::bound_99(n);
    let ac = stats::autocorrelation(&r, 25);
    let cc = stats::cross_correlation(&r, &s.voltage_v[seg.start..seg.end], 25);
    let outside = |v: &[f64]| v.iter().filter(|x| x.abs() > bound).count() as f64 / v.len().max(1) as f64;
    let (q, rejects) = stats::ljung_box(&r, 20);
    let part =
        Series::new(s.dt_s, s.voltage_v[seg.start..seg.end].to_vec(), s.speed_rad_s[seg.start..seg.end].to_vec());
    Residuals {
        autocorrelation_outside: outside(ac.get(1..).unwrap_or(&[])),
        cross_correlation_outside: outside(&cc),
        ljung_box_q: q,
        ljung_box_rejects_white: rejects,
        angle_spectrum: stats::angle_spectrum(&part, &r, 8),
        time_spectrum: stats::time_spectrum(s.dt_s, &r, 10.0, 0.1),
        rms_rad_s: libm::sqrt(r.iter().map(|e| e * e).sum::<f64>() / n.max(1) as f64),
    }
}

fn ordinal(order: f64) -> String {
    match libm::round(order) as i64 {
        1 => String::from("once"),
        2 => String::from("twice"),
        n => format!("{n} times"),
    }
}

fn finding(motor: usize, t: Term, m: &MotorModel, before: f64, after: f64) -> Finding {
    let n = motor + 1;
    let (parameters, evidence): (Vec<(&'static str, f64)>, String) = match t {
        Term::DeadZone => (
            alloc::vec![("threshold_v", m.threshold_v)],
            format!(
                "Motor {n} does not move below about {:.2} V, and above it the speed grows faster than the voltage \
                 (static friction): the first-order model predicts motion from the first volt.",
                m.threshold_v
            ),
        ),
        Term::Saturation => (
            alloc::vec![("max_speed_rad_s", m.max_speed_rad_s)],
            format!(
                "Motor {n}'s speed stops rising near {:.1} rad/s however much voltage it gets, where the \
                 first-order model keeps rising in proportion.",
                m.max_speed_rad_s
            ),
        ),
        Term::SpeedRipple => {
            let r = m.ripple.clone().unwrap_or(Ripple { order: 1.0, amplitude_rad_s: 0.0 });
            (
                alloc::vec![("amplitude_rad_s", r.amplitude_rad_s), ("order", libm::round(r.order))],
                format!(
                    "Motor {n}'s speed wobbles by ±{:.2} rad/s {} per wheel revolution, following the wheel's angle \
                     rather than the clock: an eccentric wheel or a rotating unbalance.",
                    r.amplitude_rad_s,
                    ordinal(r.order)
                ),
            )
        }
        Term::SecondPole => (
            alloc::vec![("time_constant_s", m.second_pole_s)],
            format!(
                "Motor {n} starts each step with an S-shaped curve that a first-order model cannot make, \
                 however long its delay: a second lag of about {:.0} ms.",
                m.second_pole_s * 1000.0
            ),
        ),
        Term::GainDrift => (
            alloc::vec![("percent_per_min", m.drift_percent_per_min)],
            format!(
                "Motor {n}'s gain {} by {:.1} % per minute during a run, so the same voltage gives {} speed later \
                 (a sagging battery or a supply mismatch).",
                if m.drift_percent_per_min < 0.0 { "falls" } else { "rises" },
                m.drift_percent_per_min.abs(),
                if m.drift_percent_per_min < 0.0 { "less" } else { "more" }
            ),
        ),
        Term::DirectionAsymmetry => (
            alloc::vec![("reverse_gain_ratio", m.reverse_gain_ratio)],
            format!(
                "Motor {n} in reverse reaches {:.0} % of the speed it reaches forward at the same voltage.",
                m.reverse_gain_ratio * 100.0
            ),
        ),
        Term::TimeRipple => {
            let r = m.disturbance.clone().unwrap_or(Ripple { order: 1.0, amplitude_rad_s: 0.0 });
            (
                alloc::vec![("amplitude_rad_s", r.amplitude_rad_s), ("frequency_hz", r.order)],
                format!(
                    "Motor {n}'s speed ripples by ±{:.2} rad/s at a steady {:.2} Hz whatever the wheel's speed: \
                     not the wheel's eccentricity (that would follow the angle) but something periodic in time.",
                    r.amplitude_rad_s, r.order
                ),
            )
        }
    };
    Finding {
        effect: t.name(),
        parameters,
        evidence,
        fit_before_percent: before,
        fit_after_percent: after,
        statistic: None,
    }
}
