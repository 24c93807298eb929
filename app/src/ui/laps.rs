//! The session's laps (line following): the lap table `groundstation laps` prints, and each
//! lap against the best on a distance axis, time gained or lost — live, or up to a replay's
//! cursor.

use egui::{Color32, RichText, Ui};
use egui_plot::{Line, Plot, PlotPoints};
use station::analysis::laps::{self, Lap};
use station::odometry;
use station::store::{Signal, Store};

use super::legend::Entry;

fn cell(v: Option<f64>, digits: usize, unit: &str) -> String {
    v.map_or_else(|| "—".to_owned(), |x| format!("{x:.digits$}{unit}"))
}

/// What the view shows, computed from the session up to the moment shown.
#[derive(Debug, Clone, PartialEq)]
pub struct Shown {
    source: laps::LapSource,
    found: Vec<Lap>,
    width: Option<laps::TrackWidth>,
    /// Per lap, time gained or lost against the best along the distance.
    deltas: Vec<Vec<[f64; 2]>>,
}

/// The laps of `store`'s first `n` samples, up to `until_t_s` (all of it live).
fn compute(store: &Store, n: usize, until_t_s: Option<f64>) -> Shown {
    let s = &store.series;
    let col = |sig: Signal| s.trace(sig).values()[..n].iter().map(|v| f64::from(*v)).collect::<Vec<f64>>();
    let (w1, w2, v1, v2) =
        (col(Signal::Speed(0)), col(Signal::Speed(1)), col(Signal::Voltage(0)), col(Signal::Voltage(1)));
    let t_s = &s.t_s[..n];
    let line = until_t_s.map_or_else(|| store.line.series.clone(), |t| store.line.series.until(t));
    let marks: Vec<f64> = store.lap_marks().into_iter().filter(|m| until_t_s.is_none_or(|t| *m <= t)).collect();
    let (source, found) = laps::laps_of(t_s, [&w1, &w2], Some([&v1, &v2]), &line, &marks);
    let width = laps::effective_track_width(&found, source);
    let deltas =
        if found.is_empty() { Vec::new() } else { laps::time_deltas(t_s, &odometry::integrate(t_s, &w1, &w2), &found) };
    Shown { source, found, width, deltas }
}

/// The lap table and the time-delta plot; `memo` keeps them between frames.
pub fn laps_ui(
    ui: &mut Ui,
    session: &station::session::Session,
    until_t_s: Option<f64>,
    memo: &mut super::memo::Memo<Shown>,
    exported: &mut super::export::Exported,
) {
    let store = session.store();
    let s = &store.series;
    let n = until_t_s.map_or(s.t_s.len(), |t| s.t_s.partition_point(|&x| x <= t));
    let others = store.line.series.t_s.len() + store.lap_marks().len();
    let Shown { source, found, width, deltas } = memo.get(n, others, || compute(store, n, until_t_s));
    let (source, found) = (*source, found.as_slice());
    ui.horizontal(|ui| {
        ui.heading("Laps");
        ui.label(if found.is_empty() { "none yet".to_owned() } else { source.describe().to_owned() });
    });
    if found.is_empty() {
        ui.label(
            "A lap is timed from the start line in the line byte, from lap marks (L, or the Lap button), or where \
             odometry closes on itself.",
        );
        return;
    }
    super::export::export_ui(ui, exported, session, "laps", || figure(found, deltas));
    table_ui(ui, found);
    if let Some(w) = width {
        ui.small(format!("track width: {}", w.verdict));
    }
    ui.label("time gained (−) or lost (+) against the best lap, along the lap");
    let named: Vec<(String, Color32)> = found
        .iter()
        .map(|l| {
            let name = format!("lap {}{}", l.lap, if l.best { " (best)" } else { "" });
            (name, if l.best { Color32::WHITE } else { lap_colour(l.lap) })
        })
        .collect();
    let entries: Vec<Entry<'_>> = named.iter().map(|(n, c)| Entry::line(n, *c)).collect();
    let id = super::legend::row(ui, "lap deltas", &entries);
    super::axes::with_axes(Plot::new("lap deltas").id(id), "distance into the lap [m]", "Δt [s]").show(ui, |plot| {
        for ((l, d), (name, colour)) in found.iter().zip(deltas).zip(&named) {
            let line = Line::new(name.as_str(), PlotPoints::from(d.clone())).color(*colour);
            plot.line(line.width(if l.best { 2.0 } else { 1.5 }));
        }
    });
}

