//! The spectrum of any trace over a selection, as the window shows it between cursors A and
//! B: Welch's average of Hann-windowed segments (half overlap), scaled so a sine of amplitude
//! `A` peaks at `A` — in time (hertz), or in wheel angle (orders: cycles per revolution),
//! where an eccentric wheel sits at order 1 whatever the speed did. The wheel's rotation
//! frequency over the selection is a band, not a line: the speed varies. Pure: samples in,
//! points out.

/// Whether the spectrum is over time or over the wheel's angle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Domain {
    /// Frequency in hertz.
    #[default]
    Time,
    /// Order: cycles per wheel revolution.
    Angle,
}

/// An amplitude spectrum.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum {
    pub domain: Domain,
    /// Hertz ([`Domain::Time`]) or orders ([`Domain::Angle`]), from the first bin up.
    pub x: Vec<f64>,
    /// Amplitude in the trace's own unit: a sine of amplitude `A` at a bin peaks at `A`.
    pub amplitude: Vec<f64>,
    /// Segments averaged.
    pub averages: usize,
}

/// The wheel's rotation frequency over a selection (hertz): where it mostly was (the 10th
/// and 90th percentiles of `|ω|/2π`) and its mean.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotationBand {
    pub low_hz: f64,
    pub high_hz: f64,
    pub mean_hz: f64,
}

/// Wheel speeds below this (rad/s) are a wheel at rest: no rotation to speak of.
const TURNING_RAD_S: f64 = 0.5;
/// Angle-domain resampling: samples per wheel revolution (orders up to 16 resolved).
pub const SAMPLES_PER_REV: usize = 32;

/// The rotation band of `speed_rad_s`, or `None` if the wheel turned on less than half the
/// samples (a spectrum of a wheel at rest has no rotation frequency).
pub fn rotation_band(speed_rad_s: &[f64]) -> Option<RotationBand> {
    let mut hz: Vec<f64> = speed_rad_s
        .iter()
        .filter(|w| w.is_finite() && w.abs() > TURNING_RAD_S)
        .map(|w| w.abs() / core::f64::consts::TAU)
        .collect();
    if hz.is_empty() || 2 * hz.len() < speed_rad_s.len() {
        return None;
    }
    hz.sort_by(f64::total_cmp);
    let at = |q: f64| hz[((hz.len() - 1) as f64 * q).round() as usize];
    let mean_hz = hz.iter().sum::<f64>() / hz.len() as f64;
    Some(RotationBand { low_hz: at(0.1), high_hz: at(0.9), mean_hz })
}

/// The spectrum of `x` sampled every `dt_s`, over segments of `segment` samples (fewer if the
/// selection is shorter; `None` below 16 samples or with a gap: non-finite values).
pub fn time_spectrum(x: &[f64], dt_s: f64, segment: usize) -> Option<Spectrum> {
    let (amplitude, averages, n) = welch(x, segment)?;
    let df = 1.0 / (n as f64 * dt_s);
    let x = (1..=amplitude.len()).map(|k| k as f64 * df).collect();
    Some(Spectrum { domain: Domain::Time, x, amplitude, averages })
}

/// The spectrum of `x` against the wheel's angle: `x` resampled at [`SAMPLES_PER_REV`] points
/// per revolution of the angle integrated from `speed_rad_s` (its magnitude: the angle the
/// wheel has turned through), over segments of `revolutions` turns. `None` where the wheel
/// turned less than two segments' worth, or the data have gaps.
pub fn angle_spectrum(x: &[f64], speed_rad_s: &[f64], dt_s: f64, revolutions: usize) -> Option<Spectrum> {
    let n = x.len().min(speed_rad_s.len());
    if n < 2 || x[..n].iter().chain(&speed_rad_s[..n]).any(|v| !v.is_finite()) {
        return None;
    }
    // The angle at each sample: the trapezoid integral of |ω|.
    let mut angle = Vec::with_capacity(n);
    let mut a = 0.0;
    angle.push(0.0);
    for k in 1..n {
        a += 0.5 * (speed_rad_s[k - 1].abs() + speed_rad_s[k].abs()) * dt_s;
        angle.push(a);
    }
    let step = core::f64::consts::TAU / SAMPLES_PER_REV as f64;
    let count = (a / step).floor() as usize;
    let segment = revolutions.max(1) * SAMPLES_PER_REV;
    if count < 2 * segment {
        return None;
    }
    // Linear interpolation of x at each angle step (the angle never falls).
    let mut resampled = Vec::with_capacity(count);
    let mut k = 0;
    for i in 0..count {
        let target = i as f64 * step;
        while k + 1 < n - 1 && angle[k + 1] < target {
            k += 1;
        }
        let (a0, a1) = (angle[k], angle[k + 1]);
        let f = if a1 > a0 { ((target - a0) / (a1 - a0)).clamp(0.0, 1.0) } else { 0.0 };
        resampled.push(x[k] + f * (x[k + 1] - x[k]));
    }
    let (amplitude, averages, n) = welch(&resampled, segment)?;
    let per_order = SAMPLES_PER_REV as f64 / n as f64;
    let x = (1..=amplitude.len()).map(|k| k as f64 * per_order).collect();
    Some(Spectrum { domain: Domain::Angle, x, amplitude, averages })
}

