//! Pure statistics on residuals and data: lattice detection, correlation tests, the spectrum
//! against wheel angle, and the lab's tangent method.

use alloc::vec::Vec;

use super::sim::{MotorModel, Series};

/// The lattice step the speeds sit on, if they do: every sample within 2 % of a step of a
/// multiple of it, at least 5 distinct levels. The step is refined as the mean spacing of
/// neighbouring levels, so a missing level cannot double it.
pub fn lattice_step(speeds: &[f64]) -> Option<f64> {
    let mut levels: Vec<f64> = speeds.iter().copied().filter(|v| v.is_finite()).collect();
    levels.sort_by(f64::total_cmp);
    levels.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
    if levels.len() < 5 {
        return None;
    }
    let gaps: Vec<f64> = levels.windows(2).map(|w| w[1] - w[0]).collect();
    let q0 = gaps.iter().copied().fold(f64::INFINITY, f64::min);
    if q0.is_nan() || q0 <= 1e-5 {
        return None;
    }
    // Refine: the gaps are integer multiples of the step.
    let (mut num, mut den) = (0.0, 0.0);
    for g in &gaps {
        let k = libm::round(g / q0);
        if (1.0..=3.0).contains(&k) {
            num += g;
            den += k;
        }
    }
    let q = if den > 0.0 { num / den } else { q0 };
    let on = speeds.iter().filter(|v| {
        let k = libm::round(*v / q);
        ((*v - k * q) / q).abs() < 0.02
    });
    let share = on.count() as f64 / speeds.len().max(1) as f64;
    (share > 0.99).then_some(q)
}

/// Autocorrelation of `e` at lags `0..=max_lag`, normalised (lag 0 = 1).
pub fn autocorrelation(e: &[f64], max_lag: usize) -> Vec<f64> {
    cross_correlation(e, e, max_lag)
}

/// Normalised cross-correlation `Σ a[k]·b[k−lag]` for lags `0..=max_lag`.
pub fn cross_correlation(a: &[f64], b: &[f64], max_lag: usize) -> Vec<f64> {
    let n = a.len().min(b.len());
    if n == 0 {
        return Vec::new();
    }
    let ma = a[..n].iter().sum::<f64>() / n as f64;
    let mb = b[..n].iter().sum::<f64>() / n as f64;
    let va = a[..n].iter().map(|x| (x - ma) * (x - ma)).sum::<f64>();
    let vb = b[..n].iter().map(|x| (x - mb) * (x - mb)).sum::<f64>();
    let norm = libm::sqrt(va * vb);
    (0..=max_lag.min(n - 1))
        .map(|lag| {
            let s: f64 = (lag..n).map(|k| (a[k] - ma) * (b[k - lag] - mb)).sum();
            if norm > 0.0 { s / norm } else { 0.0 }
        })
        .collect()
}

/// The 99 % bound for a correlation of white noise over `n` samples.
pub fn bound_99(n: usize) -> f64 {
    2.576 / libm::sqrt(n.max(1) as f64)
}

/// Ljung–Box Q over lags 1..=h, and whether it exceeds the 99 % χ² quantile (h degrees of freedom).
pub fn ljung_box(e: &[f64], h: usize) -> (f64, bool) {
    let n = e.len() as f64;
    let r = autocorrelation(e, h);
    let q = n * (n + 2.0) * (1..r.len()).map(|k| r[k] * r[k] / (n - k as f64)).sum::<f64>();
    // Wilson–Hilferty approximation of the χ² quantile.
    let df = h as f64;
    let z = 2.326;
    let quantile = df * libm::pow(1.0 - 2.0 / (9.0 * df) + z * libm::sqrt(2.0 / (9.0 * df)), 3.0);
    (q, q > quantile)
}

/// Residual amplitude per ripple order against wheel angle (orders 1..=max_order per revolution):
/// the spectrum that shows an eccentric wheel.
pub fn angle_spectrum(s: &Series, residual: &[f64], max_order: usize) -> Vec<(f64, f64)> {
    (1..=max_order)
        .map(|k| {
            let order = k as f64;
            let (mut re, mut im) = (0.0, 0.0);
            for (i, e) in residual.iter().enumerate() {
                let p = order * s.angle_rad[i];
                re += e * libm::cos(p);
                im += e * libm::sin(p);
            }
            (order, 2.0 * libm::hypot(re, im) / residual.len().max(1) as f64)
        })
        .collect()
}

/// Residual amplitude per frequency (Hz) in time, `0..=max_hz` in `step_hz` steps.
pub fn time_spectrum(dt_s: f64, residual: &[f64], max_hz: f64, step_hz: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut f = step_hz;
    while f <= max_hz {
        let w = core::f64::consts::TAU * f * dt_s;
        let (mut re, mut im) = (0.0, 0.0);
        for (i, e) in residual.iter().enumerate() {
            re += e * libm::cos(w * i as f64);
            im += e * libm::sin(w * i as f64);
        }
        out.push((f, 2.0 * libm::hypot(re, im) / residual.len().max(1) as f64));
        f += step_hz;
    }
    out
}

