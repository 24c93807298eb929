//! The frequency response measured on the independent generator (`ident/tests/ident/generator`:
//! its own physics, integration, coloured load noise and encoder counts), driven by the
//! robot's own chirp generator: it matches the generator's exact response where coherent, up
//! to 10 Hz, and the coherence falls where the noise, not the input, moves the wheel.

use crate::generator::{Drive, MEASUREMENT_RMS, Motor, Rng, TICK_S};
use firmware_shim::excite::Exciter;
use protocol::{Excitation, Waveform};
use station::analysis::frf;

/// The robot's own generator about 0 V (the plain motor is linear: no dead zone to clear).
fn excite(waveform: Waveform, amplitude_v: f32) -> Vec<f64> {
    let mut g = Exciter::new(Excitation { waveform, offset_v: 0.0, amplitude_v });
    core::iter::from_fn(|| g.next()).map(|s| f64::from(s.voltage_v)).collect()
}

/// The generator's motor from command samples to measured-speed samples: `K/(1 + jωτ)`, its
/// delay, the hold of the command over a tick and the count difference's average over one
/// (half a tick each, and a `sinc` each on the gain).
fn exact(m: &Motor, hz: f64) -> (f64, f64) {
    let w = core::f64::consts::TAU * hz;
    let x = w * TICK_S / 2.0;
    let sinc = if x == 0.0 { 1.0 } else { x.sin() / x };
    let gain = m.gain_rad_s_per_v / (1.0 + (w * m.tau_s).powi(2)).sqrt() * sinc * sinc;
    let phase = -(w * m.tau_s).atan() - w * (m.delay_s + TICK_S);
    (20.0 * gain.log10(), phase.to_degrees())
}

#[test]
fn the_response_of_the_independent_motor_is_its_exact_one_where_coherent() {
    let mut compared = 0;
    for seed in 0..4u64 {
        let m = Motor::plain(seed);
        let mut rng = Rng(seed ^ 0xF00D);
        // The robot's PRBS with 20 ms bits: stationary, flat to 10 Hz and beyond.
        let u = excite(Waveform::Prbs { bit_ticks: 2, bits: 3000 }, 3.0);
        let run = crate::generator::run(m, &Drive::Open(u.clone()), 0.3 * MEASUREMENT_RMS, 0.4, &mut rng);
        let f = frf::h1(&u, &run.speed_rad_s, TICK_S, 512, 10.0);
        for p in f.points.iter().skip(1).filter(|p| p.coherence > 0.9 && p.hz <= 10.0) {
            let (db, deg) = exact(&m, p.hz);
            assert!((p.magnitude_db - db).abs() < 1.0, "seed {seed}: {p:?} against {db:.2} dB");
            assert!((p.phase_deg - deg).abs() < 5.0, "seed {seed}: {p:?} against {deg:.1}°");
            compared += 1;
        }
        let coherent_top = f.points.iter().filter(|p| p.coherence > 0.9).map(|p| p.hz).fold(0.0, f64::max);
        assert!(coherent_top > 7.0, "seed {seed}: coherent only to {coherent_top} Hz");
        // The delay read off the phase slope holds the generator's (plus the tick's hold and
        // average).
        let [lo, hi] = f.delay_interval_s.unwrap();
        let truth = m.delay_s + TICK_S;
        assert!(lo - 0.005 <= truth && truth <= hi + 0.005, "seed {seed}: {truth} s outside {lo}..{hi}");
    }
    assert!(compared >= 4 * 45, "{compared} points compared (50 a run, 0.2 to 10 Hz)");
}

/// The same load noise under two inputs: the robot's PRBS of 20 ms bits, and one of 0.2 s bits
/// (what the laptop can send), which puts no power near 5 Hz. Wherever the noise, not the
/// input, moves the wheel the coherence falls, and those points are flagged, not hidden.
#[test]
fn coherence_falls_where_the_noise_dominates() {
    let m = Motor::plain(11);
    let fast = excite(Waveform::Prbs { bit_ticks: 2, bits: 3000 }, 3.0);
    let slow = excite(Waveform::Prbs { bit_ticks: 20, bits: 300 }, 3.0);
    let noise = 30.0 * MEASUREMENT_RMS;
    let fast_run = crate::generator::run(m, &Drive::Open(fast.clone()), noise, 0.2, &mut Rng(0xBEEF));
    let slow_run = crate::generator::run(m, &Drive::Open(slow.clone()), noise, 0.2, &mut Rng(0xBEEF));
    let f = frf::h1(&fast, &fast_run.speed_rad_s, TICK_S, 512, 10.0);
    let s = frf::h1(&slow, &slow_run.speed_rad_s, TICK_S, 512, 10.0);
    let near_null = |f: &frf::Frf| mean(f, 4.5, 5.5);
    // Near 5 Hz the slow bits put nothing in; the fast ones do.
    assert!(near_null(&s) < 0.4, "the slow bits leave 5 Hz to the noise: {}", near_null(&s));
    assert!(near_null(&f) > 0.8, "the fast bits drive 5 Hz: {}", near_null(&f));
    // Below 1 Hz the fast bits spread their power thin (up to 50 Hz) under a load noise that
    // lives there; the slow bits put theirs where it is.
    let (slow_low, fast_low) = (mean(&s, 0.2, 1.0), mean(&f, 0.2, 1.0));
    assert!(slow_low > 0.6 && fast_low < slow_low - 0.2, "below 1 Hz: slow {slow_low}, fast {fast_low}");
    let flagged: Vec<f64> = s.points.iter().filter(|p| p.flagged).map(|p| p.hz).collect();
    assert!(flagged.iter().any(|hz| (4.5..5.5).contains(hz)), "{flagged:?}");
    assert_eq!(s.points.len(), f.points.len(), "flagged points are kept");
}

/// The mean coherence over `lo..hi` Hz.
fn mean(f: &frf::Frf, lo: f64, hi: f64) -> f64 {
    let c: Vec<f64> = f.points.iter().filter(|p| (lo..hi).contains(&p.hz)).map(|p| p.coherence).collect();
    c.iter().sum::<f64>() / c.len() as f64
}
