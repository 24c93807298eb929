//! Comparing runs: two to eight recordings (or parts of one) laid over each other, aligned at
//! an event, with each run's step metrics side by side and each difference from the first run
//! with its interval. A room of its own beside the analysis's maths: it reads runs as the
//! analysis does ([`crate::analysis::load`]) and measures steps as `steps` does
//! ([`crate::analysis::steps`]), so the table equals `groundstation steps` on every run.
//!
//! ```no_run
//! use station::compare::{Align, compare, load_inputs};
//! let inputs = load_inputs(&["windup.mcap".into(), "anti-windup.mcap".into()]);
//! let align: Align = "step:1".parse().unwrap();
//! let c = compare(&inputs.ok, &align, protocol::Wheel::Left);
//! for d in &c.differences {
//!     println!("{} − {}: {} {:+.3} {:?}", d.run, d.against, d.metric, d.value, d.interval);
//! }
//! ```

pub mod align;
pub mod bounds;
pub mod cache;
pub mod export;
pub mod job;
pub mod lap;
pub mod predict;
pub mod trigger;

use std::path::{Path, PathBuf};

use protocol::Wheel;
use serde::Serialize;

pub use align::{Align, AlignError, Anchor, NoEvent, TraceName};
pub use bounds::{Interval, MetricIntervals};

use crate::analysis::steps::{StepInput, steps};
use crate::analysis::{AnalysisError, LoadOptions, RunData};
use crate::recorded::StepMetrics;
use crate::store::{MarkerKind, Signal};

/// The most runs one comparison lays over each other.
pub const MAX_RUNS: usize = 8;

/// Each run's colour, A first (the window's lines and the reports' figures alike).
pub const RUN_RGB: [[u8; 3]; MAX_RUNS] = [
    [0x1f, 0x77, 0xb4],
    [0xd6, 0x27, 0x28],
    [0x2c, 0xa0, 0x2c],
    [0x94, 0x67, 0xbd],
    [0xff, 0x7f, 0x0e],
    [0x8c, 0x56, 0x4b],
    [0xe3, 0x77, 0xc2],
    [0x17, 0xbe, 0xcf],
];

/// One run as a comparison takes it: the analysis's run, and the PI's command before the
/// clamp where the recording has it (the station's own MCAP).
#[derive(Debug, Clone)]
pub struct Input {
    /// The file as given.
    pub file: PathBuf,
    pub t_s: Vec<f64>,
    pub speed_rad_s: [Vec<f64>; 2],
    pub reference_rad_s: [Vec<f64>; 2],
    pub voltage_v: [Vec<f64>; 2],
    pub command_v: [Option<Vec<f64>>; 2],
    /// kp, ki and anti-windup, where the run says.
    pub gains: Option<([f32; 2], [f32; 2], bool)>,
    /// Per motor, when the robot confirmed new gains (the station's own recordings).
    pub gain_changes_t_s: [Vec<f64>; 2],
    /// The experiment segments the run entered, with their session times (the station's own
    /// recordings of an experiment).
    pub segments: Vec<(String, f64)>,
    /// The line follower's ticks and the student's lap marks, where the run has them: what
    /// its laps are found from.
    pub line: crate::store::LineSeries,
    pub lap_marks: Vec<f64>,
    pub note: Option<String>,
    /// The motor driver's mode, where the recording or its name says.
    pub drive_mode: Option<crate::recorded::DriveMode>,
}

impl Input {
    /// A run from the analysis's reading of a file, without a command column.
    pub fn from_run(file: PathBuf, run: RunData) -> Input {
        Input {
            file,
            t_s: run.t_s,
            speed_rad_s: run.speed_rad_s,
            reference_rad_s: run.reference_rad_s,
            voltage_v: run.voltage_v,
            command_v: [None, None],
            gains: run.gains,
            gain_changes_t_s: [Vec::new(), Vec::new()],
            segments: Vec::new(),
            line: run.line,
            lap_marks: run.lap_marks,
            note: run.note,
            drive_mode: run.drive_mode,
        }
    }

    /// Reads `path` (MCAP, MATLAB or CSV, by content): what `steps` reads of it.
    pub fn load(path: &Path) -> Result<Input, AnalysisError> {
        Input::load_with(path, &LoadOptions::default())
    }

