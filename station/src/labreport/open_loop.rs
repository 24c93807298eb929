//! Lab 2's tables (2–4): one row per held voltage step from rest, read by the lab's tangent
//! method and fitted by the station beside it, with what the tangent method misreads there;
//! and each run's figure (measured, baseline, extended).

use std::path::Path;

use ident::sim::Segment;
use serde::Serialize;

use super::file_name;
use super::twin::{BuiltIn, built_in_twin};
use crate::analysis::{self, RunData};
use crate::compare::align::REST_V;

/// One open-loop step (Tables 2–3; Table 4 where both motors were driven together).
#[derive(Debug, Clone, Serialize)]
pub struct StepRow {
    pub file: String,
    pub motor: u8,
    /// Both motors driven in the run (the lab's Table 4).
    pub combined: bool,
    /// The motor driver's mode, where the recording or its name says.
    pub drive_mode: Option<crate::recorded::DriveMode>,
    pub input_v: f64,
    /// The mean speed over the hold's last second.
    pub omega_rad_s: f64,
    /// `ω / u`, rad/s/V.
    pub mu: f64,
    /// The lab's tangent method on this run: time constant and delay.
    pub t_s: Option<f64>,
    pub tau_s: Option<f64>,
    /// The span the row was read from, s on the run's clock: the hold.
    pub span_s: [f64; 2],
    /// The station's own fit of the step: first order plus delay with 95 % intervals.
    pub fit: Option<Fit>,
    /// What the tangent method misreads here.
    pub note: Option<String>,
    /// The built-in robot (the lab's, as the station simulates it) driven by the same voltages:
    /// its steady speed and tangent T over the same hold, for the gap.
    pub built_in: Option<BuiltIn>,
}

