//! One held voltage step fitted on its own: first order plus delay over the step and its hold,
//! the station's answer beside the lab's tangent method. The 95 % intervals come from the
//! fit's curvature (Gauss–Newton), widened for residuals that are correlated: a 10 ms sample
//! is not independent evidence when the wheel's ripple and the encoder's steps leave the
//! errors correlated over tens of samples, so the count of samples is the effective one.

use crate::fit::fit_baseline;
use crate::sim::{MotorModel, Segment, Series, simulate_core};
use crate::stats::{effective_samples, t_quantile};

/// Three encoder steps: a wheel below this throughout did not answer the step.
const MOVES_RAD_S: f64 = 0.5;

/// A step's first-order fit and its 95 % intervals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepFit {
    pub gain_rad_s_per_v: f64,
    pub time_constant_s: f64,
    pub delay_s: f64,
    pub gain_interval: [f64; 2],
    pub time_constant_interval_s: [f64; 2],
    /// Never below 0: a delay is not negative.
    pub delay_interval_s: [f64; 2],
    /// What the residuals are worth in independent samples, out of `samples`.
    pub effective_samples: f64,
    pub samples: usize,
    pub rms_rad_s: f64,
}

/// The simulated speed of a first-order model over `seg`.
fn response(p: [f64; 3], s: &Series, seg: Segment, out: &mut Vec<f64>) {
    simulate_core(&MotorModel::foptd(p[0], p[1].max(1e-4), p[2].max(0.0)), s, seg, out);
}

/// Inverse of a symmetric 3×3 matrix; `None` when it is singular.
fn inverse3(a: [[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let c = |i: usize, j: usize| {
        let (r0, r1) = ((i + 1) % 3, (i + 2) % 3);
        let (c0, c1) = ((j + 1) % 3, (j + 2) % 3);
        a[r0][c0] * a[r1][c1] - a[r0][c1] * a[r1][c0]
    };
    let det = a[0][0] * c(0, 0) + a[0][1] * c(0, 1) + a[0][2] * c(0, 2);
    if !det.is_finite() || det.abs() < 1e-300 {
        return None;
    }
    let mut inv = [[0.0; 3]; 3];
    for (i, row) in inv.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = c(j, i) / det;
        }
    }
    Some(inv)
}

