//! Message definitions. Variant and field order *is* the wire format: postcard encodes an enum as
//! the variant's index (varint) followed by its fields in declaration order, so only ever append.

use serde::{Deserialize, Serialize};

/// Bumped whenever a variant is appended. Peers agree on the lower of their two versions: a
/// robot answers `Hello { protocol: p }` with `min(p, PROTOCOL_VERSION)` and then sends nothing
/// a version-`p` station cannot decode.
///
/// - 1: `Hello`, `Key`, `SetReference`, `SetGains`, `Stream`, `SetAntiWindup`; uplink `Hello`,
///   `Sample`, `Ack`, `Params`, `Log`.
/// - 2: downlink `SetVoltage` (open loop, with the watchdog), uplink `Mode`.
/// - 3: line following: downlink `SetLineFollow`, uplink `Line` (each tick while following) and
///   `LineParams` (the read-back).
/// - 4: excitation generated on the robot: downlink `Excite`, uplink `Excite` (each tick while
///   a motor is excited).
pub const PROTOCOL_VERSION: u16 = 4;
/// The oldest version this crate still speaks.
pub const MIN_PROTOCOL_VERSION: u16 = 1;

/// Firmware name in `Hello`: at most 32 bytes of UTF-8, enforced on decode too.
pub type FirmwareName = heapless::String<32>;
/// Text of a `Log` message: at most 64 bytes of UTF-8.
pub type LogText = heapless::String<64>;

/// A protocol message type, with the number of variants it knows so a decoder can tell an
/// unknown (newer) variant from a corrupted one.
pub trait Message: Serialize + for<'de> Deserialize<'de> {
    /// Variants `0..VARIANTS` are known.
    const VARIANTS: u32;
}

/// Robot → station.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Uplink {
    /// Answer to `Downlink::Hello`, sent before `Params`.
    Hello { protocol: u16, firmware: FirmwareName, period_us: u32 },
    /// One control tick.
    Sample(Sample),
    /// Answer to every command carrying a `seq`.
    Ack { seq: u16, status: Status },
    /// Read-back of the controller state, after every accepted or refused write.
    Params(Params),
    /// Free text: bad frames, refusals, boot notes.
    Log { text: LogText },
    /// v2: which motors run open loop (index 0 = motor 1). Sent after every `Params` and
    /// whenever the mode changes (a `SetVoltage`, a reference that closes the loop again, the
    /// watchdog).
    Mode { open_loop: [bool; 2] },
    /// v3: what the line-following controller did on one tick, sent right after that tick's
    /// `Sample` (same `seq`) while line following is on.
    Line(LineSample),
    /// v3: read-back of the line follower, after `Params` to a v3 station and after every
    /// line-following write or keypad change.
    LineParams(LineParams),
    /// v4: what the excitation generator applied on one tick, sent right after that tick's
    /// `Sample` (same `seq`) while a motor is excited.
    Excite(ExciteSample),
}

impl Message for Uplink {
    const VARIANTS: u32 = 9;
}

impl Uplink {
    /// The protocol version that introduced this message.
    pub fn since_version(&self) -> u16 {
        match self {
            Uplink::Mode { .. } => 2,
            Uplink::Line(_) | Uplink::LineParams(_) => 3,
            Uplink::Excite(_) => 4,
            _ => 1,
        }
    }
}

/// v3: one tick of the lab's line follower (report §4.2, Listing 15).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct LineSample {
    /// The `Sample.seq` of the same tick.
    pub seq: u32,
    /// The 8-photodiode line sensor: bit n is photodiode n (1 = the line under it); bit 0 is
    /// the rightmost, so a line to the right gives a positive lateral error.
    pub line: u8,
    /// The lateral error over the sensor's distance ahead of the axle, `esl / 0.085 m`
    /// (after the lab's ×1.5 branch and line-loss turn, when they apply).
    pub yaw_error: f32,
    /// The P controller's output, `K · yaw_error` (positive turns right, clockwise).
    pub yaw_command: f32,
}

/// v3: the line follower's state as the robot holds it.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct LineParams {
    /// Whether the line sensor drives the wheel references.
    pub following: bool,
    /// The lab's `MAXSPEED`: both wheels' reference on a straight.
    pub base_speed_rad_s: f32,
    /// The P gain from yaw error to yaw command (the lab's `controller`).
    pub k: f32,
}

/// v4: one tick of the robot's excitation generator. The voltage it applied is the same
/// tick's `Sample.voltage_v`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct ExciteSample {
    /// The `Sample.seq` of the same tick.
    pub seq: u32,
    /// Which motors the generator drives on this tick (index 0 = motor 1).
    pub active: [bool; 2],
    /// Ticks since the excitation started, per motor (0 on the first tick it applied).
    pub tick: [u32; 2],
    /// The chirp's instantaneous frequency; `None` for a PRBS, a multisine or an idle motor.
    pub frequency_hz: [Option<f32>; 2],
}

