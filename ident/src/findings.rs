//! What a term's fit means in words: its parameters with their intervals, whether the runs can
//! pin them down at all, and the sentence a student reads. A finding must agree with its
//! numbers; where the data cannot decide, it says which experiment would.

use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;

use super::fit::Term;
use super::sim::{MotorModel, Ripple, Series};
use super::stats::jackknife_interval;

/// One reported parameter: value, 95 % interval, and the value that means "no effect".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Param {
    pub name: &'static str,
    pub value: f64,
    pub interval: [f64; 2],
    /// `None` where the parameter has no neutral value (a ripple's order).
    pub neutral: Option<f64>,
}

impl Param {
    /// Whether the interval holds the neutral value (∞ for a ceiling counts as held when the
    /// interval is unbounded above).
    pub fn holds_neutral(&self) -> bool {
        let [lo, hi] = self.interval;
        match self.neutral {
            None => false,
            Some(n) if n.is_infinite() => hi.is_infinite() || !hi.is_finite(),
            Some(n) => !(lo.is_finite() && hi.is_finite()) || (lo <= n && n <= hi),
        }
    }
}

/// `(name, value, log scale, neutral)` of one parameter.
type RawParam = (&'static str, f64, bool, Option<f64>);

/// Each parameter a term adds.
fn raw(t: Term, m: &MotorModel) -> Vec<RawParam> {
    let ripple = |r: &Option<Ripple>| r.clone().unwrap_or(Ripple { order: 1.0, amplitude_rad_s: 0.0 });
    match t {
        Term::DeadZone => alloc::vec![("breakaway_v", m.breakaway_v, false, Some(0.0))],
        Term::Saturation => alloc::vec![
            ("max_speed_rad_s", m.max_speed_rad_s, true, Some(f64::INFINITY)),
            ("knee_sharpness", m.ceiling_sharpness, true, None)
        ],
        Term::SpeedRipple => {
            let r = ripple(&m.ripple);
            alloc::vec![
                ("amplitude_rad_s", r.amplitude_rad_s, true, Some(0.0)),
                ("order", libm::round(r.order), false, None)
            ]
        }
        Term::SecondPole => alloc::vec![("time_constant_s", m.second_pole_s, false, Some(0.0))],
        Term::GainDrift => alloc::vec![("percent_per_min", m.gain_drift_percent_per_min, false, Some(0.0))],
        Term::DirectionAsymmetry => alloc::vec![("reverse_gain_ratio", m.reverse_gain_ratio, true, Some(1.0))],
        Term::TimeRipple => {
            let r = ripple(&m.disturbance);
            alloc::vec![("amplitude_rad_s", r.amplitude_rad_s, false, Some(0.0)), ("frequency_hz", r.order, true, None)]
        }
    }
}

/// The term's parameters in `full` with jackknife intervals from the fold refits `without`.
/// A ripple's order is chosen, not fitted, so its interval is the value itself.
///
/// `floor_se` is the standard error the measurement alone puts on the term's main parameter
/// (see `floors::floor_se`: the noise at a vibration's frequency, the voltage step that probes
/// a breakaway): a jackknife over four folds has three degrees of freedom, and on one run it
/// only sees blocks of that run, so it comes out narrower than that now and then; the
/// parameter's interval is never narrower than ±1.96 of it.
pub fn parameters(t: Term, full: &MotorModel, without: &[MotorModel], floor_se: Option<f64>) -> Vec<Param> {
    let per_fold: Vec<Vec<RawParam>> = without.iter().map(|m| raw(t, m)).collect();
    raw(t, full)
        .into_iter()
        .enumerate()
        .map(|(i, (name, value, log, neutral))| {
            let interval = match name {
                "order" => [value, value],
                _ => {
                    let xs: Vec<f64> = per_fold.iter().map(|p| p[i].1).collect();
                    let [lo, hi] = jackknife_interval(value, &xs, log);
                    match floor_se {
                        Some(se) if matches!(name, "amplitude_rad_s" | "breakaway_v") => {
                            [lo.min(value - 1.96 * se), hi.max(value + 1.96 * se)]
                        }
                        _ => [lo, hi],
                    }
                }
            };
            Param { name, value, interval, neutral }
        })
        .collect()
}

/// What the runs cover, for deciding whether they can pin a term down.
#[derive(Debug, Clone, PartialEq)]
pub struct Coverage {
    pub max_speed_rad_s: f64,
    pub max_voltage_v: f64,
    /// Shares of samples moving forward and in reverse (beyond two resolution floors).
    pub forward_share: f64,
    pub reverse_share: f64,
    pub longest_run_s: f64,
    pub dt_s: f64,
    /// Per run, `|v|` of each sample and whether it was held or changed slowly (≤
    /// [`SLOW_V_PER_TICK`] since the last): where the motor had time to show what a voltage does.
    pub held_voltages_v: Vec<Vec<(f64, bool)>>,
    /// Steady levels `(|v|, |ω|)`: half seconds in which the speed had settled and the voltage's
    /// mean held, open loop or under a PI (whose voltage jitters about the mean the motor's
    /// static curve asks for). Levels at several voltages pin the static curve — a dead zone's
    /// threshold by extrapolation, as the lab found it — where no voltage dwells near it.
    pub levels: Vec<Level>,
    /// The measurement's resolution floor (rad/s RMS per sample) the coverage was read with.
    pub resolution_rad_s: f64,
}

/// One steady level: the means of `|v|` and `|ω|` over half a second, and how much the voltage
/// jittered about its mean there (0 for a held step, the PI's swing in closed loop).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Level {
    pub voltage_v: f64,
    pub speed_rad_s: f64,
    pub voltage_sd_v: f64,
}

