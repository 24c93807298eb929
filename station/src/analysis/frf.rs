//! The frequency response from a motor's voltage to its wheel speed, measured: an H1 estimate
//! (Welch's averaged cross spectrum over the input's auto spectrum) with the coherence that
//! says where it can be trusted, a 95 % band from it, the −3 dB bandwidth and the delay read
//! off the phase slope, each with an interval. Pure: samples in, points out.

use serde::Serialize;

/// Below this coherence a point is flagged: the output there is mostly not the input's doing.
pub const COHERENCE_LIMIT: f64 = 0.6;

pub use crate::recorded::{FrfPoint, ModelPoint, TooShort};

/// Fewer Welch segments than this are not a result: one segment's coherence is 1 at every
/// frequency, and the band of |H1| narrows as `1/√(2·nd)` only with several.
pub const MIN_AVERAGES: usize = 4;
/// Fewer frequencies above the coherence limit than this are not a result: no curve to read
/// a bandwidth or a delay off.
pub const MIN_COHERENT: usize = 5;

/// A measured response and what is read off it.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Frf {
    pub points: Vec<FrfPoint>,
    /// Segments averaged (Welch, Hann window, half overlap).
    pub averages: usize,
    pub bandwidth_hz: Option<f64>,
    pub bandwidth_interval_hz: Option<[f64; 2]>,
    pub delay_s: Option<f64>,
    pub delay_interval_s: Option<[f64; 2]>,
    /// Why this is not a result, where it is not: then nothing is read off it.
    pub too_short: Option<TooShort>,
}

/// The first-order-plus-delay response `K·e^(−jωθ)/(1 + jωT)` of `m`'s core at `hz`: what the
/// baseline model promises, at any amplitude.
pub fn foptd_response(m: &ident::MotorModel, hz: &[f64]) -> Vec<ModelPoint> {
    hz.iter()
        .map(|&f| {
            let w = core::f64::consts::TAU * f;
            let mag = m.gain_rad_s_per_v / (1.0 + (w * m.time_constant_s).powi(2)).sqrt();
            let phase = -(w * m.time_constant_s).atan() - w * m.delay_s;
            ModelPoint { hz: f, magnitude_db: 20.0 * mag.max(1e-12).log10(), phase_deg: phase.to_degrees() }
        })
        .collect()
}

/// A model's response at the runs' own amplitude: the model simulated on each run's recorded
/// voltage, through the same H1 as the measurement. The dead zone and the ceiling make the
/// extended model's response depend on the amplitude, so only this compares like with like.
pub fn simulated_response(
    model: &ident::MotorModel,
    runs: &[super::RunData],
    motor: protocol::Wheel,
    segment: usize,
    max_hz: f64,
) -> Vec<ModelPoint> {
    let sims: Vec<(Vec<f64>, Vec<f64>)> = runs
        .iter()
        .filter_map(|r| super::series(r, motor.index()))
        .map(|s| (s.voltage_v.clone(), super::simulate::predicted(model, &s)))
        .collect();
    let Some(dt_s) = runs.iter().find_map(super::RunData::dt_s) else { return Vec::new() };
    let pairs: Vec<(&[f64], &[f64])> = sims.iter().map(|(u, y)| (u.as_slice(), y.as_slice())).collect();
    h1_runs(&pairs, dt_s, segment, max_hz)
        .points
        .into_iter()
        .map(|p| ModelPoint { hz: p.hz, magnitude_db: p.magnitude_db, phase_deg: p.phase_deg })
        .collect()
}

/// Auto and cross spectra of one segment at bin `k` of `n`: (Suu, Syy, Suy re, Suy im).
fn segment_bin(u: &[f64], y: &[f64], window: &[f64], k: usize) -> (f64, f64, f64, f64) {
    let n = u.len();
    let w = -core::f64::consts::TAU * k as f64 / n as f64;
    let (mut ur, mut ui, mut yr, mut yi) = (0.0, 0.0, 0.0, 0.0);
    let (um, ym) = (u.iter().sum::<f64>() / n as f64, y.iter().sum::<f64>() / n as f64);
    for j in 0..n {
        let (s, c) = (w * j as f64).sin_cos();
        let (a, b) = ((u[j] - um) * window[j], (y[j] - ym) * window[j]);
        ur += a * c;
        ui += a * s;
        yr += b * c;
        yi += b * s;
    }
    // conj(U)·Y
    (ur * ur + ui * ui, yr * yr + yi * yi, ur * yr + ui * yi, ur * yi - ui * yr)
}

