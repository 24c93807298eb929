//! A downlink write before it has a `seq`: what the user (keypad, window, CLI) asks for. The
//! station's tracker gives it a `seq`; the firmware checks it against the same [`Limits`].
//!
//! It sits beside [`Downlink`] so that a new command is one variant here, one there and one arm
//! in each mapping below, all in this crate.

use core::fmt;

use crate::{Downlink, Excitation, Key, Limits, Motor};

/// A write to the robot, before it has a `seq`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    Key(Key),
    SetReference {
        motor: Motor,
        rad_s: f32,
    },
    SetGains {
        motor: Motor,
        kp: f32,
        ki: f32,
    },
    Stream(bool),
    SetAntiWindup(bool),
    /// v2: open loop at this voltage.
    SetVoltage {
        motor: Motor,
        voltage_v: f32,
    },
    /// v3: line following on or off, with its base speed and gain.
    SetLineFollow {
        following: bool,
        base_speed_rad_s: f32,
        k: f32,
    },
    /// v4: the robot generates an excitation on the motor(s).
    Excite {
        motor: Motor,
        excitation: Excitation,
    },
}

/// A value outside the firmware's limits (NaN and ∞ included): nothing is sent or changed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OutOfRange {
    Reference { max_rad_s: f32 },
    Gains { kp: (f32, f32), ki: (f32, f32) },
    Voltage { max_v: f32 },
    LineFollow { max_base_rad_s: f32, max_k: f32 },
    Excitation { max_v: f32, max_hz: f32, max_s: f32 },
}

impl fmt::Display for OutOfRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            OutOfRange::Reference { max_rad_s } => write!(f, "outside the firmware's limit of ±{max_rad_s} rad/s"),
            OutOfRange::Gains { kp, ki } => {
                write!(f, "outside the firmware's limits kp in [{}, {}], ki in [{}, {}]", kp.0, kp.1, ki.0, ki.1)
            }
            OutOfRange::Voltage { max_v } => write!(f, "outside the motor driver's ±{max_v} V"),
            OutOfRange::LineFollow { max_base_rad_s, max_k } => {
                write!(
                    f,
                    "outside the line follower's limits: base speed in [0, {max_base_rad_s}] rad/s, K in [0, {max_k}]"
                )
            }
            OutOfRange::Excitation { max_v, max_hz, max_s } => write!(
                f,
                "outside the generator's limits: |offset| + amplitude ≤ {max_v} V, 0 < f0 < f1 ≤ {max_hz} Hz, at most \
                 {max_s} s, 1-32 tones, PRBS bits of 1-1000 ticks"
            ),
        }
    }
}

impl Command {
    /// The protocol version a robot must speak to take it.
    pub fn since_version(&self) -> u16 {
        self.with_seq(0).since_version()
    }

    pub fn with_seq(self, seq: u16) -> Downlink {
        match self {
            Command::Key(key) => Downlink::Key { seq, key },
            Command::SetReference { motor, rad_s } => Downlink::SetReference { seq, motor, rad_s },
            Command::SetGains { motor, kp, ki } => Downlink::SetGains { seq, motor, kp, ki },
            Command::Stream(on) => Downlink::Stream { seq, on },
            Command::SetAntiWindup(on) => Downlink::SetAntiWindup { seq, on },
            Command::SetVoltage { motor, voltage_v } => Downlink::SetVoltage { seq, motor, voltage_v },
            Command::SetLineFollow { following, base_speed_rad_s, k } => {
                Downlink::SetLineFollow { seq, following, base_speed_rad_s, k }
            }
            Command::Excite { motor, excitation } => Downlink::Excite { seq, motor, excitation },
        }
    }

    /// The command a frame carries, with its `seq` (`None` for `Hello`).
    pub fn from_downlink(msg: &Downlink) -> Option<(u16, Command)> {
        Some(match *msg {
            Downlink::Hello { .. } => return None,
            Downlink::Key { seq, key } => (seq, Command::Key(key)),
            Downlink::SetReference { seq, motor, rad_s } => (seq, Command::SetReference { motor, rad_s }),
            Downlink::SetGains { seq, motor, kp, ki } => (seq, Command::SetGains { motor, kp, ki }),
            Downlink::Stream { seq, on } => (seq, Command::Stream(on)),
            Downlink::SetAntiWindup { seq, on } => (seq, Command::SetAntiWindup(on)),
            Downlink::SetVoltage { seq, motor, voltage_v } => (seq, Command::SetVoltage { motor, voltage_v }),
            Downlink::SetLineFollow { seq, following, base_speed_rad_s, k } => {
                (seq, Command::SetLineFollow { following, base_speed_rad_s, k })
            }
            Downlink::Excite { seq, motor, excitation } => (seq, Command::Excite { motor, excitation }),
        })
    }

