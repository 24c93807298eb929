//! What the models are scored on: folds of held-out data, and the score of a model on them.
//!
//! Runs are the unit of evidence. Samples inside a run are correlated (a wandering load, the
//! ripple, model error), runs are not: so a fold holds out whole runs (or, with a single run,
//! whole blocks of it), every comparison is made per fold, and every interval is a jackknife
//! over folds.

use alloc::vec::Vec;

use super::fit::{Term, fit_near, set_ripple_amplitudes};
use super::sim::{self, MotorModel, Ripple, Segment, Series, fit_percent};

/// Most folds: more runs are grouped (run `i` in fold `i % 4`), so 16 runs cost 4 refits per
/// model, not 16; a delete-a-group jackknife over 4 groups is as honest as over 16 runs.
pub const MAX_FOLDS: usize = 4;
/// A single run is cut into blocks of at least this many samples (10 s), 2 to 4 of them.
const MIN_BLOCK: usize = 1000;
/// Nelder–Mead budget per fold refit (warm started from the fit on all data). The jackknife
/// reads its intervals off these refits, so they must converge, not merely start.
pub const FOLD_EVALS: usize = 160;
/// The fold refit's first simplex, relative to a fit from scratch.
const FOLD_STEP: f64 = 0.25;
/// A held-out part is scored with a fit figure only if its measured speed spreads by this many
/// resolution floors (standard deviation): on a steady state MATLAB's fit compares the model
/// with the noise, and a negative figure would say nothing about the model.
pub const SCORE_SPREAD: f64 = 8.0;

/// How fit figures were obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Validation {
    /// Fitted without a group of runs, scored on it; every run is held out once.
    LeaveRunsOut,
    /// One run cut into blocks: fitted without a block, scored on it.
    LeaveBlockOut,
}

impl Validation {
    pub fn name(self) -> &'static str {
        match self {
            Validation::LeaveRunsOut => "leave-one-run-out",
            Validation::LeaveBlockOut => "leave-one-block-out",
        }
    }
}

