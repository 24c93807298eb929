//! Forward selection of terms, with every test a finding must pass (the rules in the module
//! documentation of [`super`]): evidence counted with the effective sample size, a run-level
//! held-out improvement above the resolution floor, parameters the runs pin down, and
//! intervals that exclude "no effect".

use alloc::boxed::Box;
use alloc::string::String;
use alloc::vec::Vec;

use super::findings::{self, Coverage, Param};
use super::fit::{Data, Term, fit as fit_model, sse, with_term};
use super::folds::{Fold, FoldScore, fold_scores, improvement, mean_fit};
use super::sim::{self, MotorModel, Segment, Series};
use super::stats;
use super::{Finding, Statistic, Undecided};

/// Most terms one motor can collect.
const MAX_TERMS: usize = 5;
/// Candidates tried per round, best BIC first: a look-alike that fails its tests makes way
/// for the next.
const TRIES: usize = 3;
const SCREEN_EVALS: usize = 150;
const FIT_EVALS: usize = 200;

/// The screen's budget: it only ranks candidates on a few runs. With many runs the chosen one
/// is refitted on all of them, which pins it down from a rougher start.
fn screen_evals(runs: usize) -> usize {
    (SCREEN_EVALS * 8 / (runs + 4)).clamp(80, SCREEN_EVALS)
}

/// The budget of a refit on all runs, warm started: many runs pin the optimum near the start
/// (the screen's, on a few of them), so they need fewer steps for the same precision.
pub fn refit_evals(runs: usize) -> usize {
    (FIT_EVALS * 8 / (runs + 4)).clamp(90, FIT_EVALS)
}

/// What the selection works on.
pub struct Context<'a, 'b> {
    pub motor: usize,
    pub all: &'b Data<'a>,
    pub sample: &'b Data<'a>,
    pub folds: &'b [Fold<'a>],
    pub floor_rad_s: f64,
    pub coverage: Coverage,
}

/// What forward selection settled on: the terms, the model, each fold's refit and score.
pub struct Chosen {
    pub terms: Vec<Term>,
    pub model: MotorModel,
    pub folds: Vec<FoldScore>,
    pub findings: Vec<Finding>,
    pub undecided: Vec<Undecided>,
}

/// The parameter count: the core's three, one per term, and a ripple's phase per run.
fn param_count(terms: &[Term], runs: usize) -> usize {
    3 + terms
        .iter()
        .map(|t| match t {
            Term::SpeedRipple => 1 + 2 * runs,
            Term::TimeRipple => 2 + 2 * runs,
            Term::Saturation => 2,
            _ => 1,
        })
        .sum::<usize>()
}

/// BIC with `n` replaced by the effective sample size (`ratio·n`): the log-likelihood of
/// correlated residuals is worth `n_eff` independent samples, not `n`. Two models are compared
/// with the ratio of the *candidate's* residuals: the residuals of a model that misses an
/// effect are correlated by the effect itself (that is not noise), so the model that explains
/// more shows better what the noise is; a term that explains nothing leaves them as they were.
fn bic(m: &MotorModel, terms: &[Term], data: &Data<'_>, ratio: f64) -> f64 {
    let (e, n) = sse(m, data, &mut Vec::new());
    let n = n.max(1) as f64;
    let n_eff = (ratio * n).max(2.0);
    n_eff * libm::log((e / n).max(1e-300)) + param_count(terms, data.len()) as f64 * libm::log(n_eff)
}

/// Effective samples per sample of the model's residuals on `data`.
fn effective_ratio(m: &MotorModel, data: &Data<'_>) -> (f64, f64) {
    let mut scratch = Vec::new();
    let r: Vec<Vec<f64>> = data.iter().map(|(s, seg)| sim::residual(m, s, *seg, false, &mut scratch)).collect();
    let n: usize = r.iter().map(Vec::len).sum();
    let n_eff = stats::effective_samples(&r);
    (n_eff / n.max(1) as f64, n_eff)
}

