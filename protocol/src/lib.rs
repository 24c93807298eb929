//! The TurtleBot wire format, shared by the firmware and the ground station.
//!
//! Protocol v1 frames are `COBS(postcard(message) ‖ crc32_le) ‖ 0x00`; see `protocol/README.md`
//! for the interface document with worked bytes. The course's older stream (`legacy`) is COBS of
//! bare little-endian `f32`s without a CRC, kept so the station can talk to unmodified firmware.
#![no_std]
#![forbid(unsafe_code)]

#[cfg(feature = "schema")]
extern crate alloc;

pub mod cobs;
mod command;
pub mod contract;
pub mod frame;
pub mod legacy;
mod messages;
mod wheel;

pub use command::{Command, OutOfRange};
pub use contract::{
    BAUD_RATE, KEEPALIVE_MS, Limits, MAX_EXCITE_HZ, MAX_EXCITE_S, MAX_TONES, MAX_VOLTAGE_V, PERIOD_S, PERIOD_US,
    SPEED_STEP_RAD_S, UDP_PORT, WATCHDOG_MS, WATCHDOG_TICKS,
};
pub use frame::{Decoder, EncodeError, FrameError, MAX_BODY_LEN, MAX_FRAME_LEN, encode, encode_body, with_frame};
pub use messages::{
    Downlink, Excitation, ExciteSample, FirmwareName, Key, LineParams, LineSample, LogText, MIN_PROTOCOL_VERSION,
    Message, Motor, PROTOCOL_VERSION, Params, Sample, Status, Uplink, Waveform,
};
pub use wheel::Wheel;
