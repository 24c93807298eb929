//! Trigger mode, live: each new event of the session (a reference step by default, or a trace
//! crossing a level) laid at t = 0 over the last few, each with the gains it ran under, so a
//! student who changes the gains and steps again sees the new response over the old ones at
//! once, without stopping or opening a file. Read off the store as it grows; the newest sweep
//! grows with it.

use protocol::Wheel;

use super::align::{Align, TraceName};
use crate::analysis::tune::{Prediction, prediction};
use crate::store::{Signal, Store};

/// What starts a sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// The motor's reference changes.
    Step,
    /// `trace` crosses `level`, upwards (`above`) or downwards; it must come back past the
    /// level by [`Event::rearm`] before the next crossing counts, so noise does not chatter.
    Crossing { trace: TraceName, above: bool, level: f64 },
}

/// Why an event cannot be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "{given:?} is not an event: expected step, or TRACE>VALUE or TRACE<VALUE with TRACE one of speed, reference, voltage, command"
)]
pub struct EventError {
    pub given: String,
}

impl std::str::FromStr for Event {
    type Err = EventError;

    /// `step`, or what `--align trigger:…` reads (`speed>5`), parsed by [`Align`]'s own parser.
    fn from_str(s: &str) -> Result<Event, EventError> {
        let t = s.trim();
        if t == "step" {
            return Ok(Event::Step);
        }
        match format!("trigger:{t}").parse::<Align>() {
            Ok(Align::Trigger { trace, above, level }) => Ok(Event::Crossing { trace, above, level }),
            _ => Err(EventError { given: s.to_owned() }),
        }
    }
}

impl std::fmt::Display for Event {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Event::Step => write!(f, "step"),
            Event::Crossing { trace, above, level } => {
                write!(f, "{}{}{level}", trace.name(), if *above { '>' } else { '<' })
            }
        }
    }
}

impl Event {
    /// How far back past the level a trace must go before it can cross again: one encoder
    /// step of speed (0.1636 rad/s), a tenth of a volt, or 2 % of the level if that is more.
    pub fn rearm(trace: TraceName, level: f64) -> f64 {
        let floor = match trace {
            TraceName::Speed | TraceName::Reference => f64::from(protocol::SPEED_STEP_RAD_S),
            TraceName::Voltage | TraceName::Command => 0.1,
        };
        floor.max(0.02 * level.abs())
    }
}

/// One event and what followed it, on the time from the event.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// The event on the session's clock.
    pub t0_s: f64,
    /// kp, ki of the motor and anti-windup, as the robot reported them at the event.
    pub gains: Option<(f32, f32, bool)>,
    /// The reference before and after a step.
    pub step_rad_s: Option<(f64, f64)>,
    pub t_rel_s: Vec<f64>,
    pub speed_rad_s: Vec<f64>,
    pub reference_rad_s: Vec<f64>,
    /// What the model predicts for this step with these gains, on the same axis.
    pub prediction: Option<Prediction>,
}

/// How much of each event a sweep holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Span {
    pub before_s: f64,
    pub after_s: f64,
}

impl Default for Span {
    fn default() -> Self {
        Span { before_s: 0.5, after_s: 3.0 }
    }
}

fn values(store: &Store, signal: Signal) -> &[f32] {
    store.series.trace(signal).values()
}

/// The sample indices of every event of `motor`, oldest first.
pub fn events(store: &Store, motor: Wheel, event: &Event) -> Vec<usize> {
    let m = motor.index();
    match *event {
        Event::Step => {
            let r = values(store, Signal::Reference(m));
            (1..r.len()).filter(|&k| r[k].is_finite() && r[k - 1].is_finite() && r[k] != r[k - 1]).collect()
        }
        Event::Crossing { trace, above, level } => {
            let signal = match trace {
                TraceName::Speed => Signal::Speed(m),
                TraceName::Reference => Signal::Reference(m),
                TraceName::Voltage => Signal::Voltage(m),
                TraceName::Command => Signal::Command(m),
            };
            crossings(values(store, signal), above, level, Event::rearm(trace, level))
        }
    }
}