    /// As [`Input::load`], with how to read a MATLAB file's rows.
    pub fn load_with(path: &Path, options: &LoadOptions) -> Result<Input, AnalysisError> {
        if !crate::record::read::starts_with_magic(path) {
            return crate::analysis::load_with(path, options).map(|run| Input::from_run(path.to_owned(), run));
        }
        if let Some(mut kept) = cache::load(path) {
            kept.drive_mode = crate::record::read::drive_mode_of_file(path);
            return Ok(kept);
        }
        let mut input = Input::decode_mcap(path)?;
        input.drive_mode = crate::record::read::drive_mode_of_file(path);
        // The next comparison of this run reads these columns instead of decoding it again.
        cache::store(path, &input);
        Ok(input)
    }

    /// Decodes a station recording: the analysis's run, the PI's command, the confirmed gain
    /// changes and the experiment's segments.
    fn decode_mcap(path: &Path) -> Result<Input, AnalysisError> {
        let (info, store) = crate::record::read::info(path)?;
        let damaged =
            (!info.complete).then(|| format!("incomplete recording: {} messages recovered", info.recovered_messages));
        let run = RunData::from_store(&store, String::new(), 0, damaged);
        let s = &store.series;
        let command = |m: usize| {
            let c: Vec<f64> = s.trace(Signal::Command(m)).values().iter().map(|v| f64::from(*v)).collect();
            c.iter().any(|x| x.is_finite()).then_some(c)
        };
        let gain_changes = |m: usize| {
            let changed = |k: &MarkerKind| matches!(k, MarkerKind::Gains { motor, .. } if motor.index() == m);
            store.markers.iter().filter(|mk| changed(&mk.kind)).map(|mk| mk.t_s).collect()
        };
        let segments = crate::record::read::metadata_of(path)
            .ok()
            .and_then(|m| m.get("experiment").map(crate::experiment::segments_of))
            .unwrap_or_default();
        Ok(Input {
            command_v: [command(0), command(1)],
            segments,
            gain_changes_t_s: [gain_changes(0), gain_changes(1)],
            ..Input::from_run(path.to_owned(), run)
        })
    }
}

/// What [`load_inputs`] read, and what it could not, each with its reason.
#[derive(Debug, Default)]
pub struct Loaded {
    pub ok: Vec<Input>,
    pub failed: Vec<(PathBuf, AnalysisError)>,
}

/// Reads each file; one that cannot be read is named with why, the others still load.
pub fn load_inputs(paths: &[PathBuf]) -> Loaded {
    load_inputs_with(paths, &LoadOptions::default())
}

/// As [`load_inputs`], with how to read MATLAB files. The files are read side by side, one
/// thread per core (an hour-long MCAP takes most of a second to decode), in their order.
pub fn load_inputs_with(paths: &[PathBuf], options: &LoadOptions) -> Loaded {
    let threads = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get).min(paths.len()).max(1);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut read: Vec<Option<Result<Input, AnalysisError>>> = Vec::new();
    read.resize_with(paths.len(), || None);
    let slots = std::sync::Mutex::new(read);
    let work = || {
        loop {
            let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let Some(p) = paths.get(i) else { break };
            let r = Input::load_with(p, options);
            if let Ok(mut s) = slots.lock() {
                s[i] = Some(r);
            }
        }
    };
    std::thread::scope(|scope| {
        for _ in 1..threads {
            // A thread that cannot start leaves its share to the others.
            let _ = std::thread::Builder::new().name("compare-read".into()).spawn_scoped(scope, work);
        }
        work();
    });
    let mut out = Loaded::default();
    let read = slots.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner);
    for (p, r) in paths.iter().zip(read) {
        match r {
            Some(Ok(i)) => out.ok.push(i),
            Some(Err(e)) => out.failed.push((p.clone(), e)),
            None => {
                let reason = "the thread reading it stopped".to_owned();
                out.failed.push((p.clone(), AnalysisError::Unusable { path: p.clone(), reason }));
            }
        }
    }
    out
}

/// A comparison: the alignment, each run at it, and the differences from the first.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    pub align: AlignJson,
    pub runs: Vec<ComparedRun>,
    pub differences: Vec<Difference>,
    /// The runs were made in different drive modes: each run's, by label. A difference after a
    /// step down may then be the driver's (a coasting wheel runs down slower), not the tuning's.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub drive_modes_differ: Vec<(String, crate::recorded::DriveMode)>,
}

/// The prediction's model, as the JSON says it.
#[derive(Debug, Clone, Serialize)]
pub struct PredictionModelJson {
    /// `foptd + dead_zone + …`
    pub model: String,
    pub fitted_on: String,
}

