//! Step metrics measured on a recording: for every reference change and motor, how the wheel
//! answered. Computed on the measured speed as it is — on the encoder's 0.1636 rad/s lattice,
//! ripple and all — with no smoothing: a settling band narrower than one encoder step could
//! never be met, so the band is the wider of 2 % of the step and one step. A figure the data
//! cannot give (a step that never reaches 90 % has no rise or overshoot, one that never stays
//! in the band no settling time, one held under 2 s no steady error) is `None`, never an
//! invented number. A wheel with a ripple wider than the band (the lab's eccentric wheel,
//! ±0.3 rad/s) never settles by this definition; its steady sd shows the ripple.

use std::path::Path;

use protocol::{MAX_VOLTAGE_V, SPEED_STEP_RAD_S};

use super::{AnalysisError, RunData};
use crate::store::{Signal, Store};

/// How long the speed must stay inside the band, to the end of the step, to count as settled.
pub const SETTLED_FOR_S: f64 = 0.5;
/// The steady state is the last second of a settled step.
pub const STEADY_S: f64 = 1.0;

/// One motor's signals over a recording (index 0 = motor 1). `command_v` is the PI output
/// before the clamp, where the recording has it.
#[derive(Debug, Clone, Copy)]
pub struct StepInput<'a> {
    pub motor: protocol::Wheel,
    pub t_s: &'a [f64],
    pub speed_rad_s: &'a [f64],
    pub reference_rad_s: &'a [f64],
    pub voltage_v: &'a [f64],
    pub command_v: Option<&'a [f64]>,
}

pub use crate::recorded::StepMetrics;

/// The settling band of a step of `delta_rad_s`: 2 %, or one encoder step where that is wider.
pub fn band_rad_s(delta_rad_s: f64) -> f64 {
    (0.02 * delta_rad_s.abs()).max(f64::from(SPEED_STEP_RAD_S))
}

/// Every reference change of `input`, measured up to the next change (or the end).
pub fn steps(input: &StepInput<'_>) -> Vec<StepMetrics> {
    let n = input.t_s.len().min(input.speed_rad_s.len()).min(input.reference_rad_s.len());
    let r = &input.reference_rad_s[..n];
    let mut changes: Vec<usize> =
        (1..n).filter(|&k| r[k].is_finite() && r[k - 1].is_finite() && r[k] != r[k - 1]).collect();
    changes.push(n);
    changes.windows(2).filter_map(|w| measure(input, w[0], w[1])).collect()
}

