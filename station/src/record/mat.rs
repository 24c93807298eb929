//! The lab's MATLAB recordings (DataLogTest's `.mat` files), read with the `matrw` crate and
//! turned into the station's own recording, so every door that opens an MCAP opens them too.
//!
//! A file holds one struct `data` (or several, `data_01`, `data_02`, … when a script saved
//! more than one run) with `time` (1×N, s), `signals` (a 2×1 cell: the two speeds, then a
//! second pair the firmware logged) and `size`, sometimes `sampleIndex`. The buffer is
//! preallocated and NaN-padded after the run: the run is where `time` is a number. The second
//! pair is the applied voltages in the course build and the wheel-speed references in the
//! yaw-controller build; [`guess_layout`] tells them apart where the values allow, and the
//! layout used is always said.

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use protocol::legacy::Layout;

use super::{RecordError, Recorder};
use crate::link::Inbound;

/// Why a MAT file could not be read: one sentence, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum MatError {
    #[error("cannot read {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path} is not a MATLAB MAT-file (it does not begin with \"MATLAB 5.0 MAT-file\")")]
    NotMat { path: PathBuf },
    #[error(
        "{path} is a MATLAB v7.3 (HDF5) file, which the station cannot read: in MATLAB, load it and save it as v7 \
         with save('{name}', 'data', '-v7')"
    )]
    V73 { path: PathBuf, name: String },
    #[error("{path} is damaged or cut short, so it cannot be read ({reason})")]
    Damaged { path: PathBuf, reason: String },
    #[error("{path} holds no DataLogTest recording: no struct with its fields time and signals (it has: {found})")]
    NoData { path: PathBuf, found: String },
    #[error("{path}: variable {variable} is not laid out as DataLogTest saves it: {reason}")]
    Shape { path: PathBuf, variable: String, reason: String },
    #[error("{path}: --layout {layout} does not fit a MAT file, which holds four rows (w1,w2 then the second pair)")]
    Layout { path: PathBuf, layout: String },
}

/// One run of a MAT file: the valid (not NaN-padded) samples.
#[derive(Debug, Clone, PartialEq)]
pub struct MatRun {
    /// The struct's name: `data`, `data_NN`, or any other (`data_02_FB`).
    pub variable: String,
    pub t_s: Vec<f64>,
    /// `sampleIndex` where the file has it, else 1, 2, 3, …
    pub seq: Vec<u32>,
    /// Cell 1: the wheel speeds, rad/s (index 0 = motor 1).
    pub speed_rad_s: [Vec<f64>; 2],
    /// Cell 2: the second pair, as logged.
    pub second: [Vec<f64>; 2],
}

/// Whether `path` begins as a MAT file does (v5/v7 or v7.3).
pub fn is_mat(path: &Path) -> bool {
    let mut head = [0u8; 10];
    std::fs::File::open(path).and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head)).is_ok()
        && (head == *b"MATLAB 5.0" || head == *b"MATLAB 7.3")
}

/// Named `.mat`: what the user means it to be, whatever it holds.
pub fn named_mat(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("mat"))
}

/// To be read as a MATLAB file: it begins as one, or is named as one (and then, if it is not
/// one, says so in those words rather than as a bad CSV or MCAP).
pub fn meant_as_mat(path: &Path) -> bool {
    is_mat(path) || named_mat(path)
}

/// No lab recording comes near this (100 000 samples × 5 rows of doubles is 4 MB).
const MAX_FILE_BYTES: u64 = 512 * 1024 * 1024;

