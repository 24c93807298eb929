//! Identification and gap analysis: fit the baseline (first order plus delay) on simulation
//! error, find what it gets wrong, name the cause from a catalogue of effects, add the missing
//! terms, and score every model on data it was not fitted on.
//!
//! Real residuals are correlated (a wandering load, model error), so no 10 ms sample counts
//! as independent evidence: the evidence is run-level. Runs are independent where samples are
//! not, so every test is made per fold of whole held-out runs (or blocks of a single run). A
//! term is named only when all of these hold (see `select`):
//! 1. on held-out data the error falls on most folds (each fold one observation);
//! 2. by more than the measurement can resolve: the RMS of what the term explains there is at
//!    least the floor — the encoder step over √12 combined with the white noise — one standard
//!    error below its mean across folds, or two floors on average; what the term itself carries
//!    with everything else fitted is at least one floor; and the reported fit moves at one
//!    decimal;
//! 3. the runs pin its parameters down (a ceiling the speeds run into, motion both ways for an
//!    asymmetry, a lag longer than a sample period, …);
//! 4. each parameter's 95 % interval — a delete-a-group jackknife over the folds' refits, with
//!    Student's t for the number of folds — excludes the value meaning "no effect".
//!
//! BIC counted with the residuals' effective sample size (`n / (1 + 2Σρ_k)`) is reported
//! beside each finding. Candidates that pass 1–2 but fail 3 or 4 are reported as undecided,
//! with the experiment that would decide them.

extern crate alloc;

pub mod closed_loop;
mod coverage;
mod data;
mod drift;
pub mod experiment;
pub mod findings;
pub mod fit;
pub mod floors;
pub mod folds;
mod select;
pub mod sim;
pub mod stats;
pub mod stepfit;
pub mod stopping;
mod verdicts;

use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;

pub use data::{Finding, HeldOut, MotorAnalysis, Residuals, Statistic, Undecided, worse_than_constant};
pub use findings::Coverage;
pub use fit::Term;
use fit::{fit as fit_model, fit_baseline};
pub use folds::Validation;
use folds::{FoldScore, fold_scores, folds, mean_fit};
pub use sim::{MotorModel, Ripple, Segment, Series, fit_percent};
pub use verdicts::{Considered, Disagreement, Verdict, disagreements};
use verdicts::{considered, one_speed_lookalike};

/// Runs the candidates are ranked on.
const SCREEN_RUNS: usize = 4;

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

fn whole(s: &Series) -> Segment {
    Segment { start: 0, end: s.len() }
}

