#![allow(clippy::unwrap_used)] // test code: a panic is the failure report
//! The wire format's integration tests: golden byte vectors and the decoder on hostile bytes.

mod decoder;
mod golden;
