//! CSV in and out with the `csv` crate, for the files students actually have: Excel's (a BOM,
//! `;` between cells and decimal commas in many locales, a `sep=;` first line, CRLF), MATLAB's
//! `writematrix`/`writetable`, pandas', quoted headers, and the station's own export.

use std::io::Write;

/// How a file separates cells and writes decimals.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dialect {
    pub delimiter: u8,
    /// `3,14` means 3.14: only possible when cells are not separated by commas.
    pub decimal_comma: bool,
}

/// A CSV with a header row naming the columns, then one row per sample. Cells stay text until
/// a column is asked for, so a comment column does not stop the numbers being read.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Header names, trimmed and lower-cased.
    pub names: Vec<String>,
    /// Each data row with the line it started on.
    rows: Vec<(u64, csv::StringRecord)>,
    pub dialect: Dialect,
}

impl Table {
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Column `c` as numbers, NaN where a row has no value.
    pub fn numbers(&self, c: usize) -> Result<Vec<f64>, TableError> {
        self.rows
            .iter()
            .map(|(line, record)| {
                let cell = record.get(c).unwrap_or_default();
                parse_cell(cell, self.dialect).ok_or_else(|| TableError::NotANumber {
                    line: *line,
                    column: self.names.get(c).cloned().unwrap_or_default(),
                    cell: cell.to_owned(),
                })
            })
            .collect()
    }
}

/// Why a CSV could not be read; `line` counts from 1 as an editor shows it.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    #[error("the file is empty")]
    Empty,
    #[error("line {line}: {source}")]
    Csv { line: u64, source: csv::Error },
    #[error("line {line}, column {column}: {cell:?} is not a number")]
    NotANumber { line: u64, column: String, cell: String },
}

impl TableError {
    pub fn line(&self) -> u64 {
        match self {
            TableError::Empty => 1,
            TableError::Csv { line, .. } | TableError::NotANumber { line, .. } => *line,
        }
    }
}

/// Cells that spreadsheets and MATLAB write for "no value".
const MISSING: [&str; 6] = ["", "nan", "na", "n/a", "#n/a", "null"];

/// Guesses the dialect from the header line: the separator that occurs most often outside
/// quotes (comma on a tie), or the one a `sep=X` line names.
pub fn sniff(text: &str) -> (Dialect, usize) {
    let mut lines = text.lines();
    let first = lines.next().unwrap_or_default();
    let (delimiter, skip) = match first.trim().strip_prefix("sep=").and_then(|s| s.bytes().next()) {
        Some(d) => (d, first.len() + 1),
        None => {
            let mut counts = [(b',', 0usize), (b';', 0), (b'\t', 0)];
            let mut quoted = false;
            for b in first.bytes() {
                if b == b'"' {
                    quoted = !quoted;
                } else if !quoted && let Some(c) = counts.iter_mut().find(|(d, _)| *d == b) {
                    c.1 += 1;
                }
            }
            let best = counts.iter().max_by_key(|(d, n)| (*n, *d == b',')).map_or(b',', |(d, _)| *d);
            (best, 0)
        }
    };
    (Dialect { delimiter, decimal_comma: delimiter != b',' }, skip.min(text.len()))
}

/// Reads a CSV, any dialect [`sniff`] recognises.
pub fn read(bytes: &[u8]) -> Result<Table, TableError> {
    let text = String::from_utf8_lossy(bytes);
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    if text.trim().is_empty() {
        return Err(TableError::Empty);
    }
    let (dialect, skip) = sniff(text);
    let line_offset = u64::from(skip > 0);
    let mut reader = csv::ReaderBuilder::new()
        .delimiter(dialect.delimiter)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(&text.as_bytes()[skip..]);
    let at = |pos: Option<&csv::Position>| pos.map_or(1, csv::Position::line) + line_offset;
    let names: Vec<String> = reader
        .headers()
        .map_err(|source| TableError::Csv { line: at(source.position()), source })?
        .iter()
        .map(|h| h.trim_matches('"').trim().to_ascii_lowercase())
        .collect();
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|source| TableError::Csv { line: at(source.position()), source })?;
        if record.iter().all(str::is_empty) {
            continue;
        }
        rows.push((at(record.position()), record));
    }
    Ok(Table { names, rows, dialect })
}

