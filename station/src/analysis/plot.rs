//! The report's PNG plots, drawn with plotters: labelled axes with units, tick numbers, a
//! legend. The text is set in a font compiled into the binary (Ubuntu Light, from
//! `epaint_default_fonts`), so a report looks the same on a machine without fonts.

use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};
use tiny_skia::Pixmap;

/// One line: points, an RGB colour and its name in the legend.
#[derive(Debug, Clone)]
pub struct Trace<'a> {
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub rgb: [u8; 3],
    pub width: f32,
    pub label: &'a str,
}

/// The axes' names, units included: `t [s]`, `speed [rad/s]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Axes<'a> {
    pub x: &'a str,
    pub y: &'a str,
}

/// What the picture spans, for the caption.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extent {
    pub x: (f64, f64),
    pub y: (f64, f64),
    /// Spacing of round values over x and y (the caption says it).
    pub grid: (f64, f64),
}

const FONT: &str = "sans-serif";

/// Registers the compiled-in font once; false if it could not be read (then no plot is drawn
/// rather than one without its text).
fn font_ready() -> bool {
    static READY: OnceLock<bool> = OnceLock::new();
    *READY.get_or_init(|| register_font(FONT, FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT).is_ok())
}

/// A round spacing giving about 5–10 grid lines over `span`.
fn nice_step(span: f64) -> f64 {
    if span.is_nan() || span <= 0.0 || !span.is_finite() {
        return 1.0;
    }
    let raw = span / 6.0;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * p).find(|s| *s >= raw).unwrap_or(10.0 * p)
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if lo > hi {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-9 { (lo - 0.5, hi + 0.5) } else { (lo, hi) }
}

