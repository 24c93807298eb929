#![allow(clippy::unwrap_used)] // test code: a panic is the failure report
//! End-to-end tests across the workspace's crates: the real binaries, real bytes through real
//! ptys and sockets, recordings read back by other readers. One binary, a module per area
//! (`cargo test -p e2e-tests --test e2e recording::` runs one).

mod analyze;
mod compare_cli;
mod cortex_m7;
mod experiment;
mod foxglove;
mod frf_cli;
mod laps_cli;
mod mat_import;
mod recording;
mod report;
mod robot_excitation;
mod runs_cli;
mod send_cli;
mod shim_pty;
mod shim_udp;
mod station_link;
mod steps_cli;
mod tune_cli;
mod user_signals;
