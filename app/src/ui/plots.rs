//! Live plots: per motor, speed with its reference and voltage with the PI command; x axes
//! linked; follow mode, pause, zoom and pan; markers where setpoints or gains changed.

use egui::{Color32, Ui, Vec2b};
use egui_plot::{Line, LineStyle, Plot, PlotPoints, VLine};
use station::store::{MarkerKind, Signal, Store, decimate_columns, plan, shown_t_s};

use super::legend::{Entry, Mark};

/// How the plots look at the data; survives frames, not sessions.
#[derive(Debug, Clone)]
pub struct PlotView {
    /// Keep the last `window_s` seconds in view as data arrives.
    pub follow: bool,
    pub window_s: f64,
    /// While paused the view stays where it was; data keeps arriving in the store.
    pub paused: bool,
    /// The x range shown in the last frame.
    pub x_range: (f64, f64),
    /// Set to zoom the x range by this factor around its centre next frame (buttons, tests).
    pub zoom_request: Option<f64>,
    /// Autoscale (with a minimum span, so steady-state ripple does not fill the plot) or the
    /// robot's whole range.
    pub fixed_y: bool,
    /// The values under the mouse, and the A/B cursors.
    pub cursors: super::cursors::Cursors,
    /// Time plots, trigger mode or the XY view.
    pub mode: Mode,
    /// The last "Save PNG + CSV" of the time plots.
    pub exported: super::export::Exported,
    /// Give the plots their automatic bounds back next frame (Follow, Resume, Reset view): a
    /// Ctrl+wheel zoom of the y axis is undone with the rest.
    pub reset_view: bool,
    /// The y range each plot showed last frame: motor 1's speed and voltage, then motor 2's.
    pub y_ranges: [(f64, f64); 4],
}

/// What the plot area shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    #[default]
    Time,
    /// Each new event at t = 0 over the last few (see [`super::trigger`]).
    Trigger,
    /// One trace against another (see [`super::xy`]).
    Xy,
}

impl Default for PlotView {
    fn default() -> Self {
        PlotView {
            follow: true,
            window_s: 10.0,
            paused: false,
            x_range: (0.0, 10.0),
            zoom_request: None,
            fixed_y: false,
            cursors: super::cursors::Cursors::default(),
            mode: Mode::Time,
            exported: super::export::Exported::default(),
            reset_view: false,
            y_ranges: [(0.0, 0.0); 4],
        }
    }
}

/// Autoscale never shows less than this much of an axis: 2 rad/s of speed, 2 V of voltage.
const MIN_SPAN: f64 = 2.0;
/// The least height of one plot with its title row (px): below it the page scrolls.
const MIN_PANEL_PX: f32 = 160.0;
/// The fixed ranges: the ceiling is near 12 rad/s; the clamp (±6 V) with half a volt to spare.
const FIXED_SPEED_RAD_S: f64 = 13.0;
const FIXED_VOLTAGE_V: f64 = protocol::MAX_VOLTAGE_V as f64 + 0.5;

/// The y values a panel must show: the data's extent widened to `MIN_SPAN`, or the fixed range.
pub fn y_extent(lo: f64, hi: f64, fixed: Option<f64>) -> (f64, f64) {
    if let Some(r) = fixed {
        let below = if lo.is_finite() && lo < 0.0 { -r } else { 0.0 };
        return (below.min(lo.max(-r * 10.0)), r.max(hi.min(r * 10.0)));
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (-MIN_SPAN / 2.0, MIN_SPAN / 2.0);
    }
    let mid = 0.5 * (lo + hi);
    (lo.min(mid - MIN_SPAN / 2.0), hi.max(mid + MIN_SPAN / 2.0))
}