/// The H1 response of `y` to `u` (samples `dt_s` apart) over segments of `segment` samples,
/// at the frequencies a segment resolves from its first bin up to `max_hz`.
pub fn h1(u: &[f64], y: &[f64], dt_s: f64, segment: usize, max_hz: f64) -> Frf {
    h1_runs(&[(u, y)], dt_s, segment, max_hz)
}

/// As [`h1`], averaging the segments of several runs (each `(input, output)`): runs are
/// independent, so their segments add to the averages.
pub fn h1_runs(runs: &[(&[f64], &[f64])], dt_s: f64, segment: usize, max_hz: f64) -> Frf {
    let shortest = runs.iter().map(|(u, y)| u.len().min(y.len())).filter(|&n| n > 0).min().unwrap_or(0);
    let asked = segment;
    let segment = segment.min(shortest);
    let step = (segment / 2).max(1);
    // (run, first sample) of every segment.
    let starts: Vec<(usize, usize)> = if segment < 8 {
        Vec::new()
    } else {
        runs.iter()
            .enumerate()
            .filter(|(_, (u, y))| u.len().min(y.len()) >= segment)
            .flat_map(|(r, (u, y))| (0..=u.len().min(y.len()) - segment).step_by(step).map(move |a| (r, a)))
            .collect()
    };
    let window = super::spectrum::hann(segment);
    let df = 1.0 / (segment as f64 * dt_s);
    let bins = ((max_hz / df).floor() as usize).min(segment / 2);
    let mut points = Vec::new();
    let mut last_phase: Option<f64> = None;
    let averages = starts.len();
    for k in 1..=bins {
        let (mut suu, mut syy, mut sr, mut si) = (0.0, 0.0, 0.0, 0.0);
        for &(r, a) in &starts {
            let (u, y) = runs[r];
            let (x1, x2, x3, x4) = segment_bin(&u[a..a + segment], &y[a..a + segment], &window, k);
            suu += x1;
            syy += x2;
            sr += x3;
            si += x4;
        }
        if suu <= 0.0 || syy <= 0.0 {
            continue;
        }
        let (hr, hi) = (sr / suu, si / suu);
        let mag = hr.hypot(hi);
        let coherence = ((sr * sr + si * si) / (suu * syy)).clamp(0.0, 1.0);
        let mut phase = hi.atan2(hr);
        if let Some(p) = last_phase {
            while phase - p > core::f64::consts::PI {
                phase -= core::f64::consts::TAU;
            }
            while phase - p < -core::f64::consts::PI {
                phase += core::f64::consts::TAU;
            }
        }
        last_phase = Some(phase);
        // Bendat & Piersol: the normalised random error of |H1| is √(1−γ²)/(|γ|·√(2·nd)).
        let eps = ((1.0 - coherence).max(0.0)).sqrt() / (coherence.sqrt().max(1e-9) * (2.0 * averages as f64).sqrt());
        let db = |x: f64| 20.0 * x.max(1e-12).log10();
        points.push(FrfPoint {
            hz: k as f64 * df,
            magnitude_db: db(mag),
            phase_deg: phase.to_degrees(),
            coherence,
            magnitude_band_db: [db(mag * (1.0 - 1.96 * eps).max(1e-6)), db(mag * (1.0 + 1.96 * eps))],
            flagged: coherence < COHERENCE_LIMIT,
        });
    }
    let coherent = points.iter().filter(|p| !p.flagged).count();
    let too_short = (averages < MIN_AVERAGES || coherent < MIN_COHERENT).then(|| TooShort {
        averages,
        min_averages: MIN_AVERAGES,
        coherent,
        min_coherent: MIN_COHERENT,
        segment_s: asked as f64 * dt_s,
        // With half overlap, n segments of S samples take S·(n + 1)/2.
        needed_s: asked as f64 * dt_s * (MIN_AVERAGES + 1) as f64 / 2.0,
    });
    if too_short.is_some() {
        return Frf { points, averages, too_short, ..Frf::default() };
    }
    let (bandwidth_hz, bandwidth_interval_hz) = bandwidth(&points);
    let (delay_s, delay_interval_s) = delay(&points, bandwidth_hz);
    Frf { points, averages, bandwidth_hz, bandwidth_interval_hz, delay_s, delay_interval_s, too_short }
}

