//! Where the robot went: the wheel speeds integrated into its track (differential-drive
//! odometry), live or up to the replay's cursor, coloured by time, by speed or by the line
//! follower's yaw error, with the pose at the cursor marked. On a known line-following track
//! (the built-in robot's) the track is drawn under it, and the path starts where the robot
//! was put on it.

use egui::{Color32, Ui};
use egui_plot::{Line, Plot, PlotPoints, Points};
use station::line::Track;
use station::odometry::{self, Pose};
use station::store::{Signal, Store};

use super::legend::{Entry, Mark};

/// What the path's colour shows.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub enum Colour {
    #[default]
    Time,
    Speed,
    /// The line follower's yaw error: how far off the line the robot was there.
    YawError,
}

/// The view's state.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct PathView {
    pub show: bool,
    pub colour: Colour,
    /// The lap table and the laps against the best, instead of the path.
    pub laps: bool,
    /// The track width the laps say, kept between frames.
    pub width: super::memo::Memo<Option<station::analysis::laps::TrackWidth>>,
    /// The lap table's laps and deltas, kept between frames.
    pub laps_shown: super::memo::Memo<super::laps::Shown>,
    /// The last "Save PNG + CSV" of the Laps view.
    pub laps_exported: super::export::Exported,
}

/// Points drawn at most: a long session is thinned evenly (the pose itself is exact).
const MAX_POINTS: usize = 4000;
const CHUNKS: usize = 24;

/// The poses of the session up to `until_t_s` (all of it live).
/// The poses the view draws (see [`odometry::of_store`]).
pub fn poses(store: &Store, until_t_s: Option<f64>) -> Vec<Pose> {
    odometry::of_store(store, until_t_s)
}

/// Blue → orange along `x` in 0..=1.
fn gradient(x: f64) -> Color32 {
    let x = x.clamp(0.0, 1.0) as f32;
    let lerp = |a: u8, b: u8| (f32::from(a) + (f32::from(b) - f32::from(a)) * x) as u8;
    Color32::from_rgb(lerp(0x1f, 0xff), lerp(0x77, 0x7f), lerp(0xb4, 0x0e))
}

/// `poses` placed on `track` where the robot started (the built-in robot starts
/// [`firmware_shim`'s] 15 cm before its start line, heading along it).
fn on_track(poses: Vec<Pose>, track: &Track) -> Vec<Pose> {
    let (x0, y0, h0) = track.pose_at(-station::line::START_BEFORE_M);
    let (s, c) = h0.sin_cos();
    poses
        .into_iter()
        .map(|p| Pose {
            x_m: x0 + c * p.x_m - s * p.y_m,
            y_m: y0 + s * p.x_m + c * p.y_m,
            heading_rad: p.heading_rad + h0,
            ..p
        })
        .collect()
}

/// The path odometry gives up to `until_t_s`, coloured by time, speed or yaw error, over the
/// track the robot drove on and beside the path a measured track width gives, where it differs.
pub fn path_ui(ui: &mut Ui, store: &Store, view: &mut PathView, until_t_s: Option<f64>, track: Option<&Track>) {
    let poses = match track {
        Some(t) => on_track(poses(store, until_t_s), t),
        None => poses(store, until_t_s),
    };
    let has_line = !store.line.series.is_empty();
    if view.colour == Colour::YawError && !has_line {
        view.colour = Colour::Time;
    }
    header_ui(ui, view, &poses, has_line);
    ui.small(format!(
        "odometry from the wheel speeds (r = {} m, track {} m): it drifts as wheels slip",
        protocol::contract::WHEEL_RADIUS_M,
        protocol::contract::TRACK_M
    ));
    let (width, corrected) = corrected_path(ui, store, view, until_t_s, track);
    let step = poses.len().div_ceil(MAX_POINTS).max(1);
    let thin: Vec<&Pose> = poses.iter().step_by(step).chain(poses.last()).collect();
    let speed_of = |p: &Pose| {
        let s = &store.series;
        let t = p.t_s;
        let w = |m| s.value_at(Signal::Speed(m), t).map_or(0.0, f64::from);
        odometry::forward_speed_m_s(w(0), w(1))
    };
    let top_speed = thin.iter().map(|p| speed_of(p).abs()).fold(1e-9, f64::max);
    let yaw_of = |p: &Pose| store.line.series.at(p.t_s).map_or(0.0, |l| f64::from(l.yaw_error).abs());
    // The largest yaw error the sensor can give (28 mm over 85 mm) is full orange.
    let top_yaw = f64::from(station::line::yaw_error(0b0000_0001));
    let (t0, t1) = (thin.first().map_or(0.0, |p| p.t_s), thin.last().map_or(1.0, |p| p.t_s));
    let track_name = track.map(|t| format!("track {}", t.name));
    let corrected_name = width.as_ref().map(|w| format!("odometry with {:.3} m", w.effective_m));
    let mut entries = vec![Entry::line("odometry", gradient(0.5))];
    if let Some(n) = corrected_name.as_deref().filter(|_| !corrected.is_empty()) {
        entries.push(Entry { name: n, color: Color32::from_rgb(120, 220, 140), mark: Mark::Dashed });
    }
    if let Some(n) = &track_name {
        entries.extend([Entry::line(n, Color32::GRAY), Entry::line("start line", Color32::WHITE)]);
    }
    if !poses.is_empty() {
        entries.push(Entry { name: "robot", color: Color32::WHITE, mark: Mark::Dot });
    }
    let id = super::legend::row(ui, "path", &entries);
    super::axes::with_axes(Plot::new("path").id(id).data_aspect(1.0), "x [m]", "y [m]").show(ui, |plot| {
        if let Some(t) = track {
            draw_track(plot, t);
        }
        if !corrected.is_empty() {
            let step = corrected.len().div_ceil(MAX_POINTS).max(1);
            let pts: Vec<[f64; 2]> = corrected.iter().step_by(step).map(|p| [p.x_m, p.y_m]).collect();
            let name = width.as_ref().map_or_else(String::new, |w| format!("odometry with {:.3} m", w.effective_m));
            plot.line(
                Line::new(name, PlotPoints::from(pts))
                    .color(Color32::from_rgb(120, 220, 140))
                    .style(egui_plot::LineStyle::dashed_loose())
                    .width(1.5),
            );
        }
        let per = thin.len().div_ceil(CHUNKS).max(2);
        for chunk in thin.chunks(per).enumerate().map(|(i, c)| (i, c, thin.get((i + 1) * per))) {
            let (_, points, next) = chunk;
            let mut pts: Vec<[f64; 2]> = points.iter().map(|p| [p.x_m, p.y_m]).collect();
            if let Some(n) = next {
                pts.push([n.x_m, n.y_m]);
            }
            let mid = points[points.len() / 2];
            let c = match view.colour {
                Colour::Speed => gradient(speed_of(mid).abs() / top_speed),
                Colour::YawError => gradient(yaw_of(mid) / top_yaw),
                Colour::Time => gradient((mid.t_s - t0) / (t1 - t0).max(1e-9)),
            };
            plot.line(Line::new("odometry", PlotPoints::from(pts)).color(c).width(2.0));
        }
        if let Some(p) = poses.last() {
            draw_robot(plot, p);
        }
    });
}