/// The standard error the residual noise alone puts on the amplitude of a vibration (a ripple
/// at a fixed frequency `f`): `√(2·S(ω)/Σ fade²)`, with `S(ω)` the residuals' spectral density
/// at `ω = 2π·f·dt` — the long-run variance a sine regressor sees, so a wandering load counts
/// only as far as it reaches that frequency. `None` for other terms: a wheel-locked ripple's
/// frequency in time moves with the speed.
pub fn amplitude_se(t: Term, m: &MotorModel, data: &Data<'_>) -> Option<f64> {
    let r = match t {
        Term::TimeRipple => m.disturbance.as_ref()?,
        _ => return None,
    };
    amplitude_se_of(r, m, data)
}

/// The standard error the measurement alone puts on a term's main parameter: a vibration's
/// amplitude ([`amplitude_se`]) or a breakaway voltage ([`breakaway_se`]); `None` for others.
pub fn floor_se(t: Term, m: &MotorModel, data: &Data<'_>) -> Option<f64> {
    match t {
        Term::TimeRipple => amplitude_se(t, m, data),
        Term::DeadZone => breakaway_se(m, data),
        _ => None,
    }
}

/// A breakaway voltage is only located as finely as the voltage moves near it: the median
/// change between samples within the threshold's band (a ramp's increment, a staircase's
/// step), spread uniformly, `step/√12`. However well the model fits, a threshold probed in
/// 0.25 V steps is not known to 0.001 V.
pub fn breakaway_se(m: &MotorModel, data: &Data<'_>) -> Option<f64> {
    let th = m.breakaway_v;
    let band = (0.5 * th).max(0.3);
    let mut steps: Vec<f64> = data
        .iter()
        .flat_map(|(s, seg)| {
            let v = &s.voltage_v;
            (seg.start + 1..seg.end.min(v.len())).filter_map(move |k| {
                let (a, b) = (libm::fabs(v[k - 1]), libm::fabs(v[k]));
                (libm::fabs(b - th) <= band && a != b).then(|| libm::fabs(b - a))
            })
        })
        .collect();
    if steps.is_empty() {
        return None;
    }
    steps.sort_by(f64::total_cmp);
    Some(steps[steps.len() / 2] / libm::sqrt(12.0))
}

fn amplitude_se_of(r: &sim::Ripple, m: &MotorModel, data: &Data<'_>) -> Option<f64> {
    let dt_s = data.first()?.0.dt_s;
    let mut scratch = Vec::new();
    let res: Vec<Vec<f64>> = data.iter().map(|(s, seg)| sim::residual(m, s, *seg, false, &mut scratch)).collect();
    let fade2: f64 =
        data.iter().flat_map(|(s, seg)| s.fade[seg.start..seg.end.min(s.len())].iter().map(|f| f * f)).sum();
    if fade2 <= 0.0 {
        return None;
    }
    let density = stats::spectral_density_at(&res, core::f64::consts::TAU * r.order * dt_s, 100);
    Some(libm::sqrt(2.0 * density / fade2))
}

/// `m` with term `t` switched off, everything else as fitted.
fn neutral(m: &MotorModel, t: Term) -> MotorModel {
    let mut m = m.clone();
    match t {
        Term::DeadZone => {
            m.breakaway_v = 0.0;
            m.friction_braking = 0.0;
        }
        Term::Saturation => m.max_speed_rad_s = f64::INFINITY,
        Term::SpeedRipple => m.ripple = None,
        Term::SecondPole => m.second_pole_s = 0.0,
        Term::GainDrift => m.gain_drift_percent_per_min = 0.0,
        Term::DirectionAsymmetry => m.reverse_gain_ratio = 1.0,
        Term::TimeRipple => m.disturbance = None,
    }
    m
}

