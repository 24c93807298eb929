//! The lab report's quantitative half, made from the recordings: each lab part the files
//! support as the lab's own tables (the open-loop steps of Tables 2–4, the gap the analysis
//! names, windup and drive-mode pairs compared, the laps of Table 7), what it left out and
//! why, and where every number came from. It assembles what the analysis, `compare` and
//! `laps` compute; the only numbers of its own are the steps' steady speeds and the lab's
//! tangent method per run. [`write`] lays it out as Markdown, HTML, CSV and JSON.

pub mod designs;
pub mod figures;
pub mod open_loop;
mod pairs;
mod twin;
pub mod write;

use open_loop::step_rows_beside_built_in;
pub use open_loop::{Fit, FitIntervals, StepRow};
pub use pairs::Pair;
use pairs::pairs;
pub use twin::BuiltIn;

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::analysis::{self, LoadOptions, RunData, laps};
use crate::compare::align::REST_V;

/// The whole report, in the JSON shape.
#[derive(Debug, Clone, Serialize)]
pub struct LabReport {
    /// One row per run and motor driven by a held voltage step from rest (Tables 2–4).
    pub per_run: Vec<StepRow>,
    /// The lab's Table 4: the same rows for runs that drove both motors together.
    pub combined: Vec<StepRow>,
    /// Table 5: each motor's first-order model averaged over the operating range.
    pub averaged: Vec<designs::Averaged>,
    /// What the first-order simulation gets wrong: each named effect per motor and session.
    pub gap: Vec<GapRow>,
    /// Every effect of the catalogue with its verdict (named, undecided, not seen), per motor
    /// and session: none is dropped in silence.
    pub verdicts: Vec<VerdictRow>,
    /// Table 6: the PI designs, each with its predicted and measured step.
    pub designs: Vec<designs::DesignRow>,
    /// Closed-loop pairs (windup against anti-windup, coast against brake), compared.
    pub pairs: Vec<Pair>,
    /// Table 7: each lap file as a whole, and its laps.
    pub laps: Vec<LapRow>,
    pub omitted: Vec<Omitted>,
    pub provenance: Provenance,
    /// A figure per open-loop run and motor, drawn when the report is written.
    #[serde(skip)]
    pub figures: Vec<figures::RunFigure>,
}

impl LabReport {
    /// Every open-loop step: the single-motor rows (Tables 2–3), then the combined (Table 4).
    pub fn steps(&self) -> impl Iterator<Item = &StepRow> {
        self.per_run.iter().chain(&self.combined)
    }
}

/// One named effect of the gap.
#[derive(Debug, Clone, Serialize)]
pub struct GapRow {
    /// 1 = the main session; others are runs from another session, analysed apart.
    pub session: usize,
    /// The drive mode of the runs it was found on (runs of each mode are analysed apart).
    pub drive_mode: Option<crate::recorded::DriveMode>,
    pub motor: u8,
    pub effect: &'static str,
    /// `name = value (lo–hi)` per parameter.
    pub parameters: Vec<String>,
    pub fit_before_percent: Option<f64>,
    pub fit_after_percent: Option<f64>,
    pub sentence: String,
}

/// One effect's verdict on one motor and session.
#[derive(Debug, Clone, Serialize)]
pub struct VerdictRow {
    pub session: usize,
    /// The drive mode of the runs it was found on, where they say.
    pub drive_mode: Option<crate::recorded::DriveMode>,
    pub motor: u8,
    pub effect: &'static str,
    /// `named`, `undecided` or `not seen`.
    pub verdict: &'static str,
    /// The evidence, why it is undecided, or the test that rules it out.
    pub reason: String,
    /// For an undecided effect, the experiment that would decide it.
    pub suggestion: Option<String>,
}

/// One lap file as Table 7 gives it (`lap: 0`: the whole run), or one of its laps.
#[derive(Debug, Clone, Serialize)]
pub struct LapRow {
    pub file: String,
    pub drive_mode: Option<crate::recorded::DriveMode>,
    /// 0 for the whole run.
    pub lap: usize,
    pub duration_s: f64,
    pub mean_wheel_speed_rad_s: f64,
    pub mean_speed_m_s: f64,
    pub distance_m: f64,
}

/// A section the files do not support, and why.
#[derive(Debug, Clone, Serialize)]
pub struct Omitted {
    pub section: &'static str,
    pub reason: String,
}

/// Where the numbers came from.
#[derive(Debug, Clone, Serialize)]
pub struct Provenance {
    pub version: &'static str,
    pub command: String,
    pub files: Vec<FileRead>,
}

