//! Laps compared: runs aligned at a lap's start (`lap:N`), on a distance axis, with each lap's
//! time and mean speed side by side and their differences from the first run's lap. Laps are
//! found as `groundstation laps` finds them (the start line in the line byte, the student's lap
//! marks, or odometry closing on itself: [`crate::analysis::laps`]).

use serde::Serialize;

use super::bounds::Interval;
use super::{ComparedRun, Difference, Input};
use crate::analysis::laps::{Lap, LapSource, laps_of};

/// How far a lap's start or end may lie from where it was read: one tick (the start line is
/// placed between ticks within 4 ms on the simulated tracks; a lap mark or odometry's nearest
/// approach is a sample).
pub const BOUNDARY_S: f64 = 0.01;

/// One run's lap at the alignment point, as the table shows it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LapJson {
    pub lap: usize,
    pub source: LapSource,
    /// On the run's own clock.
    pub start_s: f64,
    pub time_s: f64,
    /// Where the lap's true time lies, given where its ends were read.
    pub time_interval_s: [f64; 2],
    /// `r·ω̄`, m/s, and where it truly lies.
    pub mean_speed_m_s: f64,
    pub mean_speed_interval_m_s: [f64; 2],
    pub mean_wheel_speed_rad_s: f64,
    /// The lab's distance, `r·ω̄·T`, m.
    pub distance_m: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub line_lost: Option<usize>,
}

impl LapJson {
    fn of(l: &Lap, source: LapSource) -> LapJson {
        let (t, d) = (l.time_s, l.distance_m);
        let (t_lo, t_hi) = ((t - 2.0 * BOUNDARY_S).max(f64::MIN_POSITIVE), t + 2.0 * BOUNDARY_S);
        LapJson {
            lap: l.lap,
            source,
            start_s: l.start_s,
            time_s: t,
            time_interval_s: [t_lo, t_hi],
            mean_speed_m_s: l.mean_speed_m_s,
            // The distance is the encoder's count (whole counts: exact to a count or two over
            // a lap of thousands); the time's ends carry the uncertainty.
            mean_speed_interval_m_s: [d / t_hi, d / t_lo],
            mean_wheel_speed_rad_s: l.mean_wheel_speed_rad_s,
            distance_m: d,
            line_lost: l.line_lost,
        }
    }
}

/// Every lap of a run, and how they were found.
pub fn laps(input: &Input) -> (LapSource, Vec<Lap>) {
    let w = [input.speed_rad_s[0].as_slice(), input.speed_rad_s[1].as_slice()];
    let v = [input.voltage_v[0].as_slice(), input.voltage_v[1].as_slice()];
    laps_of(&input.t_s, w, Some(v), &input.line, &input.lap_marks)
}

/// The `index`-th lap (1-based) of a run, as the table shows it.
pub fn lap(input: &Input, index: usize) -> Result<LapJson, super::NoEvent> {
    let (source, found) = laps(input);
    match found.get(index.wrapping_sub(1)) {
        Some(l) => Ok(LapJson::of(l, source)),
        None if found.is_empty() => Err(super::NoEvent::NoLaps),
        None => Err(super::NoEvent::TooFewLaps { found: found.len(), wanted: index }),
    }
}

/// The distance the robot has travelled since the run's start at each sample, m (odometry's
/// path length, as the Laps view's distance axis).
pub fn distance_along(input: &Input) -> Vec<f64> {
    crate::analysis::laps::path_length(&crate::odometry::integrate(
        &input.t_s,
        &input.speed_rad_s[0],
        &input.speed_rad_s[1],
    ))
}

/// Each run's lap against the first run's: lap time and mean speed, each with its interval.
pub fn differences(runs: &[ComparedRun]) -> Vec<Difference> {
    let mut with = runs.iter().filter_map(|r| Some((r, r.lap.as_ref()?)));
    let Some((first, a)) = with.next() else { return Vec::new() };
    let interval = |a: [f64; 2], b: [f64; 2]| -> Interval { [Some(b[0] - a[1]), Some(b[1] - a[0])] };
    with.flat_map(|(run, b)| {
        [
            ("lap_time_s", b.time_s - a.time_s, interval(a.time_interval_s, b.time_interval_s)),
            (
                "mean_speed_m_s",
                b.mean_speed_m_s - a.mean_speed_m_s,
                interval(a.mean_speed_interval_m_s, b.mean_speed_interval_m_s),
            ),
        ]
        .map(|(metric, value, interval)| Difference {
            run: run.label.clone(),
            against: first.label.clone(),
            metric,
            value,
            interval,
        })
    })
    .collect()
}
