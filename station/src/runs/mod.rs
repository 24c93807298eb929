//! The runs in a recordings folder, in one list: every MCAP, MATLAB and CSV file with what it
//! holds (when, how long, from what, which plan and gains, which references it reached, its
//! laps), read once and kept in an index beside the recordings. The index is a cache and
//! never the only copy of anything: it is rebuilt for every file whose size or time changed,
//! and deleting it loses nothing. A damaged or foreign file is listed with the reason it
//! cannot be read; it never stops the listing.

mod index;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use index::{INDEX_NAME, IndexNote};

/// What a run is, from its file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunEntry {
    /// The file name, in the folder listed.
    pub file: String,
    /// `mcap`, `mat` or `csv`, by content.
    pub format: String,
    /// Why the file cannot be read; the other fields are then empty.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unreadable: Option<String>,
    /// The first message's time (UTC, RFC 3339); `None` for a file without a clock of its own
    /// (the lab's MAT files, CSV).
    pub start: Option<String>,
    pub duration_s: f64,
    /// `live`, `simulated` or `imported`.
    pub source: String,
    /// What the recording says it came from (`serial /dev/ttyACM0`, `simulated robot …`).
    pub source_detail: Option<String>,
    pub firmware: Option<String>,
    pub protocol: Option<u16>,
    /// The experiment's plan and motor, where one ran.
    pub plan: Option<String>,
    pub plan_motor: Option<String>,
    /// The gains the robot reported last: kp, ki per motor, and anti-windup.
    pub gains: Option<Gains>,
    /// Per motor (index 0 = motor 1), the references held a second or more, in order.
    pub references_rad_s: [Vec<f32>; 2],
    /// Lap marks and line-sensor ticks: where laps can be timed.
    pub lap_marks: usize,
    pub line_ticks: usize,
    /// Forward&Coast or Forward&Brake where the run's name says (the lab's `…FB_WINDUP`,
    /// `…_coast`); the wire does not carry the mode yet, so nothing else can.
    pub drive_mode: Option<String>,
    /// What an analysis recorded in the run found, per motor (`motor 1: dead_zone (…); …`).
    #[serde(default)]
    pub findings: Vec<String>,
    pub note: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    pub kp: [f32; 2],
    pub ki: [f32; 2],
    pub anti_windup: bool,
}

/// The listing of a folder: its runs, by file name, and what became of the index.
#[derive(Debug, Clone, Serialize)]
pub struct Listing {
    pub dir: PathBuf,
    pub runs: Vec<RunEntry>,
    pub index: IndexNote,
}

/// Why a folder cannot be listed at all (a missing folder, a file given for one).
#[derive(Debug, thiserror::Error)]
pub enum ListError {
    #[error("{}: not a folder of recordings ({source})", dir.display())]
    NotAFolder { dir: PathBuf, source: std::io::Error },
}

/// Whether `path` is a run by its name: `.mcap`, `.mat`, `.csv`.
pub fn is_run_file(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| ["mcap", "mat", "csv"].iter().any(|x| e.eq_ignore_ascii_case(x)))
}

/// The references of `r` held for at least a second, in order, each once per hold.
fn held_references(t: &[f64], r: &[f64]) -> Vec<f32> {
    let mut out: Vec<f32> = Vec::new();
    let mut start = 0;
    for k in 1..=r.len().min(t.len()) {
        if k < r.len() && (r[k] == r[start] || r[k].is_nan() && r[start].is_nan()) {
            continue;
        }
        if r[start].is_finite() && t[k - 1] - t[start] >= 1.0 && out.last() != Some(&(r[start] as f32)) {
            out.push(r[start] as f32);
        }
        start = k;
    }
    out
}

pub use crate::recorded::drive_mode_of_name;

/// Reads one run's entry; a file that cannot be read gets its reason.
pub fn entry_of(path: &Path) -> RunEntry {
    let file = path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned());
    let mcap = crate::record::read::starts_with_magic(path);
    let mat = !mcap && crate::record::mat::meant_as_mat(path);
    let format = if mcap {
        "mcap"
    } else if mat {
        "mat"
    } else {
        "csv"
    };
    let mut e = RunEntry {
        file: file.clone(),
        format: format.into(),
        unreadable: None,
        start: None,
        duration_s: 0.0,
        source: if mcap { "live" } else { "imported" }.into(),
        source_detail: None,
        firmware: None,
        protocol: None,
        plan: None,
        plan_motor: None,
        gains: None,
        references_rad_s: [Vec::new(), Vec::new()],
        lap_marks: 0,
        line_ticks: 0,
        drive_mode: crate::record::read::drive_mode_of_file(path).map(|m| m.label().to_owned()),
        findings: Vec::new(),
        note: None,
    };
    let run = match crate::analysis::load(path) {
        Ok(run) => run,
        Err(why) => {
            e.unreadable = Some(why.to_string());
            return e;
        }
    };
    e.duration_s = run.duration_s();
    e.gains = run.gains.map(|(kp, ki, anti_windup)| Gains { kp, ki, anti_windup });
    e.references_rad_s = [0, 1].map(|m| held_references(&run.t_s, &run.reference_rad_s[m]));
    e.lap_marks = run.lap_marks.len();
    e.line_ticks = run.line.t_s.len();
    e.note = run.note.clone();
    if mcap {
        if let Ok((info, store)) = crate::record::read::info(path) {
            e.start = info
                .start_ns
                .and_then(|ns| {
                    jiff::Timestamp::from_nanosecond(i128::from(ns)).ok().map(|t| t.round(jiff::Unit::Second).ok())?
                })
                .map(|t| t.to_string());
            e.firmware = store.robot.as_ref().map(|r| r.firmware.clone());
            e.protocol = store.robot.as_ref().map(|r| r.protocol);
        }
        if let Ok(meta) = crate::record::read::metadata_of(path) {
            let session = meta.get("groundstation");
            e.source_detail = session.and_then(|s| s.get("source")).cloned();
            if e.source_detail.as_deref().is_some_and(|s| s.contains("simulated") || s.starts_with("sim")) {
                e.source = "simulated".into();
            }
            if meta.contains_key("import") {
                e.source = "imported".into();
            }
            if let Some(x) = meta.get("experiment") {
                e.plan = x.get("plan").cloned();
                e.plan_motor = x.get("motor").cloned();
            }
            if let Some(a) = meta.get(crate::session::ANALYSIS_METADATA) {
                e.findings =
                    a.iter().map(|(motor, said)| format!("{}: {said}", motor.replace("motor", "motor "))).collect();
            }
            if let Some(r) = meta.get("robot") {
                e.firmware = e.firmware.or_else(|| r.get("firmware").cloned());
            }
        }
    }
    e
}

/// Lists `dir`: every run file, through the index beside it (rebuilt where files changed).
pub fn list(dir: &Path) -> Result<Listing, ListError> {
    let read = std::fs::read_dir(dir).map_err(|source| ListError::NotAFolder { dir: dir.to_owned(), source })?;
    let mut files: Vec<PathBuf> =
        read.filter_map(Result::ok).map(|e| e.path()).filter(|p| p.is_file() && is_run_file(p)).collect();
    files.sort();
    let (runs, index) = index::through(dir, &files);
    Ok(Listing { dir: dir.to_owned(), runs, index })
}

#[cfg(test)]
mod tests;