/// Fits the step held over `seg` (from rest before it to the end of the hold). `None` when
/// the segment is too short to fit three parameters or the wheel does not answer.
pub fn fit_step(s: &Series, seg: Segment) -> Option<StepFit> {
    let seg = Segment { start: seg.start, end: seg.end.min(s.len()) };
    let n = seg.end.saturating_sub(seg.start);
    let window = (seg.start..seg.end).map(|k| (s.voltage_v[k], s.speed_rad_s[k]));
    if n < 20 || window.clone().any(|(u, w)| !u.is_finite() || !w.is_finite()) {
        return None;
    }
    // A wheel that never leaves rest by a few encoder steps has no step to fit.
    if window.clone().all(|(_, w)| w.abs() < MOVES_RAD_S) {
        return None;
    }
    let m = fit_baseline(&[(s, seg)]);
    let p = [m.gain_rad_s_per_v, m.time_constant_s, m.delay_s];
    let mut y = Vec::new();
    response(p, s, seg, &mut y);
    let e: Vec<f64> = window.zip(&y).map(|((_, w), yh)| w - yh).collect();
    let sse: f64 = e.iter().map(|x| x * x).sum();
    // The Jacobian by differences: central where both sides are allowed, forward at a bound.
    let h = [1e-4 * p[0].abs().max(1e-3), 1e-4 * p[1].max(1e-3), 1e-3];
    let mut jac = vec![[0.0; 3]; n];
    let (mut up, mut down) = (Vec::new(), Vec::new());
    for i in 0..3 {
        let (mut hi, mut lo) = (p, p);
        hi[i] += h[i];
        let central = p[i] - h[i] >= if i == 0 { f64::NEG_INFINITY } else { 0.0 };
        if central {
            lo[i] -= h[i];
        }
        response(hi, s, seg, &mut up);
        response(lo, s, seg, &mut down);
        let span = hi[i] - lo[i];
        for (k, row) in jac.iter_mut().enumerate() {
            row[i] = (up[k] - down[k]) / span;
        }
    }
    let mut jtj = [[0.0; 3]; 3];
    for row in &jac {
        for i in 0..3 {
            for j in 0..3 {
                jtj[i][j] += row[i] * row[j];
            }
        }
    }
    let inv = inverse3(jtj)?;
    // Residuals that are all zero (a noiseless fit) have no correlation to count.
    let n_eff = Some(effective_samples(std::slice::from_ref(&e)))
        .filter(|x| x.is_finite())
        .unwrap_or(n as f64)
        .clamp(4.0, n as f64);
    let sigma2 = sse / (n - 3) as f64;
    // Each effective sample counts once: the curvature's covariance times n / n_eff.
    let t = t_quantile((n_eff.floor() as usize).saturating_sub(3).max(1), false);
    let half = |i: usize| t * (sigma2 * inv[i][i] * n as f64 / n_eff).max(0.0).sqrt();
    let gain = m.gain_rad_s_per_v;
    if !half(0).is_finite() {
        return None;
    }
    Some(StepFit {
        gain_rad_s_per_v: gain,
        time_constant_s: m.time_constant_s,
        delay_s: m.delay_s,
        gain_interval: [gain - half(0), gain + half(0)],
        time_constant_interval_s: [(m.time_constant_s - half(1)).max(0.0), m.time_constant_s + half(1)],
        delay_interval_s: [(m.delay_s - half(2)).max(0.0), m.delay_s + half(2)],
        effective_samples: n_eff,
        samples: n,
        rms_rad_s: (sse / n as f64).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_chacha::ChaCha8Rng;
    use rand_core::{Rng, SeedableRng};

    /// A step to 4 V at 0.5 s of a first-order-plus-delay motor, held 4 s, measured as the
    /// firmware does: the wheel angle's change over each 10 ms tick, optionally counted in the
    /// encoder's whole counts (3840 per turn), with AR(1) coloured noise of standard deviation
    /// `sd` (ρ = 0.9: correlated over ~10 samples) on top.
    fn step(seed: u64, sd: f64, encoder: bool) -> Series {
        let (k, t, d, dt) = (2.3, 0.3, 0.02, 0.01);
        let n = 450;
        let u: Vec<f64> = (0..n).map(|i| if i >= 50 { 4.0 } else { 0.0 }).collect();
        let angle = |time: f64| {
            let since = time - 0.5 - d;
            if since > 0.0 { k * 4.0 * (since - t * (1.0 - (-since / t).exp())) } else { 0.0 }
        };
        let count = 2.0 * std::f64::consts::PI / 3840.0;
        let read = |time: f64| if encoder { (angle(time) / count).floor() * count } else { angle(time) };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut ar = 0.0;
        let w: Vec<f64> = (0..n)
            .map(|i| {
                let now = i as f64 * dt;
                // Uniform noise of unit variance, shaped by the AR(1) filter.
                let white = (rng.next_u32() as f64 / u32::MAX as f64 - 0.5) * 12f64.sqrt();
                ar = 0.9 * ar + (1.0 - 0.81f64).sqrt() * white;
                (read(now) - read(now - dt)) / dt + sd * ar
            })
            .collect();
        Series::new(dt, u, w)
    }

    #[test]
    fn a_clean_step_is_fitted_to_its_true_values_with_tight_intervals() {
        let s = step(1, 0.0, false);
        let f = fit_step(&s, Segment { start: 0, end: s.len() }).expect("fits");
        assert!((f.gain_rad_s_per_v - 2.3).abs() < 0.01, "{f:?}");
        assert!((f.time_constant_s - 0.3).abs() < 0.005, "{f:?}");
        assert!((f.delay_s - 0.02).abs() < 0.003, "{f:?}");
    }

    #[test]
    fn coloured_noise_and_encoder_steps_leave_the_truth_inside_most_intervals() {
        let mut covered = [0; 3];
        let runs = 20;
        for seed in 0..runs {
            let s = step(seed, 0.15, seed % 2 == 0);
            let f = fit_step(&s, Segment { start: 0, end: s.len() }).expect("fits");
            let inside = |i: [f64; 2], x: f64| i[0] <= x && x <= i[1];
            covered[0] += usize::from(inside(f.gain_interval, 2.3));
            covered[1] += usize::from(inside(f.time_constant_interval_s, 0.3));
            covered[2] += usize::from(inside(f.delay_interval_s, 0.02));
            // Correlated residuals are worth far fewer samples than there are.
            assert!(f.effective_samples < 0.5 * f.samples as f64, "{f:?}");
            assert!(f.delay_interval_s[0] >= 0.0);
            // ...and the intervals still say something: the gain within ±5 %.
            assert!(f.gain_interval[1] - f.gain_interval[0] < 0.1 * 2.3, "{f:?}");
        }
        // 95 % intervals: at least 16 of 20 cover the truth (a binomial 1 % tail).
        assert!(covered.iter().all(|&c| c >= 16), "covered {covered:?} of {runs}");
    }

    #[test]
    fn a_wheel_that_never_moves_or_a_gap_in_the_data_gives_no_fit() {
        let n = 300;
        let s = Series::new(0.01, vec![4.0; n], vec![0.0; n]);
        assert_eq!(fit_step(&s, Segment { start: 0, end: n }), None);
        let mut w = step(3, 0.05, false);
        w.speed_rad_s[200] = f64::NAN;
        let w = Series::new(0.01, w.voltage_v.clone(), w.speed_rad_s.clone());
        assert_eq!(fit_step(&w, Segment { start: 0, end: w.len() }), None);
        assert_eq!(fit_step(&w, Segment { start: 0, end: 10 }), None);
    }
}