/// One steady level is the mean over this many samples (0.5 s at 10 ms): a PI holding a
/// reference for a second or two still gives one after its transient.
const LEVEL_SAMPLES: usize = 50;
/// Levels whose voltages differ by less than this are the same level.
const LEVEL_SPACING_V: f64 = 0.3;

/// Each half second of `s` in which the speed had settled (its mean within three floors, or
/// 2 %, of the half second before, and the wheel turning) and the voltage's mean held (within
/// 0.15 V or 3 %). Either may also move by half its own spread inside the half second: under a
/// PI the voltage jumps with every encoder count and swings against the wheel's ripple (±1 V
/// at 1–2 Hz), so half-second means wander by that much while the level holds; a step or a
/// ramp moves the mean by more than it spreads.
pub fn steady_levels(s: &Series, floor_rad_s: f64) -> Vec<Level> {
    let n = s.len() / LEVEL_SAMPLES;
    let stats = |x: &[f64], k: usize| {
        let part = &x[k * LEVEL_SAMPLES..(k + 1) * LEVEL_SAMPLES];
        let m = part.iter().sum::<f64>() / LEVEL_SAMPLES as f64;
        let sd = libm::sqrt(part.iter().map(|y| (y - m) * (y - m)).sum::<f64>() / LEVEL_SAMPLES as f64);
        (m, sd)
    };
    let v: Vec<(f64, f64)> = (0..n).map(|k| stats(&s.voltage_v, k)).collect();
    let w: Vec<(f64, f64)> = (0..n).map(|k| stats(&s.speed_rad_s, k)).collect();
    (1..n)
        .filter(|&k| {
            let (wk, wj, vk, vj) = (w[k].0, w[k - 1].0, v[k].0, v[k - 1].0);
            let w_tol = (3.0 * floor_rad_s).max(0.02 * wk.abs()).max(0.5 * w[k].1.max(w[k - 1].1));
            let v_tol = (0.15f64).max(0.03 * vk.abs()).max(0.5 * v[k].1.max(v[k - 1].1));
            (wk - wj).abs() <= w_tol && (vk - vj).abs() <= v_tol && wk.abs() > 4.0 * floor_rad_s.max(0.05)
        })
        .map(|k| Level { voltage_v: v[k].0.abs(), speed_rad_s: w[k].0.abs(), voltage_sd_v: v[k].1 })
        .collect()
}

/// A voltage changing by at most this per sample counts as held (a slow ramp included; a PI
/// reacting to each encoder count jumps by `kp·0.16 V`, more than this).
pub const SLOW_V_PER_TICK: f64 = 0.25;
/// Held samples needed on each side of a fitted threshold to pin it: a fifth of a second, as
/// a slow ramp (1 V/s) gives in passing.
const NEAR_THRESHOLD_SAMPLES: usize = 20;
/// Only stretches of this many consecutive held samples count: a PI's voltage passes through
/// the band in closed loop too, but never dwells there long enough to show the breakaway.
const DWELL_SAMPLES: usize = 15;
/// Each side of the threshold spans half of it, and at least this much.
const MIN_BAND_V: f64 = 0.3;

