#![allow(clippy::unwrap_used)] // test code: a panic is the failure report
//! The identification's integration tests on three generators: `model`'s own plant
//! (`hidden_effects`), one written apart from it (`generator`, used by `independent_generator`)
//! and one shaped as the lab's recordings (`lab_shaped`). One binary, a module per area.

mod closed_loop_honesty;
mod drive_mode;
mod generator;
mod hidden_effects;
mod independent_generator;
mod lab_shaped;
