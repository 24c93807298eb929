//! The GUI's analysis: the session (live or replayed) analysed on a named thread, so the
//! window never waits; the result comes back through a bounded channel with the overlays
//! already computed and thinned for drawing.

use super::simulate::predicted;
use super::{Report, RunData, analyse, series};
use crate::background::Background;
use crate::link::Waker;
use crate::store::Store;

/// Most samples analysed: the last 10 minutes at 100 Hz. The fit is then a few seconds.
pub const MAX_SAMPLES: usize = 60_000;
/// Points per overlay line: enough for a full-width plot.
const OVERLAY_POINTS: usize = 4_000;
/// Samples per Welch segment of the view's Bode plots: `frf`'s default.
const FRF_SEGMENT: usize = 512;

/// Measured and simulated speed of one motor over the analysed samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Overlay {
    pub motor: protocol::Wheel,
    pub t_s: Vec<f64>,
    pub measured: Vec<f64>,
    pub baseline: Vec<f64>,
    pub extended: Vec<f64>,
}

impl Overlay {
    /// Simulation error of a model's line: what the residual plot shows.
    pub fn residual(&self, model: &[f64]) -> Vec<f64> {
        self.measured.iter().zip(model).map(|(y, p)| y - p).collect()
    }
}

/// What the Analysis view shows.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub report: Report,
    pub overlays: Vec<Overlay>,
    /// The measured frequency response of each motor whose voltage moved, the models beside
    /// it (what `groundstation frf` gives on the same samples).
    pub frfs: Vec<super::bode::MotorFrf>,
    /// Per motor, the two responses of an `frf-pair` experiment in the session (recorded as it
    /// ended) and the gain shift between them, with its cause.
    pub pairs: Vec<super::bode::Pair>,
    /// Files asked for that could not be read, each with why (an analysis of files).
    pub unreadable: Vec<(std::path::PathBuf, String)>,
}

/// A running analysis.
#[derive(Debug)]
pub struct Job {
    work: Background<Result<Outcome, JobError>>,
}

/// Why an analysis gave no report.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JobError {
    #[error("no motor's voltage varies in this session yet: drive the robot (steps both ways) first")]
    NothingVaries,
    #[error("no experiment has run in this session yet: run one (Experiment panel), or analyse the session")]
    NoExperiment,
    #[error("the last experiment entered {segments} segments: it has no segment {}", index + 1)]
    NoSegment { index: usize, segments: usize },
    #[error("the span from {from_t_s:.2} s to {to_t_s:.2} s holds too few samples to analyse: widen it")]
    EmptySpan { from_t_s: f64, to_t_s: f64 },
    #[error("the analysis stopped unexpectedly")]
    Died,
    #[error("cannot start the analysis thread: {reason}")]
    CannotStart { reason: String },
    #[error("no runs to analyse: pick files, or a folder holding MCAP, MATLAB or CSV files")]
    NoFiles,
    #[error("none of the {given} files could be read ({first})")]
    NoneReadable { given: usize, first: String },
}

fn thin(v: &[f64], stride: usize) -> Vec<f64> {
    v.iter().step_by(stride.max(1)).copied().collect()
}

/// Whether `run` drives `motor`: its voltage moves by more than a tenth of a volt.
fn drives(run: &RunData, motor: usize) -> bool {
    let u = run.voltage_v[motor].iter().copied().filter(|v| v.is_finite());
    let (lo, hi) = u.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    hi - lo > 0.1
}

fn outcome(runs: Vec<RunData>) -> Result<Outcome, JobError> {
    let report = analyse(runs);
    if report.motors.is_empty() {
        return Err(JobError::NothingVaries);
    }
    let overlays = report
        .motors
        .iter()
        .filter_map(|a| {
            // Each motor's overlay is drawn on the first analysed run that drives it.
            let analysed = report.analysed.iter().filter_map(|&i| report.runs.get(i));
            let run = analysed.clone().find(|r| drives(r, a.motor)).or_else(|| analysed.clone().next())?;
            let t0 = run.t_s.first().copied().unwrap_or(0.0);
            let s = series(run, a.motor)?;
            let stride = s.len().div_ceil(OVERLAY_POINTS);
            let t: Vec<f64> = (0..s.len()).map(|k| t0 + k as f64 * s.dt_s).collect();
            Some(Overlay {
                motor: super::tune::wheel_of(a.motor),
                t_s: thin(&t, stride),
                measured: thin(&s.speed_rad_s, stride),
                baseline: thin(&predicted(&a.baseline, &s), stride),
                extended: thin(&predicted(&a.extended, &s), stride),
            })
        })
        .collect();
    let frfs = super::bode::measure(&report, |_| true, FRF_SEGMENT);
    let responses = report.runs.iter().flat_map(|r| r.frequency_responses.iter().cloned()).collect::<Vec<_>>();
    let pairs = super::bode::pairs(super::bode::pairs_of(&responses), &report);
    Ok(Outcome { report, overlays, frfs, pairs, unreadable: Vec::new() })
}

