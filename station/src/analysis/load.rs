//! Runs for the analysis, from CSV (any header naming the columns) or MCAP recordings.

use std::path::{Path, PathBuf};

use crate::store::{Signal, Store};

/// Why a file could not be analysed; each names the file (and the line, for CSV).
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    #[error("cannot read {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    /// A report, plot or export that could not be written.
    #[error("cannot write {path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    #[error("{path}:{line}: {reason}")]
    Csv { path: PathBuf, line: usize, reason: String },
    #[error("{path}: no column for {what} (expected one named {names})")]
    MissingColumn { path: PathBuf, what: &'static str, names: String },
    #[error("{path}: {reason}")]
    Unusable { path: PathBuf, reason: String },
    #[error(transparent)]
    Record(#[from] crate::record::RecordError),
}

/// One run as the analysis takes it: per motor (index 0 = motor 1) speed, voltage and, where
/// recorded, reference; NaN where a sample lacks a value.
#[derive(Debug, Clone, PartialEq)]
pub struct RunData {
    pub name: String,
    pub t_s: Vec<f64>,
    pub speed_rad_s: [Vec<f64>; 2],
    pub voltage_v: [Vec<f64>; 2],
    pub reference_rad_s: [Vec<f64>; 2],
    /// The PI gains and anti-windup the robot reported, if the recording has them.
    pub gains: Option<([f32; 2], [f32; 2], bool)>,
    /// What was wrong with the file but did not stop the analysis.
    pub note: Option<String>,
    /// A MATLAB file's layout, as its code (`w1,w2,r1,r2`); `None` for the station's own files.
    pub layout: Option<String>,
    /// Protocol v3: the line follower's ticks (empty where the run has none).
    pub line: crate::store::LineSeries,
    /// The student's lap marks (the `L` key), session times.
    pub lap_marks: Vec<f64>,
    /// Protocol v4: per motor, whether the robot's own generator drove it during the run (a
    /// voltage that moves every tick is then the excitation, not a controller's).
    pub robot_excited: [bool; 2],
    /// The responses the session recorded as its excitation experiments ended
    /// (`/station/frf`), as the store read them: `frf-pair`'s two amplitudes among them.
    pub frequency_responses: Vec<crate::recorded::MotorFrf>,
    /// The motor driver's mode: as the recording says, else as the file's name does (the
    /// lab's `…FC…`, `…FB…`).
    pub drive_mode: Option<crate::recorded::DriveMode>,
}

impl RunData {
    /// The sample period: the median spacing of `t_s`.
    pub fn dt_s(&self) -> Option<f64> {
        let mut d: Vec<f64> = self.t_s.windows(2).map(|w| w[1] - w[0]).filter(|d| *d > 0.0).collect();
        if d.is_empty() {
            return None;
        }
        d.sort_by(f64::total_cmp);
        Some(d[d.len() / 2])
    }

    pub fn duration_s(&self) -> f64 {
        match (self.t_s.first(), self.t_s.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// Closed loop when references were recorded and not all zero.
    pub fn closed_loop(&self) -> bool {
        self.reference_rad_s.iter().any(|r| r.iter().any(|v| v.is_finite() && *v != 0.0))
    }
}

/// What a file's voltage column holds. The course's PI-tuning builds log the PI output
/// *before* the ±6 V clamp (tens to hundreds of volts while the integrator winds up); the
/// motor only ever got the clamped value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VoltageColumn {
    /// The command if any value lies beyond the clamp, else the applied voltage.
    #[default]
    Auto,
    /// What the motor got: taken as it is.
    Applied,
    /// The PI output before the clamp: clamped to ±6 V, as the firmware does.
    Command,
}

impl std::str::FromStr for VoltageColumn {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "auto" => Ok(Self::Auto),
            "applied" => Ok(Self::Applied),
            "command" => Ok(Self::Command),
            other => Err(format!("{other:?}: expected auto, applied or command")),
        }
    }
}

/// Beyond this a logged voltage cannot be what the motor got (the clamp, and float noise).
const CLAMP_TOLERANCE_V: f64 = 0.05;

