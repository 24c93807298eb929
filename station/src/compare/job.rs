//! A comparison for the window: the files read and compared on a named thread, so the window
//! never waits on a disk or on eight one-hour runs; the result comes back through a bounded
//! channel with the aligned traces already thinned for drawing.

use std::path::PathBuf;
use std::sync::mpsc::{Receiver, TryRecvError, sync_channel};

use protocol::Wheel;

use super::export::{Aligned, aligned};
use super::{Align, Comparison, MAX_RUNS, compare_each, load_inputs_with};
use crate::analysis::{AnalysisError, LoadOptions};
use crate::link::Waker;

/// Points per drawn trace: each column of a full-width plot keeps its lowest and highest
/// sample, so a ripple or a spike is never thinned away.
pub const PLOT_POINTS: usize = 4_000;

/// What to compare: the files, where to align them, on which motor.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    pub files: Vec<PathBuf>,
    pub align: Align,
    pub motor: Wheel,
    pub options: LoadOptions,
}

/// A finished comparison: the table, the traces to draw, and the files that could not be read.
#[derive(Debug)]
pub struct Outcome {
    pub request: Request,
    pub comparison: Comparison,
    /// Each aligned run's traces, thinned to at most [`PLOT_POINTS`] columns.
    pub traces: Vec<Aligned>,
    /// The whole traces, for a CSV of what is compared.
    pub full: Vec<Aligned>,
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
    let comparison = compare_each(&loaded.ok, &[], &request.align, request.motor);
    let full = aligned(&loaded.ok, &comparison.runs, request.motor);
    let traces = full.iter().map(|a| thin(a, PLOT_POINTS)).collect();
    Ok(Outcome { request, comparison, traces, full, unreadable: loaded.failed })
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
    rx: Receiver<Result<Outcome, CompareError>>,
}

impl Job {
    /// Starts reading and comparing; `waker` is called when the result is there. A request
    /// that cannot be compared (none, or too many runs) is refused at once.
    pub fn start(request: Request, waker: Waker) -> Result<Job, CompareError> {
        check(&request.files)?;
        let (tx, rx) = sync_channel(1);
        std::thread::Builder::new()
            .name("compare".into())
            .spawn(move || {
                let _ = tx.send(run(request));
                waker();
            })
            .map_err(|e| CompareError::CannotStart { reason: e.to_string() })?;
        Ok(Job { rx })
    }

    /// The result once it is there; a thread that died says so.
    pub fn poll(&self) -> Option<Result<Outcome, CompareError>> {
        match self.rx.try_recv() {
            Ok(r) => Some(r),
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => Some(Err(CompareError::Died)),
        }
    }
}

/// `a` with at most `columns` columns of samples, each kept as its lowest and highest speed
/// (and the reference and voltage at those samples), in time order.
pub fn thin(a: &Aligned, columns: usize) -> Aligned {
    let n = a.t_rel_s.len().min(a.speed_rad_s.len()).min(a.reference_rad_s.len()).min(a.voltage_v.len());
    if n <= 2 * columns.max(1) {
        return a.clone();
    }
    let per = n.div_ceil(columns.max(1));
    let mut keep = Vec::with_capacity(2 * columns);
    for start in (0..n).step_by(per) {
        let span = start..(start + per).min(n);
        let finite = span.clone().filter(|&k| a.speed_rad_s[k].is_finite());
        let lo = finite.clone().min_by(|&x, &y| a.speed_rad_s[x].total_cmp(&a.speed_rad_s[y]));
        let hi = finite.max_by(|&x, &y| a.speed_rad_s[x].total_cmp(&a.speed_rad_s[y]));
        match (lo, hi) {
            (Some(lo), Some(hi)) => {
                keep.push(lo.min(hi));
                if lo != hi {
                    keep.push(lo.max(hi));
                }
            }
            // A column with no speed at all is kept as a gap, not drawn across.
            _ => keep.push(span.start),
        }
    }
    let pick = |xs: &[f64]| keep.iter().map(|&k| xs[k]).collect();
    Aligned {
        label: a.label.clone(),
        t_rel_s: pick(&a.t_rel_s),
        speed_rad_s: pick(&a.speed_rad_s),
        reference_rad_s: pick(&a.reference_rad_s),
        voltage_v: pick(&a.voltage_v),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(n: usize) -> Aligned {
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
        let w: Vec<f64> = (0..n).map(|k| if k == n / 2 { 100.0 } else { (k % 7) as f64 }).collect();
        Aligned {
            label: "A".into(),
            t_rel_s: t,
            speed_rad_s: w.clone(),
            reference_rad_s: vec![1.0; n],
            voltage_v: w.iter().map(|x| x / 2.0).collect(),
        }
    }

    #[test]
    fn thinning_keeps_each_columns_extremes_in_time_order() {
        let a = ramp(100_000);
        let t = thin(&a, 1000);
        assert!(t.t_rel_s.len() <= 2000, "{}", t.t_rel_s.len());
        assert!(t.t_rel_s.windows(2).all(|w| w[0] < w[1]));
        // The single spike survives, and so does the lowest value.
        assert!(t.speed_rad_s.contains(&100.0));
        assert!(t.speed_rad_s.contains(&0.0));
        // Voltage stays paired with its own sample.
        for (w, u) in t.speed_rad_s.iter().zip(&t.voltage_v) {
            assert_eq!(*u, w / 2.0);
        }
    }

    #[test]
    fn a_short_trace_is_kept_whole() {
        let a = ramp(500);
        assert_eq!(thin(&a, 1000), a);
    }

    #[test]
    fn too_few_or_too_many_runs_are_refused_before_any_thread() {
        let waker: Waker = std::sync::Arc::new(|| {});
        let request = |n: usize| Request {
            files: (0..n).map(|i| PathBuf::from(format!("{i}.mcap"))).collect(),
            align: Align::Step { index: 1 },
            motor: Wheel::Left,
            options: LoadOptions::default(),
        };
        assert_eq!(Job::start(request(0), waker.clone()).unwrap_err(), CompareError::NoRuns);
        assert_eq!(Job::start(request(9), waker).unwrap_err(), CompareError::TooMany { given: 9 });
        let e = run(request(2)).unwrap_err();
        assert!(matches!(e, CompareError::NoneReadable { given: 2, .. }), "{e}");
        assert!(e.to_string().contains("0.mcap"), "{e}");
    }
}
