//! Where runs line up: the alignment a comparison is made at, read from the command line or a
//! panel, and the moment it names on each run's own clock.

use super::Input;

/// Above this a voltage is no longer at rest (a logged 0 V reads back a hair off).
pub(crate) const REST_V: f64 = 0.05;
/// Samples at rest before a voltage step counts as one.
const REST_SAMPLES: usize = 5;

/// The event runs are aligned at (`--align`).
#[derive(Debug, Clone, PartialEq)]
pub enum Align {
    /// The `index`-th reference change of the motor (1-based); in a run without references,
    /// the voltage leaving rest.
    Step { index: usize },
    /// The first crossing of `trace` past `level`, upwards (`above`) or downwards.
    Trigger { trace: TraceName, above: bool, level: f64 },
    /// A shift by hand: every run's t = 0 is its own `offset_s`.
    Offset { offset_s: f64 },
    /// The `index`-th gain change of the motor the robot confirmed (1-based): before against
    /// after tuning, measured on the step that follows it.
    Gain { index: usize },
    /// The start of the experiment segment named `name` (case aside; a part of a name that
    /// only one segment holds will do): `ramp reverse`, `staircase forward`.
    Segment { name: String },
    /// The start of the `index`-th lap (1-based), found as `laps` finds them; the runs are laid
    /// over each other on the distance from it.
    Lap { index: usize },
}

/// A trace a trigger watches, on the compared motor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TraceName {
    Speed,
    Reference,
    Voltage,
    Command,
}

impl TraceName {
    pub const ALL: [TraceName; 4] = [TraceName::Speed, TraceName::Reference, TraceName::Voltage, TraceName::Command];

    pub fn name(self) -> &'static str {
        match self {
            TraceName::Speed => "speed",
            TraceName::Reference => "reference",
            TraceName::Voltage => "voltage",
            TraceName::Command => "command",
        }
    }
}

/// Why an `--align` value cannot be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AlignError {
    #[error(
        "{given:?} is not an alignment: expected step[:N], trigger:TRACE>VALUE (or <), offset:S, gain[:N], segment:NAME \
         or lap[:N], with TRACE one of speed, reference, voltage, command"
    )]
    Unknown { given: String },
    #[error("{given:?}: {why}")]
    Bad { given: String, why: String },
}

impl std::str::FromStr for Align {
    type Err = AlignError;
    fn from_str(given: &str) -> Result<Self, AlignError> {
        let bad = |why: &str| AlignError::Bad { given: given.to_owned(), why: why.to_owned() };
        let (kind, arg) = given.split_once(':').map_or((given, None), |(k, a)| (k, Some(a)));
        match kind.trim().to_ascii_lowercase().as_str() {
            k @ ("step" | "gain" | "lap") => {
                let index = match arg {
                    None => 1,
                    Some(a) => a.trim().parse::<usize>().map_err(|_| bad("N must be a whole number from 1"))?,
                };
                match (k, index) {
                    ("step", 0) => Err(bad("steps count from 1")),
                    ("gain", 0) => Err(bad("gain changes count from 1")),
                    (_, 0) => Err(bad("laps count from 1")),
                    ("step", _) => Ok(Align::Step { index }),
                    ("gain", _) => Ok(Align::Gain { index }),
                    _ => Ok(Align::Lap { index }),
                }
            }
            "offset" => {
                let s = arg.ok_or_else(|| bad("offset needs its shift in seconds, as offset:1.5"))?;
                let offset_s: f64 = s.trim().parse().map_err(|_| bad("the shift must be a number of seconds"))?;
                if !offset_s.is_finite() {
                    return Err(bad("the shift must be a finite number of seconds"));
                }
                Ok(Align::Offset { offset_s })
            }
            "trigger" => {
                let a = arg.ok_or_else(|| bad("trigger needs a trace and a level, as trigger:speed>5"))?;
                let (pos, above) = match (a.find('>'), a.find('<')) {
                    (Some(p), None) => (p, true),
                    (None, Some(p)) => (p, false),
                    _ => return Err(bad("a trigger is TRACE>VALUE or TRACE<VALUE, as trigger:speed>5")),
                };
                let name = a[..pos].trim().to_ascii_lowercase();
                let trace = TraceName::ALL
                    .into_iter()
                    .find(|t| t.name() == name)
                    .ok_or_else(|| bad("the trace must be speed, reference, voltage or command"))?;
                let level: f64 = a[pos + 1..].trim().parse().map_err(|_| bad("the level must be a number"))?;
                if !level.is_finite() {
                    return Err(bad("the level must be a finite number"));
                }
                Ok(Align::Trigger { trace, above, level })
            }
            "segment" => {
                let name = arg.map(str::trim).filter(|a| !a.is_empty());
                let name = name.ok_or_else(|| bad("segment needs a segment's name, as segment:ramp reverse"))?;
                Ok(Align::Segment { name: name.to_owned() })
            }
            _ => Err(AlignError::Unknown { given: given.to_owned() }),
        }
    }
}