impl RunData {
    /// Reads the voltage columns as `how` says, clamping a command to what the motor got, and
    /// notes what was done.
    pub fn interpret_voltage(&mut self, how: VoltageColumn) {
        let clamp = f64::from(model::MAX_VOLTAGE_V);
        for motor in 0..2 {
            let peak = self.voltage_v[motor].iter().filter(|v| v.is_finite()).fold(0.0f64, |a, v| a.max(v.abs()));
            let beyond = peak > clamp + CLAMP_TOLERANCE_V;
            let note = match (how, beyond) {
                (VoltageColumn::Applied, true) => format!(
                    "motor {}'s voltage reaches {peak:.1} V, beyond the firmware's ±{clamp:.0} V clamp, but is taken as \
                     applied as asked",
                    motor + 1
                ),
                (VoltageColumn::Applied, false) | (VoltageColumn::Auto, false) => continue,
                (VoltageColumn::Auto, true) => format!(
                    "motor {}'s voltage column reaches {peak:.1} V, beyond the firmware's ±{clamp:.0} V clamp: it is the \
                     PI command before the clamp, so it was clamped to ±{clamp:.0} V, what the motor got \
                     (--voltage applied takes it as it is)",
                    motor + 1
                ),
                (VoltageColumn::Command, _) => format!(
                    "motor {}'s voltage column is the PI command (peak {peak:.1} V), clamped to ±{clamp:.0} V",
                    motor + 1
                ),
            };
            if how != VoltageColumn::Applied {
                for v in &mut self.voltage_v[motor] {
                    *v = v.clamp(-clamp, clamp);
                }
            }
            self.add_note(note);
        }
    }

    /// Where a motor has references but no voltage (a lap recording logs speeds and
    /// references only), rebuilds the voltage the firmware applied: its PI with `gains` (the
    /// recording's own `Params` first, else these, else the course's), anti-windup and the
    /// ±6 V clamp, fed the recorded speed. Notes that it did.
    pub fn rebuild_voltage(&mut self, gains: Option<([f32; 2], [f32; 2], bool)>) {
        let Some(dt_s) = self.dt_s() else { return };
        let (kp, ki, aw) = self.gains.or(gains).unwrap_or(super::FIRMWARE_GAINS);
        let from = if self.gains.is_some() {
            "the recording's gains"
        } else if gains.is_some() {
            "the given gains"
        } else {
            "the course's gains"
        };
        for m in 0..2 {
            let has = |v: &[f64]| v.iter().any(|x| x.is_finite());
            if has(&self.voltage_v[m]) || !has(&self.reference_rad_s[m]) {
                continue;
            }
            let mut pi = model::Pi::new(kp[m], ki[m]);
            pi.anti_windup = aw;
            let (r, w) = (&self.reference_rad_s[m], &self.speed_rad_s[m]);
            self.voltage_v[m] = r
                .iter()
                .zip(w)
                .map(|(r, w)| {
                    if r.is_finite() && w.is_finite() {
                        f64::from(pi.step(*r as f32, *w as f32, dt_s as f32).voltage_v)
                    } else {
                        f64::NAN
                    }
                })
                .collect();
            self.add_note(format!(
                "motor {}'s voltage was not recorded: rebuilt from its references and speeds with the firmware's PI \
                 (kp {}, ki {}, {}, ±6 V clamp; {from})",
                m + 1,
                kp[m],
                ki[m],
                if aw { "anti-windup" } else { "no anti-windup" }
            ));
        }
    }

    fn add_note(&mut self, note: String) {
        self.note = Some(match self.note.take() {
            Some(n) => format!("{n}; {note}"),
            None => note,
        });
    }
}

/// How to read files that do not say everything themselves.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LoadOptions {
    /// The layout of a MATLAB file's rows; guessed from the values when not given.
    pub mat_layout: Option<protocol::legacy::Layout>,
    /// The PI gains to rebuild voltages with, where a run has references and no voltages and
    /// its recording does not say which gains it ran (default: the course's).
    pub gains: Option<([f32; 2], [f32; 2], bool)>,
    /// Leave a voltage that was not recorded unknown (NaN) rather than rebuild it: for figures
    /// that must be measured, such as a lap's time on the clamp.
    pub recorded_only: bool,
}

