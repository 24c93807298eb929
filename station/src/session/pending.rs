//! Work the session started on a thread of its own (an analysis, a comparison): running, done
//! or failed, and the last result, kept until a new one is done.

/// A job the session polls: its result once it is there, never waiting.
pub trait Work {
    type Output;
    type Error;
    fn poll(&self) -> Option<Result<Self::Output, Self::Error>>;
}

impl Work for crate::analysis::session::Job {
    type Output = crate::analysis::session::Outcome;
    type Error = crate::analysis::session::JobError;
    fn poll(&self) -> Option<Result<Self::Output, Self::Error>> {
        crate::analysis::session::Job::poll(self)
    }
}

impl Work for crate::compare::job::Job {
    type Output = crate::compare::job::Outcome;
    type Error = crate::compare::job::CompareError;
    fn poll(&self) -> Option<Result<Self::Output, Self::Error>> {
        crate::compare::job::Job::poll(self)
    }
}

/// One kind of background work of the session: the job running, the last outcome, why the
/// last attempt failed, and a count of outcomes taken.
#[derive(Debug)]
pub struct Pending<J: Work> {
    job: Option<J>,
    outcome: Option<J::Output>,
    error: Option<J::Error>,
    /// Counts the outcomes taken, so what was computed from one is known stale.
    generation: u64,
}

impl<J: Work> Default for Pending<J> {
    fn default() -> Self {
        Pending { job: None, outcome: None, error: None, generation: 0 }
    }
}

impl<J: Work> Pending<J> {
    pub fn running(&self) -> bool {
        self.job.is_some()
    }

    /// The last finished outcome.
    pub fn outcome(&self) -> Option<&J::Output> {
        self.outcome.as_ref()
    }

    /// Which outcome this is: a new one, a new number.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Why the last attempt gave nothing.
    pub fn error(&self) -> Option<&J::Error> {
        self.error.as_ref()
    }

    /// Takes the result of a finished job; true when one came in. Never waits.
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

    /// A job started: it runs, and the last failure is forgotten.
    pub(super) fn start(&mut self, job: J) {
        self.job = Some(job);
        self.error = None;
    }

    /// Nothing could start, or the request was refused: said in [`Pending::error`]; the last
    /// outcome stays.
    pub(super) fn fail(&mut self, e: J::Error) {
        self.job = None;
        self.error = Some(e);
    }

    /// Says why work beside this one failed (a gain design on the analysis's model); a job
    /// that runs goes on.
    pub(super) fn note(&mut self, e: J::Error) {
        self.error = Some(e);
    }
}