/// The metrics of the step at sample `k0` (reference changes there), held until `k1`.
fn measure(input: &StepInput<'_>, k0: usize, k1: usize) -> Option<StepMetrics> {
    let (t, w, r) = (input.t_s, input.speed_rad_s, input.reference_rad_s);
    let (from, to) = (r[k0 - 1], r[k0]);
    let delta = to - from;
    let t0 = t[k0];
    let dt = |k: usize| if k + 1 < t.len() { t[k + 1] - t[k] } else { t[k] - t[k.saturating_sub(1)] };
    // Progress towards the new reference, 0 at the old one, 1 at the new one.
    let progress = |k: usize| (w[k] - from) / delta;
    let first = |level: f64| (k0..k1).find(|&k| progress(k) >= level);
    let rise_s = match (first(0.1), first(0.9)) {
        (Some(a), Some(b)) => Some(t[b] - t[a]),
        _ => None,
    };
    let peak = (k0..k1).map(progress).fold(f64::NEG_INFINITY, f64::max);
    let overshoot_percent = first(0.9).map(|_| ((peak - 1.0) * 100.0).max(0.0));
    let band = band_rad_s(delta);
    let outside = (k0..k1).rev().find(|&k| (w[k] - to).abs() > band);
    let settle_from = outside.map_or(k0, |k| k + 1);
    let settled = settle_from < k1 && t[k1 - 1] + dt(k1 - 1) - t[settle_from] >= SETTLED_FOR_S;
    let settling_s = settled.then(|| t[settle_from] - t0);
    // The last second of a step held at least twice that long: what the wheel settles into,
    // settled or not (a wheel held below its reference by the ceiling has a real error).
    let held_s = t[k1 - 1] + dt(k1 - 1) - t0;
    let steady: Vec<f64> = if held_s >= 2.0 * STEADY_S {
        let start = t[k1 - 1] - STEADY_S;
        (k0..k1).filter(|&k| t[k] > start).map(|k| to - w[k]).collect()
    } else {
        Vec::new()
    };
    let (steady_error_rad_s, steady_sd_rad_s) = if !steady.is_empty() {
        let mean = steady.iter().sum::<f64>() / steady.len() as f64;
        let var = steady.iter().map(|e| (e - mean) * (e - mean)).sum::<f64>() / steady.len() as f64;
        (Some(mean), Some(var.sqrt()))
    } else {
        (None, None)
    };
    let peak_of = |xs: &[f64]| {
        xs[k0..k1.min(xs.len())]
            .iter()
            .copied()
            .filter(|x| x.is_finite())
            .fold(None, |best: Option<f64>, x| Some(best.map_or(x, |b| if x.abs() > b.abs() { x } else { b })))
    };
    let peak_voltage_v = peak_of(input.voltage_v);
    let clamp = AT_CLAMP_V;
    let clamped_s = peak_voltage_v
        .map(|_| (k0..k1.min(input.voltage_v.len())).filter(|&k| input.voltage_v[k].abs() >= clamp).map(dt).sum());
    let peak_command_v = input.command_v.and_then(peak_of);
    let iae = (k0..k1).map(|k| (to - w[k]).abs() * dt(k)).sum();
    Some(StepMetrics {
        motor: input.motor,
        t_s: t0,
        from_rad_s: from,
        to_rad_s: to,
        rise_s,
        overshoot_percent,
        settling_s,
        settled,
        steady_error_rad_s,
        steady_sd_rad_s,
        peak_voltage_v,
        clamped_s,
        peak_command_v,
        iae,
    })
}

/// The steps of both motors of a session (live, replayed, or read from a recording).
pub fn of_store(store: &Store) -> Vec<StepMetrics> {
    let mut out: Vec<StepMetrics> =
        protocol::Wheel::ALL.into_iter().flat_map(|m| window(store, m, f64::NEG_INFINITY, f64::INFINITY)).collect();
    by_time(&mut out);
    out
}

/// A voltage this close to ±6 V is on the clamp (a logged f32 of 6.0 reads back a hair off).
pub const AT_CLAMP_V: f64 = MAX_VOLTAGE_V as f64 - 1e-3;

/// In time order, motor 1 before motor 2 at the same moment.
fn by_time(steps: &mut [StepMetrics]) {
    steps.sort_by(|a, b| a.t_s.total_cmp(&b.t_s).then(a.motor.cmp(&b.motor)));
}

impl<'a> StepInput<'a> {
    /// `motor` of a run read from a file (no PI command column there).
    pub fn of_run(run: &'a RunData, motor: protocol::Wheel) -> Self {
        let i = motor.index();
        StepInput {
            motor,
            t_s: &run.t_s,
            speed_rad_s: &run.speed_rad_s[i],
            reference_rad_s: &run.reference_rad_s[i],
            voltage_v: &run.voltage_v[i],
            command_v: None,
        }
    }
}

/// The steps of `motor` between `from_t_s` and `to_t_s` of a session: cheap enough for a
/// panel to measure the step it predicted on every frame.
pub fn window(store: &Store, motor: protocol::Wheel, from_t_s: f64, to_t_s: f64) -> Vec<StepMetrics> {
    let s = &store.series;
    let i = motor.index();
    let (a, b) = (s.t_s.partition_point(|&t| t < from_t_s), s.t_s.partition_point(|&t| t <= to_t_s));
    let col = |sig: Signal| s.trace(sig).values()[a..b].iter().map(|v| f64::from(*v)).collect::<Vec<f64>>();
    let (w, r, u, c) =
        (col(Signal::Speed(i)), col(Signal::Reference(i)), col(Signal::Voltage(i)), col(Signal::Command(i)));
    steps(&StepInput {
        motor,
        t_s: &s.t_s[a..b],
        speed_rad_s: &w,
        reference_rad_s: &r,
        voltage_v: &u,
        command_v: c.iter().any(|x| x.is_finite()).then_some(&c[..]),
    })
}