/// How the runs were aligned, as the JSON says it.
#[derive(Debug, Clone, Serialize)]
pub struct AlignJson {
    pub kind: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub index: Option<usize>,
    pub motor: u8,
    /// The alignment as given (`step:2`, `trigger:speed>5`, `offset:1.5`).
    pub spec: String,
    /// What the traces are laid along: `time_s` from the alignment point, or `distance_m`
    /// from a lap's start.
    pub axis: &'static str,
}

/// One run at the alignment point.
#[derive(Debug, Clone, Serialize)]
pub struct ComparedRun {
    pub file: String,
    /// A, B, C…: the name in the legend and in the differences.
    pub label: String,
    /// The run's own alignment, where it is not the comparison's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub align: Option<String>,
    /// The alignment point on the run's own clock; `None` with `missing` when it has none.
    pub t0_s: Option<f64>,
    /// What the point is: "reference step", "voltage step (no references recorded)", a
    /// trigger's crossing, a manual shift.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub anchor: Option<&'static str>,
    /// Why this run has no such event: it is left out of the differences, not of the list.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub missing: Option<String>,
    /// The step measured from the alignment point (the one `steps` lists at `t0_s`, or for a
    /// run without references the answer to the voltage step, against the level it reached).
    pub metrics: Option<StepMetrics>,
    /// Where each metric truly lies, given the encoder and the noise (see [`bounds`]).
    pub intervals: Option<MetricIntervals>,
    /// The same metrics on the model's prediction of this run (see [`predict`]), measured at
    /// the same point; `None` without a model, or with `prediction_missing` saying why.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub prediction: Option<StepMetrics>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub prediction_missing: Option<String>,
    /// The model the prediction comes from, and what it was fitted on.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub prediction_model: Option<PredictionModelJson>,
    /// The lap at the alignment point (`lap:N`), in place of step metrics.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lap: Option<lap::LapJson>,
    /// The gains the run reports (kp, ki per motor; anti-windup).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gains: Option<GainsJson>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// The motor driver's mode, where the run says.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub drive_mode: Option<crate::recorded::DriveMode>,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct GainsJson {
    pub kp: [f32; 2],
    pub ki: [f32; 2],
    pub anti_windup: bool,
}

/// One metric of one run against the first run's.
#[derive(Debug, Clone, Serialize)]
pub struct Difference {
    pub run: String,
    pub against: String,
    pub metric: &'static str,
    /// `run − against`.
    pub value: f64,
    /// Where the true difference lies; `null` on a side the data do not bound.
    pub interval: Interval,
}

/// The run labels: A, B, C…
pub fn label(i: usize) -> String {
    char::from(b'A' + (i % 26) as u8).to_string()
}

/// Lays `inputs` over each other at `align` on `motor`.
pub fn compare(inputs: &[Input], align: &Align, motor: Wheel) -> Comparison {
    compare_each(inputs, &[], align, motor)
}

/// As [`compare`], with run `i` aligned at `own[i]` where given (two parts of one run: the
/// same file at `step:1` and `step:2`).
pub fn compare_each(inputs: &[Input], own: &[Option<Align>], align: &Align, motor: Wheel) -> Comparison {
    compare_predicted(inputs, own, align, motor, &[])
}

/// As [`compare_each`], with run `i`'s prediction by `models[i]` measured beside it (no
/// prediction where `models` has none for it).
pub fn compare_predicted(
    inputs: &[Input],
    own: &[Option<Align>],
    align: &Align,
    motor: Wheel,
    models: &[Option<predict::PredictModel>],
) -> Comparison {
    let m = motor.index();
    let runs: Vec<ComparedRun> = inputs
        .iter()
        .enumerate()
        .map(|(i, input)| {
            let a = own.get(i).and_then(Option::as_ref);
            let model = models.get(i).and_then(Option::as_ref);
            let mut run = compared(i, input, a.unwrap_or(align), m, model.map(|p| &p.model));
            run.prediction_model =
                model.map(|p| PredictionModelJson { model: p.name(), fitted_on: p.fitted_on.clone() });
            run.align = a.map(ToString::to_string);
            run
        })
        .collect();
    let differences = if matches!(align, Align::Lap { .. }) { lap::differences(&runs) } else { differences(&runs) };
    let (kind, index) = match align {
        Align::Step { index } => ("step", Some(*index)),
        Align::Trigger { .. } => ("trigger", None),
        Align::Offset { .. } => ("offset", None),
        Align::Gain { index } => ("gain", Some(*index)),
        Align::Segment { .. } => ("segment", None),
        Align::Lap { index } => ("lap", Some(*index)),
    };
    let axis = if matches!(align, Align::Lap { .. }) { "distance_m" } else { "time_s" };
    let modes: Vec<(String, crate::recorded::DriveMode)> =
        runs.iter().filter_map(|r| r.drive_mode.map(|m| (r.label.clone(), m))).collect();
    let differ = modes.windows(2).any(|w| w[0].1 != w[1].1);
    Comparison {
        align: AlignJson { kind, index, motor: motor.number(), spec: align.to_string(), axis },
        runs,
        differences,
        drive_modes_differ: if differ { modes } else { Vec::new() },
    }
}