/// v4: the signal the robot generates, one value per 10 ms tick, about an offset.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub enum Waveform {
    /// A logarithmic sweep `f(t) = f0·(f1/f0)^(t/T)`, `offset ± amplitude·sin`.
    Chirp { f0_hz: f32, f1_hz: f32, duration_s: f32 },
    /// `bits` bits of a 15-bit maximal-length sequence, each held `bit_ticks` ticks:
    /// `offset ± amplitude`.
    Prbs { bit_ticks: u16, bits: u16 },
    /// `tones` sines from `f0` to `f1` (log spaced, on the run's frequency grid, Schroeder
    /// phases), the sum scaled to stay within `offset ± amplitude`.
    Multisine { f0_hz: f32, f1_hz: f32, tones: u8, duration_s: f32 },
}

/// v4: what `Excite` asks for. The voltage stays within `offset ± amplitude` (and ±6 V).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Excitation {
    pub waveform: Waveform,
    pub offset_v: f32,
    pub amplitude_v: f32,
}

impl Waveform {
    /// How many ticks it runs (at least one).
    pub fn ticks(&self) -> u32 {
        let of = |s: f32| (s / crate::PERIOD_S + 0.5) as u32;
        match *self {
            Waveform::Chirp { duration_s, .. } | Waveform::Multisine { duration_s, .. } => of(duration_s).max(1),
            Waveform::Prbs { bit_ticks, bits } => (u32::from(bit_ticks) * u32::from(bits)).max(1),
        }
    }

    /// Its length in seconds.
    pub fn duration_s(&self) -> f32 {
        self.ticks() as f32 * crate::PERIOD_S
    }

    /// The word the CLI and the docs use.
    pub fn name(&self) -> &'static str {
        match self {
            Waveform::Chirp { .. } => "chirp",
            Waveform::Prbs { .. } => "prbs",
            Waveform::Multisine { .. } => "multisine",
        }
    }
}

/// One 10 ms control tick. Index 0 of every pair is motor 1 (left).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Sample {
    /// +1 every control tick, so a gap means lost samples.
    pub seq: u32,
    /// Firmware time since boot; 64-bit so it never wraps.
    pub t_us: u64,
    /// Measured wheel speed.
    pub speed_rad_s: [f32; 2],
    /// PI setpoint.
    pub reference_rad_s: [f32; 2],
    /// Voltage applied to the motor, after the ±6 V clamp.
    pub voltage_v: [f32; 2],
    /// PI output before the clamp: it runs away from `voltage_v` when the integrator winds up.
    pub command_v: [f32; 2],
}

/// Controller state as the robot holds it.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Params {
    pub kp: [f32; 2],
    pub ki: [f32; 2],
    pub reference_rad_s: [f32; 2],
    pub anti_windup: bool,
    /// The keypad's pending number (what has been typed but not yet set).
    pub entry: i32,
}

/// Outcome of a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub enum Status {
    Ok,
    /// A value outside the firmware's limits (or NaN / infinite); nothing was changed.
    OutOfRange,
    /// A command this firmware does not know (a newer protocol's variant).
    Unsupported,
    /// The frame passed its CRC but its fields did not parse.
    Malformed,
}

/// Station → robot. Every variant after `Hello` starts with `seq`, so a robot can acknowledge
/// (and refuse) even a command it cannot parse.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub enum Downlink {
    /// Robot answers `Hello` then `Params`.
    Hello {
        protocol: u16,
    },
    /// A keypad press, exactly as if typed on the robot.
    Key {
        seq: u16,
        key: Key,
    },
    SetReference {
        seq: u16,
        motor: Motor,
        rad_s: f32,
    },
    SetGains {
        seq: u16,
        motor: Motor,
        kp: f32,
        ki: f32,
    },
    /// Switch the sample stream on or off.
    Stream {
        seq: u16,
        on: bool,
    },
    SetAntiWindup {
        seq: u16,
        on: bool,
    },
    /// v2: open loop. The motor's PI is held (its integrator reset, so closing the loop again
    /// does not bump) and `voltage_v` goes through the ±6 V clamp to the motor. A
    /// `SetReference` or a keypad set key on that motor closes its loop again. The watchdog
    /// stops an open-loop motor after [`crate::contract::WATCHDOG_MS`] without a valid frame.
    SetVoltage {
        seq: u16,
        motor: Motor,
        voltage_v: f32,
    },
    /// v3: line following on or off, with its base speed and gain. On, the line sensor sets
    /// both wheel references every tick; off, both references go to 0 (the robot stops).
    SetLineFollow {
        seq: u16,
        following: bool,
        base_speed_rad_s: f32,
        k: f32,
    },
    /// v4: the robot generates `excitation` on the motor(s), a new value every tick, open loop
    /// (the PI held as for `SetVoltage`), under the same watchdog. It ends by itself after its
    /// duration at 0 V; a `SetVoltage`, a reference or another `Excite` on the motor ends it
    /// sooner.
    Excite {
        seq: u16,
        motor: Motor,
        excitation: Excitation,
    },
}