impl Coverage {
    pub fn of(runs: &[Series], floor_rad_s: f64) -> Self {
        let speeds = || runs.iter().flat_map(|s| s.speed_rad_s.iter().copied());
        let n = speeds().count().max(1) as f64;
        let moving = 2.0 * floor_rad_s.max(0.05);
        Coverage {
            max_speed_rad_s: speeds().fold(0.0, |a, w| a.max(w.abs())),
            max_voltage_v: runs.iter().flat_map(|s| s.voltage_v.iter()).fold(0.0, |a: f64, v| a.max(v.abs())),
            forward_share: speeds().filter(|w| *w > moving).count() as f64 / n,
            reverse_share: speeds().filter(|w| *w < -moving).count() as f64 / n,
            longest_run_s: runs.iter().map(|s| s.len() as f64 * s.dt_s).fold(0.0, f64::max),
            dt_s: runs.first().map_or(0.01, |s| s.dt_s),
            held_voltages_v: runs
                .iter()
                .map(|s| {
                    let v = &s.voltage_v;
                    (0..v.len()).map(|k| (v[k].abs(), k > 0 && (v[k] - v[k - 1]).abs() <= SLOW_V_PER_TICK)).collect()
                })
                .collect(),
            levels: runs.iter().flat_map(|s| steady_levels(s, floor_rad_s)).collect(),
            resolution_rad_s: floor_rad_s,
        }
    }

    /// The distinct voltages (at least [`LEVEL_SPACING_V`] apart) of steady levels above `v`,
    /// lowest first, with the speed held there.
    pub fn levels_above(&self, v: f64) -> Vec<Level> {
        let mut above: Vec<Level> = self.levels.iter().copied().filter(|l| l.voltage_v > v).collect();
        above.sort_by(|a, b| a.voltage_v.total_cmp(&b.voltage_v));
        let mut distinct: Vec<Level> = Vec::new();
        for l in above {
            if distinct.last().is_none_or(|d| l.voltage_v - d.voltage_v >= LEVEL_SPACING_V) {
                distinct.push(l);
            }
        }
        distinct
    }

    /// Why these runs can neither show nor rule out a static curve's bend (a breakaway, a
    /// ceiling): one steady level at most, and no voltage held below it. A line through one
    /// level has no intercept and no knee; `None` where the runs have more to go on.
    pub fn one_level(&self) -> Option<String> {
        let levels = self.levels_above(0.0);
        if levels.len() >= 2 {
            return None;
        }
        let below = levels.first().map_or(0.0, |l| l.voltage_v - LEVEL_SPACING_V);
        if below > 0.05 && self.held_between(0.05, below) >= NEAR_THRESHOLD_SAMPLES {
            return None;
        }
        Some(match levels.first() {
            Some(l) => format!(
                "these runs hold one steady level ({:.1} rad/s at {:.2} V) and no voltage below it: a line through one \
                 level has no intercept and no bend, so this can be neither named nor ruled out",
                l.speed_rad_s, l.voltage_v
            ),
            None => String::from("these runs hold no steady level: nothing to extrapolate a static curve from"),
        })
    }

    /// Whether a threshold at `th` is seen where the voltage dwells on both sides of it (the
    /// wheel stays put below, creeps above), rather than extrapolated from levels above it.
    pub fn dwells_around(&self, th: f64) -> bool {
        let w = (0.5 * th).max(MIN_BAND_V);
        self.held_between(th - w, th) >= NEAR_THRESHOLD_SAMPLES
            && self.held_between(th, th + w) >= NEAR_THRESHOLD_SAMPLES
    }

    /// Held samples with `|v|` in `[lo, hi]`, counted only in stretches of at least
    /// [`DWELL_SAMPLES`] in a row.
    pub fn held_between(&self, lo: f64, hi: f64) -> usize {
        let mut total = 0;
        for run in &self.held_voltages_v {
            let mut stretch = 0;
            for &(v, slow) in run.iter().chain(core::iter::once(&(f64::NAN, false))) {
                if slow && lo <= v && v <= hi {
                    stretch += 1;
                } else {
                    if stretch >= DWELL_SAMPLES {
                        total += stretch;
                    }
                    stretch = 0;
                }
            }
        }
        total
    }

