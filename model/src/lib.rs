//! Motor models of the TurtleBot and their simulation, open and closed loop. Identification
//! (host only, allocating) lives in the `ident` crate on top of this one.
//!
//! Pure maths: no I/O, no allocation in the simulation path, `no_std` so the firmware runs the
//! very same PI code ([`pi`]) that the station's closed-loop simulation uses. Every
//! transcendental function goes through `libm`, so a seeded run gives the same bits on the
//! robot, on CI and on a student's laptop.
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]

#[cfg(feature = "std")]
extern crate alloc;

pub mod effects;
pub mod pi;
pub mod plant;
pub mod robot;
#[cfg(feature = "std")]
pub mod track;

pub use effects::{Effect, EffectsError, EffectsSpec};
pub use pi::{MAX_VOLTAGE_V, Pi, PiOutput};
pub use plant::{MotorParams, Plant};
pub use robot::{COUNTS_PER_REV, PERIOD_S, RobotConfig, SimRobot, TRACK_WIDTH_M, WHEEL_RADIUS_M};