/// The steps in a recording (MCAP) or a CSV file with reference columns. A file without
/// references has no steps: that is said, not returned empty.
pub fn of_file(path: &Path) -> Result<Vec<StepMetrics>, AnalysisError> {
    let mut head = [0u8; 8];
    let is_mcap = std::fs::File::open(path)
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head))
        .is_ok_and(|()| head == mcap::MAGIC);
    let out = if is_mcap {
        let (_, store) = crate::record::read::info(path)?;
        of_store(&store)
    } else {
        let run: RunData = super::load(path)?;
        if run.reference_rad_s.iter().all(|r| r.iter().all(|x| !x.is_finite())) {
            return Err(AnalysisError::Unusable {
                path: path.to_owned(),
                reason: "no reference column (r1, r2): no steps to measure".into(),
            });
        }
        let mut out: Vec<StepMetrics> =
            protocol::Wheel::ALL.into_iter().flat_map(|m| steps(&StepInput::of_run(&run, m))).collect();
        by_time(&mut out);
        out
    };
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A first-order answer `w = to·(1 − e^{−(t−t0)/τ})` to a step at 1 s, sampled at 10 ms.
    fn first_order(tau_s: f64, to: f64, len_s: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = (len_s / 0.01) as usize;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
        let r: Vec<f64> = t.iter().map(|&t| if t >= 1.0 { to } else { 0.0 }).collect();
        let w: Vec<f64> =
            t.iter().map(|&t| if t >= 1.0 { to * (1.0 - (-(t - 1.0) / tau_s).exp()) } else { 0.0 }).collect();
        (t, w, r)
    }

    fn input<'a>(t: &'a [f64], w: &'a [f64], r: &'a [f64], u: &'a [f64]) -> StepInput<'a> {
        StepInput {
            motor: protocol::Wheel::Left,
            t_s: t,
            speed_rad_s: w,
            reference_rad_s: r,
            voltage_v: u,
            command_v: None,
        }
    }

    #[test]
    fn a_first_order_step_has_the_textbook_rise_and_settling() {
        let (t, w, r) = first_order(0.2, 8.0, 5.0);
        let u = vec![1.0; t.len()];
        let s = steps(&input(&t, &w, &r, &u));
        assert_eq!(s.len(), 1);
        let m = &s[0];
        assert_eq!((m.t_s, m.from_rad_s, m.to_rad_s, m.motor), (1.0, 0.0, 8.0, protocol::Wheel::Left));
        // Rise 10-90 % is τ·ln 9 = 0.439 s; no overshoot.
        assert!((m.rise_s.unwrap() - 0.2 * 9f64.ln()).abs() < 0.015, "{m:?}");
        assert_eq!(m.overshoot_percent, Some(0.0));
        // The band is 2 % of 8 = 0.16 rad/s, just under one encoder step (0.1636): τ·ln(8/0.1636).
        let want = 0.2 * (8.0 / f64::from(SPEED_STEP_RAD_S)).ln();
        assert!((m.settling_s.unwrap() - want).abs() < 0.015, "{m:?} vs {want}");
        assert!(m.settled && m.steady_error_rad_s.unwrap().abs() < 1e-6);
        // IAE of a first-order step: to·τ.
        assert!((m.iae - 8.0 * 0.2).abs() < 0.05, "{}", m.iae);
        assert_eq!(m.peak_command_v, None);
        assert_eq!(m.clamped_s, Some(0.0));
    }

    #[test]
    fn overshoot_and_the_clamp_are_measured_and_a_step_down_counts_the_same() {
        // An underdamped answer falling from 5 to −5, past it by 39 % (e^{−0.3π}) at x = π/10.
        let n = 400;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
        let r: Vec<f64> = t.iter().map(|&t| if t >= 0.5 { -5.0 } else { 5.0 }).collect();
        let w: Vec<f64> = t
            .iter()
            .map(|&t| {
                if t < 0.5 {
                    5.0
                } else {
                    let x = t - 0.5;
                    -5.0 + 10.0 * (-x * 3.0).exp() * (x * 10.0).cos()
                }
            })
            .collect();
        let u: Vec<f64> = t.iter().map(|&t| if (0.5..0.8).contains(&t) { -6.0 } else { 0.0 }).collect();
        let c: Vec<f64> = t.iter().map(|&t| if (0.5..0.8).contains(&t) { -40.0 } else { 0.0 }).collect();
        let mut inp = input(&t, &w, &r, &u);
        inp.command_v = Some(&c);
        let m = &steps(&inp)[0];
        assert!((m.overshoot_percent.unwrap() - 100.0 * (-0.3 * std::f64::consts::PI).exp()).abs() < 2.0, "{m:?}");
        assert!((m.clamped_s.unwrap() - 0.3).abs() < 0.015);
        assert_eq!((m.peak_voltage_v, m.peak_command_v), (Some(-6.0), Some(-40.0)));
    }

    #[test]
    fn a_staircase_on_the_encoder_lattice_gives_one_row_per_step() {
        // References 0 → 2 → 4 → 6 rad/s every 2 s; a first-order wheel (τ 0.15 s) measured
        // in whole counts: every step is found, rises, and settles into the one-count band.
        let q = f64::from(SPEED_STEP_RAD_S);
        let n = 800;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
        let r: Vec<f64> = t.iter().map(|&t| 2.0 * (t / 2.0).floor().min(3.0)).collect();
        let mut x = 0.0;
        let mut counts = 0.0_f64;
        let mut counted = 0.0;
        let w: Vec<f64> = r
            .iter()
            .map(|&target| {
                x += (target - x) * (1.0 - (-0.01f64 / 0.15).exp());
                counts += x / q;
                let m = (counts.floor() - counted) * q;
                counted = counts.floor();
                m
            })
            .collect();
        let u = vec![2.0; n];
        let s = steps(&input(&t, &w, &r, &u));
        let pairs: Vec<(f64, f64)> = s.iter().map(|m| (m.from_rad_s, m.to_rad_s)).collect();
        assert_eq!(pairs, [(0.0, 2.0), (2.0, 4.0), (4.0, 6.0)]);
        for m in &s {
            assert!(m.settled, "{m:?}");
            // τ·ln 9 = 0.33 s, to within the lattice's jitter.
            assert!((m.rise_s.unwrap() - 0.15 * 9f64.ln()).abs() < 0.06, "{m:?}");
            assert!(m.steady_error_rad_s.unwrap().abs() < q, "{m:?}");
        }
    }

    #[test]
    fn a_step_that_never_gets_there_says_so_instead_of_inventing_numbers() {
        // Up to 8 rad/s but the wheel stops at 5 (a ceiling): never 90 %, never settled.
        let (t, w, r) = first_order(0.2, 5.0, 4.0);
        let r: Vec<f64> = r.iter().map(|x| if *x > 0.0 { 8.0 } else { 0.0 }).collect();
        let u = vec![6.0; t.len()];
        let m = &steps(&input(&t, &w, &r, &u))[0];
        assert_eq!((m.rise_s, m.overshoot_percent, m.settling_s, m.settled), (None, None, None, false));
        // Held below the reference: a real steady error of 3 rad/s (not a settled one).
        assert!((m.steady_error_rad_s.unwrap() - 3.0).abs() < 0.01, "{m:?}");
        assert!((m.clamped_s.unwrap() - 3.0).abs() < 0.015);
        // On the encoder lattice, a settled step still settles (the band is one step wide).
        let (t, w, r) = first_order(0.2, 8.0, 5.0);
        let q = f64::from(SPEED_STEP_RAD_S);
        let wq: Vec<f64> = w.iter().map(|x| (x / q).round() * q).collect();
        let m = &steps(&input(&t, &wq, &r, &u))[0];
        assert!(m.settled, "{m:?}");
    }
}