fn compared(i: usize, input: &Input, align: &Align, m: usize, model: Option<&ident::MotorModel>) -> ComparedRun {
    let mut run = ComparedRun {
        file: input.file.display().to_string(),
        label: label(i),
        align: None,
        t0_s: None,
        anchor: None,
        missing: None,
        metrics: None,
        intervals: None,
        prediction: None,
        prediction_missing: None,
        prediction_model: None,
        lap: None,
        gains: input.gains.map(|(kp, ki, anti_windup)| GainsJson { kp, ki, anti_windup }),
        note: input.note.clone(),
        drive_mode: input.drive_mode,
    };
    let anchor = match align::anchor(input, m, align) {
        Ok(a) => a,
        Err(why) => {
            run.missing = Some(why.to_string());
            return run;
        }
    };
    let t0 = anchor.t0_s(input);
    run.t0_s = Some(t0);
    run.anchor = Some(match anchor {
        Anchor::Reference { .. } => "reference step",
        Anchor::VoltageStep { .. } => "voltage step (no references recorded)",
        Anchor::Crossing { .. } => "crossing",
        Anchor::Shift { .. } => "manual shift",
        Anchor::GainChange { .. } => "gain change (measured on the step after it)",
        Anchor::SegmentStart { .. } => "experiment segment's start (measured on its first step)",
        Anchor::LapStart { .. } => "lap start (laid on the distance from it)",
    });
    if let (Anchor::LapStart { .. }, Align::Lap { index }) = (anchor, align) {
        run.lap = lap::lap(input, *index).ok();
        return run;
    }
    let kp = input.gains.map(|(kp, _, _)| f64::from(kp[m]));
    if let Some(model) = model {
        match predict::predicted_input(input, m, model) {
            Ok(p) => match measure(&p, m, anchor, t0) {
                Some((metrics, _, _)) => run.prediction = Some(metrics),
                None => run.prediction_missing = Some("the model's run shows no step at this point".into()),
            },
            Err(why) => run.prediction_missing = Some(why.to_string()),
        }
    }
    if let Some((metrics, k0, k1)) = measure(input, m, anchor, t0) {
        let span = bounds::StepSpan { t_s: &input.t_s, speed_rad_s: &input.speed_rad_s[m], k0, k1, kp };
        run.intervals = Some(bounds::intervals(&metrics, &span));
        run.metrics = Some(metrics);
    }
    run
}

/// The step measured from the alignment point, with its span.
fn measure(input: &Input, m: usize, anchor: Anchor, t0: f64) -> Option<(StepMetrics, usize, usize)> {
    match anchor {
        Anchor::VoltageStep { k } => open_loop_step(input, m, k),
        Anchor::SegmentStart { k } if !align::has_reference(&input.reference_rad_s[m]) => {
            first_level_change(&input.voltage_v[m], k).and_then(|k0| open_loop_step(input, m, k0))
        }
        _ => closed_loop_step(input, m, t0),
    }
}

/// The step `steps` measures at or after `t0` (reference changes), with its span.
fn closed_loop_step(input: &Input, m: usize, t0: f64) -> Option<(StepMetrics, usize, usize)> {
    let wheel = Wheel::ALL[m];
    let found = steps(&step_input(input, m, &input.reference_rad_s[m]));
    let metrics = found.into_iter().find(|s| s.motor == wheel && s.t_s >= t0 - 1e-9)?;
    let changes = align::reference_changes(&input.reference_rad_s[m]);
    let k0 = input.t_s.partition_point(|&t| t < metrics.t_s);
    let k1 = changes.into_iter().find(|&k| k > k0).unwrap_or(input.t_s.len());
    Some((metrics, k0, k1))
}