/// Where `x` crosses `level` in the direction asked, each time after coming back past it by
/// `rearm`. A missing value neither crosses nor re-arms.
pub fn crossings(x: &[f32], above: bool, level: f64, rearm: f64) -> Vec<usize> {
    let sign = if above { 1.0 } else { -1.0 };
    let mut out = Vec::new();
    let mut armed = false;
    for (k, v) in x.iter().enumerate() {
        let v = f64::from(*v);
        if !v.is_finite() {
            continue;
        }
        let d = sign * (v - level);
        if d < -rearm || (d < 0.0 && out.is_empty() && !armed) {
            armed = true;
        } else if armed && d >= 0.0 {
            out.push(k);
            armed = false;
        }
    }
    out
}

/// The last `last` events of `motor`, each from `span.before_s` before it to `span.after_s`
/// after it or the next event, whichever comes first; oldest first, the newest growing.
pub fn sweeps(store: &Store, motor: Wheel, event: &Event, last: usize, span: Span) -> Vec<Sweep> {
    let m = motor.index();
    let t = &store.series.t_s;
    let all = events(store, motor, event);
    let from = all.len().saturating_sub(last);
    let (w, r) = (values(store, Signal::Speed(m)), values(store, Signal::Reference(m)));
    (from..all.len())
        .map(|i| {
            let k0 = all[i];
            let t0 = t[k0];
            let start = t.partition_point(|&x| x < t0 - span.before_s);
            let end = t.partition_point(|&x| x <= t0 + span.after_s).min(all.get(i + 1).copied().unwrap_or(t.len()));
            let f = |xs: &[f32]| xs[start..end.min(xs.len())].iter().map(|v| f64::from(*v)).collect::<Vec<f64>>();
            let params = store.history.at_params(t0);
            let step = (*event == Event::Step && k0 > 0).then(|| (f64::from(r[k0 - 1]), f64::from(r[k0])));
            Sweep {
                t0_s: t0,
                gains: params.map(|p| (p.kp[m], p.ki[m], p.anti_windup)),
                step_rad_s: step,
                t_rel_s: t[start..end].iter().map(|x| x - t0).collect(),
                speed_rad_s: f(w),
                reference_rad_s: f(r),
                prediction: None,
            }
        })
        .collect()
}

/// What `model` predicts for `sweep`'s step with its gains (a step with known gains only).
pub fn predict(sweep: &Sweep, model: &ident::MotorModel, motor: Wheel, terms: &[String]) -> Option<Prediction> {
    let (from, to) = sweep.step_rad_s?;
    let (kp, ki, _) = sweep.gains?;
    Some(prediction(model, terms.to_vec(), motor, (sweep.t0_s, from, to), (f64::from(kp), f64::from(ki))))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_read_as_typed_and_back() {
        assert_eq!("step".parse::<Event>().unwrap(), Event::Step);
        let e: Event = " speed > 5.5".parse().unwrap();
        assert_eq!(e, Event::Crossing { trace: TraceName::Speed, above: true, level: 5.5 });
        assert_eq!(e.to_string(), "speed>5.5");
        assert_eq!(
            "voltage<-1".parse::<Event>().unwrap(),
            Event::Crossing { trace: TraceName::Voltage, above: false, level: -1.0 }
        );
        for bad in ["", "steps", "torque>1", "speed>", "speed>inf", "speed=3"] {
            assert!(bad.parse::<Event>().is_err(), "{bad}");
        }
    }

    #[test]
    fn a_noisy_crossing_counts_once_until_the_trace_comes_back() {
        // Up through 5 with chatter, down, up again.
        let x = [0.0, 4.9, 5.05, 4.98, 5.1, 6.0, 3.0, 4.0, 5.2, 5.0];
        assert_eq!(crossings(&x, true, 5.0, 0.16), vec![2, 8]);
        // Starting above the level is not a crossing; going down through it is.
        let y = [7.0, 6.0, 4.0, 3.0, 6.0, 4.5];
        assert_eq!(crossings(&y, true, 5.0, 0.16), vec![4]);
        assert_eq!(crossings(&y, false, 5.0, 0.16), vec![2, 5]);
        assert_eq!(crossings(&[f32::NAN, 0.0, f32::NAN, 6.0], true, 5.0, 0.1), vec![3]);
    }
}