const SPEED: Color32 = Color32::from_rgb(0x1f, 0x77, 0xb4);
const REFERENCE: Color32 = Color32::from_rgb(0xff, 0x7f, 0x0e);
const VOLTAGE: Color32 = Color32::from_rgb(0x2c, 0xa0, 0x2c);
const COMMAND: Color32 = Color32::from_rgb(0xd6, 0x27, 0x28);

/// The plots' toolbar; Trigger and XY switch the plot area's [`Mode`].
pub fn controls_ui(ui: &mut Ui, view: &mut PlotView) {
    controls_with(ui, view, |_| {});
}

/// The toolbar with `extra` at its end (the time plots' Save).
fn controls_with(ui: &mut Ui, view: &mut PlotView, extra: impl FnOnce(&mut Ui)) {
    ui.horizontal_wrapped(|ui| {
        if ui.toggle_value(&mut view.follow, "Follow").on_hover_text("Keep the latest seconds in view").changed()
            && view.follow
        {
            view.paused = false;
            view.reset_view = true;
        }
        ui.add(egui::Slider::new(&mut view.window_s, 1.0..=120.0).logarithmic(true).suffix(" s").text("window"));
        let pause_label = if view.paused { "Resume" } else { "Pause" };
        if ui.button(pause_label).on_hover_text("Freeze the view; recording goes on").clicked() {
            // A paused view does not follow; resuming follows again.
            view.paused = !view.paused;
            view.follow = !view.paused;
            view.reset_view |= view.follow;
        }
        if ui.button("Zoom in").clicked() {
            view.zoom_request = Some(0.5);
        }
        if ui.button("Zoom out").clicked() {
            view.zoom_request = Some(2.0);
        }
        ui.toggle_value(&mut view.fixed_y, "Fixed y")
            .on_hover_text("0–13 rad/s and ±6.5 V instead of autoscale (autoscale never shows less than 2 units)");
        let reset = "The latest seconds, followed, with each plot's own range: undoes any zoom or pan \
                     (Ctrl+wheel zooms, drag pans, double-click resets one plot)";
        if ui.button("Reset view").on_hover_text(reset).clicked() {
            view.follow = true;
            view.paused = false;
            view.reset_view = true;
        }
        for (mode, name, hover) in [
            (Mode::Trigger, "Trigger", "Each new step laid at t = 0 over the last few, with the gains it ran under"),
            (
                Mode::Xy,
                "XY",
                "Any trace against another: speed against voltage (the static curve), command against voltage",
            ),
        ] {
            let mut on = view.mode == mode;
            if ui.toggle_value(&mut on, name).on_hover_text(hover).changed() {
                view.mode = if on { mode } else { Mode::Time };
            }
        }
        extra(ui);
    });
}

/// The x range to show this frame; `end_t_s` is the newest moment shown (the last sample live,
/// the cursor in a replay).
fn target_range(end_t_s: f64, view: &mut PlotView) -> Option<(f64, f64)> {
    if let Some(factor) = view.zoom_request.take() {
        let (a, b) = view.x_range;
        let mid = 0.5 * (a + b);
        let half = 0.5 * (b - a) * factor;
        view.follow = false;
        return Some((mid - half, mid + half));
    }
    if view.follow && !view.paused {
        let end = end_t_s.max(view.window_s);
        return Some((end - view.window_s, end));
    }
    if view.paused {
        return Some(view.x_range);
    }
    None
}

/// The lines of one signal from its decimated points: NaN separates segments (link gaps);
/// each segment is its own line under one legend name.
fn lines(points: &[[f64; 2]], signal: Signal, color: Color32, style: LineStyle) -> Vec<Line<'static>> {
    points
        .split(|p| p[0].is_nan())
        .filter(|seg| !seg.is_empty())
        .map(|seg| Line::new(signal.label(), PlotPoints::from(seg.to_vec())).color(color).style(style))
        .collect()
}

