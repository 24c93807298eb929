//! The command line, one file per command (as ripgrep's `flags/`): [`args`] defines every
//! subcommand and flag, [`values`] parses their values, [`hiargs`] says what they mean
//! together, and each command's body has a file of its own. `groundstation [gui …]` opens the
//! window; the others run without one.

use clap::{ArgMatches, CommandFactory, FromArgMatches};

pub mod analyze;
pub mod args;
pub mod compare;
pub mod experiment;
pub mod files;
pub mod frf;
pub mod hiargs;
pub mod laps;
pub mod record;
pub mod report;
pub mod runs;
pub mod send;
pub mod steps;
pub mod tune;
pub mod values;

#[cfg(test)]
mod doc_commands;

pub use args::*;

/// Parses the command line; returns the CLI and the raw matches (for argument order).
pub fn parse() -> (Cli, ArgMatches) {
    let matches = Cli::command().get_matches();
    match Cli::from_arg_matches(&matches) {
        Ok(cli) => (cli, matches),
        Err(e) => e.exit(),
    }
}

/// An error and its causes, each said once: a cause whose text the message already holds (a
/// library error that prints its source, under a context that repeats it) is left out.
pub fn describe(e: &anyhow::Error) -> String {
    let mut out = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !out.contains(&c) {
            out.push_str(": ");
            out.push_str(&c);
        }
    }
    out
}

/// An `f32` as the shortest decimal that reads back as it (3.98, not 3.9800000190734863).
pub(crate) fn num(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(f64::from(x))
}