fn parse_cell(cell: &str, dialect: Dialect) -> Option<f64> {
    if MISSING.iter().any(|m| cell.eq_ignore_ascii_case(m)) {
        return Some(f64::NAN);
    }
    if dialect.decimal_comma && cell.contains(',') {
        return cell.replace(',', ".").parse().ok();
    }
    cell.parse().ok()
}

/// A number as a cell: the shortest text that reads back as the same `f32`, empty for NaN.
pub fn cell_f32(v: f32) -> String {
    if v.is_nan() { String::new() } else { v.to_string() }
}

/// Writes `names` and then `rows` as a plain comma-separated CSV (RFC 4180, `.` decimals,
/// quoting where a cell needs it), what every tool reads. `progress` hears the rows written
/// every 10 000; returns how many.
pub fn write_rows<W: Write>(
    out: W,
    names: &[&str],
    rows: impl Iterator<Item = Vec<String>>,
    mut progress: impl FnMut(usize),
) -> Result<usize, csv::Error> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(names)?;
    let mut n = 0;
    for row in rows {
        w.write_record(&row)?;
        n += 1;
        if n % 10_000 == 0 {
            progress(n);
        }
    }
    w.flush()?;
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn columns(s: &str) -> (Table, Vec<Vec<f64>>) {
        let t = read(s.as_bytes()).unwrap_or_else(|e| panic!("{e}"));
        let cols = (0..t.names.len()).map(|c| t.numbers(c).unwrap_or_else(|e| panic!("{e}"))).collect();
        (t, cols)
    }

    #[test]
    fn excel_in_a_decimal_comma_locale() {
        let (t, c) = columns("\u{feff}sep=;\r\n\"t\";\"W1\";u1\r\n0,01;1,5;2\r\n0,02;-1,25;#N/A\r\n");
        assert_eq!(t.names, ["t", "w1", "u1"]);
        assert_eq!(t.dialect, Dialect { delimiter: b';', decimal_comma: true });
        assert_eq!(c[0], [0.01, 0.02]);
        assert_eq!(c[1], [1.5, -1.25]);
        assert!(c[2][1].is_nan());
    }

    #[test]
    fn semicolons_without_a_sep_line_and_quoted_headers_with_commas() {
        let (t, c) = columns("\"time, s\";w1\n0,5;3\n");
        assert_eq!(t.names, ["time, s", "w1"]);
        assert_eq!(c[0], [0.5]);
    }

    #[test]
    fn tabs_crlf_and_blank_lines() {
        let (t, c) = columns("t\tw1\r\n\r\n1\t2\r\n2\t3\r\n\r\n");
        assert_eq!((t.len(), &c[1]), (2, &vec![2.0, 3.0]));
    }

    #[test]
    fn errors_name_the_line_and_column() {
        let t = read(b"t,w1,note\n0.01,1,ok\n0.02,abc,ok\n").unwrap();
        assert_eq!(t.numbers(0).unwrap(), [0.01, 0.02], "a text column elsewhere does not matter");
        let e = t.numbers(1).unwrap_err();
        assert_eq!(e.line(), 3);
        assert!(e.to_string().contains("w1") && e.to_string().contains("abc"), "{e}");
        assert!(matches!(read(b" \n"), Err(TableError::Empty)));
    }

    #[test]
    fn what_is_written_reads_back() {
        let mut buf = Vec::new();
        let rows = [[0.01, 1.5, f32::NAN], [0.02, -2.0, 3.0]].map(|r| r.map(cell_f32).to_vec());
        let n = write_rows(&mut buf, &["t_s", "w1", "u1"], rows.into_iter(), |_| {}).unwrap();
        assert_eq!(n, 2);
        assert_eq!(String::from_utf8_lossy(&buf), "t_s,w1,u1\n0.01,1.5,\n0.02,-2,3\n");
        let (_, c) = columns(&String::from_utf8_lossy(&buf));
        assert_eq!(c[1], [1.5, -2.0]);
        assert!(c[2][0].is_nan());
    }
}