    /// Where the speeds level off, as measured: the mean speed of the steady levels at the
    /// highest voltage held, with a 95 % interval from how those half seconds spread (each
    /// one observation, Student's t). What a reference can get at most, whatever the fitted
    /// knee's asymptote; `None` without a steady level.
    pub fn level_off(&self) -> Option<Param> {
        let top = self.top_held_v();
        let at: Vec<f64> =
            self.levels.iter().filter(|l| top - l.voltage_v < LEVEL_SPACING_V).map(|l| l.speed_rad_s).collect();
        let n = at.len();
        if n == 0 {
            return None;
        }
        let mean = at.iter().sum::<f64>() / n as f64;
        let sd = if n > 1 {
            libm::sqrt(at.iter().map(|w| (w - mean) * (w - mean)).sum::<f64>() / (n - 1) as f64)
        } else {
            0.0
        };
        // One half second alone says nothing of its spread: then the level is known to the
        // encoder's step.
        let half = if n > 1 { super::stats::t_quantile(n - 1, false) * sd / libm::sqrt(n as f64) } else { 0.16 };
        Some(Param { name: "level_off_rad_s", value: mean, interval: [mean - half, mean + half], neutral: None })
    }

    /// The highest voltage of a steady level, or the highest voltage applied without one.
    pub fn top_held_v(&self) -> f64 {
        let top = self.levels.iter().map(|l| l.voltage_v).fold(0.0, f64::max);
        if top > 0.0 { top } else { self.max_voltage_v }
    }

    /// Enough motion both ways to compare them: 5 % of the samples each.
    pub fn both_directions(&self) -> bool {
        self.forward_share >= 0.05 && self.reverse_share >= 0.05
    }
}

/// How far an extrapolated threshold is trusted: to within this share of the distance the
/// line is extended over (from the lowest steady level down to the threshold). The static
/// curve of a real motor bends near its breakaway (friction falls once the wheel turns), so a
/// line through the levels above says where the threshold is, not how sharp: on the lab's
/// motors the line through the two lowest levels and the one through all of them land about
/// that far apart.
pub const EXTRAPOLATION_SHARE: f64 = 0.5;
/// The most a normal voltage swing of σ moves a threshold read off mean levels, over σ: `φ(0)`.
const JITTER_SHARE: f64 = 0.398_942_280_401_432_7;

/// How far a normal voltage swing of σ about a mean `z·σ` above a threshold pulls the mean
/// speed there below the straight line, over `K·σ`: the part of the swing that dips below
/// the threshold, `E[max(th − v, 0)]/σ = φ(z) − z·(1 − Φ(z))`. `φ(0)` at the threshold, it
/// falls off fast above it (0.08 at z = 1, 0.008 at z = 2): a level a swing seldom takes
/// below the threshold sits on the line.
pub fn swing_shortfall(z: f64) -> f64 {
    let z = z.max(0.0);
    let pdf = JITTER_SHARE * libm::exp(-0.5 * z * z);
    let upper = 0.5 * libm::erfc(z / core::f64::consts::SQRT_2);
    (pdf - z * upper).max(0.0)
}

/// For a threshold `th` the runs only extrapolate to (no dwell around it, two or more steady
/// levels above it): the half-width its interval needs at least, and the lowest voltage of a
/// steady level, where the wheel was seen turning. `None` where the threshold is observed, or
/// cannot be extrapolated.
///
/// Each level bounds the threshold on its own: by half its distance down to it (the bend
/// below it that no level shows) plus what its voltage swing blurs. The interval takes the
/// tightest of those bounds, so a level more never widens it: a PI chattering about a low
/// reference (σ of 2–4 V about a mean of 1 V) used to set the width for every clean level
/// above it, and left low thresholds on `model`'s plant undecided.
pub fn extrapolated_breakaway(th: f64, c: &Coverage) -> Option<(f64, f64)> {
    if c.dwells_around(th) {
        return None;
    }
    let levels = c.levels_above(th);
    if levels.len() < 2 {
        return None;
    }
    let half = levels.iter().map(|l| level_allowance(th, l)).fold(f64::INFINITY, f64::min);
    let cap = levels.iter().map(|l| l.voltage_v + JITTER_SHARE * l.voltage_sd_v).fold(f64::INFINITY, f64::min);
    Some((half, cap))
}