/// The lab's tangent method on each voltage step of `s` that settles for ≥ 1.5 s: gain
/// Δω/Δu, delay where the steepest tangent leaves the initial speed, time constant from
/// there to where it reaches the final one. Averaged over the steps; `None` without steps.
pub fn tangent_method(s: &Series) -> Option<MotorModel> {
    let n = s.len();
    let dt = s.dt_s;
    let hold = (1.5 / dt) as usize;
    let mut found: Vec<(f64, f64, f64)> = Vec::new();
    let mut k = 1;
    while k + hold < n {
        let du = s.voltage_v[k] - s.voltage_v[k - 1];
        // The step holds until the voltage next changes; it must hold long enough to settle.
        let held = s.voltage_v[k..].iter().take_while(|v| (*v - s.voltage_v[k]).abs() < 1e-6).count();
        if du.abs() < 0.5 || held < hold {
            k += 1;
            continue;
        }
        let hold = held;
        let before = s.speed_rad_s[k.saturating_sub(10)..k].iter().sum::<f64>() / k.clamp(1, 10) as f64;
        let tail = &s.speed_rad_s[k + hold - (0.5 / dt) as usize..k + hold];
        let after = tail.iter().sum::<f64>() / tail.len() as f64;
        let dy = after - before;
        if dy.abs() < 0.5 {
            k += hold;
            continue;
        }
        // Steepest slope, smoothed over 5 samples against encoder steps.
        let mut best = (0.0, k);
        for j in k + 2..k + hold - 2 {
            let slope = (s.speed_rad_s[j + 2] - s.speed_rad_s[j - 2]) / (4.0 * dt) * dy.signum();
            if slope > best.0 {
                best = (slope, j);
            }
        }
        if best.0 <= 0.0 {
            k += hold;
            continue;
        }
        let slope = best.0 * dy.signum();
        let t_inflect = (best.1 - k) as f64 * dt;
        let y_inflect = s.speed_rad_s[best.1];
        let delay = (t_inflect - (y_inflect - before) / slope).max(0.0);
        let tau = (dy / slope).abs();
        found.push((dy / du, tau, delay));
        k += hold;
    }
    if found.is_empty() {
        return None;
    }
    let n = found.len() as f64;
    let mean = |f: fn(&(f64, f64, f64)) -> f64| found.iter().map(f).sum::<f64>() / n;
    Some(MotorModel::foptd(mean(|x| x.0), mean(|x| x.1), mean(|x| x.2)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_is_found_and_refined_even_with_missing_levels() {
        let q = core::f64::consts::TAU / (3840.0 * 0.01);
        let speeds: Vec<f64> = [0, 1, 2, 4, 7, 8, 9, 12, 30, 31].iter().map(|&k| f64::from(k) * q).collect();
        let got = lattice_step(&speeds).unwrap();
        assert!((got - q).abs() < 1e-9, "{got} vs {q}");
        let off: Vec<f64> = speeds.iter().enumerate().map(|(i, v)| v + 0.013 * i as f64).collect();
        assert_eq!(lattice_step(&off), None);
    }

    #[test]
    fn white_noise_passes_ljung_box_and_a_sine_does_not() {
        // A fixed LCG: white enough for 2000 samples.
        let mut x = 12345u64;
        let noise: Vec<f64> = (0..2000)
            .map(|_| {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect();
        assert!(!ljung_box(&noise, 20).1);
        let sine: Vec<f64> = (0..2000).map(|k| libm::sin(k as f64 * 0.1)).collect();
        assert!(ljung_box(&sine, 20).1);
        let r = autocorrelation(&noise, 5);
        assert!((r[0] - 1.0).abs() < 1e-12);
        assert!(r[1..].iter().all(|v| v.abs() < bound_99(2000)));
    }

    #[test]
    fn tangent_method_on_a_clean_first_order_step() {
        let dt = 0.01;
        let u: Vec<f64> = (0..400).map(|k| if k >= 50 { 2.0 } else { 0.0 }).collect();
        let y: Vec<f64> = (0..400)
            .map(|k| if k >= 55 { 6.0 * (1.0 - libm::exp(-((k - 55) as f64) * dt / 0.5)) } else { 0.0 })
            .collect();
        let m = tangent_method(&Series::new(dt, u, y)).unwrap();
        assert!((m.gain_rad_s_per_v - 3.0).abs() < 0.1, "{m:?}");
        assert!((m.time_constant_s - 0.5).abs() < 0.05, "{m:?}");
        assert!((m.delay_s - 0.05).abs() < 0.02, "{m:?}");
    }
}