/// The station's fit of one step: first order plus delay, each with its 95 % interval
/// (widened for correlated residuals, see [`ident::stepfit`]).
#[derive(Debug, Clone, Serialize)]
pub struct Fit {
    pub gain: f64,
    pub time_constant_s: f64,
    pub delay_s: f64,
    pub intervals: FitIntervals,
    /// What the residuals are worth in independent samples.
    pub effective_samples: f64,
    pub rms_rad_s: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct FitIntervals {
    pub gain: [f64; 2],
    pub time_constant_s: [f64; 2],
    pub delay_s: [f64; 2],
}

impl From<ident::stepfit::StepFit> for Fit {
    fn from(f: ident::stepfit::StepFit) -> Self {
        Fit {
            gain: f.gain_rad_s_per_v,
            time_constant_s: f.time_constant_s,
            delay_s: f.delay_s,
            intervals: FitIntervals {
                gain: f.gain_interval,
                time_constant_s: f.time_constant_interval_s,
                delay_s: f.delay_interval_s,
            },
            effective_samples: f.effective_samples,
            rms_rad_s: f.rms_rad_s,
        }
    }
}

/// The fit starts this long before the step, at rest.
const FIT_REST_S: f64 = 0.2;

/// The start of the note on a step whose speed moves at once; the report explains it once.
pub const AT_ONCE_NOTE: &str = "the speed moves within";

/// What the tangent method misreads on a step, against the fit where there is one.
fn misreads(t_s: Option<f64>, tau_s: Option<f64>, fit: Option<&Fit>, dt: f64) -> Option<String> {
    let mut notes = Vec::new();
    match tau_s {
        None => notes.push("the tangent method found no step it could read (one that settles for 1.5 s)".to_owned()),
        Some(tau) if tau < AT_ONCE_TICKS * dt => {
            notes.push(format!("{AT_ONCE_NOTE} {:.0} ms of the step: the tangent reads no delay", tau * 1000.0))
        }
        Some(_) => {}
    }
    let Some(f) = fit else { return (!notes.is_empty()).then(|| notes.join("; ")) };
    for (what, value, [lo, hi], scale, unit) in
        [("T", t_s, f.intervals.time_constant_s, 1.0, "s"), ("τ", tau_s, f.intervals.delay_s, 1000.0, "ms")]
    {
        let Some(v) = value else { continue };
        if v < lo || v > hi {
            let digits = if unit == "s" { 3 } else { 0 };
            notes.push(format!(
                "the tangent's {what} of {:.digits$} {unit} lies outside the fit's {:.digits$}–{:.digits$} {unit}: one \
                 slope, read at one instant through the wheel's ripple and the encoder's steps, stands for the whole \
                 rise",
                v * scale,
                lo * scale,
                hi * scale
            ));
        }
    }
    if notes.is_empty() {
        notes.push("nothing the fit disputes: the tangent's T and τ lie inside its intervals".to_owned());
    }
    Some(notes.join("; "))
}

/// A run's step rows, each with the built-in robot's answer to the same voltages.
pub(super) fn step_rows_beside_built_in(file: &Path, run: &RunData) -> Vec<StepRow> {
    let twin = built_in_twin(run).map(|t| step_rows(file, &t, false)).unwrap_or_default();
    step_rows(file, run, true)
        .into_iter()
        .map(|mut row| {
            row.built_in =
                twin.iter().find(|t| t.motor == row.motor).map(|t| BuiltIn { omega_rad_s: t.omega_rad_s, t_s: t.t_s });
            row
        })
        .collect()
}

/// A tangent delay under this many ticks is the speed moving at once (the lab's recordings
/// move within 0–20 ms of a step).
const AT_ONCE_TICKS: f64 = 2.5;
/// A held step must last this long to give a steady speed (the last second of it).
const MIN_HOLD_S: f64 = 2.0;

/// Each motor's first held voltage step from rest in an open-loop run, as a row; with the
/// station's own fit of it where `with_fit`.
fn step_rows(file: &Path, run: &RunData, with_fit: bool) -> Vec<StepRow> {
    let Some(dt) = run.dt_s() else { return Vec::new() };
    let driven: Vec<usize> = (0..2).filter(|&m| run.voltage_v[m].iter().any(|u| u.abs() > REST_V)).collect();
    let mut out = Vec::new();
    for &m in &driven {
        let (u, w) = (&run.voltage_v[m], &run.speed_rad_s[m]);
        let Some(k0) = u.iter().position(|x| x.abs() > REST_V) else { continue };
        let level = u[k0];
        let k1 = (k0..u.len()).find(|&k| !u[k].is_finite() || (u[k] - level).abs() > 0.02).unwrap_or(u.len());
        if (k1 - k0) as f64 * dt < MIN_HOLD_S {
            continue;
        }
        let last = (1.0 / dt).round() as usize;
        let tail: Vec<f64> = w[k1 - last..k1].iter().copied().filter(|x| x.is_finite()).collect();
        if tail.is_empty() {
            continue;
        }
        let omega = tail.iter().sum::<f64>() / tail.len() as f64;
        let series = analysis::series(run, m);
        let tangent = series.as_ref().and_then(ident::stats::tangent_method);
        let (t_s, tau_s) = (tangent.as_ref().map(|t| t.time_constant_s), tangent.as_ref().map(|t| t.delay_s));
        let fit = series.as_ref().filter(|_| with_fit).and_then(|s| {
            let rest = (FIT_REST_S / dt).round() as usize;
            ident::stepfit::fit_step(s, Segment { start: k0.saturating_sub(rest), end: k1 }).map(Fit::from)
        });
        let note = misreads(t_s, tau_s, fit.as_ref(), dt);
        let t0 = run.t_s.first().copied().unwrap_or(0.0);
        out.push(StepRow {
            file: file_name(file),
            motor: m as u8 + 1,
            combined: driven.len() == 2,
            drive_mode: run.drive_mode,
            input_v: level,
            omega_rad_s: omega,
            mu: omega / level,
            t_s,
            tau_s,
            span_s: [run.t_s[k0] - t0, run.t_s[k1 - 1] - t0],
            fit,
            note,
            built_in: None,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    /// An open-loop step to `v` from rest at 1 s, held `hold_s`, settling at `w`.
    fn step(name: &str, v: f64, w: f64, hold_s: f64) -> (PathBuf, RunData) {
        let n = ((1.0 + hold_s) / 0.01) as usize;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
        let u: Vec<f64> = t.iter().map(|&t| if t >= 1.0 { v } else { 0.0 }).collect();
        let speed: Vec<f64> =
            t.iter().map(|&t| if t >= 1.0 { w * (1.0 - (-(t - 1.0) / 0.3).exp()) } else { 0.0 }).collect();
        let run = RunData::from_columns(
            name,
            t,
            [speed, vec![0.0; n]],
            [u, vec![0.0; n]],
            [vec![f64::NAN; n], vec![f64::NAN; n]],
        );
        (PathBuf::from(format!("{name}.csv")), run)
    }

    #[test]
    fn a_held_step_gives_its_steady_speed_gain_and_tangent() {
        let (f, run) = step("dataM1_35M2_0", 3.5, 6.9, 8.0);
        let rows = step_rows(&f, &run, true);
        assert_eq!(rows.len(), 1, "{rows:?}");
        let r = &rows[0];
        assert_eq!((r.motor, r.combined), (1, false));
        assert!((r.omega_rad_s - 6.9).abs() < 0.01 && (r.mu - 6.9 / 3.5).abs() < 0.01, "{r:?}");
        assert!((r.t_s.unwrap() - 0.3).abs() < 0.05, "{r:?}");
        // This motor moves on the first sample: the tangent's delay is no delay.
        assert!(r.note.as_deref().is_some_and(|n| n.contains("reads no delay")), "{r:?}");
        assert_eq!(r.span_s, [1.0, 8.99]);
    }

    #[test]
    fn the_station_fits_each_step_beside_the_tangent() {
        let (f, run) = step("dataM1_35M2_0", 3.5, 6.9, 8.0);
        let r = &step_rows(&f, &run, true)[0];
        let fit = r.fit.as_ref().expect("a fit");
        let inside = |i: [f64; 2], x: f64| i[0] <= x && x <= i[1];
        assert!((fit.gain - 6.9 / 3.5).abs() < 0.02 && inside(fit.intervals.gain, fit.gain), "{fit:?}");
        assert!((fit.time_constant_s - 0.3).abs() < 0.02, "{fit:?}");
        assert!(fit.intervals.delay_s[0] >= 0.0 && fit.delay_s < 0.015, "{fit:?}");
        assert!(step_rows(&f, &run, false)[0].fit.is_none());
    }
}
