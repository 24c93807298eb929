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

/// Each series about its own mean.
fn centred(residuals: &[Vec<f64>]) -> Vec<Vec<f64>> {
    residuals
        .iter()
        .map(|r| {
            let m = r.iter().sum::<f64>() / r.len().max(1) as f64;
            r.iter().map(|x| x - m).collect()
        })
        .collect()
}

/// How many independent samples a set of residual series is worth: `n / (1 + 2·Σρ_k)`, the
/// autocorrelations pooled over the series and summed while they stay positive (Geyer's initial
/// positive sequence, simplified). Real motors leave residuals correlated over tens of samples;
/// counting each 10 ms sample as independent evidence is what let tiny terms pass BIC.
pub fn effective_samples(residuals: &[Vec<f64>]) -> f64 {
    effective_samples_up_to(residuals, 400)
}

/// [`effective_samples`] summing lags up to `lags` at most.
pub fn effective_samples_up_to(residuals: &[Vec<f64>], lags: usize) -> f64 {
    let n: usize = residuals.iter().map(Vec::len).sum();
    if n == 0 {
        return 0.0;
    }
    let max_lag = residuals.iter().map(Vec::len).max().unwrap_or(0).saturating_sub(1).min(lags);
    // Pooled autocovariance: each series about its own mean, lags within a series only.
    let centred = centred(residuals);
    let c0: f64 = centred.iter().flat_map(|r| r.iter().map(|x| x * x)).sum();
    if c0 <= 0.0 {
        return n as f64;
    }
    let mut tau = 1.0;
    for lag in 1..=max_lag {
        let c: f64 = centred
            .iter()
            .filter(|r| r.len() > lag)
            .map(|r| (lag..r.len()).map(|k| r[k] * r[k - lag]).sum::<f64>())
            .sum();
        let rho = c / c0;
        if rho <= 0.0 {
            break;
        }
        tau += 2.0 * rho;
    }
    (n as f64 / tau).clamp(1.0, n as f64)
}

/// Spectral density of the pooled residuals at `omega_rad` per sample (the long-run variance a
/// sine regressor at that frequency sees): `γ₀ + 2·Σ w_l·γ_l·cos(ω·l)`, with a Bartlett window
/// over `lags` so the estimate stays positive. Each series is centred on its own mean.
pub fn spectral_density_at(residuals: &[Vec<f64>], omega_rad: f64, lags: usize) -> f64 {
    let n: usize = residuals.iter().map(Vec::len).sum();
    if n == 0 {
        return 0.0;
    }
    let centred = centred(residuals);
    let gamma = |lag: usize| -> f64 {
        centred
            .iter()
            .filter(|r| r.len() > lag)
            .map(|r| (lag..r.len()).map(|k| r[k] * r[k - lag]).sum::<f64>())
            .sum::<f64>()
            / n as f64
    };
    let mut s = gamma(0);
    for lag in 1..=lags {
        let w = 1.0 - lag as f64 / (lags + 1) as f64;
        s += 2.0 * w * gamma(lag) * libm::cos(omega_rad * lag as f64);
    }
    s.max(0.0)
}

/// Student's t quantile for `dof` degrees of freedom at two-sided 95 % (`one_sided: false`, the
/// 0.975 quantile) or one-sided 95 % (the 0.95 quantile). Tabulated to 10, Cornish–Fisher beyond.
pub fn t_quantile(dof: usize, one_sided: bool) -> f64 {
    const T975: [f64; 10] = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228];
    const T95: [f64; 10] = [6.314, 2.920, 2.353, 2.132, 2.015, 1.943, 1.895, 1.860, 1.833, 1.812];
    let (table, z) = if one_sided { (&T95, 1.645) } else { (&T975, 1.960) };
    match dof {
        0 => f64::INFINITY,
        1..=10 => table[dof - 1],
        _ => {
            let d = dof as f64;
            z + (z * z * z + z) / (4.0 * d) + (5.0 * z.powi(5) + 16.0 * z * z * z + 3.0 * z) / (96.0 * d * d)
        }
    }
}

/// Delete-a-group jackknife 95 % interval around `full` from the estimates `without` made with
/// each group of runs left out: `full ± t(K−1)·√((K−1)/K·Σ(θᵢ − θ̄)²)`. Runs are independent
/// even when the samples inside them are not, so this stays honest for correlated residuals.
/// With `log` the interval is built on `ln θ` (for ratios and scales, which cannot flip sign).
pub fn jackknife_interval(full: f64, without: &[f64], log: bool) -> [f64; 2] {
    let k = without.len();
    if k < 2 || !full.is_finite() {
        return [f64::NEG_INFINITY, f64::INFINITY];
    }
    let tf = |x: f64| if log { libm::log(x.max(1e-300)) } else { x };
    let xs: Vec<f64> = without.iter().map(|&x| tf(x)).collect();
    if xs.iter().any(|x| !x.is_finite()) {
        return [f64::NEG_INFINITY, f64::INFINITY];
    }
    let mean = xs.iter().sum::<f64>() / k as f64;
    let var = (k - 1) as f64 / k as f64 * xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>();
    let half = t_quantile(k - 1, false) * libm::sqrt(var);
    let c = tf(full);
    if log { [libm::exp(c - half), libm::exp(c + half)] } else { [c - half, c + half] }
}

