//! The XY view (plots' toolbar: XY): any trace against any other over the visible span, between
//! the A and B cursors, or over the whole session. Over one motor's speed against its voltage,
//! the steady levels and, once the session is analysed, the fitted static curve with its band
//! beside the baseline's straight line.

use egui::{Color32, RichText, Ui};
use egui_plot::{FilledArea, Line, LineStyle, MarkerShape, Plot, Points};
use station::analysis::xy::{StaticCurve, TRACES, Xy, xy};
use station::export::{Figure, FigureLine, FigurePanel, Table};
use station::session::Session;
use station::store::Signal;

use super::legend::{Entry, Mark};
use super::plots::PlotView;

/// Which samples the XY view takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum XySpan {
    /// What the time plots show (the last seconds while following).
    Visible,
    /// Between the A and B cursors.
    Cursors,
    Whole,
}

/// The XY view's settings and what it last computed.
#[derive(Debug, Clone)]
pub struct XyForm {
    pub x: Signal,
    pub y: Signal,
    pub span: XySpan,
    /// The last computation and what it is of (samples, traces, span, analysis), recomputed
    /// when one of them changes, not on every frame.
    shown: Option<(XyKey, Xy)>,
    /// The last "Save PNG + CSV" of the view.
    exported: super::export::Exported,
}

type XyKey = (usize, Signal, Signal, [u64; 2], u64);

impl Default for XyForm {
    fn default() -> Self {
        XyForm {
            x: Signal::Voltage(0),
            y: Signal::Speed(0),
            span: XySpan::Visible,
            shown: None,
            exported: super::export::Exported::default(),
        }
    }
}

impl XyForm {
    /// What the view shows now (for the tests and the export).
    pub fn shown(&self) -> Option<&Xy> {
        self.shown.as_ref().map(|(_, x)| x)
    }
}

const POINTS: Color32 = Color32::from_rgb(0x1f, 0x77, 0xb4);
const STEADY: Color32 = Color32::from_rgb(0xff, 0x7f, 0x0e);
const FITTED: Color32 = Color32::from_rgb(0xd6, 0x27, 0x28);
const BASELINE: Color32 = Color32::from_gray(150);

/// The traces, the ready-made pairs and the span.
fn controls_ui(ui: &mut Ui, form: &mut XyForm, cursors: Option<[f64; 2]>, visible: [f64; 2]) {
    ui.horizontal_wrapped(|ui| {
        for (axis, which) in [("x", &mut form.x), ("y", &mut form.y)] {
            let label = ui.label(axis).id;
            egui::ComboBox::from_id_salt(("xy", axis))
                .selected_text(which.label())
                .show_ui(ui, |ui| {
                    for s in TRACES {
                        ui.selectable_value(which, s, s.label());
                    }
                })
                .response
                .labelled_by(label);
        }
        let m = form.x.motor();
        if ui.button("speed against voltage").on_hover_text("The static curve: dead zone, ceiling").clicked() {
            (form.x, form.y) = (Signal::Voltage(m), Signal::Speed(m));
        }
        if ui
            .button("command against voltage")
            .on_hover_text("Windup: the PI's command runs off the ±6 V clamp the voltage stops at")
            .clicked()
        {
            (form.x, form.y) = (Signal::Voltage(m), Signal::Command(m));
        }
        if ui.button("left against right").on_hover_text("One wheel's speed against the other's").clicked() {
            (form.x, form.y) = (Signal::Speed(1), Signal::Speed(0));
        }
    });
    ui.horizontal_wrapped(|ui| {
        ui.label("over");
        ui.radio_value(
            &mut form.span,
            XySpan::Visible,
            format!("the visible span ({:.1}–{:.1} s)", visible[0], visible[1]),
        );
        let ab = cursors.map_or_else(
            || "between A and B (place the cursors first)".to_owned(),
            |c| format!("between A and B ({:.1}–{:.1} s)", c[0], c[1]),
        );
        ui.add_enabled_ui(cursors.is_some(), |ui| ui.radio_value(&mut form.span, XySpan::Cursors, ab));
        ui.radio_value(&mut form.span, XySpan::Whole, "the whole session");
    });
}

/// The time span the time plots show: the last `window_s` while following, else as left.
fn visible_span(view: &PlotView, end_t_s: f64) -> [f64; 2] {
    if view.follow && !view.paused {
        let end = end_t_s.max(view.window_s);
        [end - view.window_s, end]
    } else {
        [view.x_range.0, view.x_range.1]
    }
}