/// Every run in `path`, in the order of their names.
pub fn read_runs(path: &Path) -> Result<Vec<MatRun>, MatError> {
    let io = |source| MatError::Io { path: path.to_owned(), source };
    let len = std::fs::metadata(path).map_err(io)?.len();
    if len > MAX_FILE_BYTES {
        return Err(MatError::Damaged { path: path.to_owned(), reason: format!("{len} bytes is not a lab recording") });
    }
    let mut bytes = std::fs::read(path).map_err(io)?;
    if bytes.starts_with(b"MATLAB 7.3") {
        let name = path.file_name().map_or_else(|| "run.mat".into(), |n| n.to_string_lossy().into_owned());
        return Err(MatError::V73 { path: path.to_owned(), name });
    }
    if !bytes.starts_with(b"MATLAB 5.0 MAT-file") {
        return Err(MatError::NotMat { path: path.to_owned() });
    }
    if bytes.len() < 128 {
        return Err(MatError::Damaged { path: path.to_owned(), reason: "it ends inside its header".into() });
    }
    normalise_header_text(&mut bytes);
    let file = parse(&bytes).map_err(|reason| MatError::Damaged { path: path.to_owned(), reason })?;
    // A run is a struct with DataLogTest's fields, whatever it is called: the lab renamed them
    // (`data_02_FB`), and a variable of another kind in the file is not a run.
    let mut names: Vec<&String> = file.iter().filter(|(_, v)| is_run(v)).map(|(k, _)| k).collect();
    names.sort();
    if names.is_empty() {
        let found: Vec<&str> = file.iter().map(|(k, _)| k.as_str()).collect();
        let found = if found.is_empty() { "nothing".to_owned() } else { found.join(", ") };
        return Err(MatError::NoData { path: path.to_owned(), found });
    }
    names
        .into_iter()
        .map(|name| {
            let var = file
                .iter()
                .find(|(k, _)| *k == name)
                .map(|(_, v)| v)
                .ok_or_else(|| MatError::NoData { path: path.to_owned(), found: name.clone() })?;
            run_of(var, name).map_err(|reason| MatError::Shape {
                path: path.to_owned(),
                variable: name.clone(),
                reason,
            })
        })
        .collect()
}

/// Whether a variable is laid out as DataLogTest saves a run: a struct with `time` and
/// `signals` (its shape is checked when it is read, and said if wrong).
fn is_run(var: &matrw::MatVariable) -> bool {
    var.fieldnames().is_some_and(|f| ["time", "signals"].iter().all(|need| f.iter().any(|x| x == need)))
}

/// MATLAB writes `MATLAB 5.0 MAT-file, Platform: …`; SciPy and Octave leave out the comma.
/// The text is free-form by the format's own definition, but `matrw` matches it with the
/// comma: give it MATLAB's wording.
fn normalise_header_text(bytes: &mut [u8]) {
    const MATLAB: &[u8] = b"MATLAB 5.0 MAT-file, ";
    if bytes.len() >= 116 && bytes[19] != b',' {
        let mut text = MATLAB.to_vec();
        text.extend_from_slice(&bytes[20..116]);
        bytes[..116].copy_from_slice(&text[..116]);
    }
}

/// A value past the ±6 V clamp by more than a logged float's rounding: only a PI command
/// (before the clamp) reaches it, never an applied voltage.
const BEYOND_CLAMP_V: f64 = protocol::MAX_VOLTAGE_V as f64 + 0.05;

/// `matrw` unwraps some errors on damaged input (an incomplete deflate stream panics): a
/// damaged file must give an error, not end the station. The panic is caught here; whether its
/// message also reaches stderr is the program's choice ([`quiet_reader_panics`]).
fn parse(bytes: &[u8]) -> Result<matrw::MatFile, String> {
    QUIET.with(|q| q.set(true));
    let got = std::panic::catch_unwind(|| matrw::load_matfile_from_u8(bytes));
    QUIET.with(|q| q.set(false));
    match got {
        Ok(Ok(file)) => Ok(file),
        Ok(Err(e)) => Err(in_words(&e.to_string())),
        Err(panic) => Err(panic
            .downcast_ref::<String>()
            .map(|s| in_words(s))
            .or_else(|| panic.downcast_ref::<&str>().map(|s| in_words(s)))
            .unwrap_or_else(|| "the reader gave up".into())),
    }
}

/// The reader's complaint in the user's words: its own text is a backtrace or a Rust panic.
fn in_words(s: &str) -> String {
    if s.contains("UnexpectedEof") || s.contains("incomplete") || s.contains("end of file") {
        "it ends before its data does".into()
    } else {
        "its contents do not parse as MAT data".into()
    }
}

thread_local! {
    static QUIET: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// For a program (not a library) to call at its start: installs, once, a panic hook that says
/// nothing for a panic caught inside the MAT reader on its thread (a damaged file, reported as
/// an error naming it) and hands every other panic to the hook that was there before. The
/// library never changes the process' panic hook by itself.
pub fn quiet_reader_panics() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(std::cell::Cell::get) {
                previous(info);
            }
        }));
    });
}

