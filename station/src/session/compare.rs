//! The session's comparison of runs: started on its own thread, polled without waiting, and
//! what became of the last one. It is the same comparison `groundstation compare` prints.

use std::path::PathBuf;

use protocol::Wheel;

use super::Session;
use crate::analysis::LoadOptions;
use crate::compare::Align;
use crate::compare::job::{CompareError, Job, Outcome, Request};

/// A comparison of runs: running, done, or failed.
#[derive(Debug, Default)]
pub struct CompareRun {
    job: Option<Job>,
    outcome: Option<Outcome>,
    error: Option<CompareError>,
    /// Counts the outcomes taken, so a face knows when to refit its view.
    generation: u64,
}

impl CompareRun {
    pub fn running(&self) -> bool {
        self.job.is_some()
    }

    /// The last finished comparison.
    pub fn outcome(&self) -> Option<&Outcome> {
        self.outcome.as_ref()
    }

    /// Why the last comparison gave nothing.
    pub fn error(&self) -> Option<&CompareError> {
        self.error.as_ref()
    }

    /// A new comparison, a new number.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    fn poll(&mut self) -> bool {
        let Some(job) = &self.job else { return false };
        let Some(result) = job.poll() else { return false };
        self.job = None;
        match result {
            Ok(o) => {
                self.outcome = Some(o);
                self.generation += 1;
                self.error = None;
            }
            Err(e) => self.error = Some(e),
        }
        true
    }
}

impl Session {
    /// The last comparison of runs: running, done or failed.
    pub fn comparison(&self) -> &CompareRun {
        &self.compare
    }

    /// Takes a finished comparison's result; true when one came in. Never waits.
    pub fn poll_compare(&mut self) -> bool {
        self.compare.poll()
    }

    /// Compares `files` aligned at `align` on `motor`, on its own thread (MATLAB files read
    /// with the session's layout). A request that cannot be compared says why in
    /// [`CompareRun::error`]; the previous comparison stays in view until a new one is done.
    pub fn compare_runs(&mut self, files: Vec<PathBuf>, align: Align, motor: Wheel) {
        let options = LoadOptions { mat_layout: self.mat_layout.clone(), ..LoadOptions::default() };
        let request = Request { files, align, motor, options };
        match Job::start(request, self.waker.clone()) {
            Ok(job) => {
                self.compare.job = Some(job);
                self.compare.error = None;
            }
            Err(e) => {
                self.compare.job = None;
                self.compare.error = Some(e);
            }
        }
    }
}
