//! The TurtleBot ground station's window and command line, on top of the [`station`] core.
//!
//! Everything that is not drawing or argument parsing lives in `station`, which has no egui:
//! panels read the session's store and return intents, which the session applies.

pub mod cli;
pub mod ui;
pub mod words;