    /// Whether the firmware would accept it; the station checks before sending, the firmware
    /// on receipt, with the same numbers.
    pub fn check(&self, limits: &Limits) -> Result<(), OutOfRange> {
        match *self {
            Command::SetReference { rad_s, .. } if !limits.reference_ok(rad_s) => {
                Err(OutOfRange::Reference { max_rad_s: limits.max_reference_rad_s })
            }
            Command::SetGains { kp, ki, .. } if !limits.gains_ok(kp, ki) => {
                Err(OutOfRange::Gains { kp: limits.kp, ki: limits.ki })
            }
            Command::SetVoltage { voltage_v, .. } if !limits.voltage_ok(voltage_v) => {
                Err(OutOfRange::Voltage { max_v: crate::MAX_VOLTAGE_V })
            }
            Command::SetLineFollow { base_speed_rad_s, k, .. } if !limits.line_ok(base_speed_rad_s, k) => {
                Err(OutOfRange::LineFollow { max_base_rad_s: limits.max_reference_rad_s, max_k: limits.max_line_k })
            }
            Command::Excite { ref excitation, .. } if !limits.excitation_ok(excitation) => {
                Err(OutOfRange::Excitation {
                    max_v: crate::MAX_VOLTAGE_V,
                    max_hz: crate::MAX_EXCITE_HZ,
                    max_s: crate::MAX_EXCITE_S,
                })
            }
            _ => Ok(()),
        }
    }
}

