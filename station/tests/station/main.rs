#![allow(clippy::unwrap_used)] // test code: a panic is the failure report
//! The station's integration tests, one binary with a module per area.

mod analysis_scope;
mod compare_independent;
mod frf_independent;
#[path = "../../../ident/tests/ident/generator/mod.rs"]
mod generator;
mod line_laps;
mod sessions;
mod windup;