/// Where the magnitude first falls 3 dB below the lowest trusted point's, interpolated; the
/// interval is where the band's edges cross the same level.
fn bandwidth(points: &[FrfPoint]) -> (Option<f64>, Option<[f64; 2]>) {
    let trusted: Vec<&FrfPoint> = points.iter().filter(|p| !p.flagged).collect();
    let Some(first) = trusted.first() else { return (None, None) };
    let level = first.magnitude_db - 3.0;
    let cross = |get: &dyn Fn(&FrfPoint) -> f64| -> Option<f64> {
        trusted.windows(2).find_map(|w| {
            let (a, b) = (get(w[0]), get(w[1]));
            (a >= level && b < level).then(|| w[0].hz + (w[1].hz - w[0].hz) * (a - level) / (a - b))
        })
    };
    let at = cross(&|p| p.magnitude_db);
    let lo = cross(&|p| p.magnitude_band_db[0]);
    let hi = cross(&|p| p.magnitude_band_db[1]);
    let interval = match (at, lo, hi) {
        (Some(a), Some(l), Some(h)) => Some([l.min(a), h.max(a)]),
        _ => None,
    };
    (at, interval)
}

/// The delay from the phase slope above the bandwidth, where a first-order lag's phase has
/// levelled off near −90° and what still falls is the delay: a least-squares line through
/// the trusted points there (phase in radians against ω), with a 95 % interval from its
/// standard error. `None` with fewer than four such points.
fn delay(points: &[FrfPoint], bandwidth_hz: Option<f64>) -> (Option<f64>, Option<[f64; 2]>) {
    let from = bandwidth_hz.map_or(0.0, |b| 3.0 * b);
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| !p.flagged && p.hz >= from)
        .map(|p| (core::f64::consts::TAU * p.hz, p.phase_deg.to_radians()))
        .collect();
    if pts.len() < 4 {
        return (None, None);
    }
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if sxx <= 0.0 {
        return (None, None);
    }
    let slope = sxy / sxx;
    let resid: f64 = pts.iter().map(|p| (p.1 - my - slope * (p.0 - mx)).powi(2)).sum();
    let se = (resid / (n - 2.0) / sxx).sqrt();
    let t = ident::stats::t_quantile(pts.len() - 2, false);
    let d = -slope;
    (Some(d), Some([d - t * se, d + t * se]))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A random binary input (a new level of ±3 V every 30 ms, xorshift64 bits) of `n` samples
    /// and the response of a lag `k/(1 + s·0.4)` delayed by 5 samples (`k = 2`, 10 ms).
    fn prbs_lag(n: usize) -> (Vec<f64>, Vec<f64>) {
        let (k, tau, delay_samples, dt) = (2.0_f64, 0.4_f64, 5usize, 0.01_f64);
        let mut state = 0x2545_F491_4F6C_DD1D_u64;
        let mut level = 3.0;
        let u: Vec<f64> = (0..n)
            .map(|j| {
                if j % 3 == 0 {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    level = if state & 1 == 0 { 3.0 } else { -3.0 };
                }
                level
            })
            .collect();
        let a = (-dt / tau).exp();
        let mut y = vec![0.0; n];
        for j in 1..n {
            let uj = if j > delay_samples { u[j - 1 - delay_samples] } else { 0.0 };
            y[j] = a * y[j - 1] + (1.0 - a) * k * uj;
        }
        (u, y)
    }

    /// A first-order lag with a delay, driven by a random binary signal: the measured response
    /// is its known one (gain, corner, delay), and the coherence is high where it is excited.
    #[test]
    fn a_known_lag_reads_back_its_gain_corner_and_delay() {
        let (k, tau, delay_samples, dt) = (2.0_f64, 0.4_f64, 5usize, 0.01_f64);
        let (u, y) = prbs_lag(12_000);
        let a = (-dt / tau).exp();
        let f = h1(&u, &y, dt, 1024, 10.0);
        assert!(f.averages >= 20, "{}", f.averages);
        // Against the simulated plant's exact response, K(1−a)·z^−(d+1)/(1 − a·z^−1) at
        // z = e^(jω·dt), within 1 dB and 5° wherever the coherence is above 0.9, up to 10 Hz
        // (from the second bin: the first shares the window's leakage with the mean taken out).
        let mut compared = 0;
        for p in f.points.iter().skip(1).filter(|p| p.coherence > 0.9) {
            let w = core::f64::consts::TAU * p.hz * dt;
            // 1 − a·e^(−jw), and the delay's phase −w·(d+1).
            let (re, im) = (1.0 - a * w.cos(), a * w.sin());
            let mag = k * (1.0 - a) / re.hypot(im);
            let phase = -(im.atan2(re)) - w * (delay_samples as f64 + 1.0);
            let (db, deg) = (20.0 * mag.log10(), phase.to_degrees());
            assert!((p.magnitude_db - db).abs() < 1.0, "{p:?}: {db:.2} dB");
            assert!((p.phase_deg - deg).abs() < 5.0, "{p:?}: {deg:.1}°");
            compared += 1;
        }
        assert!(compared >= 90, "{compared} points compared");
        let corner_hz = 1.0 / (core::f64::consts::TAU * tau);
        let bw = f.bandwidth_hz.expect("a bandwidth");
        assert!((bw - corner_hz).abs() < 0.05, "{bw} against {corner_hz}");
        let [lo, hi] = f.bandwidth_interval_hz.expect("its interval");
        assert!(lo <= bw && bw <= hi);
        let d = f.delay_s.expect("a delay");
        // The discrete lag adds half a sample of delay (the input holds over the period).
        let truth = (delay_samples as f64 + 1.0) * dt;
        assert!((d - truth).abs() < 0.02, "{d} against {truth}");
        assert!(f.points.iter().take(20).all(|p| p.coherence > 0.95), "noise-free: coherent");
    }

    /// A 5-s run at 10.24-s segments is one segment: its coherence is 1 everywhere and nothing
    /// is read off it; the run length that gives four is named, and such a run gives a result.
    #[test]
    fn one_segment_is_not_a_result_and_says_how_long_a_run_would_give_one() {
        let (u, y) = prbs_lag(500);
        let f = h1(&u, &y, 0.01, 1024, 10.0);
        assert_eq!(f.averages, 1);
        assert!(f.points.iter().all(|p| p.coherence > 0.999), "one segment: coherence 1");
        let t = f.too_short.expect("not a result");
        assert_eq!((t.averages, t.min_averages), (1, MIN_AVERAGES));
        assert!((t.needed_s - 25.6).abs() < 1e-9, "{t:?}");
        assert_eq!((f.bandwidth_hz, f.delay_s), (None, None));
        let (u, y) = prbs_lag(2560);
        let f = h1(&u, &y, 0.01, 1024, 10.0);
        assert_eq!(f.averages, MIN_AVERAGES);
        assert_eq!(f.too_short, None);
        assert!(f.bandwidth_hz.is_some_and(|b| (b - 0.398).abs() < 0.1), "{:?}", f.bandwidth_hz);
    }

    /// The baseline's promise: K at low frequency, 3 dB down at the corner, 45° plus the
    /// delay's phase there.
    #[test]
    fn the_first_order_response_is_the_textbook_one() {
        let m = ident::MotorModel::foptd(2.0, 0.4, 0.05);
        let corner = 1.0 / (core::f64::consts::TAU * 0.4);
        let r = foptd_response(&m, &[1e-6, corner]);
        assert!((r[0].magnitude_db - 20.0 * 2.0_f64.log10()).abs() < 1e-6);
        assert!((r[0].magnitude_db - r[1].magnitude_db - 3.0103).abs() < 1e-3);
        let phase = -45.0 - (core::f64::consts::TAU * corner * 0.05).to_degrees();
        assert!((r[1].phase_deg - phase).abs() < 1e-9, "{}", r[1].phase_deg);
    }

    /// Output that is not the input's doing has low coherence there, and is flagged.
    #[test]
    fn an_output_the_input_does_not_drive_is_flagged() {
        let n = 8000;
        let u: Vec<f64> = (0..n).map(|j| if (j / 7) % 2 == 0 { 1.0 } else { -1.0 }).collect();
        let y: Vec<f64> = (0..n).map(|j| ((j as f64) * 0.37).sin() + ((j as f64) * 1.13).cos()).collect();
        let f = h1(&u, &y, 0.01, 512, 5.0);
        assert!(f.points.iter().filter(|p| p.flagged).count() * 2 > f.points.len(), "{:?}", &f.points[..5]);
    }
}