/// The markers on motor `motor`'s plots over `range`: their name, colour and time.
fn markers(store: &Store, range: (f64, f64), until_t_s: f64, motor: usize) -> Vec<(&'static str, Color32, f64)> {
    store
        .markers
        .iter()
        .filter(|m| m.t_s >= range.0 && m.t_s <= range.1 && m.t_s <= until_t_s)
        .filter_map(|m| {
            let (name, color) = match m.kind {
                MarkerKind::Reference { motor: mm, .. } if mm.index() == motor => {
                    ("setpoint change", Color32::from_gray(140))
                }
                MarkerKind::Gains { motor: mm, .. } if mm.index() == motor => {
                    ("gain change", Color32::from_rgb(150, 90, 200))
                }
                MarkerKind::AntiWindup(_) => ("anti-windup switched", Color32::from_rgb(150, 90, 200)),
                MarkerKind::LinkLost | MarkerKind::LinkBack | MarkerKind::Reboot => {
                    ("link gap", Color32::from_rgb(200, 60, 60))
                }
                _ => return None,
            };
            Some((name, color, m.t_s))
        })
        .collect()
}

/// What every panel of one frame shares: the data, the x plan and range, and the vertical
/// lines drawn on all of them.
struct Frame<'a> {
    store: &'a Store,
    t_s: &'a [f64],
    end_t_s: f64,
    /// The x range to set this frame (following, zooming), if any.
    target: Option<(f64, f64)>,
    range: (f64, f64),
    fixed_y: bool,
    height: f32,
    group: egui::Id,
    replay_cursor: Option<VLine>,
    cursor_lines: Vec<VLine>,
    /// Forget each plot's own zoom this frame.
    reset: bool,
}

/// What one panel saw of the user this frame.
#[derive(Default)]
struct Seen {
    hover_t_s: Option<f64>,
    clicked_t_s: Option<f64>,
    user_moved: bool,
    shown: Option<(f64, f64)>,
    y_shown: (f64, f64),
}

impl Seen {
    fn merge(&mut self, other: Seen) {
        self.hover_t_s = other.hover_t_s.or(self.hover_t_s);
        self.clicked_t_s = other.clicked_t_s.or(self.clicked_t_s);
        self.user_moved |= other.user_moved;
        self.shown = other.shown.or(self.shown);
    }
}

/// The plots, showing the session up to `until_t_s` (`None`: everything, live); a replay's
/// cursor, where it is before that (after a jump to a change), is drawn as a line.
pub fn plots_ui(ui: &mut Ui, session: &station::session::Session, view: &mut PlotView, cursor_t_s: Option<f64>) {
    let store = session.store();
    let until_t_s = session.shown_until_t_s();
    let end_t_s = until_t_s.unwrap_or_else(|| store.last_t_s());
    let span = (view.x_range.0, view.x_range.1.min(end_t_s));
    let mut exported = std::mem::take(&mut view.exported);
    controls_with(ui, view, |ui| {
        super::export::export_ui(ui, &mut exported, session, "plots", || figure(store, span));
    });
    view.exported = exported;
    // Below the toolbar the page scrolls: the cursors, the spectrum and the plots, each plot
    // at least MIN_PANEL_PX tall (with the spectrum open they shrank to 40-px strips and
    // the voltage plots fell off the screen).
    let mut seen = Seen::default();
    let mut y_ranges = view.y_ranges;
    egui::ScrollArea::vertical().id_salt("plots page").auto_shrink([false, false]).show(ui, |ui| {
        super::cursors::cursors_ui(ui, &mut view.cursors, session);
        let target = target_range(end_t_s, view);
        let frame = Frame {
            store,
            t_s: shown_t_s(store, until_t_s),
            end_t_s,
            target,
            range: target.unwrap_or(view.x_range),
            fixed_y: view.fixed_y,
            height: ((ui.available_height() - 8.0) / 2.0).max(MIN_PANEL_PX),
            group: ui.scope_id().with("linked_x"),
            replay_cursor: cursor_t_s
                .filter(|c| *c < end_t_s - 1e-9)
                .map(|c| VLine::new("replay cursor", c).color(Color32::from_rgb(230, 200, 60)).width(1.5)),
            cursor_lines: view.cursors.lines(),
            reset: std::mem::take(&mut view.reset_view),
        };
        ui.columns(2, |cols| {
            for (motor, ui) in cols.iter_mut().enumerate() {
                let speed = [
                    (Signal::Speed(motor), SPEED, LineStyle::Solid),
                    (Signal::Reference(motor), REFERENCE, LineStyle::dashed_dense()),
                ];
                // The command first, so the applied voltage is drawn over it where they agree.
                let voltage = [
                    (Signal::Command(motor), COMMAND, LineStyle::dashed_dense()),
                    (Signal::Voltage(motor), VOLTAGE, LineStyle::Solid),
                ];
                for (i, voltage, signals) in [(2 * motor, false, speed), (2 * motor + 1, true, voltage)] {
                    let one = panel_ui(ui, &frame, motor, voltage, signals);
                    y_ranges[i] = one.y_shown;
                    seen.merge(one);
                }
            }
        });
        if !store.user.is_empty() {
            seen.merge(user_panel_ui(ui, &frame));
        }
    });
    view.y_ranges = y_ranges;
    view.cursors.hover_t_s = seen.hover_t_s.map(|t| t.min(end_t_s));
    if let Some(t) = seen.clicked_t_s {
        view.cursors.click(t.min(end_t_s));
    }
    // Dragging or zooming means the user wants to look somewhere: stop following.
    if seen.user_moved {
        view.follow = false;
    }
    if let Some(r) = seen.shown {
        view.x_range = r;
    }
}