/// The XY view, in place of the time plots.
pub fn xy_ui(ui: &mut Ui, form: &mut XyForm, view: &PlotView, session: &Session) {
    let store = session.store();
    let end_t_s = session.shown_until_t_s().unwrap_or_else(|| store.last_t_s());
    let cursors = match (view.cursors.a_t_s, view.cursors.b_t_s) {
        (Some(a), Some(b)) => Some([a.min(b), a.max(b)]),
        _ => None,
    };
    let visible = visible_span(view, end_t_s);
    controls_ui(ui, form, cursors, visible);
    let span = match (form.span, cursors) {
        (XySpan::Cursors, Some(c)) => c,
        (XySpan::Whole, _) => [f64::NEG_INFINITY, end_t_s],
        _ => visible,
    };
    let span = [span[0], span[1].min(end_t_s)];
    let analysis = session.analysis();
    let key: XyKey = (store.series.len(), form.x, form.y, span.map(f64::to_bits), analysis.generation());
    if form.shown.as_ref().is_none_or(|(k, _)| *k != key) {
        let motors = analysis.outcome().map_or(&[][..], |o| &o.report.motors[..]);
        form.shown = Some((key, xy(store, form.x, form.y, span, motors)));
    }
    let Some((_, shown)) = &form.shown else { return };
    ui.horizontal(|ui| {
        super::export::export_ui(ui, &mut form.exported, session, "xy", || figure(shown, store));
    });
    ui.label(summary(shown));
    if let Some(s) = steady_sentence(shown, analysis.outcome().is_some()) {
        ui.label(s);
    }
    plot_ui(ui, shown);
}

fn rgb(c: Color32) -> [u8; 3] {
    [c.r(), c.g(), c.b()]
}

/// What the view shows, as a figure, and as a table: every sample of the span (time and the
/// two traces), then the steady levels and the curves, each a column of its own.
fn figure(x: &Xy, store: &station::store::Store) -> (Figure, Table) {
    let line = |name: &str, pts: &[[f64; 2]], c: Color32, width: f32, dots: bool| FigureLine {
        name: name.to_owned(),
        x: pts.iter().map(|p| p[0]).collect(),
        y: pts.iter().map(|p| p[1]).collect(),
        rgb: rgb(c),
        width,
        dots,
    };
    let mut lines = vec![line("samples", &x.points, POINTS, 1.0, true)];
    let mut table = Table::default();
    let s = &store.series;
    let (a, b) = (s.t_s.partition_point(|&t| t < x.span_t_s[0]), s.t_s.partition_point(|&t| t <= x.span_t_s[1]));
    let values = |sig: Signal| s.trace(sig).values()[a..b].iter().map(|v| f64::from(*v)).collect::<Vec<_>>();
    table.push("t [s]", s.t_s[a..b].to_vec());
    table.push(x.x.label(), values(x.x));
    table.push(x.y.label(), values(x.y));
    if let Some(c) = &x.curve {
        let lo: Vec<[f64; 2]> = c.band.iter().map(|b| [b[0], b[1]]).collect();
        let hi: Vec<[f64; 2]> = c.band.iter().map(|b| [b[0], b[2]]).collect();
        lines.push(line("band, low", &lo, FITTED.linear_multiply(0.4), 1.0, false));
        lines.push(line("band, high", &hi, FITTED.linear_multiply(0.4), 1.0, false));
        lines.push(line("baseline (foptd)", &c.baseline, BASELINE, 1.0, false));
        lines.push(line("fitted static curve", &c.fitted, FITTED, 2.0, false));
        table.push("curve voltage [V]", c.fitted.iter().map(|p| p[0]).collect());
        table.push("fitted speed [rad/s]", c.fitted.iter().map(|p| p[1]).collect());
        table.push("band low [rad/s]", c.band.iter().map(|b| b[1]).collect());
        table.push("band high [rad/s]", c.band.iter().map(|b| b[2]).collect());
        table.push("baseline speed [rad/s]", c.baseline.iter().map(|p| p[1]).collect());
    }
    if !x.steady.is_empty() {
        lines.push(line("steady levels", &x.steady, STEADY, 4.0, true));
        table.push("steady voltage [V]", x.steady.iter().map(|p| p[0]).collect());
        table.push("steady speed [rad/s]", x.steady.iter().map(|p| p[1]).collect());
    }
    let panel = FigurePanel {
        title: format!("{} against {}", x.y.label(), x.x.label()),
        x_name: x.x.label(),
        y_name: x.y.label(),
        lines,
        x_span: None,
    };
    (Figure { panels: vec![panel], cols: 1 }, table)
}