/// The first sample from `k` on where the voltage leaves the level held before `k`: an open-loop
/// segment's first step, a tick or two after the segment starts (the command's way to the robot).
fn first_level_change(u: &[f64], k: usize) -> Option<usize> {
    let before = u[..k].iter().rev().find(|x| x.is_finite()).copied().unwrap_or(0.0);
    (k..u.len()).find(|&j| u[j].is_finite() && (u[j] - before).abs() > align::REST_V)
}

/// Below this a voltage that changes is a controller's output, not a held level.
const HELD_LEVEL_S: f64 = 0.5;

/// A run without references: its answer to the voltage step at `k0`, against the level the
/// speed reached (the mean of the hold's last second). The hold lasts until a held level
/// (open loop) changes, or until a controller's output (the lab's closed-loop files) rests
/// again; to the end of the run otherwise. No steady error: the level is the speed's own.
fn open_loop_step(input: &Input, m: usize, k0: usize) -> Option<(StepMetrics, usize, usize)> {
    let (u, w, t) = (&input.voltage_v[m], &input.speed_rad_s[m], &input.t_s);
    let level = u[k0];
    let n = u.len().min(w.len()).min(t.len());
    let change = (k0 + 1..n).find(|&k| !u[k].is_finite() || (u[k] - level).abs() > 0.25);
    let k1 = match change {
        Some(k) if t[k] - t[k0] >= HELD_LEVEL_S => k,
        Some(_) => align::rests_again(&u[..n], k0).unwrap_or(n),
        None => n,
    };
    let last = t[k1 - 1];
    let tail: Vec<f64> = (k0..k1).filter(|&k| t[k] > last - 1.0 && w[k].is_finite()).map(|k| w[k]).collect();
    if tail.is_empty() || k1 < k0 + 2 {
        return None;
    }
    let reached = tail.iter().sum::<f64>() / tail.len() as f64;
    let from = w[..k0].iter().rev().find(|x| x.is_finite()).copied().unwrap_or(0.0);
    let mut r: Vec<f64> = vec![from; k1];
    r[k0..].fill(reached);
    let mut cut = Input { t_s: t[..k1].to_vec(), ..input.clone() };
    cut.speed_rad_s[m] = w[..k1].to_vec();
    cut.voltage_v[m] = u[..k1].to_vec();
    if let Some(c) = &mut cut.command_v[m] {
        c.truncate(k1);
    }
    let mut metrics = steps(&step_input(&cut, m, &r)).into_iter().next()?;
    metrics.steady_error_rad_s = None;
    Some((metrics, k0, k1))
}

fn step_input<'a>(input: &'a Input, m: usize, reference: &'a [f64]) -> StepInput<'a> {
    StepInput {
        motor: Wheel::ALL[m],
        t_s: &input.t_s,
        speed_rad_s: &input.speed_rad_s[m],
        reference_rad_s: reference,
        voltage_v: &input.voltage_v[m],
        command_v: input.command_v[m].as_deref(),
    }
}

/// A metric's name, its value and where it truly lies.
type Measured = (&'static str, Option<f64>, Option<Interval>);

/// The metrics a comparison sets side by side, with their intervals.
fn measured(m: &StepMetrics, i: &MetricIntervals) -> [Measured; 6] {
    [
        ("rise_s", m.rise_s, i.rise_s),
        ("overshoot_percent", m.overshoot_percent, i.overshoot_percent),
        ("settling_s", m.settling_s, i.settling_s),
        ("steady_error_rad_s", m.steady_error_rad_s, i.steady_error_rad_s),
        ("iae", Some(m.iae), i.iae),
        ("peak_command_v", m.peak_command_v, i.peak_command_v),
    ]
}

/// Each run's metrics against the first run that has them.
fn differences(runs: &[ComparedRun]) -> Vec<Difference> {
    let mut out = Vec::new();
    let mut with = runs.iter().filter_map(|r| Some((r, r.metrics.as_ref()?, r.intervals.as_ref()?)));
    let Some((first, a, ia)) = with.next() else { return out };
    for (run, b, ib) in with {
        for ((metric, va, xa), (_, vb, xb)) in measured(a, ia).into_iter().zip(measured(b, ib)) {
            if let (Some(va), Some(vb)) = (va, vb) {
                let interval = match (xa, xb) {
                    (Some(xa), Some(xb)) => bounds::difference(&xa, &xb),
                    _ => [None, None],
                };
                out.push(Difference {
                    run: run.label.clone(),
                    against: first.label.clone(),
                    metric,
                    value: vb - va,
                    interval,
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests;
