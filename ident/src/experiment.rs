//! Identification experiments on the simulated robot: an excitation of steps and ramps in
//! both directions at several voltages (what a student should run on the real robot too), and
//! open-loop runs of it. The analysis never sees how the data was made, only the series.

use alloc::vec::Vec;

use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};

use super::sim::Series;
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
