//! The robot's side of the contract that is not bytes: the firmware's limits, timing, link
//! settings and the names the station and the docs use. The firmware checks commands against
//! [`Limits::FIRMWARE`]; the station checks them before sending, with the same numbers.

use crate::Motor;

/// Control period: the firmware's TIM6 interrupt, one sample per tick.
pub const PERIOD_US: u32 = 10_000;
/// [`PERIOD_US`] in seconds.
pub const PERIOD_S: f32 = 0.01;
/// The ST-LINK virtual COM port's rate, as the course firmware sets it.
pub const BAUD_RATE: u32 = 115_200;
/// Where the course Wi-Fi bridge sends the robot's UDP frames.
pub const UDP_PORT: u16 = 9090;
/// The motor driver's supply: the PI output is clamped to ±this.
pub const MAX_VOLTAGE_V: f32 = 6.0;
/// While a motor runs open loop (`SetVoltage`), this long without a valid downlink frame stops
/// it: a laptop that goes away must not leave a motor running.
pub const WATCHDOG_MS: u32 = 500;
/// [`WATCHDOG_MS`] in control ticks.
pub const WATCHDOG_TICKS: u32 = WATCHDOG_MS * 1000 / PERIOD_US;
/// During an experiment the station sends a command at least this often (well inside the
/// watchdog, so one lost frame does not stop the motor).
pub const KEEPALIVE_MS: u32 = 200;
/// v4: the highest frequency the robot's generator takes: well below the 50 Hz Nyquist limit
/// of the 10 ms tick, so a sine still has five values a period.
pub const MAX_EXCITE_HZ: f32 = 20.0;
/// v4: the longest excitation.
pub const MAX_EXCITE_S: f32 = 600.0;
/// v4: the most tones a multisine may have.
pub const MAX_TONES: u8 = 32;
/// Wheel radius and track width (distance between the wheels' contact points), for odometry.
pub const WHEEL_RADIUS_M: f64 = 0.034;
pub const TRACK_M: f64 = 0.165;
/// Encoder counts per wheel revolution (after the gearbox).
pub const COUNTS_PER_REV: u32 = 3840;
/// The speed one encoder count per period stands for: counts·2π/(3840·0.01).
pub const SPEED_STEP_RAD_S: f32 = 2.0 * core::f32::consts::PI / (COUNTS_PER_REV as f32 * PERIOD_S);

/// What the firmware accepts; anything else is refused with `OutOfRange` and changes nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    pub max_reference_rad_s: f32,
    pub kp: (f32, f32),
    pub ki: (f32, f32),
    /// v3: the line follower's largest P gain (yaw command per unit of yaw error).
    pub max_line_k: f32,
}

impl Limits {
    pub const FIRMWARE: Limits =
        Limits { max_reference_rad_s: 20.0, kp: (0.0, 50.0), ki: (0.0, 200.0), max_line_k: 100.0 };

    /// v3: a base speed in `[0, max_reference]` (the line follower drives forward) and a gain
    /// in `[0, max_line_k]`, both finite.
    pub fn line_ok(&self, base_speed_rad_s: f32, k: f32) -> bool {
        let within = |x: f32, hi: f32| x.is_finite() && (0.0..=hi).contains(&x);
        within(base_speed_rad_s, self.max_reference_rad_s) && within(k, self.max_line_k)
    }

    pub fn reference_ok(&self, rad_s: f32) -> bool {
        rad_s.is_finite() && rad_s.abs() <= self.max_reference_rad_s
    }

    /// An open-loop voltage: finite and within the driver's ±[`MAX_VOLTAGE_V`].
    pub fn voltage_ok(&self, voltage_v: f32) -> bool {
        voltage_v.is_finite() && voltage_v.abs() <= MAX_VOLTAGE_V
    }

    /// v4: an excitation within the driver (`|offset| + amplitude ≤ 6 V`, amplitude ≥ 0) and
    /// the generator's range: `0 < f0 < f1 ≤ 20 Hz`, `0 < duration ≤ 600 s`, 1–32 tones, a PRBS
    /// of 1–1000-tick bits and at most 600 s in all; every number finite.
    pub fn excitation_ok(&self, e: &crate::Excitation) -> bool {
        use crate::Waveform;
        let finite = |x: f32| x.is_finite();
        let band = |f0: f32, f1: f32| finite(f0) && finite(f1) && f0 > 0.0 && f0 < f1 && f1 <= MAX_EXCITE_HZ;
        let length = |s: f32| finite(s) && s > 0.0 && s <= MAX_EXCITE_S;
        let shape = match e.waveform {
            Waveform::Chirp { f0_hz, f1_hz, duration_s } => band(f0_hz, f1_hz) && length(duration_s),
            Waveform::Prbs { bit_ticks, bits } => {
                (1..=1000).contains(&bit_ticks) && bits >= 1 && e.waveform.duration_s() <= MAX_EXCITE_S
            }
            Waveform::Multisine { f0_hz, f1_hz, tones, duration_s } => {
                band(f0_hz, f1_hz) && length(duration_s) && (1..=MAX_TONES).contains(&tones)
            }
        };
        shape
            && finite(e.offset_v)
            && finite(e.amplitude_v)
            && e.amplitude_v >= 0.0
            && e.offset_v.abs() + e.amplitude_v <= MAX_VOLTAGE_V
    }