#[derive(Debug, Clone, Serialize)]
pub struct FileRead {
    pub file: String,
    pub read: bool,
    /// What the file was taken as, or why it could not be read.
    pub reason: String,
    /// The gains the robot last reported in the run, where the file holds its read-back.
    pub gains: Option<crate::runs::Gains>,
}

/// Why a report cannot be made at all.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("no recordings given: name MCAP, MATLAB or CSV files, or folders holding them")]
    NoFiles,
    #[error("cannot read the folder {dir}: {source}")]
    Folder { dir: PathBuf, source: std::io::Error },
    #[error("none of the {given} files could be read ({first})")]
    NoneReadable { given: usize, first: String },
    #[error(transparent)]
    Write(#[from] analysis::AnalysisError),
}

/// The files `inputs` name: each file as given, each folder's `.mcap`, `.mat` and `.csv`
/// files, sorted by name (so a report of a folder is the same on every machine).
pub fn expand(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, ReportError> {
    let mut out = Vec::new();
    for p in inputs {
        if !p.is_dir() {
            out.push(p.clone());
            continue;
        }
        let read = std::fs::read_dir(p).map_err(|source| ReportError::Folder { dir: p.clone(), source })?;
        let mut files: Vec<PathBuf> = read
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|f| {
                f.extension().and_then(|x| x.to_str()).is_some_and(|x| {
                    let x = x.to_ascii_lowercase();
                    x == "mcap" || x == "mat" || x == "csv"
                })
            })
            .collect();
        files.sort();
        out.extend(files);
    }
    if out.is_empty() {
        return Err(ReportError::NoFiles);
    }
    Ok(out)
}

pub(crate) fn file_name(p: &Path) -> String {
    p.file_name().map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into_owned())
}

/// What a run is, for the report's sections.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    OpenLoop,
    ClosedLoop,
    Laps,
    /// Neither: the wheels do not move, or no voltage or reference is known.
    Other,
}

/// A lap file drives both wheels under references (or has the line byte or lap marks) and
/// turns the robot round: half a lap at least.
const LAP_TURN_DEG: f64 = 180.0;
/// A wheel moves when its mean speed is above this.
const MOVING_RAD_S: f64 = 1.0;

/// The lab names its closed-loop runs: `…_WINDUP`, `pi…`, `…KpKi…`. A run whose PI sat on the
/// clamp throughout logs a held 6 V and would pass for an open-loop step without its name.
fn named_closed_loop(name: &str) -> bool {
    let n = name.to_ascii_lowercase();
    n.contains("windup") || n.contains("kpki") || n.starts_with("pi")
}

fn kind(run: &RunData, name: &str) -> Kind {
    let mean_abs = |x: &[f64]| {
        let f: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
        f.iter().map(|v| v.abs()).sum::<f64>() / f.len().max(1) as f64
    };
    let both_moving = run.speed_rad_s.iter().all(|w| mean_abs(w) > MOVING_RAD_S);
    let w = [run.speed_rad_s[0].as_slice(), run.speed_rad_s[1].as_slice()];
    let turned = laps::whole_run(&run.t_s, w).heading_turned_deg.abs();
    let marked = !run.line.is_empty() || !run.lap_marks.is_empty();
    let driven = |m: usize| run.voltage_v[m].iter().any(|u| u.abs() > REST_V);
    let controller = (0..2).any(|m| driven(m) && ident::stopping::changing_share(&run.voltage_v[m]) > 0.5);
    if both_moving && (marked || (run.closed_loop() && turned >= LAP_TURN_DEG)) {
        Kind::Laps
    } else if run.closed_loop() || controller || named_closed_loop(name) {
        Kind::ClosedLoop
    } else if (0..2).any(driven) {
        Kind::OpenLoop
    } else {
        Kind::Other
    }
}

