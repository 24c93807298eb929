//! Export what a view shows: the PNG a face draws of its plots (with
//! [`crate::analysis::plot::panels`]) and a CSV of exactly the traces and span it shows, one
//! column per trace named with its unit, saved side by side under one name in the recordings
//! folder's `exports/`.

use std::path::{Path, PathBuf};

/// The traces a view shows, as columns: each named with its unit (`speed 1 [rad/s]`), all of
/// one length; a missing value is NaN (an empty cell).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    pub columns: Vec<(String, Vec<f64>)>,
}

impl Table {
    pub fn push(&mut self, name: impl Into<String>, values: Vec<f64>) {
        self.columns.push((name.into(), values));
    }

    /// The rows: as many as the longest column (a shorter one is empty below its end).
    pub fn rows(&self) -> usize {
        self.columns.iter().map(|(_, v)| v.len()).max().unwrap_or(0)
    }
}

/// What a view draws, as plain data: panels of lines and dots in a grid, each with its axes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Figure {
    pub panels: Vec<FigurePanel>,
    /// Panels per row.
    pub cols: usize,
}

/// One plot of a [`Figure`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FigurePanel {
    pub title: String,
    /// The axes' names with their units.
    pub x_name: String,
    pub y_name: String,
    pub lines: Vec<FigureLine>,
    /// The x span the view shows (the data's own when `None`).
    pub x_span: Option<(f64, f64)>,
}

/// A line, or dots of `width` px radius, with its legend name.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FigureLine {
    pub name: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub rgb: [u8; 3],
    pub width: f32,
    pub dots: bool,
}

impl Figure {
    /// The figure as a `w`×`h` PNG, with axes, titles and legends; `None` if it cannot be drawn.
    pub fn png(&self, w: u32, h: u32) -> Option<Vec<u8>> {
        use crate::analysis::plot::{Axes, Panel, Trace, panels};
        fn trace(l: &FigureLine) -> Trace<'_> {
            Trace { x: &l.x, y: &l.y, rgb: l.rgb, width: l.width, label: &l.name }
        }
        let drawn: Vec<Panel<'_>> = self
            .panels
            .iter()
            .map(|p| Panel {
                title: &p.title,
                axes: Axes { x: &p.x_name, y: &p.y_name },
                lines: p.lines.iter().filter(|l| !l.dots).map(trace).collect(),
                points: p.lines.iter().filter(|l| l.dots).map(trace).collect(),
                x_span: p.x_span,
            })
            .collect();
        panels(&drawn, self.cols, w, h)
    }
}

/// Where an export went.
#[derive(Debug, Clone, PartialEq)]
pub struct Saved {
    pub png: Option<PathBuf>,
    pub csv: PathBuf,
    pub rows: usize,
}

/// Why an export was not written.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("cannot write {path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    #[error("nothing to export: the view shows no samples")]
    Empty,
}

/// Writes `table` as CSV (full precision; an empty cell for NaN).
pub fn write_csv(out: impl std::io::Write, table: &Table) -> std::io::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(table.columns.iter().map(|(n, _)| n.as_str()))?;
    for k in 0..table.rows() {
        let cell = |v: &Vec<f64>| v.get(k).filter(|x| x.is_finite()).map_or_else(String::new, |x| format!("{x}"));
        w.write_record(table.columns.iter().map(|(_, v)| cell(v)))?;
    }
    w.flush()
}

/// Saves `png` (if drawn) and `table` into `dir` as `STEM-YYYYMMDD-HHMMSS.png` and `.csv` (with
/// `-2`, `-3`… rather than over an earlier export of the same second).
pub fn save(dir: &Path, stem: &str, png: Option<&[u8]>, table: &Table) -> Result<Saved, ExportError> {
    if table.rows() == 0 {
        return Err(ExportError::Empty);
    }
    std::fs::create_dir_all(dir).map_err(|source| ExportError::Write { path: dir.to_owned(), source })?;
    let now = jiff::Timestamp::now().strftime("%Y%m%d-%H%M%S").to_string();
    let free = |n: usize| {
        let base = if n == 1 { format!("{stem}-{now}") } else { format!("{stem}-{now}-{n}") };
        (dir.join(format!("{base}.csv")), dir.join(format!("{base}.png")))
    };
    let (csv_path, png_path) = (1..).map(free).find(|(c, p)| !c.exists() && !p.exists()).unwrap_or_else(|| free(1));
    let write = |path: &Path, bytes: &[u8]| {
        std::fs::write(path, bytes).map_err(|source| ExportError::Write { path: path.to_owned(), source })
    };
    let mut text = Vec::new();
    write_csv(&mut text, table).map_err(|source| ExportError::Write { path: csv_path.clone(), source })?;
    write(&csv_path, &text)?;
    let png = match png {
        Some(bytes) => {
            write(&png_path, bytes)?;
            Some(png_path)
        }
        None => None,
    };
    Ok(Saved { png, csv: csv_path, rows: table.rows() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_is_written_with_its_names_and_empty_cells_for_missing_values() {
        let mut t = Table::default();
        t.push("t [s]", vec![0.0, 0.01, 0.02]);
        t.push("speed 1 [rad/s]", vec![1.5, f64::NAN, 2.0]);
        t.push("label, with comma [V]", vec![3.0]);
        let mut out = Vec::new();
        write_csv(&mut out, &t).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert_eq!(text, "t [s],speed 1 [rad/s],\"label, with comma [V]\"\n0,1.5,3\n0.01,,\n0.02,2,\n");
    }

    #[test]
    fn a_figure_is_a_png_with_each_panel_drawn() {
        let x: Vec<f64> = (0..200).map(|k| f64::from(k) * 0.01).collect();
        let line = |rgb: [u8; 3], dots: bool| FigureLine {
            name: "speed".into(),
            x: x.clone(),
            y: x.iter().map(|t| t * 5.0).collect(),
            rgb,
            width: 2.0,
            dots,
        };
        let panel = |l: FigureLine| FigurePanel {
            title: "motor".into(),
            x_name: "t [s]".into(),
            y_name: "speed [rad/s]".into(),
            lines: vec![l],
            x_span: Some((0.0, 1.0)),
        };
        let f = Figure { panels: vec![panel(line([220, 0, 0], false)), panel(line([0, 0, 220], true))], cols: 2 };
        let png = f.png(600, 300).unwrap();
        let pm = tiny_skia::Pixmap::decode_png(&png).unwrap();
        assert_eq!((pm.width(), pm.height()), (600, 300));
        let (left, right): (Vec<_>, Vec<_>) = pm.pixels().iter().enumerate().partition(|(i, _)| i % 600 < 300);
        let red = left.iter().filter(|(_, p)| p.red() > 150 && p.blue() < 80).count();
        let blue = right.iter().filter(|(_, p)| p.blue() > 150 && p.red() < 80).count();
        assert!(red > 150 && blue > 150, "the line on the left, the dots on the right: {red} {blue}");
    }

    #[test]
    fn two_exports_in_one_second_are_two_files_and_an_empty_view_is_refused() {
        let dir = std::env::temp_dir().join(format!("gs-export-{}", std::process::id()));
        let mut t = Table::default();
        t.push("t [s]", vec![0.0]);
        let a = save(&dir, "plots", Some(b"png"), &t).unwrap();
        let b = save(&dir, "plots", None, &t).unwrap();
        assert_ne!(a.csv, b.csv);
        assert!(a.png.as_ref().unwrap().exists() && b.png.is_none());
        assert!(matches!(save(&dir, "plots", None, &Table::default()), Err(ExportError::Empty)));
        let _ = std::fs::remove_dir_all(dir);
    }
}