/// Loads a run from an `.mcap` recording, a MATLAB `.mat` file or a CSV file (by content, not
/// name).
pub fn load(path: &Path) -> Result<RunData, AnalysisError> {
    load_with(path, &LoadOptions::default())
}

/// As [`load`], with `options`. A run with references and no voltages (the lab's lap
/// recordings) gets its applied voltage rebuilt with the firmware's PI and clamp, and says so.
pub fn load_with(path: &Path, options: &LoadOptions) -> Result<RunData, AnalysisError> {
    // Recordings, MCAP or MATLAB, go through the recording reader; anything else is a table.
    let recording = crate::record::read::starts_with_magic(path) || crate::record::mat::meant_as_mat(path);
    let mut run = if recording { load_mcap(path, options.mat_layout.as_ref())? } else { load_csv(path)? };
    if !options.recorded_only {
        run.rebuild_voltage(options.gains);
    }
    run.drive_mode = crate::record::read::drive_mode_of_file(path);
    if run.t_s.len() < 50 {
        return Err(AnalysisError::Unusable {
            path: path.to_owned(),
            reason: format!("{} samples: too short to analyse (50 at least)", run.t_s.len()),
        });
    }
    Ok(run)
}

fn name_of(path: &Path) -> String {
    path.file_stem().map_or_else(|| path.display().to_string(), |s| s.to_string_lossy().into_owned())
}

fn load_mcap(path: &Path, mat_layout: Option<&protocol::legacy::Layout>) -> Result<RunData, AnalysisError> {
    // `info` already reads a recording (damaged ones up to the damage) into a store.
    let (info, store) = crate::record::read::info_with(path, mat_layout)?;
    let damaged =
        (!info.complete).then(|| format!("incomplete recording: {} messages recovered", info.recovered_messages));
    let mut run = RunData::from_store(&store, name_of(path), 0, damaged);
    if let Some(how) = info.imported {
        run.add_note(format!("read {how}"));
    }
    run.layout = info.layout;
    Ok(run)
}

impl RunData {
    /// A run of plain columns (per motor speed, voltage and reference, NaN where missing) and
    /// nothing else: no gains, notes, line ticks or laps. What a CSV reads and a test builds.
    pub fn from_columns(
        name: impl Into<String>,
        t_s: Vec<f64>,
        speed_rad_s: [Vec<f64>; 2],
        voltage_v: [Vec<f64>; 2],
        reference_rad_s: [Vec<f64>; 2],
    ) -> Self {
        RunData {
            name: name.into(),
            t_s,
            speed_rad_s,
            voltage_v,
            reference_rad_s,
            gains: None,
            note: None,
            layout: None,
            line: Default::default(),
            lap_marks: Vec::new(),
            robot_excited: [false; 2],
            frequency_responses: Vec::new(),
            drive_mode: None,
        }
    }

    /// The session in a store as one run, from sample `from` on (the live session and a replay
    /// are analysed this way).
    pub fn from_store(store: &Store, name: String, from: usize, note: Option<String>) -> Self {
        let s = &store.series;
        let from = from.min(s.len());
        let col = |sig: Signal| s.trace(sig).values()[from..].iter().map(|v| f64::from(*v)).collect::<Vec<f64>>();
        RunData {
            name,
            t_s: s.t_s[from..].to_vec(),
            speed_rad_s: [col(Signal::Speed(0)), col(Signal::Speed(1))],
            voltage_v: [col(Signal::Voltage(0)), col(Signal::Voltage(1))],
            reference_rad_s: [col(Signal::Reference(0)), col(Signal::Reference(1))],
            gains: store.params.map(|p| (p.kp, p.ki, p.anti_windup)),
            note,
            layout: None,
            line: store.line.series.since(s.t_s.get(from).copied().unwrap_or(f64::INFINITY)),
            lap_marks: store.lap_marks(),
            frequency_responses: store.frequency_responses.clone(),
            drive_mode: None,
            robot_excited: [0, 1]
                .map(|m| store.excite.driven_since(m, s.t_s.get(from).copied().unwrap_or(f64::INFINITY))),
        }
    }