/// The valid samples of one `data` struct.
fn run_of(var: &matrw::MatVariable, name: &str) -> Result<MatRun, String> {
    let fields = var.fieldnames().ok_or("it is not a struct")?;
    for need in ["time", "signals"] {
        if !fields.iter().any(|f| f == need) {
            return Err(format!("it has no field {need} (it has {})", fields.join(", ")));
        }
    }
    let time = var["time"].to_vec_f64().ok_or("time is not an array of doubles")?;
    let signals = &var["signals"];
    let rows = |i: usize| -> Result<[Vec<f64>; 2], String> {
        let cell = &signals[i];
        let dim = cell.dim();
        let v = cell.to_vec_f64().ok_or_else(|| format!("signals{{{}}} is not an array of doubles", i + 1))?;
        if dim.first() != Some(&2) || v.len() != 2 * time.len() {
            return Err(format!(
                "signals{{{}}} is {} where 2×{} was expected (two rows, one per motor)",
                i + 1,
                dim.iter().map(usize::to_string).collect::<Vec<_>>().join("×"),
                time.len()
            ));
        }
        // Column-major, as MATLAB stores it: row 1 is every other value from the first.
        Ok([v.iter().step_by(2).copied().collect(), v.iter().skip(1).step_by(2).copied().collect()])
    };
    if signals.dim().iter().product::<usize>() < 2 {
        return Err("signals is not a 2×1 cell (the speeds, then the second pair)".into());
    }
    let (speed, second) = (rows(0)?, rows(1)?);
    let index = var["sampleIndex"].to_vec_f64().filter(|s| s.len() == time.len());
    let keep: Vec<usize> = (0..time.len()).filter(|&k| time[k].is_finite()).collect();
    if keep.is_empty() {
        return Err("time holds no number: the run is empty".into());
    }
    if let Some(k) = keep.windows(2).position(|w| time[w[1]] <= time[w[0]]) {
        return Err(format!("time does not increase after sample {}", keep[k] + 1));
    }
    let pick = |v: &Vec<f64>| keep.iter().map(|&k| v[k]).collect::<Vec<f64>>();
    Ok(MatRun {
        variable: name.to_owned(),
        t_s: pick(&time),
        seq: keep
            .iter()
            .map(|&k| {
                index.as_ref().map(|s| s[k]).filter(|s| s.is_finite() && *s >= 0.0).map_or(k as u32 + 1, |s| s as u32)
            })
            .collect(),
        speed_rad_s: [pick(&speed[0]), pick(&speed[1])],
        second: [pick(&second[0]), pick(&second[1])],
    })
}

/// The course stream's layout, `w1,w2,u1,u2`.
pub fn voltages() -> Layout {
    Layout::course()
}

/// The yaw-controller build's layout, `w1,w2,r1,r2`.
pub fn references() -> Layout {
    "w1,w2,r1,r2".parse().unwrap_or_default()
}

/// The PI-tuning builds' layout, `w1,w2,c1,c2`: the PI command before the clamp. The
/// applied voltage is then the command clamped to ±6 V (the store derives it), so the window
/// and `analyze` both plot and fit what the motor got, from this one reading of the file.
pub fn commands() -> Layout {
    "w1,w2,c1,c2".parse().unwrap_or_default()
}

/// A change of less than this is no change (a reference is written once and held).
const SAME: f64 = 1e-9;

