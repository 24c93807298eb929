//! A comparison for the window: the files read and compared on a named thread, so the window
//! never waits on a disk or on eight one-hour runs; the result comes back through a bounded
//! channel with the aligned traces already thinned for drawing.

use std::path::PathBuf;

use protocol::Wheel;

use super::export::{Aligned, aligned_predicted};
use super::predict::PredictModel;
use super::{Align, Comparison, MAX_RUNS, compare_predicted, load_inputs_with};
use crate::analysis::{AnalysisError, LoadOptions};
use crate::background::Background;
use crate::link::Waker;
use crate::store::Trace;

/// One aligned run as a plot draws it: its samples on the time from the alignment point, each
/// trace with its min/max pyramid, so a frame decimates any span of an hour-long run to the
/// plot's width in the same time as a short one's (the live plots' [`Trace`]).
#[derive(Debug, Clone)]
pub struct Drawn {
    pub label: String,
    /// The axis the traces are laid along: time from the alignment point (s), or for runs
    /// aligned at a lap the distance from its start (m; see the comparison's `axis`).
    pub t_rel_s: Vec<f64>,
    pub speed_rad_s: Trace,
    pub reference_rad_s: Trace,
    pub voltage_v: Trace,
    /// The model's prediction of the speed, where the comparison had a model.
    pub predicted_speed_rad_s: Option<Trace>,
}

impl Drawn {
    pub fn of(a: &Aligned) -> Drawn {
        let trace = |xs: &[f64]| {
            let mut t = Trace::default();
            t.reserve(xs.len());
            for &x in xs {
                t.push(x as f32);
            }
            t
        };
        let x = a.distance_rel_m.as_ref().unwrap_or(&a.t_rel_s);
        let n = x.len().min(a.speed_rad_s.len()).min(a.reference_rad_s.len()).min(a.voltage_v.len());
        Drawn {
            label: a.label.clone(),
            t_rel_s: x[..n].to_vec(),
            speed_rad_s: trace(&a.speed_rad_s[..n]),
            reference_rad_s: trace(&a.reference_rad_s[..n]),
            voltage_v: trace(&a.voltage_v[..n]),
            predicted_speed_rad_s: a.predicted_speed_rad_s.as_ref().map(|p| trace(&p[..n.min(p.len())])),
        }
    }

    /// The span of the run on the aligned axis.
    pub fn span_s(&self) -> Option<(f64, f64)> {
        Some((*self.t_rel_s.first()?, *self.t_rel_s.last()?))
    }
}

/// What to compare: the files, where to align them, on which motor.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    pub files: Vec<PathBuf>,
    pub align: Align,
    pub motor: Wheel,
    pub options: LoadOptions,
    /// The model every run is predicted with (the session's last analysis), if any.
    pub model: Option<PredictModel>,
}

/// A finished comparison: the table, the traces to draw, and the files that could not be read.
#[derive(Debug)]
pub struct Outcome {
    pub request: Request,
    pub comparison: Comparison,
    /// Each aligned run's traces, ready to be drawn at any zoom.
    pub traces: Vec<Drawn>,
    pub unreadable: Vec<(PathBuf, AnalysisError)>,
}

/// Why a comparison gave nothing.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CompareError {
    #[error("pick at least one run to compare")]
    NoRuns,
    #[error("{given} runs picked: a comparison lays at most {MAX_RUNS} over each other")]
    TooMany { given: usize },
    #[error("none of the {given} files could be read: {first}")]
    NoneReadable { given: usize, first: String },
    #[error("the comparison stopped unexpectedly")]
    Died,
    #[error("cannot start the comparison thread: {reason}")]
    CannotStart { reason: String },
}

/// Reads and compares, on the calling thread: what the job's thread runs.
pub fn run(request: Request) -> Result<Outcome, CompareError> {
    check(&request.files)?;
    let loaded = load_inputs_with(&request.files, &request.options);
    if loaded.ok.is_empty() {
        let first = loaded.failed.first().map(|(p, e)| format!("{}: {e}", p.display())).unwrap_or_default();
        return Err(CompareError::NoneReadable { given: request.files.len(), first });
    }
    let models = vec![request.model.clone(); loaded.ok.len()];
    let comparison = compare_predicted(&loaded.ok, &[], &request.align, request.motor, &models);
    let traces =
        aligned_predicted(&loaded.ok, &comparison.runs, request.motor, &models).iter().map(Drawn::of).collect();
    Ok(Outcome { request, comparison, traces, unreadable: loaded.failed })
}

fn check(files: &[PathBuf]) -> Result<(), CompareError> {
    match files.len() {
        0 => Err(CompareError::NoRuns),
        n if n > MAX_RUNS => Err(CompareError::TooMany { given: n }),
        _ => Ok(()),
    }
}

/// A running comparison.
#[derive(Debug)]
pub struct Job {
    work: Background<Result<Outcome, CompareError>>,
}

impl Job {
    /// Starts reading and comparing; `waker` is called when the result is there. A request
    /// that cannot be compared (none, or too many runs) is refused at once.
    pub fn start(request: Request, waker: Waker) -> Result<Job, CompareError> {
        check(&request.files)?;
        let work = Background::spawn("compare", waker, move || run(request))
            .map_err(|e| CompareError::CannotStart { reason: e.to_string() })?;
        Ok(Job { work })
    }

    /// The result once it is there; a thread that died says so.
    pub fn poll(&self) -> Option<Result<Outcome, CompareError>> {
        self.work.poll().map(|r| r.unwrap_or(Err(CompareError::Died)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_drawn_run_keeps_every_sample_and_decimates_to_its_extremes() {
        let n = 100_000;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.01 - 10.0).collect();
        let w: Vec<f64> = (0..n).map(|k| if k == n / 2 { 100.0 } else { (k % 7) as f64 }).collect();
        let a = Aligned {
            label: "A".into(),
            t_rel_s: t,
            speed_rad_s: w.clone(),
            reference_rad_s: vec![1.0; n],
            voltage_v: w.iter().map(|x| x / 2.0).collect(),
            predicted_speed_rad_s: None,
            distance_rel_m: None,
        };
        let d = Drawn::of(&a);
        assert_eq!(d.speed_rad_s.len(), n);
        assert_eq!(d.span_s(), Some((-10.0, (n - 1) as f64 * 0.01 - 10.0)));
        // A whole-run view of 800 columns keeps the single spike and the lowest value.
        let plan = crate::store::plan(800.0, &d.t_rel_s, d.span_s().unwrap());
        let points = crate::store::decimate_columns(&d.t_rel_s, &d.speed_rad_s, &plan);
        assert!(points.len() <= 1600, "{}", points.len());
        assert!(points.iter().any(|p| p[1] == 100.0));
        assert!(points.iter().any(|p| p[1] == 0.0));
    }

    #[test]
    fn too_few_or_too_many_runs_are_refused_before_any_thread() {
        let waker: Waker = std::sync::Arc::new(|| {});
        let request = |n: usize| Request {
            files: (0..n).map(|i| PathBuf::from(format!("{i}.mcap"))).collect(),
            align: Align::Step { index: 1 },
            motor: Wheel::Left,
            options: LoadOptions::default(),
            model: None,
        };
        assert_eq!(Job::start(request(0), waker.clone()).unwrap_err(), CompareError::NoRuns);
        assert_eq!(Job::start(request(9), waker).unwrap_err(), CompareError::TooMany { given: 9 });
        let e = run(request(2)).unwrap_err();
        assert!(matches!(e, CompareError::NoneReadable { given: 2, .. }), "{e}");
        assert!(e.to_string().contains("0.mcap"), "{e}");
    }
}