/// One motor's speed or voltage plot: its two signals decimated to the width, the markers and
/// cursors over them, and what the user did to it.
/// A plot's heading: which motor and what, and the legend of its traces and marks.
fn heading_ui(
    ui: &mut Ui,
    plot_id: egui::Id,
    motor: usize,
    voltage: bool,
    signals: &[(Signal, Color32, LineStyle); 2],
    marks: &[(&'static str, Color32, f64)],
) {
    ui.horizontal(|ui| {
        ui.label(format!(
            "{} — {}",
            protocol::Wheel::from_index(motor).map_or("motor", protocol::Wheel::label),
            if voltage { "voltage" } else { "speed" }
        ));
        ui.add_space(8.0);
        let names: Vec<String> = signals.iter().map(|(s, _, _)| s.label()).collect();
        let mut entries: Vec<Entry<'_>> = signals
            .iter()
            .zip(&names)
            .map(|((_, color, style), name)| Entry {
                name,
                color: *color,
                mark: if *style == LineStyle::Solid { Mark::Line } else { Mark::Dashed },
            })
            .collect();
        for (name, color, _) in marks {
            if !entries.iter().any(|e| e.name == *name) {
                entries.push(Entry { name, color: *color, mark: Mark::Dashed });
            }
        }
        super::legend::legend_ui(ui, &[plot_id], &entries);
    });
}

fn panel_ui(ui: &mut Ui, f: &Frame, motor: usize, voltage: bool, signals: [(Signal, Color32, LineStyle); 2]) -> Seen {
    let (id, axis) =
        if voltage { (format!("voltage{motor}"), "voltage [V]") } else { (format!("speed{motor}"), "speed [rad/s]") };
    let plot_id = ui.make_persistent_id(&id);
    let marks = markers(f.store, f.range, f.end_t_s, motor);
    heading_ui(ui, plot_id, motor, voltage, &signals, &marks);
    let plan = plan(ui.available_width(), f.t_s, f.range);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut drawn = Vec::new();
    for (signal, color, style) in signals {
        let points = decimate_columns(f.t_s, f.store.series.trace(signal), &plan);
        for p in points.iter().filter(|p| p[1].is_finite()) {
            (lo, hi) = (lo.min(p[1]), hi.max(p[1]));
        }
        drawn.extend(lines(&points, signal, color, style));
    }
    let fixed = f.fixed_y.then_some(if voltage { FIXED_VOLTAGE_V } else { FIXED_SPEED_RAD_S });
    let (y0, y1) = y_extent(lo, hi, fixed);
    let plot = f.plot(&id, plot_id, axis).include_y(y0).include_y(y1).auto_bounds(Vec2b::new(false, true));
    let response = plot.show(ui, |plot_ui| {
        if let Some((a, b)) = f.target {
            plot_ui.set_plot_bounds_x(a..=b);
        }
        for line in drawn {
            plot_ui.line(line);
        }
        for (name, color, t_s) in marks {
            plot_ui.vline(VLine::new(name, t_s).color(color).style(LineStyle::dashed_loose()));
        }
        for v in f.replay_cursor.iter().chain(&f.cursor_lines) {
            plot_ui.vline(v.clone());
        }
        plot_ui.pointer_coordinate().map(|p| p.x)
    });
    seen(ui, &response)
}

impl Frame<'_> {
    /// A plot on the page's shared time axis: its x and cursor linked to the others', the
    /// wheel left to the page (Ctrl+wheel zooms, drag pans, double-click resets), its own
    /// zoom forgotten when the view is reset.
    fn plot(&self, id: &str, plot_id: egui::Id, axis: &str) -> Plot<'static> {
        let plot = super::axes::with_axes(
            Plot::new(id.to_owned())
                .id(plot_id)
                .height(self.height - 18.0)
                .allow_scroll(false)
                .link_axis(self.group, Vec2b::new(true, false))
                .link_cursor(self.group, Vec2b::new(true, false)),
            "t [s]",
            axis,
        );
        if self.reset { plot.reset() } else { plot }
    }
}