/// Which layout the second pair follows, and why: references are held steps the speeds
/// follow; voltages move with the controller on nearly every sample (or, in open-loop steps,
/// are held but the speeds do not follow them). Where the values cannot tell, the course
/// layout, and the reason says so.
pub fn guess_layout(run: &MatRun) -> (Layout, String) {
    let n = run.t_s.len();
    let x = &run.second;
    if n < 20 {
        return (voltages(), format!("{n} samples are too few to tell voltages from references: assumed voltages"));
    }
    let changes = |v: &[f64]| v.windows(2).filter(|w| (w[1] - w[0]).abs() > SAME).count() as f64 / (n - 1) as f64;
    let changing = changes(&x[0]).max(changes(&x[1]));
    let peak = x.iter().flatten().filter(|v| v.is_finite()).fold(0.0f64, |a, v| a.max(v.abs()));
    if peak == 0.0 {
        return (voltages(), "the second pair is zero throughout, which cannot tell voltages from references: assumed voltages (give --layout to say)".into());
    }
    if let Some(why) = line_byte(run) {
        return (speeds_only(), why);
    }
    if changing > 0.05
        && let Some(why) = steering(run, changing)
    {
        return (references(), why);
    }
    if changing > 0.05 {
        let share = 100.0 * changing;
        if peak > BEYOND_CLAMP_V {
            return (
                commands(),
                format!(
                    "the second pair changes on {share:.0} % of the samples, as a controller's output does, and reaches \
                     {peak:.1} V: the PI command before the ±6 V clamp, commands c1,c2; the voltage is that command \
                     clamped to ±6 V, what the motor got"
                ),
            );
        }
        return (
            voltages(),
            format!(
                "the second pair changes on {share:.0} % of the samples, as a controller's output does: voltages u1,u2"
            ),
        );
    }
    let miss = tracking_miss(run);
    if peak > BEYOND_CLAMP_V || miss < 0.1 {
        let why = if miss < 0.1 {
            format!("the speeds settle on it (within {:.0} % over each hold's second half)", 100.0 * miss)
        } else {
            format!("it reaches {peak:.1}, which no applied voltage does")
        };
        (references(), format!("the second pair is held steps and {why}: references r1,r2"))
    } else {
        (
            voltages(),
            format!(
                "the second pair is held steps the speeds do not settle on, as they would on references (read as rad/s, \
                 the speeds end {:.0} % away from them): open-loop voltage steps u1,u2",
                100.0 * miss
            ),
        )
    }
}

/// The speeds alone, `w1,w2,_,_`: for a second pair this station does not show yet.
pub fn speeds_only() -> Layout {
    "w1,w2,_,_".parse().unwrap_or_default()
}

/// The line sensor's byte, if that is what the second pair holds: nearly all whole numbers
/// 0..=255 (a few stray values are tolerated: the lab's own file has some) whose lit bits sit
/// side by side, as photodiodes over a line do. Said, with what is done about it.
fn line_byte(run: &MatRun) -> Option<String> {
    let bytes: Vec<u32> = run.second.iter().flatten().filter(|v| v.is_finite()).filter_map(|&v| as_byte(v)).collect();
    let finite = run.second.iter().flatten().filter(|v| v.is_finite()).count();
    // Nearly every value a byte, and many of them lit (a pair of zeros is not a sensor).
    let lit: Vec<u32> = bytes.iter().copied().filter(|&b| b != 0).collect();
    if finite == 0 || bytes.len() * 100 < finite * 95 || lit.len() * 10 < finite {
        return None;
    }
    // Adjacent photodiodes over a line: one run of set bits (allowing one stray bit).
    let contiguous = lit.iter().filter(|&&b| bit_runs(b) == 1).count();
    if contiguous * 10 < lit.len() * 8 {
        return None;
    }
    let mut seen: Vec<u32> = lit.clone();
    seen.sort_unstable();
    seen.dedup();
    // A line moves under the sensor: several patterns, some past what a voltage reaches
    // (a motor held at the 6 V clamp logs a steady 6, which is no sensor).
    if seen.len() < 3 || seen.iter().all(|&b| f64::from(b) <= BEYOND_CLAMP_V) {
        return None;
    }
    let shown: Vec<String> = seen.iter().take(8).map(u32::to_string).collect();
    Some(format!(
        "the second pair holds bytes whose lit bits sit side by side ({}{}), as the 8-photodiode line sensor \
         gives them: the line byte, read as the line follower's ticks (the yaw error is the lab's esl of it; the \
         yaw command, which needs the K the robot ran, is not in the file) beside the speeds w1,w2",
        shown.join(", "),
        if seen.len() > 8 { ", …" } else { "" }
    ))
}

/// `v` as a byte: a whole number 0..=255.
fn as_byte(v: f64) -> Option<u32> {
    (v.fract() == 0.0 && (0.0..=255.0).contains(&v)).then_some(v as u32)
}

/// How many separate runs of set bits `b` has.
fn bit_runs(b: u32) -> u32 {
    (b & !(b << 1)).count_ones()
}

