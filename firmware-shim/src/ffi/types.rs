//! What C sees of the shim besides its storage: the event kinds, and the event, sample and
//! parameter structs `firmware_shim.h` declares field for field.

use protocol::{Key, Motor};

use crate::firmware::Event;

/// `fs_event_t.kind` values.
pub const FS_EVENT_KEY: u8 = 1;
pub const FS_EVENT_REFERENCE: u8 = 2;
pub const FS_EVENT_GAINS: u8 = 3;
pub const FS_EVENT_ANTI_WINDUP: u8 = 4;
pub const FS_EVENT_STREAM: u8 = 5;
/// v2: motor `motor` runs open loop at `value_a` volts (its PI held, integrator reset) until a
/// REFERENCE event for it closes the loop again. The watchdog's stop arrives as one of these
/// with 0 V, per motor.
pub const FS_EVENT_VOLTAGE: u8 = 6;
/// v3: line following `on`, base speed `value_a` rad/s, gain K `value_b` (from the station or
/// the keypad's `A`/`#` while following).
pub const FS_EVENT_LINE: u8 = 7;
/// v4: the robot's generator started on `motor`: offset `value_a` V, amplitude `value_b` V,
/// waveform in `key` (0 chirp, 1 PRBS, 2 multisine). Its end (or the watchdog) comes as a
/// `FS_EVENT_VOLTAGE` of 0 V; the voltage each tick is what `fs_control_tick` returns.
pub const FS_EVENT_EXCITE: u8 = 8;

/// A change the shim applied. `motor`: 0 left (motor 1), 1 right (motor 2), 2 both.
/// `key`: the protocol's key index (0–9 digits, 10 `*`, 11 `#`, 12–15 `A`–`D`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct FsEvent {
    pub kind: u8,
    pub motor: u8,
    pub key: u8,
    pub on: bool,
    /// Reference in rad/s, kp, or the open-loop voltage.
    pub value_a: f32,
    /// ki.
    pub value_b: f32,
}

/// A sample as C holds it; index 0 is motor 1 (left).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct FsSample {
    pub seq: u32,
    pub t_us: u64,
    pub speed_rad_s: [f32; 2],
    pub reference_rad_s: [f32; 2],
    pub voltage_v: [f32; 2],
    pub command_v: [f32; 2],
}

/// Controller state, as `Params` reports it.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct FsParams {
    pub kp: [f32; 2],
    pub ki: [f32; 2],
    pub reference_rad_s: [f32; 2],
    pub anti_windup: bool,
    pub entry: i32,
}

fn motor_index(m: Motor) -> u8 {
    match m {
        Motor::Left => 0,
        Motor::Right => 1,
        Motor::Both => 2,
    }
}

fn key_index(k: Key) -> u8 {
    match k.as_digit() {
        Some(d) => d,
        None => match k {
            Key::Star => 10,
            Key::Hash => 11,
            Key::A => 12,
            Key::B => 13,
            Key::C => 14,
            _ => 15,
        },
    }
}

pub(super) fn key_from_index(i: u8) -> Option<Key> {
    match i {
        0..=9 => Key::digit(i),
        10 => Some(Key::Star),
        11 => Some(Key::Hash),
        12 => Some(Key::A),
        13 => Some(Key::B),
        14 => Some(Key::C),
        15 => Some(Key::D),
        _ => None,
    }
}

impl From<Event> for FsEvent {
    fn from(e: Event) -> Self {
        let mut out = FsEvent::default();
        match e {
            Event::Key(k) => {
                out.kind = FS_EVENT_KEY;
                out.key = key_index(k);
            }
            Event::SetReference { motor, rad_s } => {
                out.kind = FS_EVENT_REFERENCE;
                out.motor = motor_index(motor);
                out.value_a = rad_s;
            }
            Event::SetGains { motor, kp, ki } => {
                out.kind = FS_EVENT_GAINS;
                out.motor = motor_index(motor);
                out.value_a = kp;
                out.value_b = ki;
            }
            Event::SetAntiWindup(on) => {
                out.kind = FS_EVENT_ANTI_WINDUP;
                out.on = on;
            }
            Event::Stream(on) => {
                out.kind = FS_EVENT_STREAM;
                out.on = on;
            }
            Event::SetVoltage { motor, voltage_v } => {
                out.kind = FS_EVENT_VOLTAGE;
                out.motor = motor_index(motor);
                out.value_a = voltage_v;
                out.on = true;
            }
            Event::SetLineFollow { following, base_speed_rad_s, k } => {
                out.kind = FS_EVENT_LINE;
                out.on = following;
                out.value_a = base_speed_rad_s;
                out.value_b = k;
            }
            Event::Excite { motor, excitation } => {
                out.kind = FS_EVENT_EXCITE;
                out.motor = motor_index(motor);
                out.on = true;
                out.key = match excitation.waveform {
                    protocol::Waveform::Chirp { .. } => 0,
                    protocol::Waveform::Prbs { .. } => 1,
                    protocol::Waveform::Multisine { .. } => 2,
                };
                out.value_a = excitation.offset_v;
                out.value_b = excitation.amplitude_v;
            }
        }
        out
    }
}
