//! The session's analysis: started on its own thread, polled without waiting, and what
//! became of the last one.

use super::Session;
use crate::analysis::session::{Job, JobError, Outcome};
use crate::store::LinkState;

/// An analysis of the session: running, done, or failed.
#[derive(Debug, Default)]
pub struct AnalysisRun {
    job: Option<Job>,
    outcome: Option<Outcome>,
    pub(super) error: Option<JobError>,
    /// Counts the outcomes taken, so what was computed from one is known stale.
    generation: u64,
}

impl AnalysisRun {
    pub fn running(&self) -> bool {
        self.job.is_some()
    }

    /// The last finished analysis of this session.
    pub fn outcome(&self) -> Option<&Outcome> {
        self.outcome.as_ref()
    }

    /// Which outcome this is: a new analysis, a new number.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Why the last analysis gave no report.
    pub fn error(&self) -> Option<&JobError> {
        self.error.as_ref()
    }

    /// Takes the result of a finished job; never waits.
    pub fn poll(&mut self) -> bool {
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
    /// The session's analysis: running, done or failed.
    pub fn analysis(&self) -> &AnalysisRun {
        &self.analysis
    }

    /// Takes a finished analysis' result; true when one came in. Never waits.
    pub fn poll_analysis(&mut self) -> bool {
        self.analysis.poll()
    }

    /// Analyses the session so far, on its own thread.
    pub fn run_analysis(&mut self) {
        let name = match &self.store.link {
            LinkState::Replay { file, .. } => file.clone(),
            _ => "this session".to_owned(),
        };
        match Job::start(&self.store, &name, self.waker.clone()) {
            Ok(job) => {
                self.analysis.job = Some(job);
                self.analysis.error = None;
            }
            Err(e) => self.analysis.error = Some(JobError::CannotStart { reason: e.to_string() }),
        }
    }
}