/// References a yaw controller wrote, if that is what a pair that moves on many samples is:
/// its two values always add up to the same speed (twice the base speed) while they part to
/// steer, and the wheel speeds follow them. A PI's two outputs never keep one sum.
fn steering(run: &MatRun, changing: f64) -> Option<String> {
    let sums: Vec<f64> =
        run.second[0].iter().zip(&run.second[1]).map(|(a, b)| a + b).filter(|s| s.is_finite()).collect();
    if sums.len() < 20 {
        return None;
    }
    let mean = sums.iter().sum::<f64>() / sums.len() as f64;
    let sd = (sums.iter().map(|s| (s - mean) * (s - mean)).sum::<f64>() / sums.len() as f64).sqrt();
    if mean.abs() < 0.5 || sd > 0.01 * mean.abs() {
        return None;
    }
    let miss = follow_miss(run);
    (miss < 0.5).then(|| {
        format!(
            "the second pair changes on {:.0} % of the samples, yet its two values always add up to {mean:.2} \
             (twice a base speed of {:.2} rad/s) while they part to steer, and the speeds follow them (within {:.0} \
             %): a yaw controller's wheel-speed references r1,r2",
            100.0 * changing,
            mean / 2.0,
            100.0 * miss
        )
    })
}

/// Sample by sample: mean |speed − value| / mean |value| over both motors.
fn follow_miss(run: &MatRun) -> f64 {
    let (mut err, mut size) = (0.0, 0.0);
    for m in 0..2 {
        for (w, x) in run.speed_rad_s[m].iter().zip(&run.second[m]) {
            if w.is_finite() && x.is_finite() {
                err += (w - x).abs();
                size += x.abs();
            }
        }
    }
    if size > 0.0 { err / size } else { f64::INFINITY }
}

/// Over the second half of every hold of a nonzero value: mean |speed − value| / mean |value|.
fn tracking_miss(run: &MatRun) -> f64 {
    let (mut err, mut size) = (0.0, 0.0);
    for m in 0..2 {
        let (x, w) = (&run.second[m], &run.speed_rad_s[m]);
        let mut start = 0;
        for k in 1..=x.len() {
            if k == x.len() || (x[k] - x[k - 1]).abs() > SAME {
                for j in (start + (k - start) / 2)..k {
                    if x[j] != 0.0 && x[j].is_finite() && w[j].is_finite() {
                        err += (w[j] - x[j]).abs();
                        size += x[j].abs();
                    }
                }
                start = k;
            }
        }
    }
    if size > 0.0 { err / size } else { f64::INFINITY }
}

/// A run as a recording: the station's MCAP, in memory, with a metadata record `import`
/// saying where it came from and which layout was used. Returns the bytes and that note.
pub fn to_mcap(path: &Path, run: &MatRun, layout: Option<&Layout>) -> Result<(Vec<u8>, String), MatError> {
    let (layout, reason) = match layout {
        Some(l) => (l.clone(), "as given (--layout)".to_owned()),
        None => guess_layout(run),
    };
    if layout.fields().len() != 4 {
        return Err(MatError::Layout { path: path.to_owned(), layout: layout.to_string() });
    }
    let note = format!("{} ({}): layout {layout}, {reason}", path.display(), run.variable);
    // Line ticks from the second pair where it is the line byte (guessed so, or `w1,w2,_,_`
    // given for a file whose second pair is one).
    let line_ticks = line_byte(run).is_some() && layout == speeds_only();
    let mut session = BTreeMap::new();
    session.insert("protocol_version".to_owned(), "none (imported)".to_owned());
    session.insert("station_version".to_owned(), env!("CARGO_PKG_VERSION").to_owned());
    session.insert("source".to_owned(), format!("MATLAB file {} (variable {})", path.display(), run.variable));
    session.insert("layout".to_owned(), format!("legacy {layout}"));
    // The lab names its runs by the driver's mode (`…FC…`, `…FB…`): the import keeps it, so
    // the recording says it even renamed.
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    if let Some(mode) = crate::recorded::drive_mode_of_name(&name) {
        session.insert(crate::recorded::DriveMode::METADATA_KEY.to_owned(), mode.name().to_owned());
    }
    let write = |e: RecordError| MatError::Damaged { path: path.to_owned(), reason: e.to_string() };
    let mut rec = Recorder::with_metadata(Cursor::new(Vec::new()), true, session).map_err(write)?;
    let mut entries = BTreeMap::new();
    entries.insert("source_file".to_owned(), path.display().to_string());
    entries.insert("variable".to_owned(), run.variable.clone());
    entries.insert("layout".to_owned(), layout.to_string());
    entries.insert("layout_reason".to_owned(), reason);
    entries.insert("samples".to_owned(), run.t_s.len().to_string());
    entries.insert(
        "log_time".to_owned(),
        "the run's own clock (its time column, from 0 s): the MAT file holds no wall-clock time".to_owned(),
    );
    rec.record_station(&crate::recorded::StationRecord::Metadata { name: "import".into(), entries }).map_err(write)?;
    let mut body = [0u8; 16];
    for k in 0..run.t_s.len() {
        let values = [run.speed_rad_s[0][k], run.speed_rad_s[1][k], run.second[0][k], run.second[1][k]];
        for (chunk, v) in body.chunks_exact_mut(4).zip(values) {
            chunk.copy_from_slice(&(v as f32).to_le_bytes());
        }
        let Ok(sample) = layout.parse_body(&body) else { continue };
        let t_us = (run.t_s[k] * 1e6).round().max(0.0) as u64;
        // The file has no wall-clock time: messages are logged on the run's own clock (its
        // time column, from 0), and the metadata says so.
        let event =
            Inbound::at(t_us * 1000, crate::link::Event::Legacy { seq: run.seq[k], t_us, sample: Box::new(sample) });
        rec.record(&event).map_err(write)?;
        // The lab's line byte, as the line follower's tick: the yaw error is the lab's esl of
        // it; the command needs the K the robot ran, which the file does not hold.
        if line_ticks && let Some(byte) = as_byte(run.second[1][k]).or_else(|| as_byte(run.second[0][k])) {
            let byte = u8::try_from(byte).unwrap_or(0);
            let tick = protocol::LineSample {
                seq: run.seq[k],
                line: byte,
                yaw_error: crate::line::yaw_error(byte),
                yaw_command: f32::NAN,
            };
            let event = Inbound::at(t_us * 1000, crate::link::Event::Uplink(protocol::Uplink::Line(tick)));
            rec.record(&event).map_err(write)?;
        }
    }
    rec.finish_into().map(|c| (c.into_inner(), note)).map_err(write)
}

