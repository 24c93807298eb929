//! Runs from different sessions, told apart. Two runs that held one voltage and settled at
//! clearly different speeds (by more than 10 % and five resolution floors, as
//! [`ident::disagreements`] finds them) cannot come from one robot in one state: the battery,
//! the load or the robot changed between them. Such runs go to different sessions; a run that
//! disagrees with nobody joins the first session it agrees with. Each session is then analysed
//! apart, and how the sessions differ is said at the levels they share.

use protocol::Wheel;

use super::{RunData, series};

/// The resolution floor the disagreement test uses: the encoder's step over √12, the floor of
/// a run that holds its level (the analysis's own floor adds the noise on top).
fn floor_rad_s() -> f64 {
    f64::from(protocol::SPEED_STEP_RAD_S) / 12f64.sqrt()
}

/// Two runs of different sessions at one shared level.
#[derive(Debug, Clone, PartialEq)]
pub struct Conflict {
    /// Indices into the runs grouped.
    pub runs: [usize; 2],
    pub motor: Wheel,
    pub voltage_v: f64,
    pub speeds_rad_s: [f64; 2],
}

/// The runs in consistent sessions, largest first (ties: the one with the earliest run).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Grouping {
    /// Each session's runs, indices into the runs grouped, in order.
    pub sessions: Vec<Vec<usize>>,
    /// What set them apart.
    pub conflicts: Vec<Conflict>,
}

/// How the rule is said: what a user reads beside the sessions.
pub const RULE: &str = "runs that settled at one voltage more than 10 % (and five resolution floors) apart belong to \
                        different sessions; a run that disagrees with none joins the first session it agrees with";

/// A voltage held this long (open loop) gives a level: the mean speed over its second half.
const HOLD_S: f64 = 2.0;
/// Voltages this close are one level.
const SAME_LEVEL_V: f64 = 0.15;
/// Levels further apart than this share (and five floors) disagree.
const DISAGREE_SHARE: f64 = 0.1;

/// The open-loop holds of motor `m` in `run`: `(volts, mean speed over the hold's second half)`
/// for every voltage held [`HOLD_S`] or longer away from rest.
fn holds(run: &RunData, m: usize) -> Vec<(f64, f64)> {
    let (u, w, t) = (&run.voltage_v[m], &run.speed_rad_s[m], &run.t_s);
    let n = u.len().min(w.len()).min(t.len());
    let mut out = Vec::new();
    let mut start = 0;
    for k in 1..=n {
        let ends = k == n || !u[k].is_finite() || (u[k] - u[start]).abs() > 0.02;
        if !ends {
            continue;
        }
        let v = u[start];
        if v.is_finite() && v.abs() > 0.05 && t[k - 1] - t[start] >= HOLD_S {
            let half = start + (k - start) / 2;
            let tail: Vec<f64> = w[half..k].iter().copied().filter(|x| x.is_finite()).collect();
            if !tail.is_empty() {
                out.push((v.abs(), tail.iter().sum::<f64>().abs() / tail.len() as f64));
            }
        }
        start = k;
    }
    out
}

/// Runs that held one voltage open loop and settled clearly apart.
fn hold_conflicts(runs: &[RunData], wheel: Wheel) -> Vec<Conflict> {
    let m = wheel.index();
    let levels: Vec<Vec<(f64, f64)>> = runs.iter().map(|r| holds(r, m)).collect();
    let mut out = Vec::new();
    for i in 0..runs.len() {
        for j in i + 1..runs.len() {
            let pair = levels[i].iter().flat_map(|a| levels[j].iter().map(move |b| (a, b)));
            let clash = pair.into_iter().find(|((va, wa), (vb, wb))| {
                let gap = (wa - wb).abs();
                (va - vb).abs() <= SAME_LEVEL_V && gap > DISAGREE_SHARE * wa.max(*wb) && gap > 5.0 * floor_rad_s()
            });
            if let Some(((va, wa), (vb, wb))) = clash {
                out.push(Conflict { runs: [i, j], motor: wheel, voltage_v: 0.5 * (va + vb), speeds_rad_s: [*wa, *wb] });
            }
        }
    }
    out
}

