//! How far a step's metrics can be from what the wheel did, given how it was measured.
//!
//! The encoder's speed is off the wheel's true average over the tick by less than one count
//! per tick (0.1636 rad/s): the counts at both ends are whole. White noise adds to that. With
//! `δ` a bound of the measurement error (one encoder step plus 3.5 σ of the noise, σ read off
//! the tick-to-tick differences at the end of the hold, less what the counts alone give them),
//! the true speed lies in `w ± δ` at every sample, and each metric's
//! true value lies between the metric of the two sandwiching series:
//!
//! - a first crossing of a level (rise) comes no earlier than `w + δ`'s and no later than
//!   `w − δ`'s (unbounded above if `w − δ` never gets there);
//! - the peak (overshoot) lies within `δ` of the measured one;
//! - the last exit from the settling band lies between the last sample outside the band
//!   widened by `δ` and the last outside the band narrowed by `δ` (unbounded when `δ` is
//!   wider than the band: the noise then hides when it settled);
//! - a mean (steady error) is off by the noise's mean and the two end counts;
//! - the IAE, where the speed is clearly off the reference, by the integral of the error (the
//!   counts telescope), and near it by `δ` a sample;
//! - the PI's peak command by `kp·δ` (its proportional part sees the error).
//!
//! These intervals cover the measurement, not the run-to-run repeatability of the robot: a
//! second step of the same size says how much that adds.

use protocol::SPEED_STEP_RAD_S;

use crate::analysis::steps::{SETTLED_FOR_S, STEADY_S, band_rad_s};
use crate::recorded::StepMetrics;

/// An interval `[lo, hi]`; `None` on a side the data do not bound.
pub type Interval = [Option<f64>; 2];

/// Per metric, where its true value lies.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct MetricIntervals {
    pub rise_s: Option<Interval>,
    pub overshoot_percent: Option<Interval>,
    pub settling_s: Option<Interval>,
    pub steady_error_rad_s: Option<Interval>,
    pub iae: Option<Interval>,
    pub peak_command_v: Option<Interval>,
}

/// The measured series of one step: samples `k0..k1` of a motor.
#[derive(Debug, Clone, Copy)]
pub struct StepSpan<'a> {
    pub t_s: &'a [f64],
    pub speed_rad_s: &'a [f64],
    pub k0: usize,
    pub k1: usize,
    /// The proportional gain in use, where the run says.
    pub kp: Option<f64>,
}

/// Samples at the end of a hold the noise is read from (at most; half the hold if shorter).
const NOISE_TAIL: usize = 100;

/// The white noise's standard deviation on top of the encoder's counts, from the tick-to-tick
/// differences over the end of `w` (where the step's own motion has died down): counts alone
/// give differences of variance `step²/2` (two uniform fractions at each end), noise of sd σ
/// adds `2σ²`. Never less than zero; a count pattern that is not uniform reads a little high,
/// which only widens the intervals.
pub fn noise_sd(w: &[f64]) -> f64 {
    let tail = &w[w.len() - NOISE_TAIL.min(w.len() / 2)..];
    let d: Vec<f64> = tail.windows(2).map(|p| p[1] - p[0]).filter(|x| x.is_finite()).collect();
    if d.len() < 4 {
        return 0.0;
    }
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let var = d.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (d.len() - 1) as f64;
    let step = f64::from(SPEED_STEP_RAD_S);
    ((var - step * step / 2.0) / 2.0).max(0.0).sqrt()
}

/// The bound `δ` of the measurement error over `w`.
pub fn error_bound_rad_s(w: &[f64]) -> f64 {
    f64::from(SPEED_STEP_RAD_S) + 3.5 * noise_sd(w)
}