/// A peak that stands out of a spectrum, and which band it sits in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// Hertz or order, as the spectrum's `x`.
    pub x: f64,
    pub amplitude: f64,
    /// How far it stands above the median of the bins around it (dB).
    pub above_db: f64,
    /// The band of `bands` (counted from 1: the rotation, then its harmonics) that holds it,
    /// widened by half a bin on each side.
    pub harmonic: Option<usize>,
}

/// A peak counts if it stands this far above its surroundings (dB).
const PEAK_DB: f64 = 10.0;
/// The surroundings: this many bins on each side, the peak's own three left out.
const AROUND_BINS: usize = 10;

/// The strongest local maximum of `s` that stands [`PEAK_DB`] above the median of the bins
/// around it, and which of `bands` (low, high in `s.x`'s unit) holds it; `None` if nothing
/// stands out. The first bin is left out: a trend's leakage sits there.
pub fn strongest_peak(s: &Spectrum, bands: &[(f64, f64)]) -> Option<Peak> {
    let a = &s.amplitude;
    let bin = if s.x.len() > 1 { s.x[1] - s.x[0] } else { 0.0 };
    let mut best: Option<Peak> = None;
    for i in 1..a.len().saturating_sub(1) {
        if a[i] < a[i - 1] || a[i] < a[i + 1] || a[i] <= 0.0 {
            continue;
        }
        let mut around: Vec<f64> = (i.saturating_sub(AROUND_BINS)..(i + AROUND_BINS + 1).min(a.len()))
            .filter(|j| j.abs_diff(i) > 1)
            .map(|j| a[j])
            .collect();
        if around.len() < 4 {
            continue;
        }
        around.sort_by(f64::total_cmp);
        let median = around[around.len() / 2].max(1e-12);
        let above_db = 20.0 * (a[i] / median).log10();
        if above_db < PEAK_DB || best.is_some_and(|b| b.amplitude >= a[i]) {
            continue;
        }
        let x = s.x[i];
        let harmonic = bands.iter().position(|(lo, hi)| lo - bin / 2.0 <= x && x <= hi + bin / 2.0).map(|k| k + 1);
        best = Some(Peak { x, amplitude: a[i], above_db, harmonic });
    }
    best
}

/// The periodic Hann window of `n` samples, the one every Welch estimate here uses.
pub(crate) fn hann(n: usize) -> Vec<f64> {
    (0..n).map(|j| 0.5 - 0.5 * (core::f64::consts::TAU * j as f64 / n as f64).cos()).collect()
}

