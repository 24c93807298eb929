//! The robot's excitation generator (protocol v4): one voltage per 10 ms tick for a chirp, a
//! PRBS or a multisine, so the signal is resolved up to 20 Hz rather than the 2 Hz a laptop
//! sending acknowledged levels every 50 ms can reach. Pure and allocation-free: the firmware
//! runs it in its tick, the station runs the same code for its laptop-side plans and previews.

use core::f32::consts::{PI, TAU};

use protocol::{Excitation, MAX_TONES, PERIOD_S, Waveform};

/// The PRBS register's seed: any non-zero 15-bit value.
pub const PRBS_SEED: u16 = 0x2d5a;
/// A multisine tone's amplitude is `amplitude / (CREST · √(N/2))`, so the sum's RMS is a third
/// of the amplitude. On log-spaced tones Schroeder's phases keep the peak at 1.4–4.5 times the
/// RMS (measured for 1–32 tones over 10–120 s): fewer than 0.5 % of the ticks touch the band,
/// and those are clamped to it.
pub const MULTISINE_CREST: f32 = 3.0;

/// One value of the generator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    pub voltage_v: f32,
    /// The chirp's instantaneous frequency.
    pub frequency_hz: Option<f32>,
}

/// A running excitation: call [`Exciter::next`] once per tick until it returns `None`.
#[derive(Debug, Clone, PartialEq)]
pub struct Exciter {
    excitation: Excitation,
    tick: u32,
    ticks: u32,
    lfsr: u16,
    /// Multisine: each tone's frequency (Hz), 0 beyond `tones`.
    tones_hz: [f32; MAX_TONES as usize],
}

impl Exciter {
    /// The caller has checked `excitation` with `Limits::excitation_ok`; out-of-range numbers
    /// still give a bounded signal (the band is clamped), never a panic.
    pub fn new(excitation: Excitation) -> Exciter {
        let ticks = excitation.waveform.ticks();
        let mut tones_hz = [0.0; MAX_TONES as usize];
        if let Waveform::Multisine { f0_hz, f1_hz, tones, duration_s: _ } = excitation.waveform {
            multisine_grid(f0_hz, f1_hz, tones, ticks as f32 * PERIOD_S, &mut tones_hz);
        }
        Exciter { excitation, tick: 0, ticks, lfsr: PRBS_SEED, tones_hz }
    }

    pub fn excitation(&self) -> &Excitation {
        &self.excitation
    }

    /// Ticks applied so far.
    pub fn tick(&self) -> u32 {
        self.tick
    }

    /// The whole length in ticks.
    pub fn ticks(&self) -> u32 {
        self.ticks
    }

    /// The multisine's tones, as placed on the run's frequency grid.
    pub fn tones_hz(&self) -> impl Iterator<Item = f32> + '_ {
        self.tones_hz.iter().copied().take_while(|f| *f > 0.0)
    }

    /// The value for the coming tick, or `None` once the excitation has run its length.
    #[allow(clippy::should_implement_trait)] // an Iterator would hide the end's meaning
    pub fn next(&mut self) -> Option<Step> {
        if self.tick >= self.ticks {
            return None;
        }
        let Excitation { waveform, offset_v, amplitude_v } = self.excitation;
        let t_s = self.tick as f32 * PERIOD_S;
        let (unit, frequency_hz) = match waveform {
            Waveform::Chirp { f0_hz, f1_hz, .. } => {
                let (phase, f) = chirp_at(f0_hz, f1_hz, self.ticks as f32 * PERIOD_S, t_s);
                (libm::sinf(phase), Some(f))
            }
            Waveform::Prbs { bit_ticks, .. } => {
                if self.tick > 0 && self.tick.is_multiple_of(u32::from(bit_ticks.max(1))) {
                    self.lfsr = lfsr15(self.lfsr);
                }
                (if self.lfsr & 1 == 1 { 1.0 } else { -1.0 }, None)
            }
            Waveform::Multisine { .. } => {
                let n = self.tones_hz().count().max(1) as f32;
                let each = 1.0 / (MULTISINE_CREST * libm::sqrtf(n / 2.0));
                let sum: f32 = self
                    .tones_hz()
                    .enumerate()
                    .map(|(k, f)| libm::sinf(TAU * f * t_s + schroeder(k as u32 + 1, n)))
                    .sum();
                ((each * sum).clamp(-1.0, 1.0), None)
            }
        };
        self.tick += 1;
        let amplitude_v = if amplitude_v.is_finite() { amplitude_v.max(0.0) } else { 0.0 };
        Some(Step { voltage_v: offset_v + amplitude_v * unit, frequency_hz })
    }
}

/// The logarithmic chirp's phase (rad) and instantaneous frequency at `t_s` of `length_s`:
/// `f(t) = f0·r^(t/T)` with `r = f1/f0`, phase `2π·f0·T·(r^(t/T) − 1)/ln r`.
pub fn chirp_at(f0_hz: f32, f1_hz: f32, length_s: f32, t_s: f32) -> (f32, f32) {
    let k = libm::logf(f1_hz / f0_hz) / length_s;
    if !(k.is_finite() && k > 0.0) {
        return (TAU * f0_hz * t_s, f0_hz);
    }
    let grow = libm::expf(k * t_s);
    (TAU * f0_hz * (grow - 1.0) / k, f0_hz * grow)
}

/// One step of the 15-bit Fibonacci register `x¹⁵ + x¹⁴ + 1` (period 32767).
pub fn lfsr15(s: u16) -> u16 {
    let bit = (s ^ (s >> 1)) & 1;
    ((s >> 1) | (bit << 14)) & 0x7fff
}