/// Groups `runs` into sessions that agree at every level they share: levels held open loop,
/// and the steady levels the analysis reads under a PI too.
pub fn group(runs: &[RunData]) -> Grouping {
    let mut conflicts = Vec::new();
    for wheel in Wheel::ALL {
        let m = wheel.index();
        conflicts.extend(hold_conflicts(runs, wheel));
        let (index, series): (Vec<usize>, Vec<ident::Series>) =
            runs.iter().enumerate().filter_map(|(i, r)| series(r, m).map(|s| (i, s))).unzip();
        for d in ident::disagreements(&series, floor_rad_s()) {
            let pair = d.runs.map(|k| index[k]);
            if !conflicts.iter().any(|c| c.motor == wheel && c.runs == pair) {
                conflicts.push(Conflict {
                    runs: pair,
                    motor: wheel,
                    voltage_v: d.voltage_v,
                    speeds_rad_s: d.speeds_rad_s,
                });
            }
        }
    }
    let against = |i: usize, j: usize| conflicts.iter().any(|c| c.runs == [i, j] || c.runs == [j, i]);
    // The runs with the fewest conflicts are placed first, so a lone run from another session
    // is the one set apart, not the many it disagrees with.
    let mut order: Vec<usize> = (0..runs.len()).collect();
    order.sort_by_key(|&i| (conflicts.iter().filter(|c| c.runs.contains(&i)).count(), i));
    let mut sessions: Vec<Vec<usize>> = Vec::new();
    for i in order {
        match sessions.iter_mut().find(|s| s.iter().all(|&j| !against(i, j))) {
            Some(s) => s.push(i),
            None => sessions.push(vec![i]),
        }
    }
    for s in &mut sessions {
        s.sort_unstable();
    }
    sessions.sort_by_key(|s| (std::cmp::Reverse(s.len()), s[0]));
    Grouping { sessions, conflicts }
}

/// How one session differs from the main one at a level both held.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Difference {
    pub motor: Wheel,
    pub voltage_v: f64,
    /// The speed the main session's run settled at, and this session's.
    pub main_rad_s: f64,
    pub this_rad_s: f64,
    /// `this / main`, with the interval the encoder's resolution leaves it (two floors each way).
    pub ratio: f64,
    pub ratio_interval: [f64; 2],
}

/// The differences between session `this` and session `main` of `g`.
pub fn differences(g: &Grouping, main: usize, this: usize) -> Vec<Difference> {
    let (main_runs, these) = (&g.sessions[main], &g.sessions[this]);
    let e = 2.0 * floor_rad_s();
    g.conflicts
        .iter()
        .filter_map(|c| {
            let (a, b) = (c.runs[0], c.runs[1]);
            let (m, t) = if main_runs.contains(&a) && these.contains(&b) {
                (c.speeds_rad_s[0], c.speeds_rad_s[1])
            } else if main_runs.contains(&b) && these.contains(&a) {
                (c.speeds_rad_s[1], c.speeds_rad_s[0])
            } else {
                return None;
            };
            let ratio = t / m;
            let interval = [(t - e) / (m + e), (t + e) / (m - e).max(1e-9)];
            Some(Difference {
                motor: c.motor,
                voltage_v: c.voltage_v,
                main_rad_s: m,
                this_rad_s: t,
                ratio,
                ratio_interval: interval,
            })
        })
        .collect()
}

/// What the differences most likely mean, in words.
pub fn likely_cause(d: &[Difference]) -> String {
    let slower = |w: Wheel| d.iter().filter(|x| x.motor == w).map(|x| x.ratio < 1.0).reduce(|a, b| a && b);
    let faster = |w: Wheel| d.iter().filter(|x| x.motor == w).map(|x| x.ratio > 1.0).reduce(|a, b| a && b);
    match (slower(Wheel::Left), slower(Wheel::Right), faster(Wheel::Left), faster(Wheel::Right)) {
        (Some(true), Some(true), ..) => "both motors slower at the same voltages: a lower battery (the supply the \
                                         voltage is a share of), a heavier load, or another robot"
            .into(),
        (.., Some(true), Some(true)) => "both motors faster at the same voltages: a fresher battery, a lighter load \
                                         (wheels off the ground?), or another robot"
            .into(),
        (Some(_), None, ..) | (None, Some(_), ..) => "one motor differs where the other was not compared at a \
                                                      shared level: its load, wheel or wiring, or the battery"
            .into(),
        _ => "the motors changed unlike each other: the load or the robot, more likely than the battery".into(),
    }
}

/// A session's breakaway where its own runs cannot pin one (a single level): extrapolated
/// from the main session's breakaway and the speeds both sessions reached at a shared level.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Breakaway {
    pub motor: Wheel,
    /// Between the two readings below, and the interval spans both over the main session's
    /// own interval: wider than either, as an extrapolation should be.
    pub breakaway_v: f64,
    pub interval_v: [f64; 2],
    /// If the session's battery was lower (every voltage a share of itself): `b·v/(ω/K + b)`.
    pub if_battery_v: f64,
    /// If its friction was higher (the same gain above a later breakaway): `v − ω/K`.
    pub if_friction_v: f64,
    /// The shared level it rests on.
    pub voltage_v: f64,
}

/// The two readings of a session's breakaway, for the main session's breakaway `b`, the
/// shared level `v` and the speeds there (main `wm`, this session `wt`), with the main
/// session's incremental gain `K = wm / (v − b)`.
fn readings(b: f64, v: f64, wm: f64, wt: f64) -> Option<(f64, f64)> {
    let k = wm / (v - b);
    if !(k.is_finite() && k > 0.0) {
        return None;
    }
    let x = wt / k;
    Some((b * v / (x + b), v - x))
}