/// Analyses one motor over its runs (each a [`Series`]); `None` without usable data.
pub fn analyse_motor(motor: usize, runs: &[Series]) -> Option<MotorAnalysis> {
    let kept: Vec<usize> = (0..runs.len()).filter(|&i| voltage_varies(&runs[i].voltage_v)).collect();
    let runs: Vec<Series> = kept.iter().map(|&i| runs[i].clone()).collect();
    if runs.is_empty() {
        return None;
    }
    let (validation, folds) = folds(&runs);
    let all: Vec<(&Series, Segment)> = runs.iter().map(|s| (s, whole(s))).collect();
    // Candidates are ranked on at most four runs (spread over the set), then the chosen one is
    // fitted and judged on everything; the baseline is found the same way.
    let step = all.len().div_ceil(SCREEN_RUNS);
    let sample: Vec<(&Series, Segment)> = all.iter().step_by(step.max(1)).copied().collect();
    let baseline = fit_baseline(&sample);
    let baseline = if sample.len() < all.len() {
        fit_model(&baseline, &[], &all, select::refit_evals(all.len()))
    } else {
        baseline
    };

    let lattice = quantization_step(&runs);
    let base_residuals: Vec<Vec<f64>> =
        all.iter().map(|(s, seg)| sim::residual(&baseline, s, *seg, false, &mut Vec::new())).collect();
    let floor_rad_s = stats::resolution_floor(&base_residuals, lattice.unwrap_or(0.0));
    let effective_samples = stats::effective_samples(&base_residuals);
    let samples: usize = base_residuals.iter().map(Vec::len).sum();
    let coverage = Coverage::of(&runs, floor_rad_s);

    let baseline_folds = fold_scores(&baseline, &[], &folds, floor_rad_s);
    let context =
        select::Context { motor, all: &all, sample: &sample, folds: &folds, floor_rad_s, coverage: coverage.clone() };
    let chosen = select::select_terms(&context, &baseline, &baseline_folds);
    let extended_fit = mean_fit(&chosen.folds);
    let (findings, undecided, considered) = verdicts_of(&context, &runs, &chosen, lattice, extended_fit);
    let (terms, model) = (chosen.terms.clone(), chosen.model.clone());
    let disagreements = disagreements(&runs, floor_rad_s)
        .into_iter()
        .map(|d| Disagreement { runs: d.runs.map(|r| kept[r]), ..d })
        .collect();
    let held_out = held_out_models(&folds, &baseline_folds, &chosen.folds, &kept);
    let fold_fits = fold_fits(&baseline_folds, &chosen.folds);
    let baseline_fit = mean_fit(&baseline_folds);
    let baseline_in_sample = in_sample_fit(&baseline, &all, floor_rad_s);
    let extended_in_sample = in_sample_fit(&model, &all, floor_rad_s);
    let unscored = baseline_fit.is_none().then(|| unscored(&folds, floor_rad_s, baseline_in_sample));
    let fit_gap = fit_gap(baseline_fit, baseline_in_sample, validation);
    let (s0, seg0) = folds.first().and_then(|f| f.test.first()).map_or((&runs[0], whole(&runs[0])), |t| (t.1, t.2));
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
        undecided,
        considered,
        disagreements,
        extended: model,
        terms,
        extended_fit_percent: extended_fit,
        unscored,
        baseline_in_sample_percent: baseline_in_sample,
        extended_in_sample_percent: extended_in_sample,
        fit_gap,
        fold_fits,
        floor_rad_s,
        effective_samples,
        samples,
    })
}

/// The findings (the lattice and the one-speed look-alike among them), the undecided and every
/// effect's verdict. The undecided are exactly the effects whose verdict is undecided (a
/// borderline rejection among them), so the list and the verdicts can never disagree.
fn verdicts_of(
    ctx: &select::Context<'_, '_>,
    runs: &[Series],
    chosen: &select::Chosen,
    lattice: Option<f64>,
    extended_fit: Option<f64>,
) -> (Vec<Finding>, Vec<Undecided>, Vec<Considered>) {
    let (motor, coverage) = (ctx.motor, &ctx.coverage);
    let (mut findings, mut undecided) = (chosen.findings.clone(), chosen.undecided.clone());
    if let Some(q) = lattice {
        findings.push(quantization_finding(motor, q, extended_fit));
    }
    one_speed_lookalike(motor, runs, &mut findings, &mut undecided);
    verdicts::not_followed(motor, extended_fit, &mut findings, &mut undecided, coverage);
    // The step's tail is not a creep: five time constants of the fitted model are skipped.
    let settle_s = (5.0 * chosen.model.time_constant_s).clamp(1.0, 3.0);
    drift::one_drift(motor, runs, (ctx.floor_rad_s, settle_s), &mut findings, &mut undecided, coverage);
    if !chosen.terms.contains(&Term::DirectionAsymmetry)
        && !coverage.both_directions()
        && !undecided.iter().any(|u| u.effect == Term::DirectionAsymmetry.name())
    {
        undecided.push(verdicts::undecided_for(
            Term::DirectionAsymmetry,
            motor,
            findings::unpinned(Term::DirectionAsymmetry, &chosen.model, coverage).unwrap_or_default(),
            coverage,
        ));
    }
    let (coast, coast_verdict) = stopping::verdict(motor, runs, chosen.model.delay_s, ctx.floor_rad_s);
    findings.extend(coast);
    let mut considered = considered(motor, &findings, &undecided, &chosen.rejected, coverage, ctx.floor_rad_s);
    considered.push(coast_verdict);
    let undecided = considered
        .iter()
        .filter(|c| c.verdict == Verdict::Undecided)
        .map(|c| Undecided {
            effect: c.effect,
            motor,
            reason: c.reason.clone(),
            suggestion: c.suggestion.clone().unwrap_or_default(),
        })
        .collect();
    (findings, undecided, considered)
}