/// Where each of `m`'s metrics truly lies, `m` measured on `span`.
pub fn intervals(m: &StepMetrics, span: &StepSpan<'_>) -> MetricIntervals {
    let (t, w) = (span.t_s, span.speed_rad_s);
    let (k0, k1) = (span.k0, span.k1.min(t.len()).min(w.len()));
    if k1 <= k0 + 1 {
        return MetricIntervals::default();
    }
    let hold = &w[k0..k1];
    let sd = noise_sd(hold);
    let delta = f64::from(SPEED_STEP_RAD_S) + 3.5 * sd;
    let step = m.to_rad_s - m.from_rad_s;
    let dt = |k: usize| if k + 1 < t.len() { t[k + 1] - t[k] } else { t[k] - t[k.saturating_sub(1)] };
    let end_s = t[k1 - 1] + dt(k1 - 1);
    let t0 = t[k0];

    // In progress units (0 at the old reference, 1 at the new one) the error is ±e.
    let e = if step != 0.0 { delta / step.abs() } else { f64::INFINITY };
    let progress = |k: usize| (w[k] - m.from_rad_s) / step;
    let first = |level: f64, shift: f64| (k0..k1).find(|&k| progress(k) + shift >= level);
    let crossing = |level: f64| -> [Option<usize>; 2] { [first(level, e), first(level, -e)] };
    let rise_s = m.rise_s.map(|_| {
        let ([a_lo, a_hi], [b_lo, b_hi]) = (crossing(0.1), crossing(0.9));
        let lo = match (b_lo, a_hi) {
            (Some(b), Some(a)) => (t[b] - t[a]).max(0.0),
            _ => 0.0,
        };
        let hi = match (b_hi, a_lo) {
            (Some(b), Some(a)) => Some(t[b] - t[a]),
            _ => None,
        };
        [Some(lo), hi]
    });
    let overshoot_percent = m.overshoot_percent.map(|_| {
        let peak = (k0..k1).map(progress).fold(f64::NEG_INFINITY, f64::max);
        [Some(((peak - e - 1.0) * 100.0).max(0.0)), Some(((peak + e - 1.0) * 100.0).max(0.0))]
    });
    let band = band_rad_s(step);
    let settle_from = |width: f64| (k0..k1).rev().find(|&k| (w[k] - m.to_rad_s).abs() > width).map_or(k0, |k| k + 1);
    let settling_s = m.settling_s.map(|_| {
        let lo = t[settle_from(band + delta).min(k1 - 1)] - t0;
        let hi = (band > delta)
            .then(|| settle_from(band - delta))
            .filter(|&k| k < k1 && end_s - t[k] >= SETTLED_FOR_S)
            .map(|k| t[k] - t0);
        [Some(lo), hi]
    });
    // The steady error is the mean over the hold's last second.
    let n = (k0..k1).filter(|&k| t[k] > t[k1 - 1] - STEADY_S).count().max(1) as f64;
    let mean_slack = 3.0 * sd / n.sqrt() + 2.0 * f64::from(SPEED_STEP_RAD_S) / n;
    let steady_error_rad_s = m.steady_error_rad_s.map(|v| [Some(v - mean_slack), Some(v + mean_slack)]);
    let iae_slack = iae_slack(m.to_rad_s, t, w, k0, k1, delta, sd);
    let iae = Some([Some((m.iae - iae_slack).max(0.0)), Some(m.iae + iae_slack)]);
    let peak_command_v =
        m.peak_command_v.zip(span.kp).map(|(v, kp)| [Some(v - kp.abs() * delta), Some(v + kp.abs() * delta)]);
    MetricIntervals { rise_s, overshoot_percent, settling_s, steady_error_rad_s, iae, peak_command_v }
}

/// How far the IAE of `w` over `k0..k1` can be from the true one. Where the speed is clearly off
/// the reference (by more than `delta`) the error's sign is sure, so its integral's error is
/// the integral of the measurement error: the counts telescope to two per stretch, the noise
/// adds 3σ·dt·√n. Near the reference each sample may be off by `delta`.
fn iae_slack(to: f64, t: &[f64], w: &[f64], k0: usize, k1: usize, delta: f64, sd: f64) -> f64 {
    let dt = |k: usize| if k + 1 < t.len() { t[k + 1] - t[k] } else { t[k] - t[k.saturating_sub(1)] };
    let (mut near, mut far_n, mut stretches, mut was_far) = (0.0, 0usize, 0usize, false);
    for (k, wk) in w.iter().enumerate().take(k1).skip(k0) {
        let far = (to - wk).abs() > delta;
        if far {
            far_n += 1;
            if !was_far {
                stretches += 1;
            }
        } else {
            near += delta * dt(k);
        }
        was_far = far;
    }
    let tick = dt(k0);
    near + stretches as f64 * 2.0 * f64::from(SPEED_STEP_RAD_S) * tick + 3.0 * sd * tick * (far_n as f64).sqrt()
}

/// The interval of `b − a` from theirs: `[lo_b − hi_a, hi_b − lo_a]`, unbounded where either
/// side is.
pub fn difference(a: &Interval, b: &Interval) -> Interval {
    [b[0].zip(a[1]).map(|(lb, ha)| lb - ha), b[1].zip(a[0]).map(|(hb, la)| hb - la)]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An encoder's speeds: `w` plus white noise of sd `sd` on the angle's increments, counted
    /// at 3840 per revolution every 10 ms.
    fn counted(w: f64, sd: f64, n: usize) -> Vec<f64> {
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut uniform = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let per_rad = 3840.0 / std::f64::consts::TAU;
        let (mut angle, mut counts) = (0.0f64, 0i64);
        (0..n)
            .map(|_| {
                let (u1, u2) = (uniform().max(1e-12), uniform());
                let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                angle += (w + sd * z) * 0.01;
                let c = (angle * per_rad).floor() as i64;
                let d = c - counts;
                counts = c;
                d as f64 / (per_rad * 0.01)
            })
            .collect()
    }

    #[test]
    fn the_noise_is_read_beyond_what_the_counts_give() {
        // Counts alone, at speeds on, near and between the lattice's steps: little or no noise.
        for w in [5.0 * f64::from(SPEED_STEP_RAD_S), 5.3, 7.77] {
            let sd = noise_sd(&counted(w, 0.0, 400));
            assert!(sd < 0.5 * f64::from(SPEED_STEP_RAD_S), "{w}: {sd}");
        }
        // Noise of 0.1 and 0.3 rad/s on the counts: read back within 25 %.
        for want in [0.1, 0.3] {
            let sd = noise_sd(&counted(6.1, want, 400));
            assert!((sd - want).abs() < 0.25 * want, "{want}: {sd}");
        }
    }

    #[test]
    fn a_difference_spans_both_ends() {
        assert_eq!(difference(&[Some(1.0), Some(2.0)], &[Some(5.0), Some(7.0)]), [Some(3.0), Some(6.0)]);
        assert_eq!(difference(&[Some(1.0), None], &[Some(5.0), Some(7.0)]), [None, Some(6.0)]);
    }
}