/// What of the session to analyse.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scope {
    /// All of it, up to the last [`MAX_SAMPLES`].
    Session,
    /// The samples from `from_t_s` to `to_t_s` (session time): the A–B cursors' span.
    Span { from_t_s: f64, to_t_s: f64 },
    /// The last experiment's span, from its first command to its end: what its own recording
    /// holds, not the demo or the runs before it.
    Experiment,
    /// One segment of the last experiment (its `index`-th, as it entered them: the Lab plan's
    /// staircase, ramp or PRBS, the frf-pair's small or large swing), from its start to the
    /// next one's, or to the experiment's end.
    Segment { index: usize },
}

/// The samples of `store` in `[from_t_s, to_t_s]`, as one run named `name`.
fn span_run(store: &Store, name: String, from_t_s: f64, to_t_s: f64) -> RunData {
    let t = &store.series.t_s;
    let (from, to) = (t.partition_point(|&x| x < from_t_s), t.partition_point(|&x| x <= to_t_s));
    let mut run = RunData::from_store(store, name, from, None);
    run.truncate(to.saturating_sub(from));
    run
}

impl Job {
    /// Analyses `span` of `store` (`None`: the last [`MAX_SAMPLES`]) on a thread named
    /// `analysis`.
    pub fn start(store: &Store, name: &str, span: Option<[f64; 2]>, waker: Waker) -> std::io::Result<Job> {
        let run = match span {
            Some([a, b]) => span_run(store, name.to_owned(), a.min(b), a.max(b)),
            None => {
                let from = store.series.len().saturating_sub(MAX_SAMPLES);
                let note = (from > 0).then(|| format!("the last {MAX_SAMPLES} samples of {}", store.series.len()));
                RunData::from_store(store, name.to_owned(), from, note)
            }
        };
        Ok(Job { work: Background::spawn("analysis", waker, move || outcome(vec![run]))? })
    }

    /// Reads `files` (MCAP, MATLAB, CSV) and analyses them together, as `groundstation analyze`
    /// does, on a thread named `analysis`. A file that cannot be read is named in the outcome;
    /// the others are still analysed.
    pub fn start_files(
        files: Vec<std::path::PathBuf>,
        options: super::LoadOptions,
        waker: Waker,
    ) -> std::io::Result<Job> {
        Ok(Job {
            work: Background::spawn("analysis", waker, move || {
                if files.is_empty() {
                    return Err(JobError::NoFiles);
                }
                let (mut runs, mut unreadable) = (Vec::new(), Vec::new());
                for f in &files {
                    match super::load_with(f, &options) {
                        Ok(r) => runs.push(r),
                        Err(e) => unreadable.push((f.clone(), e.to_string())),
                    }
                }
                if runs.is_empty() {
                    let first = unreadable.first().map(|(p, e)| format!("{}: {e}", p.display())).unwrap_or_default();
                    return Err(JobError::NoneReadable { given: files.len(), first });
                }
                outcome(runs).map(|o| Outcome { unreadable, ..o })
            })?,
        })
    }

    /// The result once it is there; an analysis thread that died says so.
    pub fn poll(&self) -> Option<Result<Outcome, JobError>> {
        self.work.poll().map(|r| r.unwrap_or(Err(JobError::Died)))
    }
}

/// A gain design running on its own thread (a search of some 100 closed-loop simulations,
/// too long for a frame): the Tune panel asks, the frame goes on, the result comes back.
#[derive(Debug)]
pub struct DesignJob {
    motor: protocol::Wheel,
    work: Background<crate::analysis::tune::Gains>,
}

impl DesignJob {
    /// Designs gains for `motor` on `model` for `target`, on a thread named `design`;
    /// `waker` is called when they are there.
    pub fn start(
        motor: protocol::Wheel,
        model: ident::MotorModel,
        target: crate::analysis::tune::Target,
        waker: Waker,
    ) -> std::io::Result<DesignJob> {
        let work = Background::spawn("design", waker, move || crate::analysis::tune::design(&model, &target))?;
        Ok(DesignJob { motor, work })
    }

    /// The motor being designed for.
    pub fn motor(&self) -> protocol::Wheel {
        self.motor
    }

    /// The gains once they are there; `Err` when the design thread died.
    pub fn poll(&self) -> Option<Result<crate::analysis::tune::Gains, JobError>> {
        self.work.poll().map(|r| r.map_err(|_| JobError::Died))
    }
}