/// The time-delta plot as a figure, and a table: each lap's figures as `laps` prints them,
/// then each lap's distance and time delta, a pair of columns per lap.
fn figure(found: &[Lap], deltas: &[Vec<[f64; 2]>]) -> (station::export::Figure, station::export::Table) {
    use station::export::{Figure, FigureLine, FigurePanel, Table};
    let mut lines = Vec::new();
    let mut table = Table::default();
    let col = |f: &dyn Fn(&Lap) -> f64| found.iter().map(f).collect::<Vec<f64>>();
    table.push("lap", col(&|l| l.lap as f64));
    table.push("start [s]", col(&|l| l.start_s));
    table.push("time [s]", col(&|l| l.time_s));
    table.push("mean wheel speed [rad/s]", col(&|l| l.mean_wheel_speed_rad_s));
    table.push("mean speed [m/s]", col(&|l| l.mean_speed_m_s));
    table.push("distance [m]", col(&|l| l.distance_m));
    for (l, d) in found.iter().zip(deltas) {
        let c = if l.best { Color32::from_gray(60) } else { lap_colour(l.lap) };
        let (x, y): (Vec<f64>, Vec<f64>) = d.iter().map(|p| (p[0], p[1])).unzip();
        let name = format!("lap {}{}", l.lap, if l.best { " (best)" } else { "" });
        table.push(format!("lap {} distance into the lap [m]", l.lap), x.clone());
        table.push(format!("lap {} Δt against the best [s]", l.lap), y.clone());
        lines.push(FigureLine { name, x, y, rgb: [c.r(), c.g(), c.b()], width: 2.0, dots: false });
    }
    let panel = FigurePanel {
        title: "time gained (−) or lost (+) against the best lap".into(),
        x_name: "distance into the lap [m]".into(),
        y_name: "Δt [s]".into(),
        lines,
        x_span: None,
    };
    (Figure { panels: vec![panel], cols: 1 }, table)
}

fn lap_colour(lap: usize) -> Color32 {
    const COLOURS: [Color32; 6] = [
        Color32::from_rgb(80, 170, 250),
        Color32::from_rgb(250, 130, 60),
        Color32::from_rgb(120, 220, 140),
        Color32::from_rgb(230, 90, 200),
        Color32::from_rgb(240, 210, 80),
        Color32::from_rgb(150, 150, 250),
    ];
    COLOURS[lap % COLOURS.len()]
}

fn table_ui(ui: &mut Ui, found: &[Lap]) {
    egui::Grid::new("laps table").striped(true).show(ui, |ui| {
        for h in [
            "lap",
            "start",
            "time",
            "ω̄ rad/s",
            "r·ω̄ m/s",
            "r·ω̄·T m",
            "odometry m",
            "on clamp",
            "line lost",
            "yaw err RMS",
        ] {
            ui.label(RichText::new(h).strong());
        }
        ui.end_row();
        for l in found {
            let time = RichText::new(format!("{:.2} s", l.time_s));
            ui.label(format!("{}{}", l.lap, if l.best { " best" } else { "" }));
            ui.label(format!("{:.2} s", l.start_s));
            ui.label(if l.best { time.strong() } else { time });
            ui.label(format!("{:.2}", l.mean_wheel_speed_rad_s));
            ui.label(format!("{:.3}", l.mean_speed_m_s));
            ui.label(format!("{:.2}", l.distance_m));
            ui.label(format!("{:.2}", l.odometry_distance_m));
            ui.label(cell(l.clamped_s, 2, " s"));
            ui.label(match (l.line_lost, l.line_lost_s) {
                (Some(n), Some(s)) => format!("{n}× {s:.2} s"),
                _ => "—".to_owned(),
            });
            ui.label(cell(l.yaw_error_rms, 3, ""));
            ui.end_row();
        }
    });
}
