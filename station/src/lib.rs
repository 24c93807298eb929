//! The TurtleBot ground station without a window: the link to the robot, the store of
//! everything seen, recording and replay, analysis and the session that drives them.
//!
//! No egui here, and Cargo proves it: this crate does not depend on egui, eframe, winit or wgpu
//! (`.ci/run` checks the dependency tree). The window (`app/`) and the command line both drive
//! a [`session::Session`].
//!
//! A session on the built-in simulated lab robot, stepped as fast as it computes: a reference
//! sent and confirmed, the wheel brought to it by the firmware's PI, read back from the store.
//!
//! ```
//! use std::time::Duration;
//!
//! use protocol::{Command, Motor};
//! use station::link::{Clock, LinkConfig, Source};
//! use station::session::Session;
//! use station::store::Signal;
//!
//! let source = Source::Sim { effects: model::EffectsSpec::lab(), seed: 1, clock: Clock::Stepped, demo: false, track: None };
//! let mut session = Session::new(std::sync::Arc::new(|| {}));
//! let pace = session.connect_for_run(LinkConfig { source, legacy: None }, false)?;
//! session.wait_for_robot(pace, Duration::from_secs(5));
//!
//! let set = [Command::SetReference { motor: Motor::Both, rad_s: 8.0 }];
//! let answers = session.send_and_await(&set, Duration::from_secs(3), |s| s.pump(pace));
//! assert!(answers.all_confirmed(), "{answers:?}");
//!
//! // Three seconds of robot time (a pump is five 10 ms ticks).
//! for _ in 0..60 {
//!     session.pump(pace);
//! }
//! let speeds = session.store().series.trace(Signal::Speed(0)).values();
//! let last_second = &speeds[speeds.len() - 100..];
//! let mean = last_second.iter().map(|w| f64::from(*w)).sum::<f64>() / 100.0;
//! assert!((mean - 8.0).abs() < 0.5, "motor 1 holds {mean:.2} rad/s");
//! # Ok::<(), std::io::Error>(())
//! ```

pub mod analysis;
pub mod background;
pub mod c_header;
pub mod compare;
pub mod experiment;
pub mod export;
pub mod foxglove;
pub mod labreport;
pub mod line;
pub mod link;
pub mod odometry;
pub mod record;
pub mod recorded;
pub mod runs;
pub mod session;
pub mod settings;
pub mod store;
pub mod table;