/// How far one steady level `l` above `th` leaves the threshold open.
///
/// Under a PI the voltage swings about its mean (σ), and where a swing dips below the
/// threshold the motor still gets the part above it: the mean speed against the mean voltage
/// bends towards zero near the threshold, so a line through such levels lands low. For a
/// normal swing about a level `z·σ` above the threshold that bend is
/// `σ·(φ(z) − z·(1 − Φ(z)))` ([`swing_shortfall`]). A level bounds the threshold from above
/// only to within `σ·φ(0)`, the most a swing about a mean at or just below the threshold still
/// turns the wheel by (the cap in [`extrapolated_breakaway`]).
fn level_allowance(th: f64, l: &Level) -> f64 {
    let sd = l.voltage_sd_v;
    let z = if sd > 0.0 { (l.voltage_v - th) / sd } else { f64::INFINITY };
    EXTRAPOLATION_SHARE * (l.voltage_v - th) + sd * swing_shortfall(z)
}

/// A ceiling is seen where, at the highest voltage held, it takes at least this share off
/// the speed the straight line would reach.
const MIN_BEND: f64 = 0.05;

/// A run long enough to show a battery's drift.
const MIN_DRIFT_RUN_S: f64 = 60.0;

/// Why the runs cannot pin `t` down as fitted, or `None` if they can. Checked on top of the
/// interval, for what an interval cannot see: a parameter outside what was measured.
pub fn unpinned(t: Term, m: &MotorModel, c: &Coverage) -> Option<String> {
    // A fit that runs into the edge of what the model allows has found no value, only a
    // direction: the data would have gone further, so the term stands for something else.
    let (name, value, lo, hi) = match t {
        Term::DeadZone => ("breakaway_v", m.breakaway_v, f64::NEG_INFINITY, 6.0),
        Term::SecondPole => ("time_constant_s", m.second_pole_s, f64::NEG_INFINITY, 3.0),
        Term::GainDrift => ("percent_per_min", m.gain_drift_percent_per_min, -100.0, 100.0),
        Term::DirectionAsymmetry => ("reverse_gain_ratio", m.reverse_gain_ratio, 0.1, 10.0),
        _ => ("", 0.0, f64::NEG_INFINITY, f64::INFINITY),
    };
    let at_lo = lo.is_finite() && value <= lo + 0.01 * lo.abs();
    let at_hi = hi.is_finite() && value >= hi - 0.01 * hi.abs();
    if at_lo || at_hi {
        return Some(format!(
            "the fit runs to the edge of what the model allows ({name} = {value:.3}): the runs do not pin it down, \
             something else is at work"
        ));
    }
    match t {
        Term::Saturation => {
            // The data must run into the knee: at the highest voltage applied, the model with
            // the ceiling reaches clearly less than the straight line would. Where the knee's
            // asymptote lies is not asked — a soft knee's sits above every speed measured, and
            // the speeds still level off (the lab's 11.96 and 12.32 rad/s at 5 and 5.5 V).
            let top = c.max_voltage_v;
            let linear = MotorModel { max_speed_rad_s: f64::INFINITY, ..m.clone() }.target(top, 0.0).abs();
            let level = m.target(top, 0.0).abs();
            (linear < (1.0 + MIN_BEND) * level || level > 1.25 * c.max_speed_rad_s).then(|| {
                format!(
                    "no run reached a ceiling: at {top:.1} V, the highest voltage applied, the fitted knee ({:.1} rad/s) \
                     takes the speed to {level:.1} rad/s, against {linear:.1} rad/s without it, less than {:.0} % apart \
                     (the fastest measured is {:.1} rad/s)",
                    m.max_speed_rad_s,
                    MIN_BEND * 100.0,
                    c.max_speed_rad_s
                )
            })
        }
        Term::DirectionAsymmetry => (!c.both_directions()).then(|| {
            format!(
                "too little motion to compare directions ({:.0} % forward, {:.0} % in reverse)",
                c.forward_share * 100.0,
                c.reverse_share * 100.0
            )
        }),
        Term::SecondPole => (m.second_pole_s < c.dt_s).then(|| {
            format!(
                "the second lag comes out at {:.0} ms, shorter than one {:.0} ms sample period: the measurement cannot \
                 resolve it",
                m.second_pole_s * 1000.0,
                c.dt_s * 1000.0
            )
        }),
        Term::DeadZone => unpinned_threshold(m, c),
        // A drift on runs too short for it shows as an interval holding 0 (then undecided).
        Term::SpeedRipple | Term::TimeRipple | Term::GainDrift => None,
    }
}

