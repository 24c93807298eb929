//! Forward selection of terms, with every test a finding must pass (the rules in the module
//! documentation of [`super`]): evidence counted with the effective sample size, a run-level
//! held-out improvement above the resolution floor, parameters the runs pin down, and
//! intervals that exclude "no effect".

use crate::verdicts::undecided_for;
use alloc::string::String;
use alloc::vec::Vec;

use super::findings::{self, Coverage, Param};
use super::fit::{Data, Term, fit as fit_model, sse, with_term};
use super::floors::{floor_se, wheel_ripple_se};
use super::folds::{Fold, FoldScore, fold_scores, fold_scores_adding, improvement, mean_fit};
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
    /// Why each term left out of the model was: the last test it failed, with what it explained.
    pub rejected: Vec<(Term, Rejection)>,
}

/// The test a term failed, and by how much: what "not seen" says.
#[derive(Debug, Clone, PartialEq)]
pub struct Rejection {
    /// What the term explained where it failed, rad/s RMS, against `floor_rad_s`.
    pub explained_rms_rad_s: f64,
    pub floor_rad_s: f64,
    pub reason: String,
    /// Fitted on the runs it explained more than the floor, but not on held-out data: too close
    /// to the resolution to say it is absent.
    pub borderline: bool,
    /// It failed on held-out data (rather than explaining nothing on the runs it was fitted on).
    pub held_out: bool,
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

/// A term's parameters with their intervals as reported. A breakaway extrapolated from steady
/// levels above it (no voltage dwells near it) is not probed by voltage steps, so the step
/// floor does not apply; its interval is widened by the extrapolation instead
/// ([`findings::extrapolated_breakaway`]) and never reaches above the lowest voltage at which
/// the wheel turned steadily (plus what a PI's voltage swing there allows).
fn params_of(t: Term, m: &MotorModel, without: &[MotorModel], ctx: &Context<'_, '_>) -> Vec<Param> {
    let extrapolated = (t == Term::DeadZone).then(|| findings::extrapolated_breakaway(m.breakaway_v, &ctx.coverage));
    match extrapolated.flatten() {
        Some((half_width_v, lowest_v)) => findings::parameters(t, m, without, None)
            .into_iter()
            .map(|mut p| {
                let [lo, hi] = p.interval;
                p.interval = [lo.min(p.value - half_width_v), hi.max(p.value + half_width_v).min(lowest_v)];
                p
            })
            .collect(),
        None => {
            let mut params = findings::parameters(t, m, without, floor_se(t, m, ctx.all));
            // A ceiling is reported where the speeds were measured to level off, beside the knee.
            if t == Term::Saturation {
                params.extend(ctx.coverage.level_off());
            }
            params
        }
    }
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

/// A quick fit of one candidate (one term, or the static curve's pair). The second pole trades
/// off against the delay, so it starts from a few splits of the baseline's delay and keeps the
/// best. The dead zone is fitted both ways a turning wheel can meet static friction below its
/// threshold — coasting down, or braked to a stop (Coulomb) — and keeps the one the data
/// prefers: a choice of two shapes, not a free parameter that could bend to anything.
fn screen(model: &MotorModel, group: &[Term], with: &[Term], data: &Data<'_>, evals: usize) -> MotorModel {
    let start = group.iter().fold(model.clone(), |m, &t| with_term(&m, t, data));
    let starts: Vec<MotorModel> = if group.contains(&Term::SecondPole) {
        [0.01, 0.03, 0.08]
            .iter()
            .map(|&tau2| MotorModel { second_pole_s: tau2, delay_s: (model.delay_s - tau2).max(0.0), ..start.clone() })
            .collect()
    } else if group.contains(&Term::DeadZone) {
        [0.0, 1.0].iter().map(|&b| MotorModel { friction_braking: b, ..start.clone() }).collect()
    } else {
        return fit_model(&start, with, data, evals);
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

/// What became of one candidate: the terms it adds to the model, with a finding for each the
/// runs pin down and a reason for each they cannot. A term that clearly improves the model but
/// whose parameters the runs cannot pin stays in the model (so that the other effects are
/// judged with it) and is reported undecided.
struct Accepted {
    findings: Vec<Finding>,
    nuisances: Vec<(Term, String)>,
    model: MotorModel,
    folds: Vec<FoldScore>,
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

/// What term `t` itself carries in `m`: what switching it off, everything else kept as
/// fitted, loses. This, not what a refit gained, is what a finding says the term explains.
fn carried(m: &MotorModel, t: Term, data: &Data<'_>) -> f64 {
    explained(&neutral(m, t), m, data)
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

/// The floor a group's gain is held to: the measurement's resolution, except for a ripple
/// locked to the wheel's angle alone. That is one frequency per run, and averaging over many
/// revolutions sees it below one encoder step (the lab saw ±0.06 rad/s on motor 2, under the
/// 0.047 rad/s RMS the encoder's counts resolve per sample): its floor is what four standard
/// errors of its amplitude would explain — the noise at the wheel's frequency in each run,
/// [`wheel_ripple_se`] — but never below half the resolution, so a ripple a student could not
/// see in any plot is still not named.
fn group_floor(ctx: &Context<'_, '_>, group: &[Term], m: &MotorModel) -> f64 {
    match group {
        [Term::SpeedRipple] => match wheel_ripple_se(m, ctx.all) {
            Some(se) => (4.0 * se / core::f64::consts::SQRT_2).clamp(0.5 * ctx.floor_rad_s, ctx.floor_rad_s),
            None => ctx.floor_rad_s,
        },
        _ => ctx.floor_rad_s,
    }
}

/// Judges candidate `group` (already screened into `m`) against the current choice. The
/// evidence is run-level: what the group gains on held-out runs, fold by fold, and (in
/// [`finalise`]) intervals from the spread of the fold refits; the effective-sample BIC is
/// reported beside. Every term of a group must carry the floor itself.
fn judge(ctx: &Context<'_, '_>, chosen: &Chosen, group: &[Term], m: MotorModel) -> Result<Accepted, Rejection> {
    let mut with = chosen.terms.clone();
    with.extend_from_slice(group);
    let m = fit_model(&m, &with, ctx.all, refit_evals(ctx.all.len()));
    // The term itself must carry the gain: a refit can also polish the other parameters, and
    // that alone must not put a name on the data.
    let floor = group_floor(ctx, group, &m);
    // Failing a held-out test while explaining at least half the floor there is too close to
    // the resolution to call the effect absent.
    let reject = |explained: f64, reason: String, held_out: bool| {
        let borderline = held_out && explained >= 0.5 * floor;
        Err(Rejection { explained_rms_rad_s: explained, floor_rad_s: floor, reason, borderline, held_out })
    };
    // What each term carries as first fitted; the finding reports it for the model kept.
    let carries: Vec<f64> = group.iter().map(|&t| carried(&m, t, ctx.all)).collect();
    let least = carries.iter().copied().fold(f64::INFINITY, f64::min);
    if least < floor {
        return reject(
            least,
            alloc::format!(
                "fitted with the rest, the term itself carries {least:.3} rad/s RMS, below the floor of {floor:.3}"
            ),
            false,
        );
    }
    // A necessary condition first, without refits: the model fitted on everything must gain
    // that much on the folds' test parts, or the honest held-out gain cannot.
    let cross = in_sample_gain(&chosen.model, &m, ctx.folds);
    if cross < floor {
        return reject(
            cross,
            alloc::format!(
                "on the held-out parts (ripple phases read off the other half of each) it explains {cross:.3} rad/s \
                 RMS, below the floor of {floor:.3}"
            ),
            true,
        );
    }
    let new_folds = match (group, &m.ripple) {
        ([Term::SpeedRipple], Some(r)) => fold_scores_adding(&chosen.folds, r, ctx.folds, ctx.floor_rad_s),
        _ => fold_scores(&m, &with, ctx.folds, ctx.floor_rad_s),
    };
    let gain = improvement(&chosen.folds, &new_folds);
    let (before, after) = (mean_fit(&chosen.folds), mean_fit(&new_folds));
    let visible = visible_change(&chosen.folds, &new_folds);
    // Big enough to matter: one floor even one standard error below the mean gain (the
    // one-standard-error rule), or two floors on average where the runs disagree on how much
    // (runs excite an effect unevenly; a marginal term cannot reach two floors).
    let big_enough = gain.explained_lower_rms_rad_s >= floor || gain.explained_rms_rad_s >= 2.0 * floor;
    // A wheel-locked ripple below the resolution can pass the cross-fitted test (each half of
    // every run predicts the other's) yet carry from run to run too weakly to move a fit:
    // its amplitude differs between runs (motor 2's in the lab's runs: ±0.13 at 3 rad/s,
    // ±0.06 at 9 and 12). Held-out runs must still gain on most folds, by half its floor.
    let seen_by_averaging =
        matches!(group, [Term::SpeedRipple]) && cross >= floor && gain.explained_rms_rad_s >= 0.5 * floor;
    let shown = seen_by_averaging || (big_enough && visible);
    if !shown || 2 * gain.folds_improved <= gain.folds {
        return reject(
            gain.explained_rms_rad_s,
            alloc::format!(
                "on the held-out parts, by models fitted without them, it explains {:.3} rad/s RMS ({:.3} one \
                 standard error down), better on {}/{} folds, fit {} -> {}: needed the floor of {floor:.3} on most \
                 folds and a visible change of fit",
                gain.explained_rms_rad_s,
                gain.explained_lower_rms_rad_s,
                gain.folds_improved,
                gain.folds,
                before.map_or_else(|| String::from("not scored"), |v| alloc::format!("{v:.1} %")),
                after.map_or_else(|| String::from("not scored"), |v| alloc::format!("{v:.1} %")),
            ),
            true,
        );
    }
    let without: Vec<MotorModel> = new_folds.iter().map(|f| f.model.clone()).collect();
    let (ratio, n_eff) = effective_ratio(&m, ctx.all);
    let delta_bic = bic(&m, &with, ctx.all, ratio) - bic(&chosen.model, &chosen.terms, ctx.all, ratio);
    let statistic = Statistic {
        delta_bic,
        effective_samples: n_eff,
        folds_improved: gain.folds_improved,
        folds: gain.folds,
        t: gain.t,
        explained_rms_rad_s: 0.0,
        floor_rad_s: floor,
    };
    let mut accepted = Accepted { findings: Vec::new(), nuisances: Vec::new(), model: m, folds: new_folds };
    for (&t, &explained_rms_rad_s) in group.iter().zip(&carries) {
        let m = &accepted.model;
        if let Some(why) = findings::unpinned(t, m, &ctx.coverage) {
            accepted.nuisances.push((t, why));
            continue;
        }
        let statistic = Statistic { explained_rms_rad_s, ..statistic };
        accepted.findings.push(finding(ctx, t, m, &without, (before, after), statistic));
    }
    Ok(accepted)
}

/// Whether a student sees the change: the mean fit rises at one decimal, or the fit of most
/// scored held-out parts does. A mean alone can fall by one part's loss — a run at a low level
/// has a small spread, so a ripple slightly too large for it costs that run points that the
/// runs where it is right do not give back.
fn visible_change(old: &[FoldScore], new: &[FoldScore]) -> bool {
    let pairs: Vec<(i64, i64)> = old
        .iter()
        .zip(new)
        .flat_map(|(o, n)| o.fits.iter().zip(&n.fits))
        .filter_map(|(o, n)| Some((round1(*o)?, round1(*n)?)))
        .collect();
    let most_parts = 2 * pairs.iter().filter(|(o, n)| n > o).count() > pairs.len();
    match (round1(mean_fit(old)), round1(mean_fit(new))) {
        (Some(b), Some(a)) => a > b || most_parts,
        _ => true,
    }
}

/// The finding for an accepted term `t` of model `m`: its parameters with intervals from the
/// fold refits (`without`), its evidence in words, the fit before and after.
fn finding(
    ctx: &Context<'_, '_>,
    t: Term,
    m: &MotorModel,
    without: &[MotorModel],
    (before, after): (Option<f64>, Option<f64>),
    statistic: Statistic,
) -> Finding {
    let params: Vec<Param> = params_of(t, m, without, ctx);
    Finding {
        effect: t.name(),
        parameters: params.iter().map(|p| (p.name, p.value)).collect(),
        intervals: params.iter().map(|p| (p.name, p.interval)).collect(),
        evidence: findings::evidence(t, ctx.motor, m, &params, &ctx.coverage),
        fit_before_percent: before,
        fit_after_percent: after,
        statistic: Some(statistic),
    }
}

/// The candidates of one round: every remaining term alone, and the static curve's pair (dead
/// zone and ceiling) while neither is in. The pair is needed on real motors: steps at a few
/// levels through a curve that starts late and levels off are fitted worse by either term
/// alone than by a straight line — a dead zone alone steepens the line and overshoots the
/// highest level, a ceiling alone cannot lift the lowest — so one at a time neither is ever
/// taken, though together they explain most of what the line misses.
fn groups(chosen: &[Term]) -> Vec<Vec<Term>> {
    let mut g: Vec<Vec<Term>> = Term::ALL.iter().filter(|t| !chosen.contains(t)).map(|&t| alloc::vec![t]).collect();
    if !chosen.contains(&Term::DeadZone) && !chosen.contains(&Term::Saturation) {
        g.push(alloc::vec![Term::DeadZone, Term::Saturation]);
    }
    g
}

/// Forward selection from the baseline: each round ranks every remaining candidate on the
/// sample, then judges the best few in turn on everything; the first accepted joins the model.
/// A pair is ranked only by what its second term adds over the better of its two alone, so
/// that it never outranks a single term it merely contains.
pub fn select_terms(ctx: &Context<'_, '_>, baseline: &MotorModel, baseline_folds: &[FoldScore]) -> Chosen {
    let mut chosen = Chosen {
        terms: Vec::new(),
        model: baseline.clone(),
        folds: baseline_folds.to_vec(),
        findings: Vec::new(),
        undecided: Vec::new(),
        rejected: Vec::new(),
    };
    while chosen.terms.len() < MAX_TERMS {
        // Each candidate is ranked by what it explains on the sample, and judged only if
        // that is above the resolution floor.
        let screened: Vec<(f64, Vec<Term>, MotorModel)> = groups(&chosen.terms)
            .into_iter()
            .map(|group| {
                let mut with = chosen.terms.clone();
                with.extend_from_slice(&group);
                let m = screen(&chosen.model, &group, &with, ctx.sample, screen_evals(ctx.all.len()));
                (explained(&chosen.model, &m, ctx.sample), group, m)
            })
            .collect();
        let alone = |t: Term| screened.iter().find(|(_, g, _)| g[..] == [t]).map_or(0.0, |c| c.0);
        let mut candidates: Vec<(f64, Vec<Term>, MotorModel)> = screened
            .iter()
            .filter(|(gain, group, _)| {
                let best_alone = group.iter().map(|&t| alone(t)).fold(0.0, f64::max);
                let more = libm::sqrt((gain * gain - best_alone * best_alone).max(0.0));
                *gain >= ctx.floor_rad_s && (group.len() == 1 || more >= ctx.floor_rad_s)
            })
            .cloned()
            .collect();
        candidates.sort_by(|a, b| b.0.total_cmp(&a.0));
        let floor = ctx.floor_rad_s;
        chosen.rejected = screened
            .iter()
            .filter_map(|(gain, group, _)| match group[..] {
                [t] => Some((
                    t,
                    Rejection {
                        explained_rms_rad_s: *gain,
                        floor_rad_s: floor,
                        borderline: *gain >= floor,
                        held_out: false,
                        reason: if *gain < floor {
                            alloc::format!(
                                "fitted on the runs, it explains {gain:.3} rad/s RMS, below the floor of {floor:.3}"
                            )
                        } else {
                            alloc::format!(
                                "fitted on the runs, it explains {gain:.3} rad/s RMS (floor {floor:.3}), but {TRIES} \
                             stronger candidates failed on held-out data before it and it was not tested there"
                            )
                        },
                    },
                )),
                _ => None,
            })
            .collect();
        let mut accepted = false;
        for (_, group, m) in candidates.into_iter().take(TRIES) {
            let a = match judge(ctx, &chosen, &group, m) {
                Ok(a) => a,
                Err(why) => {
                    for t in &group {
                        if let Some(r) = chosen.rejected.iter_mut().find(|r| r.0 == *t) {
                            r.1 = why.clone();
                        }
                    }
                    continue;
                }
            };
            for &t in &group {
                chosen.undecided.retain(|u| u.effect != t.name());
            }
            for (t, reason) in a.nuisances {
                chosen.undecided.push(undecided_for(t, ctx.motor, reason, &ctx.coverage));
            }
            chosen.findings.extend(a.findings);
            chosen.terms.extend_from_slice(&group);
            chosen.model = a.model;
            chosen.folds = a.folds;
            accepted = true;
            break;
        }
        if !accepted {
            break;
        }
    }
    if chosen.terms.len() >= MAX_TERMS {
        for (_, r) in &mut chosen.rejected {
            r.reason =
                alloc::format!("not tried: the model already holds the most terms one motor may have ({MAX_TERMS})");
        }
    }
    chosen.rejected.retain(|(t, _)| !chosen.terms.contains(t));
    finalise(ctx, &mut chosen);
    chosen
}

/// Why `t` cannot be told from a dead zone the model holds but the runs do not observe: a
/// threshold that was only extrapolated (or not pinned at all) shapes the start of each step
/// and the gain in each direction, so a second lag or an asymmetry fitted beside it may be
/// standing in for its error — under a PI, whose swing blurs the threshold, a 30 ms "second
/// lag" appeared beside an extrapolated dead zone on a plant that has none.
fn confounded(t: Term, chosen: &Chosen, coverage: &Coverage) -> Option<String> {
    let observed = chosen.findings.iter().any(|f| f.effect == Term::DeadZone.name())
        && coverage.dwells_around(chosen.model.breakaway_v);
    let unobserved_dead_zone = chosen.terms.contains(&Term::DeadZone) && !observed;
    (unobserved_dead_zone && matches!(t, Term::SecondPole | Term::DirectionAsymmetry)).then(|| {
        String::from(
            "it may stand in for the dead zone, whose threshold these runs do not observe (no voltage dwells near \
             it): both shape the start of each step and the speed reached in each direction",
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
            let params = params_of(t, m, &without, ctx);
            if let Some(reason) = findings::unpinned(t, m, &ctx.coverage) {
                demoted = Some((t, reason, false));
                break;
            }
            if let Some(reason) = confounded(t, chosen, &ctx.coverage) {
                demoted = Some((t, reason, false));
                break;
            }
            if let Some(p) = params.iter().find(|p| p.holds_neutral()) {
                // An extrapolated threshold whose interval reaches 0 is not one the runs
                // disagree about: the levels want it, but they lie too far above it (or a PI's
                // swing blurs it). It stays in the model, undecided.
                let extrapolated =
                    t == Term::DeadZone && findings::extrapolated_breakaway(m.breakaway_v, &ctx.coverage).is_some();
                let reason = if extrapolated {
                    alloc::format!(
                        "extrapolated from steady levels well above it (or blurred by a PI's voltage swing), its \
                         95 % interval ({:.2} to {:.2} V) reaches no threshold at all",
                        p.interval[0],
                        p.interval[1]
                    )
                } else {
                    alloc::format!(
                        "the runs disagree about it: {} = {:.3}, but its 95 % interval ({:.3} to {:.3}) holds no effect",
                        p.name,
                        p.value,
                        p.interval[0],
                        p.interval[1]
                    )
                };
                demoted = Some((t, reason, !extrapolated));
                break;
            }
            // Refitted with every later term, the term must still carry the floor itself: a
            // ripple whose amplitude the final fit took to nothing is no finding.
            let carries = carried(m, t, ctx.all);
            let floor = group_floor(ctx, &[t], m);
            if carries < floor {
                let reason = alloc::format!(
                    "refitted with every other term, it carries {carries:.3} rad/s RMS itself, below the floor of {floor:.3}"
                );
                demoted = Some((t, reason, true));
                break;
            }
            // What the term explains in the model reported: switched off there, all else kept.
            let statistic = f.statistic.map(|s| Statistic { explained_rms_rad_s: carries, ..s });
            restated.push(Finding {
                statistic,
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