impl std::fmt::Display for Align {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Align::Step { index } => write!(f, "step:{index}"),
            Align::Trigger { trace, above, level } => {
                write!(f, "trigger:{}{}{level}", trace.name(), if *above { '>' } else { '<' })
            }
            Align::Offset { offset_s } => write!(f, "offset:{offset_s}"),
            Align::Gain { index } => write!(f, "gain:{index}"),
            Align::Segment { name } => write!(f, "segment:{name}"),
            Align::Lap { index } => write!(f, "lap:{index}"),
        }
    }
}

/// What the alignment point is on one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Anchor {
    /// A reference change, at sample `k`.
    Reference { k: usize },
    /// The voltage leaving rest at sample `k` (a run without references).
    VoltageStep { k: usize },
    /// A trace's crossing, at sample `k`.
    Crossing { k: usize },
    /// A manual shift: `t0_s` on the run's clock.
    Shift { t0_s: f64 },
    /// A gain change the robot confirmed, at sample `k`.
    GainChange { k: usize },
    /// An experiment segment's start, at sample `k`.
    SegmentStart { k: usize },
    /// A lap's start, at sample `k`.
    LapStart { k: usize },
}

/// Why a run has no such event: it is named and left out, the others are still compared.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NoEvent {
    #[error("it has {found} reference change(s) on this motor, not {wanted}")]
    TooFewSteps { found: usize, wanted: usize },
    #[error("it records no reference, and its voltage never leaves rest")]
    NoStep,
    #[error("it records no reference: only step:1 (the voltage leaving rest) aligns it")]
    OnlyFirstStep,
    #[error("its {trace} never goes {direction} {level}")]
    NoCrossing { trace: &'static str, direction: &'static str, level: String },
    #[error("it does not record the {trace} of this motor")]
    NoTrace { trace: &'static str },
    #[error(
        "it records no gain change on this motor (the station's own recordings keep them; a CSV or MATLAB file does not)"
    )]
    NoGainChanges,
    #[error("it has {found} gain change(s) on this motor, not {wanted}")]
    TooFewGainChanges { found: usize, wanted: usize },
    #[error(
        "it records no experiment segments (the station records them for an experiment it ran; an older recording, a CSV \
         or a MATLAB file has none)"
    )]
    NoSegments,
    #[error("it has no segment named {name:?}; its segments are {have}")]
    NoSegment { name: String, have: String },
    #[error("{name:?} names more than one of its segments ({have}); give the whole name")]
    AmbiguousSegment { name: String, have: String },
    #[error(
        "it has no laps: no start line in a line byte, no lap marks (the L key), and its odometry never closes on itself"
    )]
    NoLaps,
    #[error("it has {found} lap(s), not {wanted}")]
    TooFewLaps { found: usize, wanted: usize },
    #[error("it has no samples")]
    Empty,
}

impl Anchor {
    /// The alignment point on the run's own clock.
    pub fn t0_s(&self, input: &Input) -> f64 {
        match *self {
            Anchor::Reference { k }
            | Anchor::VoltageStep { k }
            | Anchor::Crossing { k }
            | Anchor::GainChange { k }
            | Anchor::SegmentStart { k }
            | Anchor::LapStart { k } => input.t_s[k],
            Anchor::Shift { t0_s } => t0_s,
        }
    }
}

/// The reference changes of `r`: samples where a finite value differs from the finite one
/// before it (as `steps` counts them).
pub fn reference_changes(r: &[f64]) -> Vec<usize> {
    (1..r.len()).filter(|&k| r[k].is_finite() && r[k - 1].is_finite() && r[k] != r[k - 1]).collect()
}

/// Whether `r` holds a reference at all (not every value missing).
pub fn has_reference(r: &[f64]) -> bool {
    r.iter().any(|x| x.is_finite())
}