/// Laps that say the robot turns with another track width: that width, said, and the path
/// odometry gives with it (drawn beside the raw one).
fn corrected_path(
    ui: &mut Ui,
    store: &Store,
    view: &mut PathView,
    until_t_s: Option<f64>,
    track: Option<&Track>,
) -> (Option<station::analysis::laps::TrackWidth>, Vec<Pose>) {
    let others = store.line.series.t_s.len() + store.lap_marks().len();
    let width = view
        .width
        .get(store.series.len(), others, || station::analysis::laps::track_width_of_store(store))
        .clone()
        .filter(|w| w.differs);
    if let Some(w) = &width {
        ui.small(format!("track width: {}", w.verdict));
    }
    let corrected: Vec<Pose> = match (&width, track) {
        (Some(w), Some(t)) => on_track(odometry::of_store_with(store, until_t_s, w.effective_m), t),
        (Some(w), None) => odometry::of_store_with(store, until_t_s, w.effective_m),
        (None, _) => Vec::new(),
    };
    (width, corrected)
}

/// The view's title row: the colouring and where the robot is now, how far it drove.
fn header_ui(ui: &mut Ui, view: &mut PathView, poses: &[Pose], has_line: bool) {
    ui.horizontal(|ui| {
        ui.heading("Path");
        ui.selectable_value(&mut view.colour, Colour::Time, "colour by time");
        ui.selectable_value(&mut view.colour, Colour::Speed, "colour by speed");
        if has_line {
            ui.selectable_value(&mut view.colour, Colour::YawError, "colour by yaw error");
        }
        match poses.last() {
            Some(p) => {
                let distance = odometry::distance_m(poses);
                ui.label(format!(
                    "at {:.2} s: x {:.3} m, y {:.3} m, heading {:.1}°, {:.2} m driven",
                    p.t_s,
                    p.x_m,
                    p.y_m,
                    p.heading_rad.to_degrees(),
                    distance
                ));
            }
            None => {
                ui.label("no samples yet");
            }
        }
    });
}

/// The track's centreline and its start line, under the path.
fn draw_track(plot: &mut egui_plot::PlotUi<'_>, t: &Track) {
    let line: Vec<[f64; 2]> = t.centreline().step_by(5).map(|(x, y)| [x, y]).collect();
    plot.line(Line::new(format!("track {}", t.name), PlotPoints::from(line)).color(Color32::GRAY).width(4.0));
    let across = station::line::START_LINE_ACROSS_M / 2.0;
    plot.line(Line::new("start line", vec![[0.0, -across], [0.0, across]]).color(Color32::WHITE).width(3.0));
}

/// The robot now: a dot and a nose along its heading.
fn draw_robot(plot: &mut egui_plot::PlotUi<'_>, p: &Pose) {
    plot.points(Points::new("robot", vec![[p.x_m, p.y_m]]).radius(5.0).color(Color32::WHITE));
    let nose = 0.08;
    let tip = [p.x_m + nose * p.heading_rad.cos(), p.y_m + nose * p.heading_rad.sin()];
    plot.line(Line::new("heading", vec![[p.x_m, p.y_m], tip]).color(Color32::WHITE).width(2.5));
}
