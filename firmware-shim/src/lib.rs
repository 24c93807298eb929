//! The TurtleBot firmware's logic, free of any hardware: the keypad state machine, the PI per
//! wheel (shared with `model`), the command handler and the sample logger.
//!
//! `no_std` and heap-free so it links into the STM32CubeIDE firmware through the C API in
//! [`ffi`] (header `include/firmware_shim.h`); with the `host` feature it also builds the
//! `firmware-shim` binary, which runs this very logic against a simulated robot.
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(unsafe_code)]

pub mod excite;
pub mod ffi;
#[cfg(any(feature = "board-sim", test))]
pub mod ffi_plant;
pub mod firmware;
pub mod keypad;
pub mod line;
#[cfg(feature = "std")]
pub mod sim;
#[cfg(feature = "transport")]
pub mod transport;

pub use firmware::{Event, FIRMWARE_NAME, Firmware, Replies, TickOutput};
pub use keypad::{KeyOutcome, Keypad};
pub use line::LineFollower;
pub use model::pi::{Pi, PiOutput};

// `model` is pure maths with no wire format in it, so it writes the robot's facts itself; the
// contract's are the protocol's. Each pair must be one number, or the build stops here (this
// crate is the one that depends on both).
const _: () = assert!(model::pi::MAX_VOLTAGE_V == protocol::MAX_VOLTAGE_V);
const _: () = assert!(model::COUNTS_PER_REV == protocol::contract::COUNTS_PER_REV);
const _: () = assert!((model::PERIOD_S * 1e6 + 0.5) as u32 == protocol::PERIOD_US);
const _: () = assert!(model::WHEEL_RADIUS_M == protocol::contract::WHEEL_RADIUS_M);
const _: () = assert!(model::TRACK_WIDTH_M == protocol::contract::TRACK_M);

/// On the robot the C firmware links this crate as a staticlib, which must bring its own panic
/// handler. Nothing in the shim panics on input; this only satisfies the linker.
#[cfg(all(not(feature = "std"), target_os = "none", not(test)))]
#[panic_handler]
fn panic(_info: &core::panic::PanicInfo) -> ! {
    loop {
        core::hint::spin_loop();
    }
}
