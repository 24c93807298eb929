//! Which of the real robot's effects a simulated robot shows, as the user writes it:
//! `lab`, `none`, or a list such as `dead_zone,speed_ripple=0.5,noise=0.1`.
//!
//! Effects are settable one at a time because the analysis is tested by hiding one effect in
//! the data and asking it to be found. Names are those the analysis reports.

use core::fmt;
use core::str::FromStr;

/// One switchable effect of the simulated robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Effect {
    /// Breakaway voltage (static friction). Value: threshold in V, both motors.
    DeadZone,
    /// Speed ceiling. Value: max speed in rad/s, both motors.
    Saturation,
    /// Once-per-revolution ripple locked to wheel angle. Value: amplitude in rad/s.
    SpeedRipple,
    /// A second, slower pole. Value: its time constant in s.
    SecondPole,
    /// Gain drifting over the run. Value: percent per minute.
    GainDrift,
    /// Reverse differs from forward. Value: reverse/forward gain ratio.
    DirectionAsymmetry,
    /// Speeds measured through the encoder's counts. Value: counts per wheel revolution.
    Quantization,
    /// White measurement noise on the speed. Value: RMS in rad/s.
    Noise,
    /// Motor 1 and motor 2 differ as the lab's did; off, both are motor 1. No value.
    UnequalMotors,
    /// The driver coasts (Forward&Coast): it leaves the winding open where it would brake, so
    /// a slowing wheel runs down on friction alone. Value: that run-down's time constant in s.
    /// Off, it brakes (Forward&Brake): the back-EMF drives current through the shorted winding
    /// and the wheel slows on the motor's own time constant, as the first-order model has it.
    Coast,
}

impl Effect {
    pub const ALL: [Effect; 10] = [
        Effect::DeadZone,
        Effect::Saturation,
        Effect::SpeedRipple,
        Effect::SecondPole,
        Effect::GainDrift,
        Effect::DirectionAsymmetry,
        Effect::Quantization,
        Effect::Noise,
        Effect::UnequalMotors,
        Effect::Coast,
    ];

    /// The effects the lab measured on the real TurtleBot.
    pub const LAB: [Effect; 6] = [
        Effect::DeadZone,
        Effect::Saturation,
        Effect::SpeedRipple,
        Effect::Quantization,
        Effect::Noise,
        Effect::UnequalMotors,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Effect::DeadZone => "dead_zone",
            Effect::Saturation => "saturation",
            Effect::SpeedRipple => "speed_ripple",
            Effect::SecondPole => "second_pole",
            Effect::GainDrift => "gain_drift",
            Effect::DirectionAsymmetry => "direction_asymmetry",
            Effect::Quantization => "quantization",
            Effect::Noise => "noise",
            Effect::UnequalMotors => "unequal_motors",
            Effect::Coast => "coast",
        }
    }

    /// The unit of the effect's value, for help texts.
    pub fn unit(self) -> &'static str {
        match self {
            Effect::DeadZone => "V",
            Effect::Saturation | Effect::SpeedRipple | Effect::Noise => "rad/s",
            Effect::SecondPole | Effect::Coast => "s",
            Effect::GainDrift => "%/min",
            Effect::DirectionAsymmetry => "ratio",
            Effect::Quantization => "counts/rev",
            Effect::UnequalMotors => "",
        }
    }

    fn from_name(s: &str) -> Option<Effect> {
        Effect::ALL.into_iter().find(|e| e.name() == s)
    }
}

impl fmt::Display for Effect {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The effects switched on, each with an optional value overriding the lab's.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EffectsSpec {
    /// Indexed like [`Effect::ALL`].
    on: [Option<Option<f64>>; 10],
}

impl EffectsSpec {
    /// No effect at all: the lab's fitted first-order-plus-delay motors (its Table 5; `table5`
    /// names the same).
    pub fn none() -> Self {
        Self::default()
    }

    /// Everything the lab measured, at the lab's values.
    pub fn lab() -> Self {
        let mut s = Self::none();
        for e in Effect::LAB {
            s.set(e, None);
        }
        s
    }

