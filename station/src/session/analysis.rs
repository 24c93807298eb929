//! The session's analysis: started on its own thread, polled without waiting, and what
//! became of the last one.

use super::Session;
use crate::analysis::session::{Job, JobError, Outcome as AnalysisOutcome, Scope};
use crate::experiment::{ExperimentEnd, Outcome};
use crate::store::LinkState;

/// An analysis of the session: running, done, or failed.
#[derive(Debug, Default)]
pub struct AnalysisRun {
    job: Option<Job>,
    outcome: Option<AnalysisOutcome>,
    pub(super) error: Option<JobError>,
    /// Counts the outcomes taken, so what was computed from one is known stale.
    generation: u64,
}

impl AnalysisRun {
    pub fn running(&self) -> bool {
        self.job.is_some()
    }

    /// The last finished analysis of this session.
    pub fn outcome(&self) -> Option<&AnalysisOutcome> {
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

    /// Analyses `scope` of the session (all of it, the A–B span, or the last experiment), on
    /// its own thread. A scope that holds nothing says why in [`AnalysisRun::error`].
    pub fn run_analysis(&mut self, scope: Scope) {
        let session = match &self.store.link {
            LinkState::Replay { file, .. } => file.clone(),
            _ => "this session".to_owned(),
        };
        let (name, span) = match scope {
            Scope::Session => (session, None),
            Scope::Span { from_t_s, to_t_s } => {
                (format!("{session}, {from_t_s:.2}–{to_t_s:.2} s"), Some([from_t_s, to_t_s]))
            }
            Scope::Experiment => match &self.experiment_end {
                Some(ExperimentEnd::Ended { plan, outcome: Outcome { span_t_s: Some(span), .. } }) => {
                    (format!("the {} experiment, {:.2}–{:.2} s", plan.name(), span[0], span[1]), Some(*span))
                }
                _ => {
                    self.analysis.error = Some(JobError::NoExperiment);
                    return;
                }
            },
        };
        if let Some([a, b]) = span {
            let t = &self.store.series.t_s;
            let n = t.partition_point(|&x| x <= a.max(b)) - t.partition_point(|&x| x < a.min(b));
            if n < MIN_SPAN_SAMPLES {
                self.analysis.error = Some(JobError::EmptySpan { from_t_s: a.min(b), to_t_s: a.max(b) });
                return;
            }
        }
        match Job::start(&self.store, &name, span, self.waker.clone()) {
            Ok(job) => {
                self.analysis.job = Some(job);
                self.analysis.error = None;
            }
            Err(e) => self.analysis.error = Some(JobError::CannotStart { reason: e.to_string() }),
        }
    }
}

/// Fewer samples than this (a second at 100 Hz) are no span to analyse.
const MIN_SPAN_SAMPLES: usize = 100;