/// Makes the report of `files`; `command` is the command line, for the provenance; `range`
/// the steady speeds the averaged model (Table 5) is taken over, rad/s.
pub fn build(
    files: &[PathBuf],
    command: String,
    options: &LoadOptions,
    range: [f64; 2],
) -> Result<LabReport, ReportError> {
    let (read, provenance) = read_all(files, options);
    if read.is_empty() {
        let first = provenance.first().map(|p| format!("{}: {}", p.file, p.reason)).unwrap_or_default();
        return Err(ReportError::NoneReadable { given: files.len(), first });
    }
    let of = |k: Kind| read.iter().filter(move |r| r.2 == k);
    let open: Vec<&(PathBuf, RunData, Kind)> = of(Kind::OpenLoop).collect();
    let mut omitted = Vec::new();
    let (combined, per_run): (Vec<StepRow>, Vec<StepRow>) =
        open.iter().flat_map(|(f, run, _)| step_rows_beside_built_in(f, run)).partition(|r| r.combined);
    // Runs of each drive mode are analysed apart (a coasting driver slows the wheel another
    // way); the largest group's analysis designs the gains.
    let groups = by_drive_mode(&open);
    let mut figures = Vec::new();
    let (mut verdicts, mut gap) = (Vec::new(), Vec::new());
    let mut fitted: Option<analysis::Report> = None;
    for (mode, members) in &groups {
        let report = analysis::analyse(members.iter().map(|r| r.1.clone()).collect());
        let names: Vec<String> = members.iter().map(|r| file_name(&r.0)).collect();
        figures.extend(figures::run_figures(&report, &names));
        verdicts.extend(verdict_rows(&report, *mode));
        gap.extend(gap_rows(&report, *mode));
        fitted.get_or_insert(report);
    }
    if open.is_empty() {
        omitted.push(Omitted {
            section: "open-loop identification (Lab 2) and the gap",
            reason: "no open-loop run: no Lab 2 section".into(),
        });
    }
    let averaged = designs::averaged(&per_run, range);
    if !open.is_empty() && averaged.is_empty() {
        omitted.push(Omitted {
            section: "the averaged model (Table 5)",
            reason: format!("no single-motor step settles between {} and {} rad/s (--range)", range[0], range[1]),
        });
    }
    let closed: Vec<(PathBuf, RunData)> = of(Kind::ClosedLoop).map(|r| (r.0.clone(), r.1.clone())).collect();
    let named: Vec<(String, RunData)> = closed.iter().map(|(f, r)| (file_name(f), r.clone())).collect();
    let designs = match &fitted {
        Some(report) => design_rows(report, &averaged, &named),
        None => {
            omitted.push(Omitted {
                section: "PI design (Table 6)",
                reason: "no open-loop run: no model to design the gains on".into(),
            });
            Vec::new()
        }
    };
    let pairs = if closed.is_empty() {
        omitted.push(Omitted { section: "closed loop (Lab 3)", reason: "no closed-loop run: no Lab 3 section".into() });
        Vec::new()
    } else {
        let p = pairs(&closed);
        if p.is_empty() {
            omitted.push(Omitted {
                section: "closed-loop pairs (Lab 3)",
                reason: "no two closed-loop runs differ by `_WINDUP` alone in their names, by their drive mode alone (`FC`/`FB`, coast/brake), or by their recorded gains".into(),
            });
        }
        p
    };
    let lap_files: Vec<&(PathBuf, RunData, Kind)> = of(Kind::Laps).collect();
    if lap_files.is_empty() {
        omitted.push(Omitted {
            section: "line following (Lab 4)",
            reason: "no run turns the robot round a track: no Lab 4 section".into(),
        });
    }
    let laps = lap_files.iter().flat_map(|(f, run, _)| lap_rows(f, run)).collect();
    Ok(LabReport {
        per_run,
        combined,
        averaged,
        gap,
        verdicts,
        designs,
        pairs,
        laps,
        omitted,
        provenance: Provenance { version: env!("CARGO_PKG_VERSION"), command, files: provenance },
        figures,
    })
}

/// Each file read and taken as a lab part, and every file's provenance (a file that cannot be
/// read is listed with why, never stops the report).
fn read_all(files: &[PathBuf], options: &LoadOptions) -> (Vec<(PathBuf, RunData, Kind)>, Vec<FileRead>) {
    let mut read = Vec::new();
    let mut provenance = Vec::new();
    for f in files {
        match analysis::load_with(f, options) {
            Ok(mut run) => {
                let k = kind(&run, &file_name(f));
                let mut what = match k {
                    Kind::OpenLoop => "open-loop voltage steps (Lab 2)",
                    Kind::ClosedLoop => "a closed-loop run (Lab 3)",
                    Kind::Laps => "laps (Lab 4)",
                    Kind::Other => "no section: neither held voltage steps, a controller's run nor laps",
                }
                .to_owned();
                // A closed-loop file that does not say its gains runs with those given, said so.
                // A `…_WINDUP` file is the lab's run without anti-windup.
                if let (Kind::ClosedLoop, None, Some((kp, ki, _))) = (k, run.gains, options.gains) {
                    let windup = file_name(f).to_ascii_uppercase().contains("_WINDUP");
                    run.gains = Some((kp, ki, !windup));
                    what.push_str(", its gains as given by --gains");
                }
                let gains = run.gains.map(|(kp, ki, anti_windup)| crate::runs::Gains { kp, ki, anti_windup });
                provenance.push(FileRead { file: file_name(f), read: true, reason: what, gains });
                read.push((f.clone(), run, k));
            }
            Err(e) => provenance.push(FileRead { file: file_name(f), read: false, reason: e.to_string(), gains: None }),
        }
    }
    (read, provenance)
}

