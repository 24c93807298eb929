//! The TurtleBot ground station: link, store, UI and command line.
//!
//! `link` and `store` know nothing of egui; the UI reads the store and returns intents, which
//! the app applies.

pub mod analysis;
pub mod cli;
pub mod link;
pub mod record;
pub mod store;
pub mod ui;