/// Why no held-out part was scored.
fn unscored(folds: &[folds::Fold<'_>], floor_rad_s: f64, baseline_in_sample: Option<f64>) -> String {
    let moving_test = folds
        .iter()
        .flat_map(|f| &f.test)
        .any(|&(_, s, seg)| folds::scoreable(&s.speed_rad_s[seg.start..seg.end], floor_rad_s));
    let in_sample_note = baseline_in_sample
        .map_or(String::new(), |b| format!("; fitted on all of it, the baseline follows it at {b:.1} % in-sample"));
    if moving_test {
        format!(
            "no held-out part can be scored: the part that moves (the start of the run) was predicted by models \
             fitted only on parts that hold one level, which pin no time constant, so a held-out figure would judge \
             the split, not the model{in_sample_note}"
        )
    } else {
        format!(
            "no held-out part moves enough to score a model (a steady state or a single level): the fit figures are \
             left out, the findings rest on the held-out error{in_sample_note}"
        )
    }
}

/// Points by which a held-out figure may fall short of the in-sample one before it is explained.
const FIT_GAP_POINTS: f64 = 15.0;

/// MATLAB's fit of `m` on each run that moves enough to score, fitted there (ripple phases
/// included), averaged.
fn in_sample_fit(m: &MotorModel, all: &[(&Series, Segment)], floor_rad_s: f64) -> Option<f64> {
    let fits: Vec<f64> = all
        .iter()
        .filter(|(s, seg)| folds::scoreable(&s.speed_rad_s[seg.start..seg.end], floor_rad_s))
        .map(|(s, seg)| {
            fit_percent(&s.speed_rad_s[seg.start..seg.end], &sim::residual(m, s, *seg, false, &mut Vec::new()))
        })
        .collect();
    (!fits.is_empty()).then(|| mean(&fits))
}

/// The sentence a held-out figure far below the in-sample one needs: the same model, scored
/// on what it was not fitted on, does worse because the parts differ.
fn fit_gap(held_out: Option<f64>, in_sample: Option<f64>, validation: Validation) -> Option<String> {
    let (h, i) = (held_out?, in_sample?);
    (h < i - FIT_GAP_POINTS).then(|| match validation {
        Validation::LeaveBlockOut => format!(
            "held out, the baseline fits {h:.1} % against {i:.1} % in-sample: each block was predicted by a model \
             fitted on the other blocks of the same run, which hold other levels or none of its start-up, so the \
             held-out figure says how far the model carries, the in-sample one how well it can follow"
        ),
        Validation::LeaveRunsOut => format!(
            "held out, the baseline fits {h:.1} % against {i:.1} % in-sample: each run was predicted by a model fitted \
             on the others, at other levels, so the linear model's error between levels shows there, not in-sample"
        ),
    })
}

/// Per held-out part, the baseline and extended models of its fold.
fn held_out_models(
    folds: &[folds::Fold<'_>],
    baseline: &[FoldScore],
    extended: &[FoldScore],
    kept: &[usize],
) -> Vec<HeldOut> {
    folds
        .iter()
        .zip(baseline.iter().zip(extended))
        .flat_map(|(f, (b, e))| {
            f.test.iter().map(move |&(run, _, segment)| HeldOut {
                run: kept[run],
                segment,
                baseline: b.model.clone(),
                extended: e.model.clone(),
            })
        })
        .collect()
}

fn fold_fits(baseline: &[FoldScore], extended: &[FoldScore]) -> Vec<(Option<f64>, Option<f64>)> {
    baseline.iter().zip(extended).flat_map(|(b, e)| b.fits.iter().copied().zip(e.fits.iter().copied())).collect()
}

fn quantization_finding(motor: usize, step_rad_s: f64, fit: Option<f64>) -> Finding {
    Finding {
        effect: "quantization",
        parameters: alloc::vec![("step_rad_s", step_rad_s)],
        intervals: alloc::vec![("step_rad_s", [step_rad_s * 0.99, step_rad_s * 1.01])],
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