/// Table 6 for each analysed motor, on its averaged model where there is one.
fn design_rows(
    report: &analysis::Report,
    averaged: &[designs::Averaged],
    closed: &[(String, RunData)],
) -> Vec<designs::DesignRow> {
    report
        .motors
        .iter()
        .flat_map(|a| {
            let t5 = averaged.iter().find(|t| usize::from(t.motor) == a.motor + 1);
            designs::designs(a, t5, closed)
        })
        .collect()
}

/// A file read: its path, its run and what it was taken as.
type Read = (PathBuf, RunData, Kind);

/// The open-loop runs by drive mode, the largest group first (ties: in the modes' order,
/// unknown last), each in the order given.
fn by_drive_mode<'a>(open: &[&'a Read]) -> Vec<(Option<crate::recorded::DriveMode>, Vec<&'a Read>)> {
    let modes = crate::recorded::DriveMode::ALL.map(Some).into_iter().chain([None]);
    let mut groups: Vec<_> = modes
        .map(|m| (m, open.iter().copied().filter(|r| r.1.drive_mode == m).collect::<Vec<_>>()))
        .filter(|(_, g)| !g.is_empty())
        .collect();
    groups.sort_by_key(|(_, g)| std::cmp::Reverse(g.len()));
    groups
}

/// Each session's analysis, numbered from 1 (the main session).
fn by_session(report: &analysis::Report) -> impl Iterator<Item = (usize, &Vec<ident::MotorAnalysis>)> {
    let main = std::iter::once((1, &report.motors));
    main.chain(report.sessions.iter().enumerate().skip(1).map(|(i, s)| (i + 1, &s.motors)))
}

fn verdict_rows(report: &analysis::Report, drive_mode: Option<crate::recorded::DriveMode>) -> Vec<VerdictRow> {
    by_session(report)
        .flat_map(|(session, motors)| {
            motors.iter().flat_map(move |a| {
                a.considered.iter().map(move |c| VerdictRow {
                    session,
                    drive_mode,
                    motor: a.motor as u8 + 1,
                    effect: c.effect,
                    verdict: c.verdict.name(),
                    reason: c.reason.clone(),
                    suggestion: c.suggestion.clone(),
                })
            })
        })
        .collect()
}

fn gap_rows(report: &analysis::Report, drive_mode: Option<crate::recorded::DriveMode>) -> Vec<GapRow> {
    by_session(report)
        .flat_map(|(session, motors)| {
            motors.iter().flat_map(move |a| {
                a.findings.iter().map(move |f| GapRow {
                    session,
                    drive_mode,
                    motor: a.motor as u8 + 1,
                    effect: f.effect,
                    parameters: analysis::parameters_text(f),
                    fit_before_percent: f.fit_before_percent,
                    fit_after_percent: f.fit_after_percent,
                    sentence: f.evidence.clone(),
                })
            })
        })
        .collect()
}

fn lap_rows(file: &Path, run: &RunData) -> Vec<LapRow> {
    let w = [run.speed_rad_s[0].as_slice(), run.speed_rad_s[1].as_slice()];
    let whole = laps::whole_run(&run.t_s, w);
    let mut out = vec![LapRow {
        file: file_name(file),
        drive_mode: run.drive_mode,
        lap: 0,
        duration_s: whole.duration_s,
        mean_wheel_speed_rad_s: whole.mean_wheel_speed_rad_s,
        mean_speed_m_s: whole.mean_speed_m_s,
        distance_m: whole.distance_m,
    }];
    let (_, found) = laps::laps_of(&run.t_s, w, None, &run.line, &run.lap_marks);
    out.extend(found.into_iter().map(|l| LapRow {
        file: file_name(file),
        drive_mode: run.drive_mode,
        lap: l.lap,
        duration_s: l.time_s,
        mean_wheel_speed_rad_s: l.mean_wheel_speed_rad_s,
        mean_speed_m_s: l.mean_speed_m_s,
        distance_m: l.distance_m,
    }));
    out
}