/// The first sample from `from` on where the voltage has been at rest [`REST_SAMPLES`] ticks
/// running: where it rests again.
pub fn rests_again(u: &[f64], from: usize) -> Option<usize> {
    let mut rest = 0;
    for (k, v) in u.iter().enumerate().skip(from) {
        if v.is_finite() && v.abs() <= REST_V {
            rest += 1;
            if rest == REST_SAMPLES {
                return Some(k + 1 - REST_SAMPLES);
            }
        } else {
            rest = 0;
        }
    }
    None
}

/// The first sample where the voltage leaves rest after at least [`REST_SAMPLES`] at rest, or
/// after any rest at the very start (the lab's closed-loop files start one sample before the
/// step).
pub fn voltage_step(u: &[f64]) -> Option<usize> {
    let mut rest = 0;
    for (k, v) in u.iter().enumerate() {
        if v.is_finite() && v.abs() <= REST_V {
            rest += 1;
        } else if v.is_finite() && (rest >= REST_SAMPLES || rest > 0 && rest == k) {
            return Some(k);
        } else {
            rest = 0;
        }
    }
    None
}

/// Finds `align`'s event in `input`'s motor `m` (0-based).
pub fn anchor(input: &Input, m: usize, align: &Align) -> Result<Anchor, NoEvent> {
    if input.t_s.is_empty() {
        return Err(NoEvent::Empty);
    }
    match align {
        Align::Step { index } => {
            let r = &input.reference_rad_s[m];
            if has_reference(r) {
                let changes = reference_changes(r);
                return changes
                    .get(index - 1)
                    .map(|&k| Anchor::Reference { k })
                    .ok_or(NoEvent::TooFewSteps { found: changes.len(), wanted: *index });
            }
            if *index != 1 {
                return Err(NoEvent::OnlyFirstStep);
            }
            voltage_step(&input.voltage_v[m]).map(|k| Anchor::VoltageStep { k }).ok_or(NoEvent::NoStep)
        }
        Align::Trigger { trace, above, level } => {
            let xs: &[f64] = match trace {
                TraceName::Speed => &input.speed_rad_s[m],
                TraceName::Reference => &input.reference_rad_s[m],
                TraceName::Voltage => &input.voltage_v[m],
                TraceName::Command => input.command_v[m].as_deref().unwrap_or(&[]),
            };
            if !xs.iter().any(|x| x.is_finite()) {
                return Err(NoEvent::NoTrace { trace: trace.name() });
            }
            let past = |x: f64| if *above { x > *level } else { x < *level };
            // A crossing: past the level where the sample before was not.
            (1..xs.len())
                .find(|&k| xs[k].is_finite() && xs[k - 1].is_finite() && past(xs[k]) && !past(xs[k - 1]))
                .map(|k| Anchor::Crossing { k })
                .ok_or_else(|| NoEvent::NoCrossing {
                    trace: trace.name(),
                    direction: if *above { "above" } else { "below" },
                    level: format!("{level}"),
                })
        }
        Align::Offset { offset_s } => Ok(Anchor::Shift { t0_s: input.t_s[0] + offset_s }),
        Align::Gain { index } => {
            let changes = &input.gain_changes_t_s[m];
            if changes.is_empty() {
                return Err(NoEvent::NoGainChanges);
            }
            let t =
                changes.get(index - 1).ok_or(NoEvent::TooFewGainChanges { found: changes.len(), wanted: *index })?;
            Ok(Anchor::GainChange { k: sample_at(&input.t_s, *t) })
        }
        Align::Segment { name } => {
            let (_, t) = segment_named(&input.segments, name)?;
            Ok(Anchor::SegmentStart { k: sample_at(&input.t_s, t) })
        }
        Align::Lap { index } => {
            let lap = super::lap::lap(input, *index)?;
            Ok(Anchor::LapStart { k: sample_at(&input.t_s, lap.start_s) })
        }
    }
}

/// The first sample at or after `t` (the last one if `t` came after them all).
fn sample_at(t_s: &[f64], t: f64) -> usize {
    t_s.partition_point(|x| *x < t).min(t_s.len() - 1)
}