/// What a plot saw of the user: every plot knows where the pointer is in its own coordinates;
/// only the one it is over says what it points at.
fn seen(ui: &Ui, response: &egui_plot::PlotResponse<Option<f64>>) -> Seen {
    let r = &response.response;
    let hover_t_s = response.inner.filter(|_| r.contains_pointer());
    let scrolled = r.hovered() && ui.input(|i| i.zoom_delta() != 1.0);
    let b = response.transform.bounds();
    Seen {
        hover_t_s,
        clicked_t_s: hover_t_s.filter(|_| r.clicked()),
        user_moved: r.dragged() || scrolled,
        shown: Some((b.min()[0], b.max()[0])),
        y_shown: (b.min()[1], b.max()[1]),
    }
}

/// Colours of the student's own signals, in the layout's order.
const USER_COLOURS: [Color32; 4] = [
    Color32::from_rgb(0x8c, 0x56, 0x4b),
    Color32::from_rgb(0xe3, 0x77, 0xc2),
    Color32::from_rgb(0x17, 0xbe, 0xcf),
    Color32::from_rgb(0xbc, 0xbd, 0x22),
];

/// The course stream's signals of the student's own (`name[unit]` in the layout), under the
/// four plots, on the same time axis; a missing value (a NaN sent) breaks the line.
fn user_panel_ui(ui: &mut Ui, f: &Frame) -> Seen {
    let user = &f.store.user;
    let names: Vec<String> = user
        .names
        .iter()
        .zip(&user.missing)
        .map(
            |((name, unit), missing)| {
                if *missing == 0 { format!("{name} [{unit}]") } else { format!("{name} [{unit}], {missing} missing") }
            },
        )
        .collect();
    let plot_id = ui.make_persistent_id("user signals");
    ui.horizontal(|ui| {
        ui.label("your signals");
        ui.add_space(8.0);
        let entries: Vec<Entry<'_>> = names
            .iter()
            .enumerate()
            .map(|(i, name)| Entry { name, color: USER_COLOURS[i % USER_COLOURS.len()], mark: Mark::Line })
            .collect();
        super::legend::legend_ui(ui, &[plot_id], &entries);
    });
    let plan = plan(ui.available_width(), f.t_s, f.range);
    let mut drawn = Vec::new();
    for (i, name) in names.iter().enumerate() {
        let Some(trace) = user.trace(i) else { continue };
        let len = trace.len().min(f.t_s.len());
        let points = decimate_columns(&f.t_s[..len], trace, &plan);
        let color = USER_COLOURS[i % USER_COLOURS.len()];
        drawn.extend(
            points
                .split(|p| p[0].is_nan() || p[1].is_nan())
                .filter(|seg| !seg.is_empty())
                .map(|seg| Line::new(name.clone(), PlotPoints::from(seg.to_vec())).color(color)),
        );
    }
    let response = f.plot("user signals", plot_id, "as each is named").show(ui, |plot_ui| {
        if let Some((a, b)) = f.target {
            plot_ui.set_plot_bounds_x(a..=b);
        }
        for line in drawn {
            plot_ui.line(line);
        }
        plot_ui.pointer_coordinate().map(|p| p.x)
    });
    seen(ui, &response)
}

