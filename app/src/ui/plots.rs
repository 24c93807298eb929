//! Live plots: per motor, speed with its reference and voltage with the PI command; x axes
//! linked; follow mode, pause, zoom and pan; markers where setpoints or gains changed.

use egui::{Color32, Ui, Vec2b};
use egui_plot::{Legend, Line, LineStyle, Plot, PlotPoints, VLine};
use protocol::Motor;

use station::store::{Columns, MarkerKind, Signal, Store, decimate_columns, plan, shown_t_s};

/// How the plots look at the data; survives frames, not sessions.
#[derive(Debug, Clone, PartialEq)]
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
}

impl Default for PlotView {
    fn default() -> Self {
        PlotView { follow: true, window_s: 10.0, paused: false, x_range: (0.0, 10.0), zoom_request: None }
    }
}

const SPEED: Color32 = Color32::from_rgb(0x1f, 0x77, 0xb4);
const REFERENCE: Color32 = Color32::from_rgb(0xff, 0x7f, 0x0e);
const VOLTAGE: Color32 = Color32::from_rgb(0x2c, 0xa0, 0x2c);
const COMMAND: Color32 = Color32::from_rgb(0xd6, 0x27, 0x28);

fn controls_ui(ui: &mut Ui, view: &mut PlotView) {
    ui.horizontal(|ui| {
        ui.toggle_value(&mut view.follow, "Follow").on_hover_text("Keep the latest seconds in view");
        ui.add(egui::Slider::new(&mut view.window_s, 1.0..=120.0).logarithmic(true).suffix(" s").text("window"));
        let pause_label = if view.paused { "Resume" } else { "Pause" };
        if ui.button(pause_label).on_hover_text("Freeze the view; recording goes on").clicked() {
            view.paused = !view.paused;
        }
        if ui.button("Zoom in").clicked() {
            view.zoom_request = Some(0.5);
        }
        if ui.button("Zoom out").clicked() {
            view.zoom_request = Some(2.0);
        }
        if ui.button("Latest").on_hover_text("Back to follow mode").clicked() {
            view.follow = true;
            view.paused = false;
        }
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

/// The lines of one signal on a column plan: min/max decimated per pixel column, so the cost
/// of a frame does not grow with the history.
pub fn lines(
    plan: &Columns,
    t_s: &[f64],
    store: &Store,
    signal: Signal,
    color: Color32,
    style: LineStyle,
) -> Vec<Line<'static>> {
    let points = decimate_columns(t_s, store.series.trace(signal), plan);
    // NaN separates segments (link gaps); each segment is its own line under one legend name.
    points
        .split(|p| p[0].is_nan())
        .filter(|seg| !seg.is_empty())
        .map(|seg| Line::new(signal.label(), PlotPoints::from(seg.to_vec())).color(color).style(style))
        .collect()
}

fn markers(store: &Store, range: (f64, f64), until_t_s: f64, motor: usize) -> Vec<VLine> {
    store
        .markers
        .iter()
        .filter(|m| m.t_s >= range.0 && m.t_s <= range.1 && m.t_s <= until_t_s)
        .filter_map(|m| {
            let (name, color) = match m.kind {
                MarkerKind::Reference { motor: mm, .. } if mm == motor => ("setpoint change", Color32::from_gray(140)),
                MarkerKind::Gains { motor: mm, .. } if mm == motor => ("gain change", Color32::from_rgb(150, 90, 200)),
                MarkerKind::AntiWindup(_) => ("anti-windup switched", Color32::from_rgb(150, 90, 200)),
                MarkerKind::LinkLost | MarkerKind::LinkBack | MarkerKind::Reboot => {
                    ("link gap", Color32::from_rgb(200, 60, 60))
                }
                _ => return None,
            };
            Some(VLine::new(name, m.t_s).color(color).style(LineStyle::dashed_loose()))
        })
        .collect()
}

/// The plots, showing the session up to `until_t_s` (`None`: everything, live).
pub fn plots_ui(ui: &mut Ui, store: &Store, view: &mut PlotView, until_t_s: Option<f64>) {
    controls_ui(ui, view);
    let t_s = shown_t_s(store, until_t_s);
    let end_t_s = until_t_s.unwrap_or_else(|| store.last_t_s());
    let target = target_range(end_t_s, view);
    let group = ui.scope_id().with("linked_x");
    let height = ((ui.available_height() - 8.0) / 2.0).max(80.0);
    let mut shown = None;
    let mut user_moved = false;
    ui.columns(2, |cols| {
        for (motor, ui) in cols.iter_mut().enumerate() {
            let range = target.unwrap_or(view.x_range);
            let plan = plan(ui.available_width(), t_s, range);
            let panels = [
                (
                    format!("speed{motor}"),
                    "rad/s",
                    [
                        (Signal::Speed(motor), SPEED, LineStyle::Solid),
                        (Signal::Reference(motor), REFERENCE, LineStyle::dashed_dense()),
                    ],
                ),
                (
                    format!("voltage{motor}"),
                    "V",
                    // The command first, so the applied voltage is drawn over it where they agree.
                    [
                        (Signal::Command(motor), COMMAND, LineStyle::dashed_dense()),
                        (Signal::Voltage(motor), VOLTAGE, LineStyle::Solid),
                    ],
                ),
            ];
            for (id, unit, signals) in panels {
                ui.label(Motor::label(motor));
                let mut plot = Plot::new(id)
                    .height(height - 18.0)
                    .legend(Legend::default())
                    .link_axis(group, Vec2b::new(true, false))
                    .link_cursor(group, Vec2b::new(true, false))
                    .y_axis_label(unit)
                    .auto_bounds(Vec2b::new(false, true));
                if unit == "V" {
                    plot = plot.include_y(-6.5).include_y(6.5);
                }
                let response = plot.show(ui, |plot_ui| {
                    if let Some((a, b)) = target {
                        plot_ui.set_plot_bounds_x(a..=b);
                    }
                    for (signal, color, style) in signals {
                        for line in lines(&plan, t_s, store, signal, color, style) {
                            plot_ui.line(line);
                        }
                    }
                    for v in markers(store, range, end_t_s, motor) {
                        plot_ui.vline(v);
                    }
                });
                let r = &response.response;
                let scrolled =
                    r.hovered() && ui.input(|i| i.smooth_scroll_delta != egui::Vec2::ZERO || i.zoom_delta() != 1.0);
                user_moved |= r.dragged() || scrolled;
                let b = response.transform.bounds();
                shown = Some((b.min()[0], b.max()[0]));
            }
        }
    });
    // Dragging or zooming means the user wants to look somewhere: stop following.
    if user_moved {
        view.follow = false;
    }
    if let Some(r) = shown {
        view.x_range = r;
    }
}