/// The smallest speed error the measurement can resolve, RMS: the encoder step over √12 (the
/// error of rounding to the lattice; `step_rad_s` = 0 without one) combined with the white
/// noise beyond it. The noise is read from the residuals' first differences, where smooth
/// model error vanishes, trimmed of the largest 1 % (the edges of steps). A speed from count
/// differences carries two roundings, so its `Δe` holds `q²/4` of quantisation; what is
/// beyond that is the noise.
pub fn resolution_floor(residuals: &[Vec<f64>], step_rad_s: f64) -> f64 {
    let quantisation = step_rad_s * step_rad_s / 12.0;
    let mut d2: Vec<f64> = residuals.iter().flat_map(|r| r.windows(2).map(|w| (w[1] - w[0]) * (w[1] - w[0]))).collect();
    if d2.is_empty() {
        return libm::sqrt(quantisation);
    }
    d2.sort_by(f64::total_cmp);
    let kept = &d2[..(d2.len() * 99).div_ceil(100)];
    let half_diff = kept.iter().sum::<f64>() / kept.len().max(1) as f64 / 2.0;
    let noise = (half_diff - 3.0 * quantisation).max(0.0);
    libm::sqrt(quantisation + noise)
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

    #[test]
    fn effective_samples_of_white_and_of_ar1_noise() {
        let mut x = 987654321u64;
        let mut white = || {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let w: Vec<f64> = (0..20000).map(|_| white()).collect();
        let n_w = effective_samples(&[w]);
        assert!(n_w > 15000.0, "white: {n_w}");
        // AR(1) with φ = 0.9: τ = (1 + φ)/(1 − φ) = 19.
        let mut y = 0.0;
        let ar: Vec<f64> = (0..20000)
            .map(|_| {
                y = 0.9 * y + white();
                y
            })
            .collect();
        let n_ar = effective_samples(&[ar]);
        assert!((n_ar / (20000.0 / 19.0) - 1.0).abs() < 0.3, "AR(1): {n_ar}");
    }

    #[test]
    fn spectral_density_of_white_noise_is_its_variance_and_of_ar1_follows_the_formula() {
        let mut x = 24680u64;
        let mut uniform = || {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        // Uniform on ±0.5: variance 1/12 at every frequency.
        let w: Vec<f64> = (0..40_000).map(|_| uniform()).collect();
        let s_w = spectral_density_at(core::slice::from_ref(&w), 1.0, 50);
        assert!((s_w * 12.0 - 1.0).abs() < 0.1, "white: {s_w}");
        // AR(1) with φ = 0.8: S(ω) = σ²/(1 − 2φ·cos ω + φ²).
        let mut y = 0.0;
        let ar: Vec<f64> = w
            .iter()
            .map(|e| {
                y = 0.8 * y + e;
                y
            })
            .collect();
        for omega in [0.1, 0.8, 2.0] {
            let want = (1.0 / 12.0) / (1.0 - 1.6 * libm::cos(omega) + 0.64);
            let got = spectral_density_at(core::slice::from_ref(&ar), omega, 200);
            assert!((got / want - 1.0).abs() < 0.25, "ω {omega}: {got} vs {want}");
        }
    }

    #[test]
    fn t_quantiles_and_jackknife() {
        assert!((t_quantile(3, false) - 3.182).abs() < 1e-9);
        assert!((t_quantile(30, false) - 2.042).abs() < 0.01);
        assert!((t_quantile(30, true) - 1.697).abs() < 0.01);
        // Four leave-one-out means of 1, 2, 3, 4: the jackknife SE is the SE of the mean.
        let data = [1.0, 2.0, 3.0, 4.0];
        let without: Vec<f64> = (0..4).map(|i| (10.0 - data[i]) / 3.0).collect();
        let [lo, hi] = jackknife_interval(2.5, &without, false);
        let se = (1.25f64 / 3.0).sqrt() * (3.0f64 / 4.0f64).sqrt() * (4.0f64 / 3.0).sqrt();
        assert!((hi - 2.5 - 3.182 * se).abs() < 1e-3, "{lo} {hi} {se}");
        assert!((2.5 - lo - (hi - 2.5)).abs() < 1e-9);
    }

    #[test]
    fn the_floor_is_the_lattice_over_root_12_without_noise() {
        let q = core::f64::consts::TAU / (3840.0 * 0.01);
        let smooth: Vec<f64> = (0..1000).map(|k| 0.001 * k as f64).collect();
        assert!((resolution_floor(&[smooth], q) - q / 12f64.sqrt()).abs() < 1e-9);
        // A speed sweeping slowly across the lattice, read through counts: the error is the
        // difference of two roundings; none of it is noise.
        let speed = |k: usize| (3.0 + 0.00137 * k as f64) * q;
        let mut angle = 0.0;
        let counts: Vec<f64> = (0..4000)
            .map(|k| {
                angle += speed(k) / q;
                f64::floor(angle)
            })
            .collect();
        let e: Vec<f64> = (1..counts.len()).map(|k| (counts[k] - counts[k - 1]) * q - speed(k)).collect();
        let f = resolution_floor(&[e], q);
        assert!((f / (q / 12f64.sqrt()) - 1.0).abs() < 0.15, "{f}");
        let alternating: Vec<f64> = (0..1000).map(|k| if k % 2 == 0 { 0.1 } else { -0.1 }).collect();
        assert!((resolution_floor(&[alternating], 0.0) - 0.2 / 2f64.sqrt()).abs() < 1e-9);
    }
}
