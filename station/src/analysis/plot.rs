//! Small PNG plots for the analysis report: lines over a frame with grid lines at round
//! values. Text stays in the HTML around them (ranges, legend), so no font is needed here.

use tiny_skia::{Color, Paint, PathBuilder, Pixmap, Rect, Stroke, Transform};

/// One line: points and an RGB colour.
#[derive(Debug, Clone)]
pub struct Trace<'a> {
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub rgb: [u8; 3],
    pub width: f32,
}

/// What the picture spans, for the caption.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extent {
    pub x: (f64, f64),
    pub y: (f64, f64),
    /// Spacing of the grid lines in x and y.
    pub grid: (f64, f64),
}

const MARGIN: f32 = 8.0;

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

/// Draws `traces` into a `w`×`h` PNG; `None` if the canvas cannot be made.
pub fn lines(traces: &[Trace<'_>], w: u32, h: u32) -> Option<(Vec<u8>, Extent)> {
    let x = range(traces.iter().flat_map(|t| t.x.iter().copied()));
    let (y0, y1) = range(traces.iter().flat_map(|t| t.y.iter().copied()));
    let pad = 0.05 * (y1 - y0);
    let y = (y0 - pad, y1 + pad);
    let mut pm = Pixmap::new(w, h)?;
    pm.fill(Color::WHITE);
    let (fw, fh) = (w as f32 - 2.0 * MARGIN, h as f32 - 2.0 * MARGIN);
    let px = |v: f64| MARGIN + ((v - x.0) / (x.1 - x.0)) as f32 * fw;
    let py = |v: f64| MARGIN + (1.0 - ((v - y.0) / (y.1 - y.0)) as f32) * fh;
    let grid = (nice_step(x.1 - x.0), nice_step(y.1 - y.0));
    let mut paint = Paint { anti_alias: true, ..Paint::default() };
    let thin = Stroke { width: 1.0, ..Stroke::default() };
    // Grid, the zero line darker, then the frame.
    let mut g = PathBuilder::new();
    let mut v = (x.0 / grid.0).ceil() * grid.0;
    while v <= x.1 {
        g.move_to(px(v), MARGIN);
        g.line_to(px(v), MARGIN + fh);
        v += grid.0;
    }
    let mut v = (y.0 / grid.1).ceil() * grid.1;
    while v <= y.1 {
        g.move_to(MARGIN, py(v));
        g.line_to(MARGIN + fw, py(v));
        v += grid.1;
    }
    if let Some(path) = g.finish() {
        paint.set_color_rgba8(225, 225, 225, 255);
        pm.stroke_path(&path, &paint, &thin, Transform::identity(), None);
    }
    if y.0 < 0.0 && y.1 > 0.0 {
        let mut z = PathBuilder::new();
        z.move_to(MARGIN, py(0.0));
        z.line_to(MARGIN + fw, py(0.0));
        if let Some(path) = z.finish() {
            paint.set_color_rgba8(150, 150, 150, 255);
            pm.stroke_path(&path, &paint, &thin, Transform::identity(), None);
        }
    }
    if let Some(frame) = Rect::from_xywh(MARGIN, MARGIN, fw, fh).map(PathBuilder::from_rect) {
        paint.set_color_rgba8(90, 90, 90, 255);
        pm.stroke_path(&frame, &paint, &thin, Transform::identity(), None);
    }
    for t in traces {
        let mut b = PathBuilder::new();
        let mut pen_down = false;
        for (&xv, &yv) in t.x.iter().zip(t.y) {
            if !xv.is_finite() || !yv.is_finite() {
                pen_down = false;
                continue;
            }
            if pen_down {
                b.line_to(px(xv), py(yv));
            } else {
                b.move_to(px(xv), py(yv));
                pen_down = true;
            }
        }
        if let Some(path) = b.finish() {
            paint.set_color_rgba8(t.rgb[0], t.rgb[1], t.rgb[2], 255);
            let stroke = Stroke { width: t.width, ..Stroke::default() };
            pm.stroke_path(&path, &paint, &stroke, Transform::identity(), None);
        }
    }
    let png = pm.encode_png().ok()?;
    Some((png, Extent { x, y, grid }))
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
        let (png, extent) = lines(&[Trace { x: &x, y: &y, rgb: [200, 0, 0], width: 2.0 }], 300, 200).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        assert_eq!(extent.x, (0.0, 99.0));
        let pm = Pixmap::decode_png(&png).unwrap();
        assert_eq!((pm.width(), pm.height()), (300, 200));
        let red = pm.pixels().iter().filter(|p| p.red() > 150 && p.green() < 80).count();
        assert!(red > 200, "the line is there: {red} red pixels");
    }
}