/// Why a fitted breakaway is not pinned: no dwell on both sides of it, and fewer than two
/// steady levels above it to extrapolate from.
fn unpinned_threshold(m: &MotorModel, c: &Coverage) -> Option<String> {
    // A threshold is seen where the voltage dwells on both sides of it (the wheel
    // stays put below, creeps above), or extrapolated from steady levels at two or more
    // voltages above it (the static curve's intercept, as the lab found it). One level
    // pins no line: the threshold then trades against the gain and the ceiling.
    let th = m.breakaway_v;
    let levels = c.levels_above(th);
    (!c.dwells_around(th) && levels.len() < 2).then(|| {
            let w = (0.5 * th).max(MIN_BAND_V);
            let seen = match levels.first() {
                Some(Level { voltage_v: v, speed_rad_s: speed, .. }) => {
                    format!("only one steady level above it ({speed:.1} rad/s at {v:.2} V), and a line through one level has no intercept")
                }
                None => String::from("no steady level above it to extrapolate from"),
            };
            format!(
                "no run dwells at a voltage on both sides of the fitted threshold ({th:.2} V: {} held samples \
                 between {:.2} and {th:.2} V, {} above), and {seen}, so the threshold is not pinned",
                c.held_between(th - w, th),
                (th - w).max(0.0),
                c.held_between(th, th + w),
            )
        })
}

/// The experiment that would decide `t` on motor `n` (1-based).
pub fn suggestion(t: Term, n: usize, c: &Coverage) -> String {
    match t {
        Term::DeadZone => format!(
            "run a slow voltage ramp through 0-3 V on motor {n}, both ways, so the runs hold samples between rest and \
             the first motion"
        ),
        Term::Saturation => {
            if c.max_voltage_v < 5.5 {
                format!("drive motor {n} above {:.1} V (up to 6 V) for a few seconds to see a ceiling", c.max_voltage_v)
            } else {
                format!("hold motor {n} at 6 V for a few seconds, open loop, to see where the speed levels off")
            }
        }
        Term::SpeedRipple => format!("hold motor {n} at a few steady speeds for 10 s each to average the ripple"),
        Term::SecondPole => {
            format!("record open-loop voltage steps on motor {n} (rest, step, hold 3 s) to show the start of each step")
        }
        Term::GainDrift => {
            format!("record one run of at least {MIN_DRIFT_RUN_S:.0} s on motor {n} at a steady voltage or setpoint")
        }
        Term::DirectionAsymmetry => format!(
            "drive motor {n} in reverse as long as forward (negative setpoints, e.g. 8 then `A` on the keypad, or \
             open-loop steps both ways)"
        ),
        Term::TimeRipple => {
            format!("hold motor {n} at two different steady speeds: a ripple that keeps its frequency is in time")
        }
    }
}

fn ordinal(order: f64) -> String {
    match libm::round(order) as i64 {
        1 => String::from("once"),
        2 => String::from("twice"),
        k => format!("{k} times"),
    }
}

fn span(p: &Param, scale: f64, decimals: usize) -> String {
    let [lo, hi] = p.interval;
    format!("{:.*}–{:.*}", decimals, lo * scale, decimals, hi * scale)
}

