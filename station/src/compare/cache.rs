//! A recording's decoded columns kept beside it, so a comparison reads an hour-long MCAP in
//! milliseconds the second time rather than decoding its JSON again (most of a second each).
//!
//! The cache is `.groundstation-cache/NAME.cols` in the recording's folder: a short header
//! (JSON: the recording's size and modification time, the column lengths, what is not a
//! column) and the columns as little-endian numbers (time as f64; the traces as f32, which is
//! what the recording holds). It is never the only copy of anything: one that does not match
//! its recording's size and time, or does not read whole, is passed over and written anew, and a
//! folder the station may not write to is read from the recordings every time.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::Input;
use crate::store::LineSeries;

/// The cache's folder, in the recordings' folder.
pub const CACHE_DIR: &str = ".groundstation-cache";
const MAGIC: &[u8; 8] = b"GSCOLS01";
/// A header longer than this is not one of ours.
const MAX_HEADER: u32 = 1 << 20;

#[derive(Debug, Serialize, Deserialize, PartialEq)]
struct Header {
    source_len: u64,
    source_modified_ns: u64,
    samples: usize,
    line_ticks: usize,
    command: [bool; 2],
    gains: Option<([f32; 2], [f32; 2], bool)>,
    gain_changes_t_s: [Vec<f64>; 2],
    segments: Vec<(String, f64)>,
    lap_marks: Vec<f64>,
    note: Option<String>,
}

/// Where `recording`'s cache lives.
pub fn path_for(recording: &Path) -> Option<PathBuf> {
    let name = recording.file_name()?;
    let mut file = name.to_owned();
    file.push(".cols");
    Some(recording.parent().unwrap_or(Path::new(".")).join(CACHE_DIR).join(file))
}

/// The recording's size and modification time (ns since the epoch): what a cache must match.
fn stamp(recording: &Path) -> Option<(u64, u64)> {
    let meta = std::fs::metadata(recording).ok()?;
    let ns = meta.modified().ok()?.duration_since(std::time::UNIX_EPOCH).ok()?.as_nanos();
    Some((meta.len(), u64::try_from(ns).ok()?))
}

/// The recording's columns from its cache, if one matches it and reads whole.
pub fn load(recording: &Path) -> Option<Input> {
    let (len, modified) = stamp(recording)?;
    let mut bytes = Vec::new();
    std::fs::File::open(path_for(recording)?).ok()?.read_to_end(&mut bytes).ok()?;
    let rest = bytes.strip_prefix(MAGIC)?;
    let (n, rest) = rest.split_first_chunk::<4>()?;
    let n = u32::from_le_bytes(*n);
    if n > MAX_HEADER {
        return None;
    }
    let (head, body) = rest.split_at_checked(n as usize)?;
    let h: Header = serde_json::from_slice(head).ok()?;
    if (h.source_len, h.source_modified_ns) != (len, modified) {
        return None;
    }
    let (s, m) = (h.samples, h.line_ticks);
    let traces = 6 + h.command.iter().filter(|c| **c).count();
    let want = s.checked_mul(8 + 4 * traces)?.checked_add(m.checked_mul(8 + 1 + 4 + 4)?)?;
    if body.len() != want {
        return None;
    }
    let mut r = Columns(body);
    let t_s = r.f64s(s);
    let mut wide = || r.f32s(s).into_iter().map(f64::from).collect::<Vec<f64>>();
    let speed = [wide(), wide()];
    let reference = [wide(), wide()];
    let voltage = [wide(), wide()];
    let command = h.command.map(|on| on.then(&mut wide));
    let line = LineSeries { t_s: r.f64s(m), line: r.bytes(m).to_vec(), yaw_error: r.f32s(m), yaw_command: r.f32s(m) };
    Some(Input {
        file: recording.to_owned(),
        t_s,
        speed_rad_s: speed,
        reference_rad_s: reference,
        voltage_v: voltage,
        command_v: command,
        gains: h.gains,
        gain_changes_t_s: h.gain_changes_t_s,
        segments: h.segments,
        line,
        lap_marks: h.lap_marks,
        note: h.note,
        // Read beside the cache: it is the recording's metadata, or its name.
        drive_mode: None,
    })
}

/// The body of a cache, read column by column (its length checked against the header first).
struct Columns<'a>(&'a [u8]);

impl<'a> Columns<'a> {
    fn bytes(&mut self, n: usize) -> &'a [u8] {
        let (a, b) = self.0.split_at(n.min(self.0.len()));
        self.0 = b;
        a
    }

    fn f64s(&mut self, n: usize) -> Vec<f64> {
        self.bytes(8 * n).chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap_or_default())).collect()
    }

    fn f32s(&mut self, n: usize) -> Vec<f32> {
        self.bytes(4 * n).chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap_or_default())).collect()
    }
}

/// Keeps `input`'s columns beside `recording` (written whole to a temporary file, then moved
/// into place). A folder the station may not write to keeps none: `false`.
pub fn store(recording: &Path, input: &Input) -> bool {
    write(recording, input).is_some()
}

fn write(recording: &Path, input: &Input) -> Option<()> {
    let (source_len, source_modified_ns) = stamp(recording)?;
    let s = input.t_s.len();
    let columns = [&input.speed_rad_s, &input.reference_rad_s, &input.voltage_v];
    if columns.iter().flat_map(|c| c.iter()).any(|c| c.len() != s)
        || input.command_v.iter().flatten().any(|c| c.len() != s)
    {
        return None;
    }
    let line = &input.line;
    let m = line.t_s.len();
    if line.line.len() != m || line.yaw_error.len() != m || line.yaw_command.len() != m {
        return None;
    }
    let header = Header {
        source_len,
        source_modified_ns,
        samples: s,
        line_ticks: m,
        command: input.command_v.each_ref().map(Option::is_some),
        gains: input.gains,
        gain_changes_t_s: input.gain_changes_t_s.clone(),
        segments: input.segments.clone(),
        lap_marks: input.lap_marks.clone(),
        note: input.note.clone(),
    };
    let head = serde_json::to_vec(&header).ok()?;
    let mut out = Vec::with_capacity(16 + head.len() + s * 40 + m * 17);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&u32::try_from(head.len()).ok()?.to_le_bytes());
    out.extend_from_slice(&head);
    out.extend(input.t_s.iter().flat_map(|x| x.to_le_bytes()));
    let narrow = |xs: &[f64]| xs.iter().flat_map(|x| (*x as f32).to_le_bytes()).collect::<Vec<u8>>();
    for c in columns {
        out.extend(narrow(&c[0]));
        out.extend(narrow(&c[1]));
    }
    for c in input.command_v.iter().flatten() {
        out.extend(narrow(c));
    }
    out.extend(line.t_s.iter().flat_map(|x| x.to_le_bytes()));
    out.extend_from_slice(&line.line);
    out.extend(line.yaw_error.iter().flat_map(|x| x.to_le_bytes()));
    out.extend(line.yaw_command.iter().flat_map(|x| x.to_le_bytes()));
    let path = path_for(recording)?;
    std::fs::create_dir_all(path.parent()?).ok()?;
    let tmp = path.with_extension(format!("cols.{}.tmp", std::process::id()));
    let written = std::fs::File::create(&tmp).and_then(|mut f| f.write_all(&out));
    if written.is_err() || std::fs::rename(&tmp, &path).is_err() {
        let _ = std::fs::remove_file(&tmp);
        return None;
    }
    Some(())
}