    /// Keeps the first `n` samples (an experiment's phase out of its session): the line ticks
    /// and lap marks after the last one go too.
    pub fn truncate(&mut self, n: usize) {
        if n >= self.t_s.len() {
            return;
        }
        self.t_s.truncate(n);
        for m in 0..2 {
            self.speed_rad_s[m].truncate(n);
            self.voltage_v[m].truncate(n);
            self.reference_rad_s[m].truncate(n);
        }
        let last = self.t_s.last().copied().unwrap_or(f64::NEG_INFINITY);
        self.line = self.line.until(last);
        self.lap_marks.retain(|t| *t <= last);
    }
}

/// Column names the CSV reader accepts, per quantity.
const COLUMNS: [(&str, &[&str]); 7] = [
    ("time", &["t", "t_s"]),
    ("speed 1", &["w1", "speed1_rad_s"]),
    ("speed 2", &["w2", "speed2_rad_s"]),
    ("voltage 1", &["u1", "voltage1_v"]),
    ("voltage 2", &["u2", "voltage2_v"]),
    ("reference 1", &["r1", "reference1_rad_s"]),
    ("reference 2", &["r2", "reference2_rad_s"]),
];

fn load_csv(path: &Path) -> Result<RunData, AnalysisError> {
    let bytes = std::fs::read(path).map_err(|source| AnalysisError::Io { path: path.to_owned(), source })?;
    let csv_error = |e: crate::table::TableError| AnalysisError::Csv {
        path: path.to_owned(),
        line: usize::try_from(e.line()).unwrap_or(usize::MAX),
        reason: match &e {
            crate::table::TableError::Empty => "empty file".into(),
            crate::table::TableError::Csv { source, .. } => source.to_string(),
            crate::table::TableError::NotANumber { column, cell, .. } => {
                format!("column {column}: {cell:?} is not a number")
            }
        },
    };
    if bytes.iter().take(4096).any(|b| *b == 0) {
        return Err(AnalysisError::Unusable {
            path: path.to_owned(),
            reason: "binary data: not a CSV file, an MCAP recording or a MATLAB file".into(),
        });
    }
    let table = crate::table::read(&bytes).map_err(csv_error)?;
    let names = &table.names;
    let index: Vec<Option<usize>> =
        COLUMNS.iter().map(|(_, aliases)| names.iter().position(|n| aliases.contains(&n.as_str()))).collect();
    // Voltages may be missing where references are there: they are rebuilt (`rebuild_voltage`).
    for (i, (what, aliases)) in COLUMNS.iter().enumerate().take(5) {
        let rebuildable = (3..5).contains(&i) && index[i + 2].is_some();
        if index[i].is_none() && !rebuildable {
            return Err(AnalysisError::MissingColumn { path: path.to_owned(), what, names: aliases.join(" or ") });
        }
    }
    let cols = index
        .iter()
        .map(|i| i.map_or_else(|| Ok(vec![f64::NAN; table.len()]), |i| table.numbers(i)))
        .collect::<Result<Vec<_>, _>>()
        .map_err(csv_error)?;
    if let Some(k) = cols[0].windows(2).position(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater)) {
        return Err(AnalysisError::Unusable {
            path: path.to_owned(),
            reason: format!("time does not increase after sample {} (data line {})", k + 1, k + 2),
        });
    }
    let mut it = cols.into_iter();
    let mut next = || it.next().unwrap_or_default();
    let t_s = next();
    let (w1, w2, u1, u2, r1, r2) = (next(), next(), next(), next(), next(), next());
    Ok(RunData::from_columns(name_of(path), t_s, [w1, w2], [u1, u2], [r1, r2]))
}
