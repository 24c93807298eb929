//! What a term's fit means in words: its parameters with their intervals, whether the runs can
//! pin them down at all, and the sentence a student reads. A finding must agree with its
//! numbers; where the data cannot decide, it says which experiment would.

use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;

use super::fit::Term;
use super::sim::{MotorModel, Ripple};
use super::stats::jackknife_interval;

#[cfg(test)]
use super::coverage::JITTER_SHARE;
use super::coverage::MIN_BAND_V;
pub use super::coverage::{
    CONTROLLER_SD_V, Coverage, EXTRAPOLATION_SHARE, Level, SLOW_V_PER_TICK, extrapolated_breakaway, steady_levels,
    swing_shortfall,
};
pub use super::data::Param;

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
            if let Some(why) = c.only_references_held() {
                return Some(why);
            }
            let top = c.ceiling_probe_v();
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
    let top_v = c.top_held_v().unwrap_or(c.max_voltage_v);
    let p = |i: usize| &params[i];
    match t {
        Term::DeadZone if !c.dwells_around(m.breakaway_v) => {
            let levels = c.levels_above(m.breakaway_v);
            let (lo, hi) = (levels.first().map_or(0.0, |l| l.voltage_v), levels.last().map_or(0.0, |l| l.voltage_v));
            let swing = levels.iter().filter(|l| !l.controlled).map(|l| l.voltage_sd_v).fold(0.0, f64::max);
            let lowest =
                c.held_voltages_v.iter().flatten().map(|(v, _)| *v).filter(|v| *v > 0.05).fold(f64::INFINITY, f64::min);
            let (levels_said, below) = if swing >= CONTROLLER_SD_V {
                // Half-second means of an excitation (a PRBS, a chirp): voltages the plan never
                // held, and it did apply voltages below them, only never long enough to settle.
                let dips = if lowest < lo {
                    format!("the excitation dips to {lowest:.1} V but dwells nowhere near the threshold")
                } else {
                    format!("no run applies a voltage below {lo:.1} V")
                };
                (
                    format!(
                        "its mean speeds over {} half-second windows of the excitation, at mean voltages between {lo:.1} and \
                         {hi:.1} V (the voltage swinging by up to ±{swing:.1} V within them)",
                        levels.len()
                    ),
                    dips,
                )
            } else {
                (
                    format!("the steady speeds it holds at {} voltages between {lo:.1} and {hi:.1} V", levels.len()),
                    format!("no run holds a voltage below {lo:.1} V"),
                )
            };
            format!(
                "Motor {n} needs about {:.2} V ({} V) to move (static friction): extrapolated from {levels_said}, which \
                 grow faster than the voltage; {below}, so the threshold itself is not observed. The first-order model \
                 predicts motion from the first volt.",
                m.breakaway_v,
                span(p(0), 1.0, 2),
            )
        }
        Term::DeadZone => format!(
            "Motor {n} does not move below about {:.2} V ({} V), and above it the speed grows faster than the voltage \
             (static friction): the first-order model predicts motion from the first volt.",
            m.breakaway_v,
            span(p(0), 1.0, 2)
        ),
        Term::Saturation => {
            let level = params.get(2).map_or(m.target(top_v, 0.0).abs(), |l| l.value);
            let interval =
                params.get(2).map_or_else(|| String::from("not held long enough for an interval"), |l| span(l, 1.0, 1));
            let [knee_lo, knee_hi] = p(0).interval;
            // Runs that reach one top level (a PI on its clamp) show the level, not the knee's
            // shape: an asymptote the interval cannot place within half again is no ceiling.
            let knee = if knee_hi > 1.5 * knee_lo.max(level) {
                format!(
                    "Where the curve would level off beyond that is not pinned by these runs ({} rad/s): the level                      reached is what they show.",
                    span(p(0), 1.0, 1)
                )
            } else {
                format!("The fitted knee approaches {:.1} rad/s ({} rad/s).", m.max_speed_rad_s, span(p(0), 1.0, 1))
            };
            let swing = c.top_swing_v();
            if swing >= CONTROLLER_SD_V {
                // The highest levels are half-second means of an excitation (a PRBS, a chirp),
                // not voltages held: the sentence names the voltage applied, not a mean the
                // plan never held.
                format!(
                    "Motor {n}'s speed levels off: driven up to {:.1} V, it averages {level:.1} rad/s ({interval} \
                     rad/s) over its fastest half seconds (their voltage swinging by ±{swing:.1} V about {top_v:.1} \
                     V), where the first-order model keeps rising in proportion. {knee}",
                    c.max_voltage_v
                )
            } else {
                format!(
                    "Motor {n}'s speed levels off: at {top_v:.1} V it reaches {level:.1} rad/s ({interval} rad/s) \
                     where the first-order model keeps rising in proportion; no speed above that is reached at the \
                     voltages held. {knee}"
                )
            }
        }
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
