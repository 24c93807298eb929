//! Forward&Coast against Forward&Brake: how a wheel slows against how it speeds up. The
//! first-order model slows a wheel on the same time constant it speeds it up with. That is a
//! braking driver: on a step down the shorted winding's back-EMF current brakes the wheel. A
//! coasting driver leaves the winding open where it would brake, and the wheel runs down on
//! friction alone, several times slower.
//!
//! The test reads each held open-loop step's time to 63 % of its change, steps up and steps
//! down apart. Each step is one measurement, and steps are independent of each other even
//! where the samples inside one are not. The ratio of the down time to the up time, with a
//! t interval over the steps, names the coast where it is clearly above 1. It rules the coast
//! out where the interval stays below [`COAST_RATIO`], and leaves it undecided otherwise.

use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;

use super::sim::Series;
use super::stats::t_quantile;
use super::{Considered, Finding, Verdict};

/// A step down taking this many times a step up's time is coasting.
pub const COAST_RATIO: f64 = 1.25;
/// A step's speed change must be at least this (about 12 encoder steps) to be timed.
const MIN_CHANGE_RAD_S: f64 = 2.0;
/// A step must hold this long to settle and be timed.
const MIN_HOLD_S: f64 = 1.5;
/// The speed before a step: its mean over this long.
const BEFORE_S: f64 = 0.3;
/// The speed a step settles at: its mean over the hold's last this long.
const AFTER_S: f64 = 0.5;
/// A voltage change smaller than this is not a step.
const MIN_STEP_V: f64 = 0.3;

/// One timed step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedStep {
    /// Towards a smaller speed the same way round (or to rest).
    pub down: bool,
    pub from_rad_s: f64,
    pub to_rad_s: f64,
    /// Time from the voltage step to 63 % of the speed's change.
    pub t63_s: f64,
}

/// The mean of `w[a..b]`, or `None` where any value is missing.
fn mean(w: &[f64]) -> Option<f64> {
    (!w.is_empty() && w.iter().all(|x| x.is_finite())).then(|| w.iter().sum::<f64>() / w.len() as f64)
}

/// Every held voltage step of an open-loop run whose speed changes by at least
/// [`MIN_CHANGE_RAD_S`] without reversing, timed.
pub fn timed_steps(s: &Series) -> Vec<TimedStep> {
    let (u, w, dt) = (&s.voltage_v, &s.speed_rad_s, s.dt_s);
    let n = u.len().min(w.len());
    let [before, after, hold] = [BEFORE_S, AFTER_S, MIN_HOLD_S].map(|x| (libm::round(x / dt) as usize).max(1));
    let mut out = Vec::new();
    let mut k = 1;
    while k < n {
        if !(u[k].is_finite() && u[k - 1].is_finite()) || (u[k] - u[k - 1]).abs() < MIN_STEP_V {
            k += 1;
            continue;
        }
        let held = u[k..n].iter().take_while(|v| (*v - u[k]).abs() < 1e-6).count();
        let next = k + held;
        if held < hold || k < before {
            k = next.max(k + 1);
            continue;
        }
        // At 0 V the wheel is bound for rest, whether or not it got there before the hold ended
        // (a coasting wheel's run-down can outlast it).
        let settled = if u[k] == 0.0 { Some(0.0) } else { mean(&w[next - after..next]) };
        let (Some(from), Some(to)) = (mean(&w[k - before..k]), settled) else {
            k = next;
            continue;
        };
        let change = to - from;
        let reverses = from * to < 0.0;
        if change.abs() >= MIN_CHANGE_RAD_S && !reverses {
            // The speed smoothed over 5 samples (centred: no lag), against encoder steps and ripple.
            let smooth = |j: usize| {
                let (a, b) = (j.saturating_sub(2), (j + 3).min(next));
                w[a..b].iter().sum::<f64>() / (b - a) as f64
            };
            let progress = |j: usize| (smooth(j) - from) / change;
            if let Some(j) = (k..next).find(|&j| progress(j) >= 0.632) {
                // Between the sample before and this one, linearly.
                let (p0, p1) = (if j > k { progress(j - 1) } else { 0.0 }, progress(j));
                let frac = if p1 > p0 { ((0.632 - p0) / (p1 - p0)).clamp(0.0, 1.0) } else { 1.0 };
                let t63_s = ((j - k) as f64 - 1.0 + frac).max(0.0) * dt + dt;
                out.push(TimedStep { down: to.abs() < from.abs(), from_rad_s: from, to_rad_s: to, t63_s });
            }
        }
        k = next;
    }
    out
}

/// The share of samples on which a voltage changes: a held step's changes almost never, a
/// controller's output almost always.
pub fn changing_share(u: &[f64]) -> f64 {
    let pairs = u.windows(2).filter(|p| p[0].is_finite() && p[1].is_finite());
    let (n, changed) = pairs.fold((0usize, 0usize), |(n, c), p| (n + 1, c + usize::from((p[1] - p[0]).abs() > 1e-6)));
    changed as f64 / n.max(1) as f64
}

