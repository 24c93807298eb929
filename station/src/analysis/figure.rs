//! The presentation floor's shared pieces: the palette of measured, baseline and extended,
//! HTML escaping and swatches, and a [`Figure`]: one plot of a motor drawn, saved as a PNG and
//! linked with its caption. The reports (`report`, `bode`) draw with these; the maths below
//! them never does.

use std::fmt::Write as _;
use std::path::Path;

use super::AnalysisError;
use super::plot::{Axes, Extent, Trace, lines};

pub(crate) const MEASURED: [u8; 3] = [120, 120, 120];
pub(crate) const BASELINE: [u8; 3] = [230, 120, 20];
pub(crate) const EXTENDED: [u8; 3] = [30, 110, 200];
pub(crate) fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

pub(crate) fn swatch(rgb: [u8; 3], label: &str) -> String {
    format!("<span class=sw style=\"background:rgb({},{},{})\"></span>{}", rgb[0], rgb[1], rgb[2], escape(label))
}

fn caption(e: &Extent, x_unit: &str, y_unit: &str) -> String {
    format!(
        "x {:.3}…{:.3} {x_unit}, y {:.3}…{:.3} {y_unit}; grid every {} {x_unit} and {} {y_unit}",
        e.x.0, e.x.1, e.y.0, e.y.1, e.grid.0, e.grid.1
    )
}

fn write_png(dir: &Path, name: &str, png: &[u8]) -> Result<(), AnalysisError> {
    let path = dir.join(name);
    std::fs::write(&path, png).map_err(|source| AnalysisError::Write { path, source })
}

/// One plot of a motor: drawn, saved as `motor{N}_{name}.png`, and linked with its caption.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Figure<'a> {
    pub(crate) dir: &'a Path,
    pub(crate) motor: protocol::Wheel,
    pub(crate) size: (u32, u32),
    /// x and y units, for the caption.
    pub(crate) units: (&'a str, &'a str),
    /// The axes' names with their units.
    pub(crate) axes: Axes<'a>,
}

impl Figure<'_> {
    pub(crate) fn write(
        &self,
        out: &mut String,
        name: &str,
        alt: &str,
        traces: &[Trace<'_>],
        legend: &str,
    ) -> Result<(), AnalysisError> {
        let Some((png, e)) = lines(traces, self.size.0, self.size.1, self.axes) else { return Ok(()) };
        let file = format!("motor{}_{name}.png", self.motor.number());
        write_png(self.dir, &file, &png)?;
        let _ = writeln!(
            out,
            "<figure><img src=\"{file}\" alt=\"motor {}: {alt}\"><figcaption>{legend} &mdash; {}</figcaption></figure>",
            self.motor.number(),
            caption(&e, self.units.0, self.units.1)
        );
        Ok(())
    }
}