    pub fn gains_ok(&self, kp: f32, ki: f32) -> bool {
        let within = |x: f32, (lo, hi): (f32, f32)| x.is_finite() && x >= lo && x <= hi;
        within(kp, self.kp) && within(ki, self.ki)
    }
}

/// The names recordings use: one topic per message type, and its schema's name.
pub mod names {
    // The JSON topics' table (path, type, schema) is the station's `record::Topic`.
    pub const HELLO: &str = "/uplink/hello";
    pub const SAMPLE: &str = "/uplink/sample";
    pub const ACK: &str = "/uplink/ack";
    pub const PARAMS: &str = "/uplink/params";
    pub const LOG: &str = "/uplink/log";
    /// Protocol v2: which motors run open loop.
    pub const MODE: &str = "/uplink/mode";
    /// Protocol v3: the line follower's tick and its read-back.
    pub const LINE: &str = "/uplink/line";
    pub const LINE_PARAMS: &str = "/uplink/line_params";
    /// Protocol v4: the robot's excitation generator, each tick it runs.
    pub const EXCITE: &str = "/uplink/excite";
    pub const DOWNLINK: &str = "/downlink";
    /// The station's own: what its model predicted for a step (not on the wire).
    pub const PREDICTION: &str = "/station/prediction";
    /// The station's own: a mark the student made (a lap with the `L` key).
    pub const MARK: &str = "/station/mark";
    /// The station's own: a motor's frequency response, measured as an excitation experiment
    /// (chirp, PRBS) ends.
    pub const FRF: &str = "/station/frf";
    /// The station's own: gains the gate judged before they went to the robot, and whether
    /// they were sent, refused or sent anyway.
    pub const GATE: &str = "/station/gate";
    /// The exact bytes of each frame: postcard ‖ CRC for v1, the floats for the course stream.
    pub const RAW_UPLINK: &str = "/raw/uplink";
    pub const RAW_DOWNLINK: &str = "/raw/downlink";
    /// Prefix of every schema name.
    pub const SCHEMA_PREFIX: &str = "turtlebot.";
}

/// A motor word the user typed is none of `left`, `right`, `both`, `1`, `2`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UnknownMotor;

impl core::fmt::Display for UnknownMotor {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("not a motor: use left (1), right (2) or both")
    }
}

impl Motor {
    /// The word the CLI, the docs and the recordings use.
    pub fn name(self) -> &'static str {
        match self {
            Motor::Left => "left",
            Motor::Right => "right",
            Motor::Both => "both",
        }
    }

    /// `left`/`1`, `right`/`2` or `both`, in any case, with spaces around.
    pub fn parse(s: &str) -> Result<Motor, UnknownMotor> {
        let s = s.trim();
        for (m, words) in
            [(Motor::Left, ["left", "1"]), (Motor::Right, ["right", "2"]), (Motor::Both, ["both", "both"])]
        {
            if words.iter().any(|w| s.eq_ignore_ascii_case(w)) {
                return Ok(m);
            }
        }
        Err(UnknownMotor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_speed_step_is_the_encoders() {
        assert!((SPEED_STEP_RAD_S - 0.163_624).abs() < 1e-5);
    }

    #[test]
    fn motors_parse_as_typed() {
        assert_eq!(Motor::parse(" Left "), Ok(Motor::Left));
        assert_eq!(Motor::parse("2"), Ok(Motor::Right));
        assert_eq!(Motor::parse("BOTH"), Ok(Motor::Both));
        assert_eq!(Motor::parse("middle"), Err(UnknownMotor));
        for m in [Motor::Left, Motor::Right, Motor::Both] {
            assert_eq!(Motor::parse(m.name()), Ok(m));
        }
    }

    #[test]
    fn limits_refuse_what_the_firmware_refuses() {
        let l = Limits::FIRMWARE;
        assert!(l.reference_ok(20.0) && !l.reference_ok(20.01) && !l.reference_ok(f32::NAN));
        assert!(l.gains_ok(0.0, 200.0) && !l.gains_ok(-0.1, 1.0) && !l.gains_ok(1.0, f32::INFINITY));
        assert!(l.voltage_ok(-6.0) && !l.voltage_ok(6.01) && !l.voltage_ok(f32::NAN) && !l.voltage_ok(f32::INFINITY));
        assert_eq!(WATCHDOG_TICKS, 50);
    }
}
