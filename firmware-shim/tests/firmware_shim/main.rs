#![allow(clippy::unwrap_used)] // test code: a panic is the failure report
//! The firmware logic's integration tests: anti-windup, the line follower, and the C API
//! compiled with gcc against the staticlib.

mod anti_windup;
mod c_api;
mod line_follow;