/// One run converted by [`import`].
#[derive(Debug, Clone, PartialEq)]
pub struct Imported {
    pub from: PathBuf,
    pub variable: String,
    pub to: PathBuf,
    pub samples: usize,
    /// Which layout was read, and why.
    pub note: String,
}

/// Why a conversion failed, beyond the file's own trouble.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error(transparent)]
    Mat(#[from] MatError),
    #[error("{out} is one file but {runs} runs were given: name a folder with --out")]
    OutIsAFile { out: PathBuf, runs: usize },
    #[error("cannot write {path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
}

/// Converts every run of `files` into the station's MCAP: into the folder `out` (one
/// `STEM.mcap` per file, `STEM_data_NN.mcap` where a file holds several runs), or into `out`
/// itself when it ends in `.mcap` and there is one run. One result per run (or per file that
/// could not be read), so a batch goes on past a bad file; an `Err` when nothing can be
/// written at all.
#[allow(clippy::type_complexity)]
pub fn import(
    files: &[PathBuf],
    out: &Path,
    layout: Option<&Layout>,
) -> Result<Vec<Result<Imported, ImportError>>, ImportError> {
    let read: Vec<(PathBuf, Result<Vec<MatRun>, MatError>)> = files.iter().map(|f| (f.clone(), read_runs(f))).collect();
    let runs: usize = read.iter().map(|(_, r)| r.as_ref().map_or(0, Vec::len)).sum();
    let one_file = out.extension().is_some_and(|e| e.eq_ignore_ascii_case("mcap"));
    if one_file && runs > 1 {
        return Err(ImportError::OutIsAFile { out: out.to_owned(), runs });
    }
    if !one_file {
        std::fs::create_dir_all(out).map_err(|source| ImportError::Write { path: out.to_owned(), source })?;
    }
    let mut results = Vec::new();
    for (path, got) in read {
        let list = match got {
            Ok(list) => list,
            Err(e) => {
                results.push(Err(e.into()));
                continue;
            }
        };
        let several = list.len() > 1;
        for run in &list {
            let to = if one_file {
                out.to_owned()
            } else {
                let stem = path.file_stem().map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned());
                let name = if several { format!("{stem}_{}.mcap", run.variable) } else { format!("{stem}.mcap") };
                out.join(name)
            };
            results.push(to_mcap(&path, run, layout).map_err(ImportError::from).and_then(|(bytes, note)| {
                std::fs::write(&to, bytes).map_err(|source| ImportError::Write { path: to.clone(), source })?;
                Ok(Imported { from: path.clone(), variable: run.variable.clone(), to, samples: run.t_s.len(), note })
            }));
        }
    }
    Ok(results)
}

#[cfg(test)]
mod tests;
