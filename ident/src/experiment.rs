//! Identification experiments on the simulated robot: an excitation of steps and ramps in
//! both directions at several voltages (what a student should run on the real robot too),
//! open-loop runs of it, and closed-loop runs through the firmware's PI on reference steps.
//! The analysis never sees how the data was made, only the series.

use alloc::vec::Vec;

use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};

use super::sim::Series;
use model::Pi;
use model::robot::{PERIOD_S, RobotConfig, SimRobot};

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
}

/// `samples` voltages at the 10 ms period: a slow ramp (1 V/s) to half of `max_v`, then holds
/// and ramps of 1–3 s to levels of 0.3–`max_v` volts, alternating direction every two moves,
/// starting and ending at rest. The slow ramp and the low levels are there on purpose: a
/// breakaway voltage is only seen where the voltage dwells near it.
pub fn excitation(seed: u64, samples: usize, max_v: f64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(samples);
    let rest = (0.5 / PERIOD_S) as usize;
    out.resize(rest.min(samples), 0.0);
    let mut sign = if rng.next_u64() & 1 == 0 { 1.0 } else { -1.0 };
    // First a slow ramp (1 V/s) to half the maximum: the breakaway is seen only where the
    // voltage passes it slowly.
    let ramp = (0.5 * max_v / PERIOD_S) as usize;
    out.extend((1..=ramp).map(|i| sign * 0.5 * max_v * i as f64 / ramp as f64));
    let mut level = sign * 0.5 * max_v;
    let mut moves = 0;
    while out.len() < samples.saturating_sub(rest) {
        if moves % 2 == 0 && moves > 0 {
            sign = -sign;
        }
        moves += 1;
        let target = sign * uniform(&mut rng, 0.3, max_v);
        let hold = (uniform(&mut rng, 1.2, 2.5) / PERIOD_S) as usize;
        let ramp = if rng.next_u64() % 3 == 0 { (uniform(&mut rng, 0.8, 2.0) / PERIOD_S) as usize } else { 0 };
        for i in 0..ramp {
            out.push(level + (target - level) * (i + 1) as f64 / ramp as f64);
        }
        level = target;
        out.extend(core::iter::repeat_n(level, hold));
    }
    out.truncate(samples.saturating_sub(rest));
    out.resize(samples, 0.0);
    out
}

/// A recorded run: per motor what the encoder measured, and the true speeds (for tests that
/// need to know how strong a hidden effect is).
#[derive(Debug, Clone)]
pub struct Run {
    pub measured: [Series; 2],
    pub true_speed_rad_s: [Vec<f64>; 2],
}

/// Drives a fresh robot with `voltages` (per motor, same length) open loop.
pub fn open_loop(config: RobotConfig, voltages: &[Vec<f64>; 2]) -> Run {
    let n = voltages[0].len().min(voltages[1].len());
    let mut robot = SimRobot::new(config);
    let mut measured = [Vec::with_capacity(n), Vec::with_capacity(n)];
    let mut truth = [Vec::with_capacity(n), Vec::with_capacity(n)];
    // Log as the firmware does: the speed read at tick k, and the voltage computed then
    // (applied until tick k+1).
    let mut speed = [0.0f32; 2];
    for (v0, v1) in voltages[0].iter().zip(&voltages[1]) {
        for m in 0..2 {
            measured[m].push(f64::from(speed[m]));
            truth[m].push(robot.true_speed_rad_s()[m]);
        }
        let v = [*v0 as f32, *v1 as f32];
        speed = robot.step(v);
    }
    let [m0, m1] = measured;
    Run {
        measured: [
            Series::new(PERIOD_S, voltages[0][..n].to_vec(), m0),
            Series::new(PERIOD_S, voltages[1][..n].to_vec(), m1),
        ],
        true_speed_rad_s: truth,
    }
}

/// `samples` speed references at the 10 ms period: holds of 1.5–3 s at 2–14 rad/s (some past
/// a ceiling), alternating direction every two holds, rests between, starting at rest — the
/// lab's PI tests with the keypad's setpoints.
pub fn reference_steps(seed: u64, samples: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5e7);
    let mut out = Vec::with_capacity(samples);
    out.extend(core::iter::repeat_n(0.0, 30.min(samples)));
    let mut k = 0u32;
    while out.len() < samples {
        let sign = if (k / 2).is_multiple_of(2) { 1.0 } else { -1.0 };
        let level = if k % 5 == 4 { 0.0 } else { sign * uniform(&mut rng, 2.0, 14.0) };
        let hold = (uniform(&mut rng, 1.5, 3.0) / PERIOD_S) as usize;
        out.extend(core::iter::repeat_n(level, hold));
        k += 1;
    }
    out.truncate(samples);
    out
}

/// Drives a fresh robot through the firmware's PI (`gains[m]` = `(kp, ki)`, anti-windup on)
/// following `references` per motor; logs as the firmware does: the speed read at tick k and
/// the voltage the PI applied from then on.
pub fn closed_loop(config: RobotConfig, references: &[Vec<f64>; 2], gains: [(f32, f32); 2]) -> Run {
    let n = references[0].len().min(references[1].len());
    let mut robot = SimRobot::new(config);
    let mut pi = gains.map(|(kp, ki)| Pi::new(kp, ki));
    let mut measured = [Vec::with_capacity(n), Vec::with_capacity(n)];
    let mut volts = [Vec::with_capacity(n), Vec::with_capacity(n)];
    let mut truth = [Vec::with_capacity(n), Vec::with_capacity(n)];
    let mut speed = [0.0f32; 2];
    for (r0, r1) in references[0][..n].iter().zip(&references[1][..n]) {
        let reference = [*r0, *r1];
        let mut v = [0.0f32; 2];
        for m in 0..2 {
            v[m] = pi[m].step(reference[m] as f32, speed[m], PERIOD_S as f32).voltage_v;
            measured[m].push(f64::from(speed[m]));
            volts[m].push(f64::from(v[m]));
            truth[m].push(robot.true_speed_rad_s()[m]);
        }
        speed = robot.step(v);
    }
    let [m0, m1] = measured;
    let [v0, v1] = volts;
    Run { measured: [Series::new(PERIOD_S, v0, m0), Series::new(PERIOD_S, v1, m1)], true_speed_rad_s: truth }
}
