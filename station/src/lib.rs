//! The TurtleBot ground station without a window: the link to the robot, the store of
//! everything seen, recording and replay, analysis and the session that drives them.
//!
//! No egui here, and Cargo proves it: this crate does not depend on egui, eframe, winit or wgpu
//! (`.ci/run` checks the dependency tree). The window (`app/`) and the command line both drive
//! a [`session::Session`].

pub mod analysis;
pub mod compare;
pub mod experiment;
pub mod foxglove;
pub mod line;
pub mod link;
pub mod odometry;
pub mod record;
pub mod recorded;
pub mod session;
pub mod settings;
pub mod store;
pub mod table;