impl fmt::Display for Command {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let on_off = |on: bool| if on { "on" } else { "off" };
        match *self {
            Command::Key(k) => write!(f, "key {}", k.as_char()),
            Command::SetReference { motor, rad_s } => write!(f, "reference {} = {rad_s} rad/s", motor.name()),
            Command::SetGains { motor, kp, ki } => write!(f, "gains {} kp = {kp}, ki = {ki}", motor.name()),
            Command::Stream(on) => write!(f, "stream {}", on_off(on)),
            Command::SetAntiWindup(on) => write!(f, "anti-windup {}", on_off(on)),
            Command::SetVoltage { motor, voltage_v } => write!(f, "open-loop voltage {} = {voltage_v} V", motor.name()),
            Command::SetLineFollow { following, base_speed_rad_s, k } => {
                write!(f, "line following {}, base speed {base_speed_rad_s} rad/s, K = {k}", on_off(following))
            }
            Command::Excite { motor, excitation: e } => {
                write!(f, "excite {} with a ", motor.name())?;
                match e.waveform {
                    crate::Waveform::Chirp { f0_hz, f1_hz, duration_s } => {
                        write!(f, "chirp {f0_hz}-{f1_hz} Hz over {duration_s} s")?
                    }
                    crate::Waveform::Prbs { bit_ticks, bits } => write!(f, "prbs of {bits} bits of {bit_ticks} ticks")?,
                    crate::Waveform::Multisine { f0_hz, f1_hz, tones, duration_s } => {
                        write!(f, "multisine of {tones} tones {f0_hz}-{f1_hz} Hz over {duration_s} s")?
                    }
                }
                write!(f, " about {} V ± {} V", e.offset_v, e.amplitude_v)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::string::ToString;

    use super::*;

    #[test]
    fn limits_are_checked_before_sending() {
        let l = Limits::FIRMWARE;
        assert!(Command::SetReference { motor: Motor::Both, rad_s: 20.0 }.check(&l).is_ok());
        assert!(Command::SetReference { motor: Motor::Both, rad_s: -20.5 }.check(&l).is_err());
        assert!(Command::SetGains { motor: Motor::Left, kp: 3.98, ki: 10.0 }.check(&l).is_ok());
        let e = Command::SetGains { motor: Motor::Left, kp: 60.0, ki: 10.0 }.check(&l).unwrap_err();
        assert!(e.to_string().contains("kp in [0, 50]"), "{e}");
        assert!(Command::SetGains { motor: Motor::Left, kp: f32::NAN, ki: 10.0 }.check(&l).is_err());
        assert!(Command::SetVoltage { motor: Motor::Both, voltage_v: -6.0 }.check(&l).is_ok());
        let e = Command::SetVoltage { motor: Motor::Both, voltage_v: 6.5 }.check(&l).unwrap_err();
        assert_eq!(e.to_string(), "outside the motor driver's ±6 V");
        assert!(Command::SetVoltage { motor: Motor::Both, voltage_v: f32::NAN }.check(&l).is_err());
        assert_eq!(Command::SetVoltage { motor: Motor::Both, voltage_v: 1.0 }.since_version(), 2);
        assert_eq!(Command::Stream(true).since_version(), 1);
        let line = |b: f32, k: f32| Command::SetLineFollow { following: true, base_speed_rad_s: b, k };
        assert!(line(12.0, 14.4).check(&l).is_ok());
        assert_eq!(line(12.0, 14.4).since_version(), 3);
        let e = line(25.0, 14.4).check(&l).unwrap_err();
        assert_eq!(e.to_string(), "outside the line follower's limits: base speed in [0, 20] rad/s, K in [0, 100]");
        assert!(line(-1.0, 14.4).check(&l).is_err() && line(12.0, f32::NAN).check(&l).is_err());
    }

    fn chirp(offset_v: f32, amplitude_v: f32, f1_hz: f32) -> Excitation {
        Excitation { waveform: crate::Waveform::Chirp { f0_hz: 0.1, f1_hz, duration_s: 40.0 }, offset_v, amplitude_v }
    }

    #[test]
    fn an_excitation_stays_within_the_driver_and_the_generator() {
        use crate::Waveform;
        let l = Limits::FIRMWARE;
        let ok = |e: Excitation| Command::Excite { motor: Motor::Left, excitation: e }.check(&l);
        assert!(ok(chirp(3.6, 1.5, 10.0)).is_ok());
        assert_eq!(chirp(3.6, 1.5, 10.0).waveform.ticks(), 4000);
        assert_eq!(Command::Excite { motor: Motor::Left, excitation: chirp(3.6, 1.5, 10.0) }.since_version(), 4);
        let e = ok(chirp(4.6, 1.5, 10.0)).unwrap_err();
        assert!(e.to_string().contains("|offset| + amplitude ≤ 6 V"), "{e}");
        assert!(ok(chirp(-4.5, 1.5, 10.0)).is_ok() && ok(chirp(3.0, -0.1, 10.0)).is_err());
        assert!(ok(chirp(3.0, 1.0, 20.0)).is_ok() && ok(chirp(3.0, 1.0, 25.0)).is_err(), "at most 20 Hz");
        assert!(ok(chirp(3.0, 1.0, 0.05)).is_err(), "f1 above f0");
        assert!(ok(chirp(f32::NAN, 1.0, 10.0)).is_err() && ok(chirp(3.0, f32::INFINITY, 10.0)).is_err());
        let with = |waveform| Excitation { waveform, offset_v: 3.0, amplitude_v: 1.0 };
        assert!(ok(with(Waveform::Prbs { bit_ticks: 5, bits: 800 })).is_ok());
        assert!(ok(with(Waveform::Prbs { bit_ticks: 0, bits: 800 })).is_err());
        assert!(ok(with(Waveform::Prbs { bit_ticks: 1000, bits: 7000 })).is_err(), "70 000 s");
        let multi = |tones, duration_s| with(Waveform::Multisine { f0_hz: 0.1, f1_hz: 10.0, tones, duration_s });
        assert!(ok(multi(20, 40.0)).is_ok() && ok(multi(0, 40.0)).is_err() && ok(multi(33, 40.0)).is_err());
        assert!(ok(multi(20, 601.0)).is_err() && ok(multi(20, 0.0)).is_err());
        let shown = Command::Excite { motor: Motor::Right, excitation: chirp(3.6, 1.5, 10.0) }.to_string();
        assert_eq!(shown, "excite right with a chirp 0.1-10 Hz over 40 s about 3.6 V ± 1.5 V");
    }

    #[test]
    fn every_command_survives_a_seq() {
        let all = [
            Command::Key(Key::Hash),
            Command::SetReference { motor: Motor::Right, rad_s: -3.5 },
            Command::SetGains { motor: Motor::Both, kp: 1.0, ki: 2.0 },
            Command::Stream(true),
            Command::SetAntiWindup(false),
            Command::SetVoltage { motor: Motor::Left, voltage_v: -2.5 },
            Command::SetLineFollow { following: true, base_speed_rad_s: 12.0, k: 14.4 },
            Command::Excite { motor: Motor::Both, excitation: chirp(3.6, 1.5, 10.0) },
        ];
        for c in all {
            assert_eq!(Command::from_downlink(&c.with_seq(7)), Some((7, c)));
        }
        assert_eq!(Command::from_downlink(&Downlink::Hello { protocol: 1 }), None);
    }
}