/// Welch's amplitude spectrum of `x` over Hann segments of `segment` samples (half overlap):
/// per bin 1…n/2 the RMS over segments of `2·|X_k|/Σw`, the segments averaged and their
/// length. `None` below 16 samples or with non-finite values.
fn welch(x: &[f64], segment: usize) -> Option<(Vec<f64>, usize, usize)> {
    let n = segment.min(x.len());
    if n < 16 || x.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let window = hann(n);
    let gain: f64 = window.iter().sum();
    // cos and sin of 2πm/n, looked up as m = j·k mod n: no trigonometry in the loop.
    let table: Vec<(f64, f64)> = (0..n)
        .map(|m| {
            let w = core::f64::consts::TAU * m as f64 / n as f64;
            (w.cos(), w.sin())
        })
        .collect();
    let bins = n / 2;
    let mut power = vec![0.0; bins];
    let mut averages = 0;
    let mut start = 0;
    let mut buf = vec![0.0; n];
    while start + n <= x.len() {
        let part = &x[start..start + n];
        let mean = part.iter().sum::<f64>() / n as f64;
        for ((b, v), w) in buf.iter_mut().zip(part).zip(&window) {
            *b = (v - mean) * w;
        }
        for (k, p) in power.iter_mut().enumerate() {
            let k = k + 1;
            let (mut re, mut im) = (0.0, 0.0);
            for (j, b) in buf.iter().enumerate() {
                let (c, s) = table[(j * k) % n];
                re += b * c;
                im -= b * s;
            }
            let amp = 2.0 * (re * re + im * im).sqrt() / gain;
            *p += amp * amp;
        }
        averages += 1;
        start += (n / 2).max(1);
    }
    Some((power.into_iter().map(|p| (p / averages as f64).sqrt()).collect(), averages, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 0.3 amplitude sine at 1.5625 Hz (a bin of a 512-sample segment at 100 Hz) on a
    /// constant: its peak there, at 0.3, and nothing else near it.
    #[test]
    fn a_sine_peaks_at_its_frequency_with_its_amplitude() {
        let x: Vec<f64> =
            (0..3000).map(|k| 5.0 + 0.3 * (core::f64::consts::TAU * 1.5625 * k as f64 * 0.01).sin()).collect();
        let s = time_spectrum(&x, 0.01, 512).unwrap();
        let (i, peak) = s.amplitude.iter().enumerate().fold((0, 0.0), |b, (i, a)| if *a > b.1 { (i, *a) } else { b });
        assert!((s.x[i] - 1.5625).abs() < 1e-9, "{}", s.x[i]);
        assert!((peak - 0.3).abs() < 0.01, "{peak}");
        assert!(s.amplitude.iter().enumerate().filter(|(j, _)| j.abs_diff(i) > 2).all(|(_, a)| *a < 0.01));
        assert_eq!(s.averages, 10);
        assert!(time_spectrum(&x[..10], 0.01, 512).is_none());
        assert!(time_spectrum(&[f64::NAN; 100], 0.01, 512).is_none());
    }

    /// An eccentric wheel's ripple (±0.25 rad/s once per revolution) while the wheel speeds
    /// up from 6 to 12 rad/s: smeared in time, one sharp peak at order 1 in angle.
    #[test]
    fn a_wheel_locked_ripple_sits_at_order_1_however_the_speed_varies() {
        let dt = 0.01;
        let mut angle = 0.0;
        let speed: Vec<f64> = (0..6000)
            .map(|k| {
                let base = 6.0 + 6.0 * k as f64 / 6000.0;
                angle += base * dt;
                base + 0.25 * angle.sin()
            })
            .collect();
        let s = angle_spectrum(&speed, &speed, dt, 8).unwrap();
        let (i, peak) = s.amplitude.iter().enumerate().fold((0, 0.0), |b, (i, a)| if *a > b.1 { (i, *a) } else { b });
        assert!((s.x[i] - 1.0).abs() < 1e-9, "peak at order {}", s.x[i]);
        assert!((peak - 0.25).abs() < 0.03, "{peak}");
        // In time the same ripple spreads over 0.95–1.91 Hz: no bin holds it.
        let t = time_spectrum(&speed, dt, 512).unwrap();
        let in_band = t.x.iter().zip(&t.amplitude).filter(|(f, _)| (0.9..2.0).contains(*f));
        assert!(in_band.map(|(_, a)| *a).fold(0.0, f64::max) < 0.7 * peak);
        let band = rotation_band(&speed).unwrap();
        assert!((band.low_hz - 6.6 / core::f64::consts::TAU).abs() < 0.05, "{band:?}");
        assert!((band.high_hz - 11.4 / core::f64::consts::TAU).abs() < 0.05, "{band:?}");
        assert!(band.low_hz < band.mean_hz && band.mean_hz < band.high_hz);
    }

    #[test]
    fn a_wheel_at_rest_has_no_rotation_and_no_angle_spectrum() {
        let still = vec![0.0; 1000];
        assert_eq!(rotation_band(&still), None);
        assert!(angle_spectrum(&still, &still, 0.01, 8).is_none());
    }

    /// The loop's own 3.2 Hz oscillation on a wheel turning at 1.4 Hz: the strongest peak,
    /// outside the wheel's band; a ripple at the wheel's rate sits in band 1; noise alone
    /// has no peak.
    #[test]
    fn the_strongest_peak_is_found_and_placed_against_the_wheel() {
        let tau = core::f64::consts::TAU;
        // White noise of ±0.01 from a linear congruential generator, the same every run.
        let noise: Vec<f64> = (0..3000u64)
            .scan(1u64, |s, _| {
                *s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
                Some(0.02 * ((*s >> 11) as f64 / (1u64 << 53) as f64 - 0.5))
            })
            .collect();
        let noise = |k: usize| noise[k];
        let bands = [(1.3, 1.5), (2.6, 3.0), (3.9, 4.5)];
        let x: Vec<f64> = (0..3000)
            .map(|k| {
                10.0 + 0.3 * (tau * 3.2 * k as f64 * 0.01).sin() + 0.05 * (tau * 1.4 * k as f64 * 0.01).sin() + noise(k)
            })
            .collect();
        let s = time_spectrum(&x, 0.01, 512).unwrap();
        let p = strongest_peak(&s, &bands).unwrap();
        assert!((p.x - 3.2).abs() < 0.2 && p.harmonic.is_none() && p.above_db > 20.0, "{p:?}");
        let wheel: Vec<f64> = (0..3000).map(|k| 10.0 + 0.2 * (tau * 1.4 * k as f64 * 0.01).sin() + noise(k)).collect();
        let p = strongest_peak(&time_spectrum(&wheel, 0.01, 512).unwrap(), &bands).unwrap();
        assert_eq!(p.harmonic, Some(1), "{p:?}");
        let flat: Vec<f64> = (0..3000).map(noise).collect();
        assert_eq!(strongest_peak(&time_spectrum(&flat, 0.01, 512).unwrap(), &bands), None);
    }
}