/// How many samples, from when to when.
fn summary(x: &Xy) -> String {
    let drawn = if x.points.len() < x.samples {
        format!(", {} of them drawn (evenly spaced)", x.points.len())
    } else {
        String::new()
    };
    format!("{} against {}: {} samples{drawn}.", x.y.label(), x.x.label(), x.samples)
}

/// What the steady levels and the curves say, for one motor's speed against its voltage.
fn steady_sentence(x: &Xy, analysed: bool) -> Option<String> {
    let (Signal::Voltage(a), Signal::Speed(b)) = (x.x, x.y) else { return None };
    if a != b {
        return None;
    }
    let levels = format!(
        "{} steady levels (diamonds): the last half second of each hold of a second or more whose speed had settled",
        x.steady.len()
    );
    Some(match &x.curve {
        Some(c) => format!("{levels}. {}", curve_sentence(c)),
        None if analysed => format!("{levels}. The last analysis has no model of motor {}.", a + 1),
        None => format!(
            "{levels}. Analyse the session (Analysis) to draw the fitted static curve and the baseline's straight line."
        ),
    })
}

fn curve_sentence(c: &StaticCurve) -> String {
    let model = if c.terms.is_empty() { "foptd".to_owned() } else { format!("foptd + {}", c.terms.join(" + ")) };
    match (c.fitted_rms_rad_s, c.baseline_rms_rad_s) {
        (Some(f), Some(b)) => format!(
            "Fitted static curve ({model}) with its band: the levels lie {f:.2} rad/s RMS from it, {b:.2} rad/s from the \
             baseline's straight line."
        ),
        _ => format!("Fitted static curve ({model}) with its band, and the baseline's straight line."),
    }
}

fn plot_ui(ui: &mut Ui, x: &Xy) {
    let mut entries = vec![Entry { name: "samples", color: POINTS, mark: Mark::Dot }];
    if x.curve.is_some() {
        entries.extend([
            Entry { name: "fitted curve's band", color: FITTED.linear_multiply(0.3), mark: Mark::Fill },
            Entry { name: "baseline (foptd)", color: BASELINE, mark: Mark::Dashed },
            Entry::line("fitted static curve", FITTED),
        ]);
    }
    if !x.steady.is_empty() {
        entries.push(Entry { name: "steady levels", color: STEADY, mark: Mark::Dot });
    }
    let id = super::legend::row(ui, "xy", &entries);
    let plot = Plot::new("xy").id(id).height(ui.available_height() - 4.0);
    super::axes::with_axes(plot, &x.x.label(), &x.y.label()).show(ui, |p| {
        if let Some(c) = &x.curve {
            let vs: Vec<f64> = c.band.iter().map(|b| b[0]).collect();
            let lo: Vec<f64> = c.band.iter().map(|b| b[1]).collect();
            let hi: Vec<f64> = c.band.iter().map(|b| b[2]).collect();
            p.add(FilledArea::new("fitted curve's band", &vs, &lo, &hi).fill_color(FITTED.linear_multiply(0.15)));
        }
        p.points(Points::new("samples", x.points.clone()).radius(1.2).color(POINTS.linear_multiply(0.6)));
        if let Some(c) = &x.curve {
            p.line(Line::new("baseline (foptd)", c.baseline.clone()).color(BASELINE).style(LineStyle::dashed_loose()));
            p.line(Line::new("fitted static curve", c.fitted.clone()).color(FITTED).width(2.0));
        }
        if !x.steady.is_empty() {
            let steady = Points::new("steady levels", x.steady.clone()).radius(4.0).shape(MarkerShape::Diamond);
            p.points(steady.color(STEADY).filled(true));
        }
    });
    if x.samples == 0 {
        ui.label(RichText::new("No samples in this span.").weak());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_visible_span_follows_the_newest_seconds_or_stays_where_left() {
        let mut v = PlotView::default();
        assert_eq!(visible_span(&v, 42.0), [32.0, 42.0]);
        assert_eq!(visible_span(&v, 3.0), [0.0, 10.0], "the first window starts at 0");
        v.follow = false;
        v.x_range = (5.0, 7.5);
        assert_eq!(visible_span(&v, 42.0), [5.0, 7.5]);
    }
}