/// A controller's voltage changes on most samples.
fn changes_on_most_samples(u: &[f64]) -> bool {
    changing_share(u) > 0.5
}

/// What the steps say about the driver.
#[derive(Debug, Clone, PartialEq)]
pub enum Stopping {
    /// The down time over the up time and its 95 % interval, the mean times (after the delay;
    /// the down time's 95 % interval) and the counts.
    Measured {
        ratio: f64,
        interval: [f64; 2],
        down_s: f64,
        down_interval_s: [f64; 2],
        up_s: f64,
        downs: usize,
        ups: usize,
    },
    /// Why the runs cannot compare them.
    Unmeasured(String),
}

/// The ratio of the steps' down time to their up time over `runs`, each run one motor's
/// open-loop data (runs whose voltage is a controller's are left out: a PI drives a slowing
/// wheel backwards, which neither driver mode changes). `delay_s` (the motor's, fitted) is
/// taken off each time: the wheel answers both ways after it, and the ratio is of the lags.
pub fn stopping(runs: &[Series], delay_s: f64) -> Stopping {
    let open: Vec<&Series> = runs.iter().filter(|s| !changes_on_most_samples(&s.voltage_v)).collect();
    let steps: Vec<TimedStep> = open.iter().flat_map(|s| timed_steps(s)).collect();
    let dt = open.first().map_or(0.01, |s| s.dt_s);
    let logs = |down: bool| -> Vec<f64> {
        steps.iter().filter(|s| s.down == down).map(|s| libm::log((s.t63_s - delay_s).max(0.5 * dt))).collect()
    };
    let (down, up) = (logs(true), logs(false));
    if open.is_empty() {
        return Stopping::Unmeasured(String::from(
            "no open-loop run: a controller's voltage hides how the driver slows the wheel",
        ));
    }
    if down.is_empty() || up.is_empty() {
        return Stopping::Unmeasured(format!(
            "{} held step(s) up and {} down of {MIN_CHANGE_RAD_S} rad/s or more: a step down cannot be compared with a \
             step up",
            up.len(),
            down.len()
        ));
    }
    if down.len() + up.len() < 3 {
        return Stopping::Unmeasured(String::from(
            "one step up and one down: too few to tell how the wheel slows from the noise",
        ));
    }
    let m = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let (md, mu) = (m(&down), m(&up));
    let ss = |x: &[f64], c: f64| x.iter().map(|v| (v - c) * (v - c)).sum::<f64>();
    let dof = down.len() + up.len() - 2;
    // Pooled spread of the log times; at least what reading a time to half a tick allows.
    let floor = 0.5 * dt / libm::exp(mu.min(md));
    let var = if dof > 0 { (ss(&down, md) + ss(&up, mu)) / dof as f64 } else { 0.0 };
    let var = var.max(floor * floor);
    let se = libm::sqrt(var * (1.0 / down.len() as f64 + 1.0 / up.len() as f64));
    let se_down = libm::sqrt(var / down.len() as f64);
    let t = t_quantile(dof.max(1), false);
    let ratio = libm::exp(md - mu);
    Stopping::Measured {
        ratio,
        interval: [libm::exp(md - mu - t * se), libm::exp(md - mu + t * se)],
        down_s: libm::exp(md),
        down_interval_s: [libm::exp(md - t * se_down), libm::exp(md + t * se_down)],
        up_s: libm::exp(mu),
        downs: down.len(),
        ups: up.len(),
    }
}

/// The experiment that decides it.
fn suggestion(motor: usize) -> String {
    format!(
        "hold motor {motor} at a voltage until it settles, then drop it to 0 V and hold 1.5 s or more, at a few \
         voltages (`experiment --plan voltage-step` does one), in the drive mode the lab labels its runs by"
    )
}

