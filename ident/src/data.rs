//! ident's plain data, at the bottom of the crate: what an analysis of one motor found (the
//! findings with their evidence, the undecided with the experiment that would decide them, the
//! residual diagnostics) and the models behind it. The machinery above (`select`, `verdicts`,
//! `findings`) makes these; the station and the faces read them.

use alloc::string::String;
use alloc::vec::Vec;

use crate::fit::Term;
use crate::folds::Validation;
use crate::sim::{MotorModel, Segment};
use crate::verdicts::{Considered, Disagreement};

/// The models fitted without one held-out part, and where that part is: for scoring anything
/// else (the closed loop, the residuals) on data the models did not see.
#[derive(Debug, Clone, PartialEq)]
pub struct HeldOut {
    /// Index into the runs given to [`analyse_motor`].
    pub run: usize,
    pub segment: Segment,
    pub baseline: MotorModel,
    pub extended: MotorModel,
}

/// A named effect with its parameters, their intervals, evidence, and the validation fit it
/// was worth.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// Catalogue name (`dead_zone`, …, `quantization`; `periodic_disturbance` for the look-alike).
    pub effect: &'static str,
    pub parameters: Vec<(&'static str, f64)>,
    /// 95 % interval of each parameter, in the order of `parameters`.
    pub intervals: Vec<(&'static str, [f64; 2])>,
    /// One plain sentence, with the interval.
    pub evidence: String,
    /// Held-out fit without and with the term; `None` where no held-out part moves enough to score.
    pub fit_before_percent: Option<f64>,
    pub fit_after_percent: Option<f64>,
    /// Why the term was accepted. `None` for quantization, which is read off the data.
    pub statistic: Option<Statistic>,
}

/// The evidence behind a finding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Statistic {
    /// How far the term lowered BIC counted with the effective sample size.
    pub delta_bic: f64,
    /// The effective sample size of the residuals the BIC was counted with.
    pub effective_samples: f64,
    pub folds_improved: usize,
    pub folds: usize,
    /// One-sided t of the held-out improvement across folds.
    pub t: f64,
    /// RMS of what the term explains on held-out data, and the resolution floor it beat.
    pub explained_rms_rad_s: f64,
    pub floor_rad_s: f64,
}

/// An effect the runs could neither confirm nor rule out, and what would decide it.
#[derive(Debug, Clone, PartialEq)]
pub struct Undecided {
    pub effect: &'static str,
    /// 0 = motor 1 (left).
    pub motor: usize,
    pub reason: String,
    pub suggestion: String,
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
    /// Mean held-out fit; `None` when no held-out part moves enough to be scored.
    pub baseline_fit_percent: Option<f64>,
    /// The lab's tangent-method estimate on the first run's steps, where it has steps.
    pub tangent: Option<MotorModel>,
    pub findings: Vec<Finding>,
    pub undecided: Vec<Undecided>,
    /// Every effect of the catalogue (and the look-alike vibration) with its verdict.
    pub considered: Vec<Considered>,
    /// Runs that held the same voltage and settled at clearly different speeds: the robot
    /// changed between them (battery, load, another session), which no single model fits.
    pub disagreements: Vec<Disagreement>,
    pub extended: MotorModel,
    pub terms: Vec<Term>,
    pub extended_fit_percent: Option<f64>,
    /// Why there is no fit figure, when there is none.
    pub unscored: Option<String>,
    /// The same models' fit on the data they were fitted on (mean over the runs that move
    /// enough to score): the figure a least-squares fit in MATLAB or SciPy shows. Reported
    /// beside the held-out figure, never instead of it.
    pub baseline_in_sample_percent: Option<f64>,
    pub extended_in_sample_percent: Option<f64>,
    /// Why the held-out figure is well below the in-sample one, when it is.
    pub fit_gap: Option<String>,
    /// Per held-out part: baseline and extended fit (`None`: not scored).
    pub fold_fits: Vec<(Option<f64>, Option<f64>)>,
    /// Per held-out part, the models fitted without it.
    pub held_out: Vec<HeldOut>,
    /// The smallest RMS speed error the measurement resolves, rad/s.
    pub floor_rad_s: f64,
    /// What the baseline's residuals are worth in independent samples, and how many there are.
    pub effective_samples: f64,
    pub samples: usize,
    pub residuals_before: Residuals,
    pub residuals_after: Residuals,
}

/// A fit figure that says the model follows the motor worse than a constant would (a negative
/// fit): what it designs or predicts is for another motor. The held-out figure where one was
/// scored, else the in-sample one; `None` where neither is negative (or neither exists).
pub fn worse_than_constant(held_out_percent: Option<f64>, in_sample_percent: Option<f64>) -> Option<f64> {
    held_out_percent.or(in_sample_percent).filter(|f| *f < 0.0)
}

impl MotorAnalysis {
    /// [`worse_than_constant`] of the extended model: why nothing designed on it is trusted.
    pub fn extended_worse_than_constant(&self) -> Option<f64> {
        worse_than_constant(self.extended_fit_percent, self.extended_in_sample_percent)
    }

    /// The extended model's terms as a reader should take them: each by its name, and one the
    /// analysis left undecided marked so (`gain_drift (undecided)`). The model holds it because
    /// it improved the fit; the verdict says the runs do not pin it.
    pub fn term_labels(&self) -> Vec<String> {
        self.terms
            .iter()
            .map(|t| {
                let undecided = self.undecided.iter().any(|u| u.effect == t.name());
                if undecided { alloc::format!("{} (undecided)", t.name()) } else { t.name().into() }
            })
            .collect()
    }
}

/// One reported parameter: value, 95 % interval, and the value that means "no effect".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Param {
    pub name: &'static str,
    pub value: f64,
    pub interval: [f64; 2],
    /// `None` where the parameter has no neutral value (a ripple's order).
    pub neutral: Option<f64>,
}

impl Param {
    /// Whether the interval holds the neutral value (∞ for a ceiling counts as held when the
    /// interval is unbounded above).
    pub fn holds_neutral(&self) -> bool {
        let [lo, hi] = self.interval;
        match self.neutral {
            None => false,
            Some(n) if n.is_infinite() => hi.is_infinite() || !hi.is_finite(),
            Some(n) => !(lo.is_finite() && hi.is_finite()) || (lo <= n && n <= hi),
        }
    }
}