/// The four plots over `span`, as a figure (motor 1 left, motor 2 right; speed above, voltage
/// below) and a table (time and the eight traces) of every sample in it.
pub fn figure(store: &Store, span: (f64, f64)) -> (station::export::Figure, station::export::Table) {
    use station::export::{Figure, FigureLine, FigurePanel, Table};
    let s = &store.series;
    let (a, b) = (s.t_s.partition_point(|&t| t < span.0), s.t_s.partition_point(|&t| t <= span.1));
    let t = s.t_s[a..b].to_vec();
    let values = |sig: Signal| -> Vec<f64> { s.trace(sig).values()[a..b].iter().map(|v| f64::from(*v)).collect() };
    let rgb = |c: Color32| [c.r(), c.g(), c.b()];
    let mut panels = Vec::new();
    for (m, voltage) in [(0, false), (1, false), (0, true), (1, true)] {
        let pair = if voltage {
            [(Signal::Command(m), COMMAND), (Signal::Voltage(m), VOLTAGE)]
        } else {
            [(Signal::Speed(m), SPEED), (Signal::Reference(m), REFERENCE)]
        };
        let line = |(sig, c): &(Signal, Color32)| FigureLine {
            name: sig.label(),
            x: t.clone(),
            y: values(*sig),
            rgb: rgb(*c),
            width: 2.0,
            dots: false,
        };
        let motor = protocol::Wheel::from_index(m).map_or("motor", protocol::Wheel::label);
        panels.push(FigurePanel {
            title: format!("{motor} — {}", if voltage { "voltage" } else { "speed" }),
            x_name: "t [s]".into(),
            y_name: if voltage { "voltage [V]" } else { "speed [rad/s]" }.into(),
            lines: pair.iter().map(line).collect(),
            x_span: Some(span),
        });
    }
    let mut table = Table::default();
    table.push("t [s]", t);
    for sig in Signal::ALL {
        table.push(sig.label(), values(sig));
    }
    (Figure { panels, cols: 2 }, table)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn autoscale_keeps_a_minimum_span_and_fixed_ranges_hold() {
        // Steady state: 8 ± 0.2 rad/s of ripple does not fill the plot.
        assert_eq!(y_extent(7.8, 8.2, None), (7.0, 9.0));
        assert_eq!(y_extent(0.0, 12.0, None), (0.0, 12.0));
        assert_eq!(y_extent(1.0, 9.0, Some(13.0)), (0.0, 13.0));
        assert_eq!(y_extent(-3.0, 5.0, Some(6.5)), (-6.5, 6.5));
        assert_eq!(y_extent(f64::INFINITY, f64::NEG_INFINITY, None), (-1.0, 1.0));
    }
}
