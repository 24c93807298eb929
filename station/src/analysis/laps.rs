//! Laps of a line-following run, and the whole run in the form of the lab's Table 7: duration,
//! mean wheel speed ω̄, mean speed `r·ω̄`, and the distance by the lab's method (`r·ω̄·T`)
//! beside the odometry's. Pure: a run's samples in, figures out.
//!
//! Laps are found, best first: from the start line in the line byte (every photodiode lit for
//! [`START_LINE_TICKS`] ticks or more); from the lap marks the student made (the `L` key); or,
//! failing both, from odometry closing on itself: the path leaves the lap's start by more than
//! [`AWAY_M`] and comes back within [`CLOSE_M`] of it. On a real track odometry drifts (the
//! lab's laps turn about 310° where the track turns 360°), so a run whose path never closes and
//! that has neither gets the whole-run figures alone, and says why.

use protocol::contract::WHEEL_RADIUS_M;
use serde::Serialize;

use super::steps::AT_CLAMP_V;
use crate::odometry::{self, Pose};
use crate::store::LineSeries;

/// Consecutive ticks on the start line that make a crossing (one is a glint).
pub const START_LINE_TICKS: usize = 2;
/// Two start-line crossings closer than this are the same one (the robot weaving over it).
pub const MIN_LAP_S: f64 = 2.0;

/// How a run's laps were found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LapSource {
    /// The start line in the line byte.
    StartLine,
    /// The student's lap marks (the `L` key).
    Marks,
    /// Odometry closing on itself.
    Odometry,
}

impl LapSource {
    pub fn describe(self) -> &'static str {
        match self {
            LapSource::StartLine => "from the start line in the line byte (six photodiodes lit or more)",
            LapSource::Marks => "from the lap marks (the L key)",
            LapSource::Odometry => "where odometry closes on itself",
        }
    }
}

/// How far the path must leave a lap's start before a return counts as closing it, m.
pub const AWAY_M: f64 = 0.5;
/// How near the start a return must come to close the lap, m.
pub const CLOSE_M: f64 = 0.10;

/// The whole run, as the lab's Table 7 gives a lap.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct RunFigures {
    pub duration_s: f64,
    /// The mean over time of the two wheels' mean speed, rad/s.
    pub mean_wheel_speed_rad_s: f64,
    /// `r·ω̄`, m/s.
    pub mean_speed_m_s: f64,
    /// The lab's distance, `r·ω̄·T`, m.
    pub distance_m: f64,
    /// The length of the odometry path, m (it counts a wheel spinning back and forth).
    pub odometry_distance_m: f64,
    /// How far odometry's heading turned over the run, degrees (counter-clockwise positive):
    /// a closed lap of a track turns ±360°.
    pub heading_turned_deg: f64,
}

/// One lap.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Lap {
    /// 1, 2, …
    pub lap: usize,
    pub start_s: f64,
    pub time_s: f64,
    /// The fastest lap of the run.
    pub best: bool,
    pub mean_wheel_speed_rad_s: f64,
    /// `r·ω̄`, m/s.
    pub mean_speed_m_s: f64,
    pub distance_m: f64,
    pub odometry_distance_m: f64,
    /// Line-sensor figures, where the run has the line byte (`None` otherwise).
    pub line_lost: Option<usize>,
    pub line_lost_s: Option<f64>,
    pub yaw_error_rms: Option<f64>,
    /// Time either motor spent on the ±6 V clamp, where the voltage is known.
    pub clamped_s: Option<f64>,
    /// How far odometry's heading turned over the lap, degrees (counter-clockwise positive);
    /// the track turns ±360° a lap.
    pub heading_turned_deg: f64,
}