/// One fold: what to fit on and what to score on. `test` holds `(run index, run, part)`.
#[derive(Debug, Clone)]
pub struct Fold<'a> {
    pub train: Vec<(&'a Series, Segment)>,
    pub test: Vec<(usize, &'a Series, Segment)>,
}

/// `s` cut into `parts` contiguous segments.
fn cut(s: &Series, parts: usize) -> Vec<Segment> {
    let edge = |b: usize| s.len() * b / parts;
    (0..parts).map(|b| Segment { start: edge(b), end: edge(b + 1) }).collect()
}

/// The folds for `runs`. The units held out are whole runs, or 2–4 blocks of a single run;
/// unit `i` is held out in fold `i % K`, with `K` = min(units, [`MAX_FOLDS`]).
pub fn folds(runs: &[Series]) -> (Validation, Vec<Fold<'_>>) {
    let (validation, per_run) = match runs.len() {
        0 => return (Validation::LeaveBlockOut, Vec::new()),
        1 => (Validation::LeaveBlockOut, (runs[0].len() / MIN_BLOCK).clamp(2, 4)),
        _ => (Validation::LeaveRunsOut, 1),
    };
    let units: Vec<(usize, &Series, Segment)> =
        runs.iter().enumerate().flat_map(|(i, s)| cut(s, per_run).into_iter().map(move |seg| (i, s, seg))).collect();
    let k = units.len().min(MAX_FOLDS);
    let folds = (0..k)
        .map(|g| Fold {
            train: units.iter().enumerate().filter(|(u, _)| u % k != g).map(|(_, &(_, s, seg))| (s, seg)).collect(),
            test: units.iter().enumerate().filter(|(u, _)| u % k == g).map(|(_, &t)| t).collect(),
        })
        .collect();
    (validation, folds)
}

/// A model refitted without one fold's test data, and how it did there.
#[derive(Debug, Clone)]
pub struct FoldScore {
    pub model: MotorModel,
    /// Sum of squared held-out errors and their count.
    pub sse: f64,
    pub n: usize,
    /// MATLAB's fit per held-out part; `None` where the part does not move enough to score.
    pub fits: Vec<Option<f64>>,
}

impl FoldScore {
    pub fn mse(&self) -> f64 {
        self.sse / self.n.max(1) as f64
    }
}

/// Whether a held-out part moves enough (standard deviation ≥ [`SCORE_SPREAD`] floors) for a
/// fit figure to mean anything.
pub fn scoreable(y: &[f64], floor_rad_s: f64) -> bool {
    let n = y.len();
    if n < 20 {
        return false;
    }
    let m = y.iter().sum::<f64>() / n as f64;
    let sd = libm::sqrt(y.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n as f64);
    sd >= SCORE_SPREAD * floor_rad_s
}

/// Each fold's model as it was, with `ripple` added (its amplitude read off the fold's
/// training runs), scored on its held-out data. A wheel-locked ripple is added to a speed the
/// core already predicts: refitting everything else with it would score the refit's noise —
/// three runs' refits move the dead zone and the ceiling by more than the ripple explains —
/// rather than the ripple.
pub fn fold_scores_adding(old: &[FoldScore], ripple: &Ripple, folds: &[Fold<'_>], floor_rad_s: f64) -> Vec<FoldScore> {
    old.iter()
        .zip(folds)
        .map(|(o, f)| {
            let mut model = MotorModel { ripple: Some(ripple.clone()), ..o.model.clone() };
            set_ripple_amplitudes(&mut model, &f.train);
            score(model, f, floor_rad_s)
        })
        .collect()
}

/// `model`, fitted without fold `f`'s test data, scored there.
fn score(model: MotorModel, f: &Fold<'_>, floor_rad_s: f64) -> FoldScore {
    // A model fitted only on parts that hold one level has seen no dynamics (a steady state
    // pins no time constant): its score on a part that moves would judge the split, not the
    // model, so that part gets no figure either.
    let trained_on_motion = f.train.iter().any(|(s, seg)| scoreable(&s.speed_rad_s[seg.start..seg.end], floor_rad_s));
    let mut scratch = Vec::new();
    let (mut sse, mut n, mut fits) = (0.0, 0, Vec::with_capacity(f.test.len()));
    for &(_, s, seg) in &f.test {
        let r = sim::residual(&model, s, seg, true, &mut scratch);
        sse += r.iter().map(|e| e * e).sum::<f64>();
        n += r.len();
        let y = &s.speed_rad_s[seg.start..seg.end];
        fits.push((trained_on_motion && scoreable(y, floor_rad_s)).then(|| fit_percent(y, &r)));
    }
    FoldScore { model, sse, n, fits }
}

/// Each fold refitted from `full` with `terms`, and scored on its held-out data.
pub fn fold_scores(full: &MotorModel, terms: &[Term], folds: &[Fold<'_>], floor_rad_s: f64) -> Vec<FoldScore> {
    folds
        .iter()
        .map(|f| {
            // With many runs a fold leaves out a small share and its optimum is next to the
            // full fit's: fewer steps reach it.
            let evals = (FOLD_EVALS * 6 / (f.train.len() + 3)).clamp(60, FOLD_EVALS);
            score(fit_near(full, terms, &f.train, evals, FOLD_STEP), f, floor_rad_s)
        })
        .collect()
}

/// The mean fit over every scored held-out part; `None` if no part could be scored.
pub fn mean_fit(scores: &[FoldScore]) -> Option<f64> {
    let fits: Vec<f64> = scores.iter().flat_map(|s| s.fits.iter().flatten().copied()).collect();
    (!fits.is_empty()).then(|| fits.iter().sum::<f64>() / fits.len() as f64)
}

/// Run-level comparison of two models' held-out errors: per fold the drop in mean squared
/// error, each fold one observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Improvement {
    /// `√(mean drop in MSE)`: the RMS of what the new model explains that the old did not,
    /// rad/s (0 when it explains nothing on average).
    pub explained_rms_rad_s: f64,
    /// The same less one standard error of the mean drop across folds (the one-standard-error
    /// rule of cross-validation): what the gain is at least, given how the folds disagree.
    pub explained_lower_rms_rad_s: f64,
    /// Folds on which the new model's held-out error is lower.
    pub folds_improved: usize,
    pub folds: usize,
    /// t statistic of the mean drop over its standard error across folds (reported; with 4
    /// folds a t test has little power, so the gate is the jackknife interval instead).
    pub t: f64,
}

pub fn improvement(old: &[FoldScore], new: &[FoldScore]) -> Improvement {
    let d: Vec<f64> = old.iter().zip(new).map(|(o, n)| o.mse() - n.mse()).collect();
    let k = d.len();
    let mean = d.iter().sum::<f64>() / k.max(1) as f64;
    let sd =
        if k > 1 { libm::sqrt(d.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (k - 1) as f64) } else { 0.0 };
    let t = if sd > 0.0 {
        mean / (sd / libm::sqrt(k as f64))
    } else if mean > 0.0 {
        f64::INFINITY
    } else {
        0.0
    };
    let se = if k > 0 { sd / libm::sqrt(k as f64) } else { 0.0 };
    Improvement {
        explained_rms_rad_s: libm::sqrt(mean.max(0.0)),
        explained_lower_rms_rad_s: libm::sqrt((mean - se).max(0.0)),
        folds_improved: d.iter().filter(|x| **x > 0.0).count(),
        folds: k,
        t,
    }
}