/// One sentence that agrees with the numbers, intervals included.
pub fn evidence(t: Term, motor: usize, m: &MotorModel, params: &[Param], c: &Coverage) -> String {
    let n = motor + 1;
    let p = |i: usize| &params[i];
    match t {
        Term::DeadZone if !c.dwells_around(m.breakaway_v) => {
            let levels = c.levels_above(m.breakaway_v);
            let (lo, hi) = (levels.first().map_or(0.0, |l| l.voltage_v), levels.last().map_or(0.0, |l| l.voltage_v));
            format!(
                "Motor {n} needs about {:.2} V ({} V) to move (static friction): extrapolated from the steady speeds \
                 it holds at {} voltages between {lo:.1} and {hi:.1} V, which grow faster than the voltage; no run \
                 holds a voltage below {lo:.1} V, so the threshold itself is not observed. The first-order model \
                 predicts motion from the first volt.",
                m.breakaway_v,
                span(p(0), 1.0, 2),
                levels.len()
            )
        }
        Term::DeadZone => format!(
            "Motor {n} does not move below about {:.2} V ({} V), and above it the speed grows faster than the voltage \
             (static friction): the first-order model predicts motion from the first volt.",
            m.breakaway_v,
            span(p(0), 1.0, 2)
        ),
        Term::Saturation => format!(
            "Motor {n}'s speed levels off: at {:.1} V it reaches {:.1} rad/s ({} rad/s) where the first-order model \
             keeps rising in proportion; no reference above that is reached. The fitted knee approaches {:.1} rad/s \
             ({} rad/s).",
            c.top_held_v(),
            params.get(2).map_or(m.target(c.top_held_v(), 0.0).abs(), |l| l.value),
            params.get(2).map_or_else(|| String::from("not held long enough for an interval"), |l| span(l, 1.0, 1)),
            m.max_speed_rad_s,
            span(p(0), 1.0, 1)
        ),
        Term::SpeedRipple => {
            let r = m.ripple.clone().unwrap_or(Ripple { order: 1.0, amplitude_rad_s: 0.0 });
            let small = r.amplitude_rad_s / core::f64::consts::SQRT_2 < c.resolution_rad_s;
            format!(
                "Motor {n}'s speed wobbles by ±{:.2} rad/s ({}) {} per wheel revolution, following the wheel's angle \
                 rather than the clock: an eccentric wheel or a rotating unbalance.{}",
                r.amplitude_rad_s,
                span(p(0), 1.0, 2),
                ordinal(r.order),
                if small {
                    format!(
                        " It is smaller than what one sample resolves ({:.3} rad/s RMS, an encoder count's \
                         lattice): it shows over many revolutions, not in one, and barely changes the fit.",
                        c.resolution_rad_s
                    )
                } else {
                    String::new()
                }
            )
        }
        Term::SecondPole => format!(
            "Motor {n} starts each step with an S-shaped curve that a first-order model cannot make, however long its \
             delay: a second lag of about {:.0} ms ({} ms).",
            m.second_pole_s * 1000.0,
            span(p(0), 1000.0, 0)
        ),
        Term::GainDrift => format!(
            "Motor {n}'s gain {} by {:.1} % per minute ({} %/min) during a run, so the same voltage gives {} speed \
             later ({}).",
            if m.gain_drift_percent_per_min < 0.0 { "falls" } else { "rises" },
            m.gain_drift_percent_per_min.abs(),
            span(p(0), 1.0, 1),
            if m.gain_drift_percent_per_min < 0.0 { "less" } else { "more" },
            if m.gain_drift_percent_per_min < 0.0 {
                "a sagging battery or a supply mismatch"
            } else {
                "friction easing as the gearbox warms up, or a supply recovering"
            }
        ),
        Term::DirectionAsymmetry => {
            let ratio = m.reverse_gain_ratio;
            let (lo, hi) = (p(0).interval[0], p(0).interval[1]);
            if ratio < 1.0 {
                format!(
                    "Motor {n} in reverse reaches {:.0} % ({:.0}–{:.0} %) of the speed it reaches forward at the same \
                     voltage.",
                    ratio * 100.0,
                    lo * 100.0,
                    hi * 100.0
                )
            } else {
                format!(
                    "Motor {n} forward reaches {:.0} % ({:.0}–{:.0} %) of the speed it reaches in reverse at the same \
                     voltage.",
                    100.0 / ratio,
                    100.0 / hi,
                    100.0 / lo
                )
            }
        }
        Term::TimeRipple => {
            let r = m.disturbance.clone().unwrap_or(Ripple { order: 1.0, amplitude_rad_s: 0.0 });
            format!(
                "Motor {n}'s speed ripples by ±{:.2} rad/s ({}) at a steady {:.2} Hz whatever the wheel's speed: not \
                 the wheel's eccentricity (that would follow the angle) but something periodic in time.",
                r.amplitude_rad_s,
                span(p(0), 1.0, 2),
                r.order
            )
        }
    }
}

#[cfg(test)]
mod tests;