/// The track width the robot turns with, from laps known to be one circuit each (from the
/// start line or lap marks): odometry's heading turns `r·Δω/D`, so a lap that odometry turns
/// by θ instead of 360° says the wheels act `D·θ/360°` apart — slip and scrub in the turns,
/// or contact points other than the nominal 0.165 m.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrackWidth {
    pub effective_m: f64,
    /// 95 % over the laps (Student's t); `None` from a single lap.
    pub interval_m: Option<[f64; 2]>,
    pub laps: usize,
    /// The mean |turn| odometry gives a lap, degrees.
    pub turned_deg: f64,
    /// Whether the interval excludes the nominal width: a gap to act on.
    pub differs: bool,
    pub verdict: String,
}

/// The distance travelled since the first pose at each pose, m: odometry's path length.
pub fn path_length(poses: &[Pose]) -> Vec<f64> {
    let mut d = 0.0;
    poses
        .iter()
        .enumerate()
        .map(|(k, p)| {
            if k > 0 {
                d += (p.x_m - poses[k - 1].x_m).hypot(p.y_m - poses[k - 1].y_m);
            }
            d
        })
        .collect()
}

/// Each lap against the best one on a distance axis: per lap, `(distance into the lap m, time
/// gained (−) or lost (+) against the best lap at that distance s)`, from odometry's path
/// length. The best lap is the zero line; a lap behind it climbs.
pub fn time_deltas(t_s: &[f64], poses: &[Pose], laps: &[Lap]) -> Vec<Vec<[f64; 2]>> {
    let along = path_length(poses);
    let index = |t: f64| t_s.partition_point(|&x| x < t).min(along.len().saturating_sub(1));
    // (distance into the lap, time into the lap) per sample of a lap.
    let profile = |l: &Lap| -> Vec<(f64, f64)> {
        let (a, b) = (index(l.start_s), index(l.start_s + l.time_s));
        (a..=b.min(along.len().saturating_sub(1))).map(|k| (along[k] - along[a], t_s[k] - t_s[a])).collect()
    };
    let Some(best) = laps.iter().find(|l| l.best) else { return Vec::new() };
    let reference = profile(best);
    // The best lap's time at distance `x`, linearly between its samples.
    let best_time_at = |x: f64| -> Option<f64> {
        let i = reference.partition_point(|p| p.0 < x);
        let (hi, lo) = (reference.get(i)?, reference.get(i.checked_sub(1)?)?);
        let f = if hi.0 > lo.0 { (x - lo.0) / (hi.0 - lo.0) } else { 0.0 };
        Some(lo.1 + f * (hi.1 - lo.1))
    };
    laps.iter().map(|l| profile(l).into_iter().filter_map(|(x, t)| Some([x, t - best_time_at(x)?])).collect()).collect()
}

/// The session's effective track width, from its laps (see [`laps_of`]).
pub fn track_width_of_store(store: &crate::store::Store) -> Option<TrackWidth> {
    let run = super::RunData::from_store(store, String::new(), 0, None);
    let w = [run.speed_rad_s[0].as_slice(), run.speed_rad_s[1].as_slice()];
    let (source, found) = laps_of(&run.t_s, w, None, &run.line, &run.lap_marks);
    effective_track_width(&found, source)
}