    /// Switches `effect` on, with `value` replacing its lab value when given.
    pub fn set(&mut self, effect: Effect, value: Option<f64>) {
        self.on[index(effect)] = Some(value);
    }

    /// Switches `effect` off.
    pub fn unset(&mut self, effect: Effect) {
        self.on[index(effect)] = None;
    }

    /// `None` if off; `Some(None)` if on at the lab's value; `Some(Some(v))` if on at `v`.
    pub fn get(&self, effect: Effect) -> Option<Option<f64>> {
        self.on[index(effect)]
    }

    pub fn is_on(&self, effect: Effect) -> bool {
        self.get(effect).is_some()
    }
}

fn index(effect: Effect) -> usize {
    Effect::ALL.iter().position(|&e| e == effect).unwrap_or(0)
}

/// Why an effects list was refused.
#[derive(Debug, Clone, PartialEq)]
pub enum EffectsError {
    /// Not one of the effect names; the message lists them.
    Unknown { index: usize },
    /// `name=value` with a value that is not a finite number, or is out of its range.
    BadValue { effect: Effect },
    /// `unequal_motors` takes no value.
    NoValueExpected { effect: Effect },
}

impl fmt::Display for EffectsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EffectsError::Unknown { index } => {
                write!(f, "item {} is not an effect; use lab, none (or table5), or a list of ", index + 1)?;
                for (i, e) in Effect::ALL.iter().enumerate() {
                    if i > 0 {
                        f.write_str(", ")?;
                    }
                    f.write_str(e.name())?;
                }
                f.write_str(" (each optionally =VALUE)")
            }
            EffectsError::BadValue { effect } => {
                write!(f, "{effect} needs a finite, non-negative value in {}", effect.unit())
            }
            EffectsError::NoValueExpected { effect } => write!(f, "{effect} takes no value"),
        }
    }
}

impl core::error::Error for EffectsError {}

impl FromStr for EffectsSpec {
    type Err = EffectsError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim() {
            "lab" => return Ok(Self::lab()),
            // The lab's own first-order model (its report's Table 5), as the students named it.
            "none" | "table5" | "" => return Ok(Self::none()),
            _ => {}
        }
        let mut spec = Self::none();
        for (index, item) in s.split(',').map(str::trim).enumerate() {
            let (name, value) = match item.split_once('=') {
                Some((n, v)) => (n.trim(), Some(v.trim())),
                None => (item, None),
            };
            // `lab` inside a list is the lab's set, with the rest added: `lab,coast`.
            if name == "lab" && value.is_none() {
                for e in Effect::LAB {
                    spec.set(e, None);
                }
                continue;
            }
            let effect = Effect::from_name(name).ok_or(EffectsError::Unknown { index })?;
            let value = match value {
                None => None,
                Some(_) if effect == Effect::UnequalMotors => {
                    return Err(EffectsError::NoValueExpected { effect });
                }
                Some(v) => {
                    let v: f64 = v.parse().map_err(|_| EffectsError::BadValue { effect })?;
                    // A ripple, noise or threshold of exactly 0 is "off"; negative is nonsense,
                    // except a gain drift, which may fall or rise.
                    if !v.is_finite() || (v < 0.0 && effect != Effect::GainDrift) {
                        return Err(EffectsError::BadValue { effect });
                    }
                    Some(v)
                }
            };
            spec.set(effect, value);
        }
        Ok(spec)
    }
}

impl fmt::Display for EffectsSpec {
    /// `lab` for the lab's set, as it is typed (the window's form and status bar show it, and a
    /// list of nine names overflowed them); otherwise the list, or `none`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if *self == Self::lab() {
            return f.write_str("lab");
        }
        let mut first = true;
        for e in Effect::ALL {
            let Some(value) = self.get(e) else { continue };
            if !first {
                f.write_str(",")?;
            }
            first = false;
            match value {
                Some(v) => write!(f, "{e}={v}")?,
                None => write!(f, "{e}")?,
            }
        }
        if first {
            f.write_str("none")?;
        }
        Ok(())
    }
}
