//! The session's analysis: started on its own thread, polled without waiting, and what
//! became of the last one.

use super::Session;
use crate::analysis::session::{Job, JobError, Scope};
use crate::experiment::{ExperimentEnd, Outcome};
use crate::store::LinkState;

/// An analysis of the session: running, done, or failed.
pub type AnalysisRun = super::pending::Pending<Job>;

impl Session {
    /// The session's analysis: running, done or failed.
    pub fn analysis(&self) -> &AnalysisRun {
        &self.analysis
    }

    /// Takes a finished analysis' result; true when one came in. Never waits. An analysis of
    /// the session while it is being recorded goes into the recording (`analysis` metadata:
    /// each motor's findings), so the recordings listing can say what was found in it.
    pub fn poll_analysis(&mut self) -> bool {
        let came = self.analysis.poll();
        if came && std::mem::take(&mut self.analysis_of_session) {
            let entries = self.analysis.outcome().map(|o| findings_metadata(&o.report));
            if let Some(entries) = entries.filter(|e| !e.is_empty()) {
                self.add_metadata(ANALYSIS_METADATA, entries);
            }
        }
        came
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
                    self.analysis.fail(JobError::NoExperiment);
                    return;
                }
            },
            Scope::Segment { index } => match &self.experiment_end {
                Some(ExperimentEnd::Ended { plan, outcome: o @ Outcome { span_t_s: Some(span), .. } }) => {
                    let Some((segment, [a, b])) = segment_span(&o.segments, *span, index) else {
                        self.analysis.fail(JobError::NoSegment { index, segments: o.segments.len() });
                        return;
                    };
                    (format!("{segment} of the {} experiment, {a:.2}–{b:.2} s", plan.name()), Some([a, b]))
                }
                _ => {
                    self.analysis.fail(JobError::NoExperiment);
                    return;
                }
            },
        };
        if let Some([a, b]) = span {
            let t = &self.store.series.t_s;
            let n = t.partition_point(|&x| x <= a.max(b)) - t.partition_point(|&x| x < a.min(b));
            if n < MIN_SPAN_SAMPLES {
                self.analysis.fail(JobError::EmptySpan { from_t_s: a.min(b), to_t_s: a.max(b) });
                return;
            }
        }
        match Job::start(&self.store, &name, span, self.waker.clone()) {
            Ok(job) => {
                self.analysis_of_session = true;
                self.analysis.start(job);
            }
            Err(e) => self.analysis.fail(JobError::CannotStart { reason: e.to_string() }),
        }
    }
}

impl Session {
    /// Reads `files` and analyses them together (a folder of the lab's runs), on its own
    /// thread, as `groundstation analyze` does: the Analysis view shows it like the session's.
    pub fn analyse_files(&mut self, files: Vec<std::path::PathBuf>) {
        let options = crate::analysis::LoadOptions { mat_layout: self.mat_layout.clone(), ..Default::default() };
        match Job::start_files(files, options, self.waker.clone()) {
            Ok(job) => {
                self.analysis_of_session = false;
                self.analysis.start(job);
            }
            Err(e) => self.analysis.fail(JobError::CannotStart { reason: e.to_string() }),
        }
    }
}

/// The metadata record an analysis of a recorded session is kept in.
pub const ANALYSIS_METADATA: &str = "analysis";

/// Each motor's findings as the recording keeps them: `motor1` = `dead_zone (breakaway
/// 2.05 V (1.82–2.27 V)); saturation (…)`, one entry per motor that has any.
pub fn findings_metadata(report: &crate::analysis::Report) -> std::collections::BTreeMap<String, String> {
    report
        .motors
        .iter()
        .filter(|a| !a.findings.is_empty())
        .map(|a| {
            let said: Vec<String> = a
                .findings
                .iter()
                .map(|f| format!("{} ({})", f.effect, crate::analysis::parameters_text(f).join(", ")))
                .collect();
            (format!("motor{}", a.motor + 1), said.join("; "))
        })
        .collect()
}

/// Fewer samples than this (a second at 100 Hz) are no span to analyse.
const MIN_SPAN_SAMPLES: usize = 100;

/// The `index`-th of `segments` (name and start, session time) of an experiment that spanned
/// `span`: its name and its span, to the next segment's start or the experiment's end.
fn segment_span(segments: &[(String, f64)], span: [f64; 2], index: usize) -> Option<(&str, [f64; 2])> {
    let (name, start) = segments.get(index)?;
    let end = segments.get(index + 1).map_or(span[1], |(_, t)| *t);
    Some((name.as_str(), [start.max(span[0]), end.min(span[1])]))
}