/// Each motor's breakaway in a session that shares levels with the main one, where the main
/// session named one.
pub fn breakaways(main: &[ident::MotorAnalysis], differences: &[Difference]) -> Vec<Breakaway> {
    let mut out = Vec::new();
    for a in main {
        let wheel = super::tune::wheel_of(a.motor);
        let Some(f) = a.findings.iter().find(|f| f.effect == "dead_zone") else { continue };
        let Some(&(_, b)) = f.parameters.iter().find(|p| p.0 == "breakaway_v") else { continue };
        let interval = f.intervals.iter().find(|p| p.0 == "breakaway_v").map_or([b, b], |p| p.1);
        let Some(d) = differences.iter().find(|d| d.motor == wheel) else { continue };
        let Some((battery, friction)) = readings(b, d.voltage_v, d.main_rad_s, d.this_rad_s) else { continue };
        let ends: Vec<f64> = interval
            .iter()
            .filter_map(|&bb| readings(bb, d.voltage_v, d.main_rad_s, d.this_rad_s))
            .flat_map(|(x, y)| [x, y])
            .chain([battery, friction])
            .collect();
        let lo = ends.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = ends.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        out.push(Breakaway {
            motor: wheel,
            breakaway_v: 0.5 * (battery + friction),
            interval_v: [lo, hi],
            if_battery_v: battery,
            if_friction_v: friction,
            voltage_v: d.voltage_v,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run of one open-loop step per motor, sampled at 10 ms on the encoder's lattice:
    /// `(volts, settled speed)` per motor, `None` for a motor at rest.
    fn run(name: &str, levels: [Option<(f64, f64)>; 2]) -> RunData {
        let n = 800;
        let q = f64::from(protocol::SPEED_STEP_RAD_S);
        let col = |l: Option<(f64, f64)>, speed: bool| -> Vec<f64> {
            (0..n)
                .map(|k| match l {
                    Some((v, w)) if k >= 50 => {
                        if speed {
                            let rise = 1.0 - (-((k - 50) as f64) * 0.01 / 0.4).exp();
                            q * (w * rise / q + 0.3 * (k as f64).sin()).round()
                        } else {
                            v
                        }
                    }
                    _ => 0.0,
                })
                .collect()
        };
        RunData::from_columns(
            name,
            (0..n).map(|k| k as f64 * 0.01).collect(),
            [col(levels[0], true), col(levels[1], true)],
            [col(levels[0], false), col(levels[1], false)],
            [vec![f64::NAN; n], vec![f64::NAN; n]],
        )
    }

    /// The development set's shape: seven runs of one session, one of another where both
    /// motors are slower at the levels it shares.
    #[test]
    fn the_run_of_another_session_is_set_apart_and_the_rest_kept_together() {
        let runs = vec![
            run("m1_25", [Some((2.5, 2.2)), None]),
            run("m1_35", [Some((3.5, 6.9)), None]),
            run("m1_45", [Some((4.5, 10.4)), None]),
            run("m1_55", [Some((5.5, 12.3)), None]),
            run("m2_15", [None, Some((1.5, 3.1))]),
            run("m2_25", [None, Some((2.5, 9.2))]),
            run("m2_35", [None, Some((3.5, 11.9))]),
            run("both", [Some((4.5, 8.6)), Some((2.5, 5.4))]),
        ];
        let g = group(&runs);
        assert_eq!(g.sessions, vec![vec![0, 1, 2, 3, 4, 5, 6], vec![7]], "{:?}", g.conflicts);
        let d = differences(&g, 0, 1);
        assert_eq!(d.len(), 2, "{d:?}");
        let m1 = d.iter().find(|x| x.motor == Wheel::Left).unwrap();
        assert!((m1.ratio - 8.6 / 10.4).abs() < 0.03, "{m1:?}");
        assert!(m1.ratio_interval[0] < m1.ratio && m1.ratio < m1.ratio_interval[1]);
        assert!(likely_cause(&d).contains("both motors slower"));
        // The lab's motor 1: breakaway 2.05 V, 10.4 rad/s at 4.5 V; 8.6 in the other session.
        let (battery, friction) = readings(2.05, 4.5, 10.4, 8.6).unwrap();
        // K = 10.4 / 2.45 = 4.245; ω/K = 2.026: a battery 0.906 of the first's, or friction to 2.47 V.
        assert!((battery - 2.05 * 4.5 / (8.6 / (10.4 / 2.45) + 2.05)).abs() < 1e-12);
        assert!((friction - (4.5 - 8.6 * 2.45 / 10.4)).abs() < 1e-12);
        assert!(battery > 2.05 && friction > battery, "{battery} {friction}");
        // Without the other session's run, one session.
        assert_eq!(group(&runs[..7]).sessions.len(), 1);
    }
}