/// [`TrackWidth`] from `laps` found by `source`; `None` for laps odometry found itself (they
/// close where odometry says, not where the track does).
pub fn effective_track_width(laps: &[Lap], source: LapSource) -> Option<TrackWidth> {
    if source == LapSource::Odometry || laps.is_empty() {
        return None;
    }
    let nominal = protocol::contract::TRACK_M;
    let widths: Vec<f64> = laps.iter().map(|l| nominal * l.heading_turned_deg.abs() / 360.0).collect();
    let n = widths.len();
    let mean = widths.iter().sum::<f64>() / n as f64;
    let turned_deg = mean / nominal * 360.0;
    let interval_m = (n >= 2).then(|| {
        let sd = (widths.iter().map(|w| (w - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
        let half = ident::stats::t_quantile(n - 1, false) * sd / (n as f64).sqrt();
        [mean - half, mean + half]
    });
    let differs = interval_m.is_some_and(|[lo, hi]| nominal < lo || nominal > hi);
    let verdict = match interval_m {
        None => format!(
            "one lap: odometry turns it by {turned_deg:.0}°, as if the wheels were {mean:.3} m apart (nominal {nominal} \
             m); two laps or more give an interval"
        ),
        Some([lo, hi]) if differs => format!(
            "odometry turns a lap by {turned_deg:.0}° where the track turns 360°: the robot turns as if its wheels \
             were {mean:.3} m apart ({lo:.3}–{hi:.3}), not {nominal} m — wheels slipping or scrubbing in the turns, \
             or contact points off the nominal track; odometry with {mean:.3} m closes the laps"
        ),
        Some([lo, hi]) => format!(
            "odometry turns a lap by {turned_deg:.0}°: the effective track width {mean:.3} m ({lo:.3}–{hi:.3}) holds \
             the nominal {nominal} m"
        ),
    };
    Some(TrackWidth { effective_m: mean, interval_m, laps: n, turned_deg, differs, verdict })
}

/// The figures of samples `a..b` (times `t_s`, wheel speeds in rad/s).
fn figures(t_s: &[f64], w: [&[f64]; 2], poses: &[Pose], a: usize, b: usize) -> RunFigures {
    let b = b.min(t_s.len()).min(w[0].len()).min(w[1].len());
    if b <= a + 1 {
        return RunFigures::default();
    }
    let duration_s = t_s[b - 1] - t_s[a];
    // Time-weighted, so a gap in the samples does not count as time at the speed before it.
    let (mut area, mut span) = (0.0, 0.0);
    for k in a + 1..b {
        let dt = t_s[k] - t_s[k - 1];
        let mean = 0.5 * (w[0][k - 1] + w[1][k - 1]);
        if dt > 0.0 && mean.is_finite() {
            area += mean * dt;
            span += dt;
        }
    }
    let omega = if span > 0.0 { area / span } else { 0.0 };
    let v = odometry::forward_speed_m_s(omega, omega);
    RunFigures {
        duration_s,
        mean_wheel_speed_rad_s: omega,
        mean_speed_m_s: v,
        distance_m: WHEEL_RADIUS_M * omega * duration_s,
        odometry_distance_m: odometry::distance_m(&poses[a.min(poses.len())..b.min(poses.len())]),
        heading_turned_deg: match (poses.get(a), poses.get(b - 1)) {
            (Some(p0), Some(p1)) => (p1.heading_rad - p0.heading_rad).to_degrees(),
            _ => 0.0,
        },
    }
}

/// The whole run's figures.
pub fn whole_run(t_s: &[f64], w: [&[f64]; 2]) -> RunFigures {
    let poses = odometry::integrate(t_s, w[0], w[1]);
    figures(t_s, w, &poses, 0, t_s.len())
}

/// The sample indices at which the odometry path closes on each lap's start: after leaving
/// it by [`AWAY_M`], the nearest approach within [`CLOSE_M`] of it (not the first sample
/// inside, which would cut every lap short by the time it takes to cross that circle).
pub fn closings(poses: &[Pose]) -> Vec<usize> {
    let mut out = Vec::new();
    let Some(mut start) = poses.first().copied() else { return out };
    let mut left = false;
    let mut nearest: Option<(usize, f64)> = None;
    for (k, p) in poses.iter().enumerate() {
        let d = (p.x_m - start.x_m).hypot(p.y_m - start.y_m);
        match nearest {
            Some((_, best)) if d < best => nearest = Some((k, d)),
            Some((at, _)) => {
                // Moving away again: the lap closed at the nearest approach.
                out.push(at);
                start = poses[at];
                left = false;
                nearest = None;
            }
            None if left && d < CLOSE_M => nearest = Some((k, d)),
            None if d > AWAY_M => left = true,
            None => {}
        }
    }
    if let Some((at, _)) = nearest {
        out.push(at);
    }
    out
}

/// The times at which the sensor bar's centre crossed the start line, [`MIN_LAP_S`] apart at
/// least: the middle of each run of [`START_LINE_TICKS`] ticks or more on it
/// ([`crate::line::is_start_line`]), its ends placed between ticks by the number of lit
/// photodiodes either side (a bar meeting the line askew lights them one after another, so
/// the count tells how far into a tick the threshold was passed). On the simulated tracks this
/// puts each crossing within 4 ms of the ground truth's spread, where the ticks alone give 10.
pub fn start_line_crossings(line: &LineSeries) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    let mut k = 0;
    let n = line.line.len();
    while k < n {
        if !crate::line::is_start_line(line.line[k]) {
            k += 1;
            continue;
        }
        let first = k;
        while k < n && crate::line::is_start_line(line.line[k]) {
            k += 1;
        }
        let t = crossing_within(line, first, k - 1);
        if k - first >= START_LINE_TICKS && out.last().is_none_or(|last| t - last >= MIN_LAP_S) {
            out.push(t);
        }
    }
    out
}

/// The middle of the run of ticks `first..=last` on the start line, each end placed within its
/// tick by how the lit count passed the threshold (linearly between the ticks either side).
fn crossing_within(line: &LineSeries, first: usize, last: usize) -> f64 {
    let count = |k: usize| f64::from(line.line[k].count_ones());
    let threshold = f64::from(crate::line::START_LINE_LIT) - 0.5;
    let dt = |k: usize| line.t_s.get(k + 1).map_or(0.01, |t| t - line.t_s[k]);
    let passed = |below: f64, above: f64| ((threshold - below) / (above - below)).clamp(0.0, 1.0);
    let start = match first.checked_sub(1) {
        Some(p) => line.t_s[first] - dt(p) * (1.0 - passed(count(p), count(first))),
        None => line.t_s[first] - 0.5 * dt(first),
    };
    let end = match line.line.get(last + 1) {
        Some(_) => line.t_s[last] + dt(last) * (1.0 - passed(count(last + 1), count(last))),
        None => line.t_s[last] + 0.5 * dt(last),
    };
    0.5 * (start + end)
}

/// A run's laps, found the best way it allows (see the module), each with its figures; the
/// fastest is marked. `marks` are the student's lap marks (session times). Voltages, where
/// known (finite), give each lap's time on the clamp.
pub fn laps_of(
    t_s: &[f64],
    w: [&[f64]; 2],
    voltage_v: Option<[&[f64]; 2]>,
    line: &LineSeries,
    marks: &[f64],
) -> (LapSource, Vec<Lap>) {
    let index = |t: f64| t_s.partition_point(|&x| x < t).min(t_s.len().saturating_sub(1));
    let crossings = start_line_crossings(line);
    let (source, bounds) = if crossings.len() >= 2 {
        (LapSource::StartLine, crossings.iter().map(|&t| index(t)).collect())
    } else if marks.len() >= 2 {
        (LapSource::Marks, marks.iter().map(|&t| index(t)).collect())
    } else {
        let poses = odometry::integrate(t_s, w[0], w[1]);
        let mut b = vec![0];
        b.extend(closings(&poses));
        (LapSource::Odometry, b)
    };
    (source, laps_between(t_s, w, voltage_v, line, &bounds))
}

/// The laps odometry finds in a run (see [`laps_of`] for the line byte and marks).
pub fn laps(t_s: &[f64], w: [&[f64]; 2], voltage_v: Option<[&[f64]; 2]>) -> Vec<Lap> {
    laps_of(t_s, w, voltage_v, &LineSeries::default(), &[]).1
}

/// Laps from sample `bounds[i]` to `bounds[i + 1]`, with the line's figures where it has ticks.
fn laps_between(
    t_s: &[f64],
    w: [&[f64]; 2],
    voltage_v: Option<[&[f64]; 2]>,
    line: &LineSeries,
    bounds: &[usize],
) -> Vec<Lap> {
    let poses = odometry::integrate(t_s, w[0], w[1]);
    let mut out: Vec<Lap> = bounds
        .windows(2)
        .enumerate()
        .filter(|(_, ab)| ab[1] > ab[0])
        .map(|(i, ab)| {
            let (a, b) = (ab[0], ab[1] + 1);
            let f = figures(t_s, w, &poses, a, b);
            let lf = line_figures(line, t_s[a], t_s[b.min(t_s.len()) - 1]);
            Lap {
                lap: i + 1,
                start_s: t_s[a],
                time_s: f.duration_s,
                best: false,
                mean_wheel_speed_rad_s: f.mean_wheel_speed_rad_s,
                mean_speed_m_s: f.mean_speed_m_s,
                distance_m: f.distance_m,
                odometry_distance_m: f.odometry_distance_m,
                line_lost: lf.map(|l| l.0),
                line_lost_s: lf.map(|l| l.1),
                yaw_error_rms: lf.map(|l| l.2),
                clamped_s: voltage_v.and_then(|v| clamped_s(t_s, v, a, b)),
                heading_turned_deg: f.heading_turned_deg,
            }
        })
        .collect();
    // The fastest (the first of equals) is the best.
    let best = out.iter().enumerate().min_by(|a, b| a.1.time_s.total_cmp(&b.1.time_s)).map(|(i, _)| i);
    if let Some(l) = best.and_then(|i| out.get_mut(i)) {
        l.best = true;
    }
    out
}

/// The line's figures between two times: how often the line was lost (runs of ticks with no
/// photodiode lit), for how long in all, and the yaw error's RMS; `None` without ticks there.
fn line_figures(line: &LineSeries, from_s: f64, to_s: f64) -> Option<(usize, f64, f64)> {
    let (i, j) = (line.t_s.partition_point(|&t| t < from_s), line.t_s.partition_point(|&t| t < to_s));
    if j <= i {
        return None;
    }
    let (mut lost, mut lost_s, mut sq) = (0usize, 0.0, 0.0);
    for k in i..j {
        let e = f64::from(line.yaw_error[k]);
        sq += e * e;
        if line.line[k] == 0 {
            if k == i || line.line[k - 1] != 0 {
                lost += 1;
            }
            lost_s += line.t_s.get(k + 1).map_or(0.01, |t| t - line.t_s[k]);
        }
    }
    Some((lost, lost_s, (sq / (j - i) as f64).sqrt()))
}

/// Time either motor spent at the ±6 V clamp over samples `a..b`; `None` when a voltage is
/// not known there.
fn clamped_s(t_s: &[f64], v: [&[f64]; 2], a: usize, b: usize) -> Option<f64> {
    let b = b.min(t_s.len()).min(v[0].len()).min(v[1].len());
    let mut total = 0.0;
    for k in a + 1..b {
        let (v0, v1) = (v[0][k - 1], v[1][k - 1]);
        if !v0.is_finite() || !v1.is_finite() {
            return None;
        }
        if v0.abs() >= AT_CLAMP_V || v1.abs() >= AT_CLAMP_V {
            total += t_s[k] - t_s[k - 1];
        }
    }
    Some(total)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn times(n: usize) -> Vec<f64> {
        (0..n).map(|k| k as f64 * 0.01).collect()
    }

    /// The lab's Table 7 by its own method: ω̄ 5.87 rad/s over 19.38 s is 0.20 m/s and 3.87 m.
    #[test]
    fn the_whole_run_is_the_labs_table_7_by_its_method() {
        let t = times(1939);
        let (w1, w2) = (vec![6.37; t.len()], vec![5.37; t.len()]);
        let f = whole_run(&t, [&w1, &w2]);
        assert!((f.duration_s - 19.38).abs() < 1e-9);
        assert!((f.mean_wheel_speed_rad_s - 5.87).abs() < 1e-9);
        assert!((f.mean_speed_m_s - 0.19958).abs() < 1e-5, "{}", f.mean_speed_m_s);
        assert!((f.distance_m - 3.868).abs() < 1e-3, "{}", f.distance_m);
    }

    /// A steady turn closes a circle every period: each lap is one period long and as long as
    /// the circle; no lap is found in a straight run.
    #[test]
    fn a_slower_lap_loses_time_in_proportion_to_distance() {
        // Two laps of 2 m, the first at 0.4 m/s (5 s), the second at 0.5 m/s (4 s): at a
        // distance d the first is d/0.4 − d/0.5 = 0.5·d s behind the best.
        let mut t_s = Vec::new();
        let mut poses = Vec::new();
        let (mut t, mut x) = (0.0, 0.0);
        for (v, secs) in [(0.4, 5.0), (0.5, 4.0)] {
            for _ in 0..(secs * 100.0) as usize {
                t_s.push(t);
                poses.push(Pose { t_s: t, x_m: x, y_m: 0.0, heading_rad: 0.0 });
                t += 0.01;
                x += v * 0.01;
            }
        }
        t_s.push(t);
        poses.push(Pose { t_s: t, x_m: x, y_m: 0.0, heading_rad: 0.0 });
        let lap = |start_s: f64, time_s: f64, best: bool| Lap {
            lap: 1,
            start_s,
            time_s,
            best,
            mean_wheel_speed_rad_s: 0.0,
            mean_speed_m_s: 0.0,
            distance_m: 0.0,
            odometry_distance_m: 2.0,
            line_lost: None,
            line_lost_s: None,
            yaw_error_rms: None,
            clamped_s: None,
            heading_turned_deg: 0.0,
        };
        let d = time_deltas(&t_s, &poses, &[lap(0.0, 5.0, false), lap(5.0, 4.0, true)]);
        assert_eq!(d.len(), 2);
        assert!(d[1].iter().all(|p| p[1].abs() < 1e-9), "the best lap is the zero line");
        for p in d[0].iter().filter(|p| p[0] > 0.1) {
            assert!((p[1] - 0.5 * p[0]).abs() < 0.02, "{p:?}");
        }
    }

    #[test]
    fn a_steady_turn_closes_a_lap_every_period() {
        // Left 4, right 6 rad/s: ω = 0.034·2/0.165 rad/s, a circle of radius 0.4125 m.
        let omega = WHEEL_RADIUS_M * 2.0 / protocol::contract::TRACK_M;
        let period_s = std::f64::consts::TAU / omega;
        let t = times((3.5 * period_s / 0.01) as usize);
        let (w1, w2) = (vec![4.0; t.len()], vec![6.0; t.len()]);
        let laps = laps(&t, [&w1, &w2], None);
        assert_eq!(laps.len(), 3, "{laps:?}");
        for l in &laps {
            assert!((l.time_s - period_s).abs() < 0.03, "lap {} took {} s, not {period_s}", l.lap, l.time_s);
            let circumference = std::f64::consts::TAU * 0.4125;
            assert!((l.odometry_distance_m - circumference).abs() < 0.02 * circumference, "{l:?}");
            assert!((l.distance_m - circumference).abs() < 0.02 * circumference, "{l:?}");
        }
        assert_eq!(laps.iter().filter(|l| l.best).count(), 1);
        let straight = super::laps(&t, [&w2, &w2], None);
        assert!(straight.is_empty(), "a straight run never closes");
    }

    #[test]
    fn time_on_the_clamp_counts_either_motor_and_needs_both_voltages() {
        let t = times(101);
        let v1: Vec<f64> = (0..101).map(|k| if k < 50 { 6.0 } else { 2.0 }).collect();
        let v2 = vec![1.0; 101];
        assert!((clamped_s(&t, [&v1, &v2], 0, 101).unwrap() - 0.5).abs() < 1e-9);
        let unknown = vec![f64::NAN; 101];
        assert_eq!(clamped_s(&t, [&v1, &unknown], 0, 101), None);
    }
}