/// The coast's verdict on one motor (0 = motor 1) from its runs: a finding where it is named,
/// and the verdict with its reason.
pub(crate) fn verdict(motor: usize, runs: &[Series], delay_s: f64, floor_rad_s: f64) -> (Option<Finding>, Considered) {
    let n = motor + 1;
    let entry = |verdict, reason: String, suggestion| Considered {
        effect: NAME,
        motor,
        verdict,
        reason,
        suggestion,
        explained_rms_rad_s: None,
        floor_rad_s,
    };
    let (ratio, [lo, hi], down_s, down_interval_s, up_s, downs, ups) = match stopping(runs, delay_s) {
        Stopping::Measured { ratio, interval, down_s, down_interval_s, up_s, downs, ups } => {
            (ratio, interval, down_s, down_interval_s, up_s, downs, ups)
        }
        Stopping::Unmeasured(why) => return (None, entry(Verdict::Undecided, why, Some(suggestion(n)))),
    };
    let read = format!(
        "63 % of a step down takes {down_s:.2} s after the delay against {up_s:.2} s for a step up, over {downs} down \
         and {ups} up: ratio {ratio:.2} ({lo:.2}–{hi:.2})"
    );
    if lo > COAST_RATIO {
        let evidence = format!(
            "Motor {n} slows {ratio:.1} times slower than it speeds up: {read}. The driver leaves the winding open where \
             it would brake (Forward&Coast), so the wheel runs down on friction; the first-order model slows it as fast \
             as it speeds it up, as a braking driver (Forward&Brake) does. Measured on the steps, not in the extended \
             model."
        );
        let finding = Finding {
            effect: NAME,
            parameters: alloc::vec![("stop_time_ratio", ratio), ("stop_time_s", down_s)],
            intervals: alloc::vec![("stop_time_ratio", [lo, hi]), ("stop_time_s", down_interval_s)],
            evidence: evidence.clone(),
            fit_before_percent: None,
            fit_after_percent: None,
            statistic: None,
        };
        return (Some(finding), entry(Verdict::Named, evidence, None));
    }
    if hi < COAST_RATIO {
        let why = if hi < 1.0 {
            format!("{read}: it stops faster than it starts, the opposite of coasting (friction brakes it)")
        } else {
            format!("{read}, below {COAST_RATIO}: it slows as it speeds up, as a braking driver (Forward&Brake) does")
        };
        return (None, entry(Verdict::NotSeen, why, None));
    }
    (None, entry(Verdict::Undecided, format!("{read}: the interval reaches past {COAST_RATIO}"), Some(suggestion(n))))
}

/// The effect's name, as the simulator's `--effects` spells it.
pub const NAME: &str = "coast";

#[cfg(test)]
mod tests {
    use super::*;

    /// A first-order wheel (gain 2.5, T 0.3 s) stepped 0 → `v` → 0 → `v` → 0, each held 3 s,
    /// slowing on `down_tau_s`; sampled as the encoder averages over the 10 ms tick.
    fn run(v: f64, down_tau_s: f64) -> Series {
        let (dt, sub) = (0.01, 10);
        let levels = [0.0, v, 0.0, v, 0.0];
        let mut x = 0.0f64;
        let (mut u, mut w) = (Vec::new(), Vec::new());
        for level in levels {
            for _ in 0..300 {
                let target = 2.5 * level;
                let tau = if target.abs() < x.abs() { down_tau_s } else { 0.3 };
                let mut area = 0.0;
                for _ in 0..sub {
                    x += (target - x) * (1.0 - libm::exp(-dt / sub as f64 / tau));
                    area += x;
                }
                u.push(level);
                w.push(area / sub as f64);
            }
        }
        // The voltage logged at a tick acts over the next one.
        u.rotate_left(1);
        Series::new(dt, u, w)
    }

    #[test]
    fn steps_are_timed_up_and_down() {
        let steps = timed_steps(&run(4.0, 0.3));
        assert_eq!(steps.iter().filter(|s| s.down).count(), 2, "{steps:?}");
        assert_eq!(steps.iter().filter(|s| !s.down).count(), 2, "{steps:?}");
        for s in &steps {
            assert!((s.t63_s - 0.3).abs() < 0.02, "{s:?}");
        }
    }

    #[test]
    fn a_coasting_wheel_is_told_from_a_braking_one() {
        let Stopping::Measured { ratio, interval, .. } = stopping(&[run(4.0, 1.2), run(3.0, 1.2)], 0.0) else {
            panic!("measured")
        };
        // 1.2 s against 0.3 s is 4, though a 3 s hold ends before the run-down does (8 % is
        // left): at 0 V the wheel is bound for rest.
        assert!((ratio - 4.0).abs() < 0.2 && interval[0] > COAST_RATIO, "{ratio} {interval:?}");
        let Stopping::Measured { ratio, interval, .. } = stopping(&[run(4.0, 0.3), run(3.0, 0.3)], 0.0) else {
            panic!("measured")
        };
        assert!((ratio - 1.0).abs() < 0.05 && interval[1] < COAST_RATIO, "{ratio} {interval:?}");
    }

    #[test]
    fn runs_without_a_step_down_say_why() {
        let mut only_up = run(4.0, 1.2);
        let n = only_up.len();
        // Held at 4 V from 3 s to the end: one step up, none down.
        let u: Vec<f64> = (0..n).map(|k| if k >= 299 { 4.0 } else { 0.0 }).collect();
        only_up = Series::new(0.01, u, only_up.speed_rad_s.clone());
        let Stopping::Unmeasured(why) = stopping(&[only_up], 0.0) else { panic!("unmeasured") };
        assert!(why.contains("0 down"), "{why}");
    }
}
