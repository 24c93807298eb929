//! A session as one CSV row per sample, for spreadsheets, MATLAB and pandas.

use std::io::Write;

use crate::store::{Signal, Store};
use crate::table::{cell_f32, write_rows};

/// The export's columns: time, seq, then [`Signal::ALL`] (speed, reference, voltage, command;
/// motor 1 first).
pub const COLUMNS: [&str; 10] = [
    "t_s",
    "seq",
    "speed1_rad_s",
    "speed2_rad_s",
    "reference1_rad_s",
    "reference2_rad_s",
    "voltage1_v",
    "voltage2_v",
    "command1_v",
    "command2_v",
];

/// Writes every sample in `store`; `progress` hears the rows written every 10 000. Returns the
/// number of rows. The course stream's signals of the student's own follow the built-in
/// columns, each headed `name[unit]` as its layout names it, empty where missing.
pub fn csv<W: Write>(store: &Store, out: W, progress: impl FnMut(usize)) -> Result<usize, csv::Error> {
    let s = &store.series;
    let user = &store.user;
    let user_headers: Vec<String> = user.names.iter().map(|(name, unit)| format!("{name}[{unit}]")).collect();
    let mut headers: Vec<&str> = COLUMNS.to_vec();
    headers.extend(user_headers.iter().map(String::as_str));
    let rows = (0..s.len()).map(|i| {
        let mut row = Vec::with_capacity(headers.len());
        row.push(format!("{:.6}", s.t_s[i]));
        row.push(s.seq[i].to_string());
        row.extend(Signal::ALL.iter().map(|&c| cell_f32(s.trace(c).values()[i])));
        for k in 0..user.names.len() {
            row.push(cell_f32(user.trace(k).and_then(|t| t.values().get(i).copied()).unwrap_or(f32::NAN)));
        }
        row
    });
    write_rows(out, &headers, rows, progress)
}