/// The segment `name` names: the one of that name (case aside), else the only one whose name
/// holds it.
pub fn segment_named<'a>(segments: &'a [(String, f64)], name: &str) -> Result<(&'a str, f64), NoEvent> {
    if segments.is_empty() {
        return Err(NoEvent::NoSegments);
    }
    let want = name.trim().to_lowercase();
    let have = || segments.iter().map(|(n, _)| format!("{n:?}")).collect::<Vec<_>>().join(", ");
    if let Some((n, t)) = segments.iter().find(|(n, _)| n.to_lowercase() == want) {
        return Ok((n, *t));
    }
    let holding: Vec<&(String, f64)> = segments.iter().filter(|(n, _)| n.to_lowercase().contains(&want)).collect();
    match holding.as_slice() {
        [(n, t)] => Ok((n, *t)),
        [] => Err(NoEvent::NoSegment { name: name.to_owned(), have: have() }),
        _ => Err(NoEvent::AmbiguousSegment { name: name.to_owned(), have: have() }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignments_read_as_written_and_bad_ones_say_why() {
        assert_eq!("step".parse::<Align>(), Ok(Align::Step { index: 1 }));
        assert_eq!("STEP:3".parse::<Align>(), Ok(Align::Step { index: 3 }));
        assert_eq!("offset:-1.25".parse::<Align>(), Ok(Align::Offset { offset_s: -1.25 }));
        assert_eq!(
            "trigger:speed>5".parse::<Align>(),
            Ok(Align::Trigger { trace: TraceName::Speed, above: true, level: 5.0 })
        );
        assert_eq!(
            "trigger: voltage < -2.5".parse::<Align>(),
            Ok(Align::Trigger { trace: TraceName::Voltage, above: false, level: -2.5 })
        );
        for (given, says) in [
            ("step:0", "count from 1"),
            ("step:x", "whole number"),
            ("offset", "seconds"),
            ("offset:nan", "finite"),
            ("trigger:speed", "TRACE>VALUE"),
            ("trigger:torque>1", "speed, reference"),
            ("trigger:speed>fast", "number"),
            ("wobble", "not an alignment"),
            ("lap:0", "laps count from 1"),
            ("segment", "segment's name"),
            ("segment: ", "segment's name"),
            ("gain:0", "count from 1"),
        ] {
            let e = given.parse::<Align>().unwrap_err().to_string();
            assert!(e.contains(says), "{given}: {e}");
        }
        assert_eq!("gain".parse::<Align>(), Ok(Align::Gain { index: 1 }));
        assert_eq!("segment: Ramp reverse".parse::<Align>(), Ok(Align::Segment { name: "Ramp reverse".into() }));
        assert_eq!("lap".parse::<Align>(), Ok(Align::Lap { index: 1 }));
        for a in ["step:2", "trigger:command<-7", "offset:0.5", "gain:3", "segment:ramp reverse", "lap:2"] {
            assert_eq!(a.parse::<Align>().unwrap().to_string(), a);
        }
    }

    #[test]
    fn a_voltage_step_needs_rest_before_it() {
        assert_eq!(voltage_step(&[0.0, 0.0, 0.0, 0.0, 0.0, 4.5, 4.5]), Some(5));
        assert_eq!(voltage_step(&[0.0, 0.0, 4.5, 4.5]), Some(2), "at rest from the start");
        assert_eq!(voltage_step(&[4.5, 0.0, 0.0, 4.5, 4.5]), None, "too short a rest");
        assert_eq!(voltage_step(&[f64::NAN; 8]), None);
        assert_eq!(reference_changes(&[0.0, 0.0, 5.0, 5.0, f64::NAN, 3.0, 2.0]), vec![2, 6]);
    }

    #[test]
    fn a_segment_is_named_whole_or_by_a_part_only_it_holds() {
        let segs: Vec<(String, f64)> =
            [("ramp forward", 1.0), ("ramp reverse", 9.5), ("step response", 20.0)].map(|(n, t)| (n.into(), t)).into();
        assert_eq!(segment_named(&segs, "Ramp Reverse"), Ok(("ramp reverse", 9.5)));
        assert_eq!(segment_named(&segs, "step"), Ok(("step response", 20.0)));
        let e = segment_named(&segs, "ramp").unwrap_err().to_string();
        assert!(e.contains("more than one") && e.contains("\"ramp forward\""), "{e}");
        let e = segment_named(&segs, "chirp").unwrap_err().to_string();
        assert!(e.contains("no segment named \"chirp\"") && e.contains("\"step response\""), "{e}");
        assert_eq!(segment_named(&[], "ramp"), Err(NoEvent::NoSegments));
    }
}