/// Draws `traces` into a `w`×`h` PNG with `axes` named and a legend; `None` if it cannot be
/// drawn.
pub fn lines(traces: &[Trace<'_>], w: u32, h: u32, axes: Axes<'_>) -> Option<(Vec<u8>, Extent)> {
    if !font_ready() {
        return None;
    }
    let x = range(traces.iter().flat_map(|t| t.x.iter().copied()));
    let (y0, y1) = range(traces.iter().flat_map(|t| t.y.iter().copied()));
    let pad = 0.05 * (y1 - y0);
    let y = (y0 - pad, y1 + pad);
    let grid = (nice_step(x.1 - x.0), nice_step(y.1 - y.0));
    let mut rgb = vec![255u8; usize::try_from(w).ok()? * usize::try_from(h).ok()? * 3];
    draw(&mut rgb, (w, h), traces, x, y, axes).ok()?;
    let mut pm = Pixmap::new(w, h)?;
    for (px, c) in pm.pixels_mut().iter_mut().zip(rgb.chunks_exact(3)) {
        *px = tiny_skia::PremultipliedColorU8::from_rgba(c[0], c[1], c[2], 255)?;
    }
    let png = pm.encode_png().ok()?;
    Some((png, Extent { x, y, grid }))
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

fn draw(
    rgb: &mut [u8],
    size: (u32, u32),
    traces: &[Trace<'_>],
    x: (f64, f64),
    y: (f64, f64),
    axes: Axes<'_>,
) -> DrawResult {
    let root = BitMapBackend::with_buffer(rgb, size).into_drawing_area();
    root.fill(&WHITE)?;
    let panel = Panel { title: "", axes, lines: traces.to_vec(), points: Vec::new(), x_span: Some(x) };
    draw_panel(&root, &panel, y)?;
    root.present()?;
    Ok(())
}

/// One panel of a figure: its lines and scattered points, its axes and title, and the x span
/// it shows (the data's own when `None`).
#[derive(Debug, Clone)]
pub struct Panel<'a> {
    pub title: &'a str,
    pub axes: Axes<'a>,
    pub lines: Vec<Trace<'a>>,
    /// Drawn as dots of `width` pixels' radius.
    pub points: Vec<Trace<'a>>,
    pub x_span: Option<(f64, f64)>,
}

/// `panels` in a grid of `cols` columns (row by row) as one `w`×`h` PNG, each with its axes,
/// title and legend; `None` if it cannot be drawn.
pub fn panels(panels: &[Panel<'_>], cols: usize, w: u32, h: u32) -> Option<Vec<u8>> {
    if !font_ready() || panels.is_empty() {
        return None;
    }
    let cols = cols.clamp(1, panels.len());
    let rows = panels.len().div_ceil(cols);
    let mut rgb = vec![255u8; usize::try_from(w).ok()? * usize::try_from(h).ok()? * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE).ok()?;
        for (area, p) in root.split_evenly((rows, cols)).iter().zip(panels) {
            let inside = |x: f64| p.x_span.is_none_or(|(a, b)| x >= a && x <= b);
            let ys = p.lines.iter().chain(&p.points).flat_map(|t| t.x.iter().zip(t.y).filter(|(x, _)| inside(**x)));
            let y = range(ys.map(|(_, y)| *y));
            let pad = 0.05 * (y.1 - y.0);
            draw_panel(area, p, (y.0 - pad, y.1 + pad)).ok()?;
        }
        root.present().ok()?;
    }
    let mut pm = Pixmap::new(w, h)?;
    for (px, c) in pm.pixels_mut().iter_mut().zip(rgb.chunks_exact(3)) {
        *px = tiny_skia::PremultipliedColorU8::from_rgba(c[0], c[1], c[2], 255)?;
    }
    pm.encode_png().ok()
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    p: &Panel<'_>,
    y: (f64, f64),
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let x = p.x_span.unwrap_or_else(|| range(p.lines.iter().chain(&p.points).flat_map(|t| t.x.iter().copied())));
    let mut builder = ChartBuilder::on(area);
    builder.margin(8).x_label_area_size(34).y_label_area_size(58);
    if !p.title.is_empty() {
        builder.caption(p.title, (FONT, 15));
    }
    let mut chart = builder.build_cartesian_2d(x.0..x.1, y.0..y.1)?;
    chart
        .configure_mesh()
        .x_desc(p.axes.x)
        .y_desc(p.axes.y)
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()?;
    let shown = |a: f64| a >= x.0 && a <= x.1;
    for t in &p.points {
        let color = RGBColor(t.rgb[0], t.rgb[1], t.rgb[2]);
        let r = t.width.round().max(1.0) as u32;
        let dots = t.x.iter().zip(t.y).filter(|(a, b)| a.is_finite() && b.is_finite() && shown(**a));
        let series = chart.draw_series(dots.map(|(a, b)| Circle::new((*a, *b), r, color.filled())))?;
        if !t.label.is_empty() {
            series.label(t.label).legend(move |(lx, ly)| Circle::new((lx + 9, ly), r.max(3), color.filled()));
        }
    }
    for t in &p.lines {
        let color = RGBColor(t.rgb[0], t.rgb[1], t.rgb[2]);
        let style = color.stroke_width(t.width.round().max(1.0) as u32);
        // NaN separates segments (gaps); the first one carries the legend entry.
        let mut labelled = false;
        for seg in t.x.iter().zip(t.y).collect::<Vec<_>>().split(|(a, b)| !a.is_finite() || !b.is_finite()) {
            if seg.is_empty() {
                continue;
            }
            let series = chart.draw_series(LineSeries::new(seg.iter().map(|(a, b)| (**a, **b)), style))?;
            if !labelled && !t.label.is_empty() {
                series.label(t.label).legend(move |(lx, ly)| PathElement::new([(lx, ly), (lx + 18, ly)], style));
                labelled = true;
            }
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FONT, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(150, 150, 150))
        .draw()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_grid_steps() {
        assert_eq!(nice_step(15.0), 5.0);
        assert_eq!(nice_step(1.0), 0.2);
        assert_eq!(nice_step(0.0), 1.0);
    }

    #[test]
    fn a_plot_is_a_png_of_the_asked_size_with_the_line_drawn() {
        let x: Vec<f64> = (0..100).map(f64::from).collect();
        let y: Vec<f64> = x.iter().map(|v| v * 0.1).collect();
        let axes = Axes { x: "t [s]", y: "speed [rad/s]" };
        let trace = Trace { x: &x, y: &y, rgb: [200, 0, 0], width: 2.0, label: "measured" };
        let (png, extent) = lines(&[trace], 300, 200, axes).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        assert_eq!(extent.x, (0.0, 99.0));
        let pm = Pixmap::decode_png(&png).unwrap();
        assert_eq!((pm.width(), pm.height()), (300, 200));
        let red = pm.pixels().iter().filter(|p| p.red() > 150 && p.green() < 80).count();
        assert!(red > 200, "the line is there: {red} red pixels");
        // The axis names are set in the font: the same plot without them has fewer dark pixels.
        let dark = |png: &[u8]| {
            let pm = Pixmap::decode_png(png).unwrap();
            pm.pixels().iter().filter(|p| p.red() < 100 && p.green() < 100 && p.blue() < 100).count()
        };
        let unnamed = Trace { x: &x, y: &y, rgb: [200, 0, 0], width: 2.0, label: "" };
        let (bare, _) = lines(&[unnamed], 300, 200, Axes { x: "", y: "" }).unwrap();
        assert!(dark(&png) > dark(&bare) + 50, "named {} vs bare {} dark pixels", dark(&png), dark(&bare));
        assert!(dark(&bare) > 100, "tick numbers are drawn even so: {}", dark(&bare));
    }
}