/// A quick fit of one candidate term. The second pole trades off against the delay, so it
/// starts from a few splits of the baseline's delay and keeps the best. The dead zone is
/// fitted both ways a turning wheel can meet static friction below its threshold — coasting
/// down, or braked to a stop (Coulomb) — and keeps the one the data prefers: a choice of two
/// shapes, not a free parameter that could bend to anything.
fn screen(model: &MotorModel, t: Term, with: &[Term], data: &Data<'_>, evals: usize) -> MotorModel {
    let start = with_term(model, t, data);
    let starts: Vec<MotorModel> = match t {
        Term::SecondPole => [0.01, 0.03, 0.08]
            .iter()
            .map(|&tau2| MotorModel { second_pole_s: tau2, delay_s: (model.delay_s - tau2).max(0.0), ..start.clone() })
            .collect(),
        Term::DeadZone => [0.0, 1.0].iter().map(|&b| MotorModel { friction_braking: b, ..start.clone() }).collect(),
        _ => return fit_model(&start, with, data, evals),
    };
    let mut scratch = Vec::new();
    starts
        .into_iter()
        .map(|init| {
            let m = fit_model(&init, with, data, evals);
            (sse(&m, data, &mut scratch).0, m)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map_or(start, |(_, m)| m)
}

pub fn undecided_for(t: Term, motor: usize, reason: String, c: &Coverage) -> Undecided {
    Undecided { effect: t.name(), motor, reason, suggestion: findings::suggestion(t, motor + 1, c) }
}

/// What became of one candidate.
enum Verdict {
    Accept(Box<(Finding, MotorModel, Vec<FoldScore>)>),
    /// The term clearly improves the model, but the runs cannot pin its parameters: it stays
    /// in the model (so that the other effects are judged with it) and is reported undecided.
    Nuisance(Box<(String, MotorModel, Vec<FoldScore>)>),
    /// No evidence, or too small to matter.
    Reject,
}

fn round1(x: Option<f64>) -> Option<i64> {
    x.map(|v| libm::round(v * 10.0) as i64)
}

/// RMS of what `better` explains over `worse` on the folds' test parts, both as fitted on
/// everything (ripple phases cross-fitted, as held out): an upper bound, roughly, on the
/// held-out gain.
fn in_sample_gain(worse: &MotorModel, better: &MotorModel, folds: &[Fold<'_>]) -> f64 {
    let test: Vec<(&Series, Segment)> = folds.iter().flat_map(|f| f.test.iter().map(|&(_, s, seg)| (s, seg))).collect();
    explained_as(worse, better, &test, true)
}

/// RMS of what `better` explains over `worse` on `data` (0 if it explains nothing), ripple
/// phases fitted on the data itself.
fn explained(worse: &MotorModel, better: &MotorModel, data: &Data<'_>) -> f64 {
    explained_as(worse, better, data, false)
}

/// [`explained`], with `held_out` scoring ripples as [`sim::residual`] does for held-out data.
fn explained_as(worse: &MotorModel, better: &MotorModel, data: &Data<'_>, held_out: bool) -> f64 {
    let mut scratch = Vec::new();
    let (mut e0, mut e1, mut n) = (0.0, 0.0, 0);
    for (s, seg) in data {
        let r0 = sim::residual(worse, s, *seg, held_out, &mut scratch);
        let r1 = sim::residual(better, s, *seg, held_out, &mut scratch);
        e0 += r0.iter().map(|e| e * e).sum::<f64>();
        e1 += r1.iter().map(|e| e * e).sum::<f64>();
        n += r0.len();
    }
    libm::sqrt(((e0 - e1) / n.max(1) as f64).max(0.0))
}

/// Judges candidate `t` (already screened into `m`) against the current choice. The evidence
/// is run-level: what the term gains on held-out runs, fold by fold, and (in [`finalise`])
/// intervals from the spread of the fold refits; the effective-sample BIC is reported beside.
fn judge(ctx: &Context<'_, '_>, chosen: &Chosen, t: Term, m: MotorModel) -> Verdict {
    let mut with = chosen.terms.clone();
    with.push(t);
    let m = fit_model(&m, &with, ctx.all, refit_evals(ctx.all.len()));
    // The term itself must carry the gain: a refit can also polish the other parameters, and
    // that alone must not put a name on the data.
    if explained(&neutral(&m, t), &m, ctx.all) < ctx.floor_rad_s {
        return Verdict::Reject;
    }
    // A necessary condition first, without refits: the model fitted on everything must gain
    // that much on the folds' test parts, or the honest held-out gain cannot.
    if in_sample_gain(&chosen.model, &m, ctx.folds) < ctx.floor_rad_s {
        return Verdict::Reject;
    }
    let new_folds = fold_scores(&m, &with, ctx.folds, ctx.floor_rad_s);
    let gain = improvement(&chosen.folds, &new_folds);
    let (before, after) = (mean_fit(&chosen.folds), mean_fit(&new_folds));
    let visible = match (round1(before), round1(after)) {
        (Some(b), Some(a)) => a > b,
        _ => true,
    };
    // Big enough to matter: one floor even one standard error below the mean gain (the
    // one-standard-error rule), or two floors on average where the runs disagree on how much
    // (runs excite an effect unevenly; a marginal term cannot reach two floors).
    let big_enough =
        gain.explained_lower_rms_rad_s >= ctx.floor_rad_s || gain.explained_rms_rad_s >= 2.0 * ctx.floor_rad_s;
    if !big_enough || !visible || 2 * gain.folds_improved <= gain.folds {
        return Verdict::Reject;
    }
    let without: Vec<MotorModel> = new_folds.iter().map(|f| f.model.clone()).collect();
    let params: Vec<Param> = findings::parameters(t, &m, &without, floor_se(t, &m, ctx.all));
    if let Some(why) = findings::unpinned(t, &m, &params, &ctx.coverage) {
        return Verdict::Nuisance(Box::new((why, m, new_folds)));
    }
    let (ratio, n_eff) = effective_ratio(&m, ctx.all);
    let finding = Finding {
        effect: t.name(),
        parameters: params.iter().map(|p| (p.name, p.value)).collect(),
        intervals: params.iter().map(|p| (p.name, p.interval)).collect(),
        evidence: findings::evidence(t, ctx.motor, &m, &params, &ctx.coverage),
        fit_before_percent: before,
        fit_after_percent: after,
        statistic: Some(Statistic {
            delta_bic: bic(&m, &with, ctx.all, ratio) - bic(&chosen.model, &chosen.terms, ctx.all, ratio),
            effective_samples: n_eff,
            folds_improved: gain.folds_improved,
            folds: gain.folds,
            t: gain.t,
            explained_rms_rad_s: gain.explained_rms_rad_s,
            floor_rad_s: ctx.floor_rad_s,
        }),
    };
    Verdict::Accept(Box::new((finding, m, new_folds)))
}

/// Forward selection from the baseline: each round ranks every remaining term on the sample,
/// then judges the best few in turn on everything; the first accepted joins the model.
pub fn select_terms(ctx: &Context<'_, '_>, baseline: &MotorModel, baseline_folds: &[FoldScore]) -> Chosen {
    let mut chosen = Chosen {
        terms: Vec::new(),
        model: baseline.clone(),
        folds: baseline_folds.to_vec(),
        findings: Vec::new(),
        undecided: Vec::new(),
    };
    while chosen.terms.len() < MAX_TERMS {
        // Each candidate is ranked by what it explains on the sample, and judged only if
        // that is above the resolution floor.
        let mut candidates: Vec<(f64, Term, MotorModel)> = Term::ALL
            .iter()
            .filter(|t| !chosen.terms.contains(t))
            .map(|&t| {
                let mut with = chosen.terms.clone();
                with.push(t);
                let m = screen(&chosen.model, t, &with, ctx.sample, screen_evals(ctx.all.len()));
                (explained(&chosen.model, &m, ctx.sample), t, m)
            })
            .filter(|(gain, _, _)| *gain >= ctx.floor_rad_s)
            .collect();
        candidates.sort_by(|a, b| b.0.total_cmp(&a.0));
        let mut accepted = false;
        for (_, t, m) in candidates.into_iter().take(TRIES) {
            match judge(ctx, &chosen, t, m) {
                Verdict::Accept(accepted_term) => {
                    let (finding, model, folds) = *accepted_term;
                    chosen.undecided.retain(|u| u.effect != t.name());
                    chosen.findings.push(finding);
                    chosen.terms.push(t);
                    chosen.model = model;
                    chosen.folds = folds;
                    accepted = true;
                    break;
                }
                Verdict::Nuisance(kept) => {
                    let (reason, model, folds) = *kept;
                    chosen.undecided.retain(|u| u.effect != t.name());
                    chosen.undecided.push(undecided_for(t, ctx.motor, reason, &ctx.coverage));
                    chosen.terms.push(t);
                    chosen.model = model;
                    chosen.folds = folds;
                    accepted = true;
                    break;
                }
                Verdict::Reject => {}
            }
        }
        if !accepted {
            break;
        }
    }
    finalise(ctx, &mut chosen);
    chosen
}

/// Why `t` cannot be told from a term the model holds but the runs cannot pin: a dead zone
/// that was only extrapolated shapes the start of each step and the gain in each direction,
/// so a second lag or an asymmetry fitted beside it may be standing in for it.
fn confounded(t: Term, chosen: &Chosen) -> Option<String> {
    let unpinned_dead_zone =
        chosen.terms.contains(&Term::DeadZone) && !chosen.findings.iter().any(|f| f.effect == Term::DeadZone.name());
    (unpinned_dead_zone && matches!(t, Term::SecondPole | Term::DirectionAsymmetry)).then(|| {
        String::from(
            "it may stand in for the dead zone, which these runs cannot pin: both shape the start of each step and the \
             speed reached in each direction",
        )
    })
}

/// Restates every finding on the final model: its parameters were fitted again with every
/// later term, so the values, intervals and sentence are those of the model reported. A term
/// whose parameters the final fit no longer pins down becomes undecided but stays in the
/// model; one whose interval now holds "no effect" becomes undecided and the model is refitted
/// without it.
fn finalise(ctx: &Context<'_, '_>, chosen: &mut Chosen) {
    loop {
        let without: Vec<MotorModel> = chosen.folds.iter().map(|f| f.model.clone()).collect();
        let m = &chosen.model;
        let mut demoted = None;
        let mut restated = Vec::with_capacity(chosen.findings.len());
        for f in &chosen.findings {
            let Some(t) = Term::ALL.iter().copied().find(|t| t.name() == f.effect) else { continue };
            let params = findings::parameters(t, m, &without, floor_se(t, m, ctx.all));
            if let Some(reason) = findings::unpinned(t, m, &params, &ctx.coverage) {
                demoted = Some((t, reason, false));
                break;
            }
            if let Some(reason) = confounded(t, chosen) {
                demoted = Some((t, reason, false));
                break;
            }
            if let Some(p) = params.iter().find(|p| p.holds_neutral()) {
                let reason = alloc::format!(
                    "the runs disagree about it: {} = {:.3}, but its 95 % interval ({:.3} to {:.3}) holds no effect",
                    p.name,
                    p.value,
                    p.interval[0],
                    p.interval[1]
                );
                demoted = Some((t, reason, true));
                break;
            }
            restated.push(Finding {
                parameters: params.iter().map(|p| (p.name, p.value)).collect(),
                intervals: params.iter().map(|p| (p.name, p.interval)).collect(),
                evidence: findings::evidence(t, ctx.motor, m, &params, &ctx.coverage),
                ..f.clone()
            });
        }
        let Some((t, reason, drop)) = demoted else {
            chosen.findings = restated;
            return;
        };
        chosen.findings.retain(|f| f.effect != t.name());
        chosen.undecided.retain(|u| u.effect != t.name());
        chosen.undecided.push(undecided_for(t, ctx.motor, reason, &ctx.coverage));
        if drop {
            chosen.terms.retain(|x| *x != t);
            chosen.model = fit_model(&neutral(&chosen.model, t), &chosen.terms, ctx.all, FIT_EVALS);
            chosen.folds = fold_scores(&chosen.model, &chosen.terms, ctx.folds, ctx.floor_rad_s);
        }
    }
}
