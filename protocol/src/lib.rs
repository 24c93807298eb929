//! The TurtleBot wire format, shared by the firmware and the ground station.
//!
//! Protocol v1 frames are `COBS(postcard(message) ‖ crc32_le) ‖ 0x00`; see `protocol/README.md`
//! for the interface document with worked bytes. The course's older stream (`legacy`) is COBS of
//! bare little-endian `f32`s without a CRC, kept so the station can talk to unmodified firmware.
//!
//! A command encoded into a frame and decoded back, a byte at a time as a UART delivers it:
//!
//! ```
//! use protocol::{Decoder, Downlink, MAX_FRAME_LEN, Motor, encode};
//!
//! let cmd = Downlink::SetReference { seq: 7, motor: Motor::Left, rad_s: 10.0 };
//! let mut frame = [0u8; MAX_FRAME_LEN];
//! let n = encode(&cmd, &mut frame).unwrap();
//! assert_eq!(frame[n - 1], 0x00, "a frame ends at its delimiter, and only there");
//! assert!(!frame[..n - 1].contains(&0x00));
//!
//! let mut decoder = Decoder::<Downlink>::new();
//! let mut got = None;
//! for &byte in &frame[..n] {
//!     if let Some(result) = decoder.push(byte) {
//!         got = Some(result.unwrap());
//!     }
//! }
//! assert_eq!(got, Some(cmd));
//!
//! // A corrupted byte fails the CRC: the frame is refused, the next one decodes.
//! frame[2] ^= 0x55;
//! let bad: Vec<_> = frame[..n].iter().filter_map(|&b| decoder.push(b)).collect();
//! assert!(bad[0].is_err());
//! ```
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