impl Message for Downlink {
    const VARIANTS: u32 = 9;
}

impl Downlink {
    /// The command's sequence number; `None` for `Hello`.
    pub fn seq(&self) -> Option<u16> {
        match *self {
            Downlink::Hello { .. } => None,
            Downlink::Key { seq, .. }
            | Downlink::SetReference { seq, .. }
            | Downlink::SetGains { seq, .. }
            | Downlink::Stream { seq, .. }
            | Downlink::SetAntiWindup { seq, .. }
            | Downlink::SetVoltage { seq, .. }
            | Downlink::SetLineFollow { seq, .. }
            | Downlink::Excite { seq, .. } => Some(seq),
        }
    }

    /// The protocol version that introduced this command: a peer older than that cannot
    /// decode it.
    pub fn since_version(&self) -> u16 {
        match self {
            Downlink::SetVoltage { .. } => 2,
            Downlink::SetLineFollow { .. } => 3,
            Downlink::Excite { .. } => 4,
            _ => 1,
        }
    }
}

/// Which motor a command is for. Motor 1 is the left wheel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub enum Motor {
    Left,
    Right,
    Both,
}

impl Motor {
    /// Whether the command applies to motor index `i` (0 = motor 1 = left).
    pub fn includes(self, i: usize) -> bool {
        matches!((self, i), (Motor::Both, 0 | 1) | (Motor::Left, 0) | (Motor::Right, 1))
    }
}

/// A key of the robot's 4x4 keypad (1 2 3 A / 4 5 6 B / 7 8 9 C / * 0 # D).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub enum Key {
    Digit0,
    Digit1,
    Digit2,
    Digit3,
    Digit4,
    Digit5,
    Digit6,
    Digit7,
    Digit8,
    Digit9,
    /// Clears the pending number.
    Star,
    /// Sets both references to the pending number.
    Hash,
    /// Sets both references to minus the pending number.
    A,
    /// Sets motor 1 (left).
    B,
    /// Sets motor 2 (right).
    C,
    /// Negates the pending number.
    D,
}

impl Key {
    /// All keys in the robot's layout order, row by row.
    pub const LAYOUT: [[Key; 4]; 4] = [
        [Key::Digit1, Key::Digit2, Key::Digit3, Key::A],
        [Key::Digit4, Key::Digit5, Key::Digit6, Key::B],
        [Key::Digit7, Key::Digit8, Key::Digit9, Key::C],
        [Key::Star, Key::Digit0, Key::Hash, Key::D],
    ];

    /// The digit key for `d` in 0..=9.
    pub fn digit(d: u8) -> Option<Key> {
        const DIGITS: [Key; 10] = [
            Key::Digit0,
            Key::Digit1,
            Key::Digit2,
            Key::Digit3,
            Key::Digit4,
            Key::Digit5,
            Key::Digit6,
            Key::Digit7,
            Key::Digit8,
            Key::Digit9,
        ];
        DIGITS.get(usize::from(d)).copied()
    }

    /// The digit value of a digit key.
    pub fn as_digit(self) -> Option<u8> {
        let c = self.as_char();
        c.to_digit(10).and_then(|d| u8::try_from(d).ok())
    }

    /// The character printed on the key.
    pub fn as_char(self) -> char {
        match self {
            Key::Digit0 => '0',
            Key::Digit1 => '1',
            Key::Digit2 => '2',
            Key::Digit3 => '3',
            Key::Digit4 => '4',
            Key::Digit5 => '5',
            Key::Digit6 => '6',
            Key::Digit7 => '7',
            Key::Digit8 => '8',
            Key::Digit9 => '9',
            Key::Star => '*',
            Key::Hash => '#',
            Key::A => 'A',
            Key::B => 'B',
            Key::C => 'C',
            Key::D => 'D',
        }
    }

    /// The key printed with `c` (letters in either case).
    pub fn from_char(c: char) -> Option<Key> {
        match c.to_ascii_uppercase() {
            '*' => Some(Key::Star),
            '#' => Some(Key::Hash),
            'A' => Some(Key::A),
            'B' => Some(Key::B),
            'C' => Some(Key::C),
            'D' => Some(Key::D),
            d => d.to_digit(10).and_then(|d| Key::digit(d as u8)),
        }
    }
}