/// Schroeder's phase for tone `k` of `n` (1-based): a low crest factor for a flat spectrum.
fn schroeder(k: u32, n: f32) -> f32 {
    let k = k as f32;
    -PI * k * (k - 1.0) / n
}

/// `tones` frequencies log spaced from `f0` to `f1`, each moved to a whole number of periods
/// in `length_s` (so the sum repeats cleanly and a window over the run sees each tone whole),
/// at least one period, each above the last; written into `out`, 0 after the last.
fn multisine_grid(f0_hz: f32, f1_hz: f32, tones: u8, length_s: f32, out: &mut [f32]) {
    let n = usize::from(tones).min(out.len());
    let df = 1.0 / length_s.max(PERIOD_S);
    let mut last = 0.0_f32;
    let mut placed = 0;
    for k in 0..n {
        let share = if n > 1 { k as f32 / (n - 1) as f32 } else { 0.0 };
        let f = f0_hz * libm::powf(f1_hz / f0_hz, share);
        let mut cycles = libm::roundf(f / df).max(1.0);
        if cycles * df <= last {
            cycles = libm::roundf(last / df) + 1.0;
        }
        let on_grid = cycles * df;
        if !(on_grid.is_finite() && on_grid < 0.5 / PERIOD_S) {
            break;
        }
        out[placed] = on_grid;
        last = on_grid;
        placed += 1;
    }
    for slot in &mut out[placed..] {
        *slot = 0.0;
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::vec::Vec;

    use super::*;

    fn run(waveform: Waveform) -> Vec<Step> {
        let mut e = Exciter::new(Excitation { waveform, offset_v: 3.0, amplitude_v: 1.5 });
        core::iter::from_fn(|| e.next()).collect()
    }

    #[test]
    fn a_chirp_sweeps_logarithmically_within_its_band() {
        let steps = run(Waveform::Chirp { f0_hz: 0.1, f1_hz: 10.0, duration_s: 40.0 });
        assert_eq!(steps.len(), 4000);
        assert!(steps.iter().all(|s| (1.5..=4.5).contains(&s.voltage_v)));
        assert_eq!(steps[0].voltage_v, 3.0, "starts at the offset (sin 0)");
        let f = |i: usize| steps[i].frequency_hz.unwrap_or(f32::NAN);
        assert!((f(0) - 0.1).abs() < 1e-6);
        assert!((f(2000) - 1.0).abs() < 1e-3, "half way, log: {}", f(2000));
        assert!((f(3999) - 10.0).abs() < 0.02, "{}", f(3999));
        // The instantaneous frequency is the phase's slope: count the zero crossings.
        let crossings = steps.windows(2).filter(|w| (w[0].voltage_v - 3.0) * (w[1].voltage_v - 3.0) < 0.0).count();
        let cycles = 0.1 * 40.0 * (100.0_f32 - 1.0) / 100.0_f32.ln();
        assert!((crossings as f32 / 2.0 - cycles).abs() < 3.0, "{crossings} crossings, {cycles} cycles");
    }

    #[test]
    fn a_prbs_holds_each_bit_and_is_balanced() {
        let steps = run(Waveform::Prbs { bit_ticks: 5, bits: 800 });
        assert_eq!(steps.len(), 4000);
        assert!(steps.iter().all(|s| s.frequency_hz.is_none()));
        assert!(steps.iter().all(|s| s.voltage_v == 1.5 || s.voltage_v == 4.5));
        assert!(steps.chunks(5).all(|c| c.iter().all(|s| s.voltage_v == c[0].voltage_v)), "held 5 ticks");
        let highs = steps.iter().filter(|s| s.voltage_v > 3.0).count();
        assert!((1800..=2200).contains(&highs), "{highs}");
        // The register's period is 2¹⁵ − 1.
        let mut s = PRBS_SEED;
        let period = (1..=40_000).find(|_| {
            s = lfsr15(s);
            s == PRBS_SEED
        });
        assert_eq!(period, Some(32_767));
    }

    #[test]
    fn a_multisine_puts_whole_periods_of_distinct_tones_in_the_band() {
        let mut e = Exciter::new(Excitation {
            waveform: Waveform::Multisine { f0_hz: 0.1, f1_hz: 10.0, tones: 20, duration_s: 40.0 },
            offset_v: 3.0,
            amplitude_v: 1.5,
        });
        let tones: Vec<f32> = e.tones_hz().collect();
        assert_eq!(tones.len(), 20);
        assert!(tones.windows(2).all(|w| w[1] > w[0]));
        assert!((tones[0] - 0.1).abs() < 1e-6 && (tones[19] - 10.0).abs() < 1e-3, "{tones:?}");
        assert!(tones.iter().all(|f| ((f * 40.0) - libm::roundf(f * 40.0)).abs() < 1e-3), "on the 1/40 Hz grid");
        let v: Vec<f32> = core::iter::from_fn(|| e.next()).map(|s| s.voltage_v).collect();
        assert!(v.iter().all(|v| (1.5..=4.5).contains(v)));
        let clipped = v.iter().filter(|v| **v == 1.5 || **v == 4.5).count();
        assert!(clipped < 20, "the crest allowance keeps the sum inside: {clipped} ticks clipped");
        let rms = (v.iter().map(|v| (v - 3.0).powi(2)).sum::<f32>() / v.len() as f32).sqrt();
        assert!(rms > 0.4, "power where it is wanted: rms {rms} V");
        // More tones than the grid has room for between f0 and f1 stop at Nyquist, not panic.
        let mut grid = [0.0; 32];
        multisine_grid(0.01, 20.0, 32, 0.05, &mut grid);
        assert!(grid.iter().all(|f| *f < 50.0));
    }
}
