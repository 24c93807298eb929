//! The line follower (protocol v3): the 8-photodiode sensor as cells lit at the moment shown
//! (live, or at a replay's cursor), the yaw error and command over the last seconds, and the
//! base speed and K, each write confirmed by the robot's read-back.

use egui::{Color32, RichText, Sense, TextEdit, Ui, vec2};
use egui_plot::{Line, Plot, PlotPoints};
use protocol::{LineParams, LineSample};
use station::link::Command;
use station::store::{CommandRecord, CommandState, LineSeries};

use super::Intent;
use super::legend::Entry;

/// What the user is typing; fields nobody edits follow the robot's read-back.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LineForm {
    pub base_speed: String,
    pub k: String,
    pub edited: bool,
}

/// What the panel shows.
#[derive(Debug, Clone, Copy)]
pub struct LineState<'a> {
    /// The robot's read-back, once it sent one.
    pub params: Option<LineParams>,
    /// The tick at the moment shown.
    pub now: Option<LineSample>,
    pub series: &'a LineSeries,
    /// The moment shown (a replay's cursor), or the last tick live.
    pub at_t_s: Option<f64>,
    pub recent: &'a [CommandRecord],
    pub enabled: bool,
    /// How many lap marks were made (the `L` key, the Lap button), and the last one's time.
    pub last_lap_mark: Option<(usize, f64)>,
}

const LIT: Color32 = Color32::from_rgb(250, 210, 60);
const DARK: Color32 = Color32::from_rgb(45, 45, 50);
/// The yaw traces show this much before the moment.
const TRACE_S: f64 = 10.0;

/// The 8 cells, the robot's left on the left (bit 7) as a student behind the robot sees them.
/// Each cell is named for screen readers (and UI tests): "photodiode 3 lit".
pub fn cells_ui(ui: &mut Ui, line: Option<u8>) {
    ui.horizontal(|ui| {
        ui.small("left");
        for n in (0..8u8).rev() {
            let lit = line.is_some_and(|b| b >> n & 1 == 1);
            let (rect, response) = ui.allocate_exact_size(vec2(18.0, 18.0), Sense::hover());
            ui.painter().rect_filled(rect, 3.0, if lit { LIT } else { DARK });
            let name = format!("photodiode {n} {}", if lit { "lit" } else { "dark" });
            response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Label, true, name.clone()));
        }
        ui.small("right");
    });
}

fn parse(field: &str, what: &str) -> Result<f32, String> {
    field.trim().replace(',', ".").parse::<f32>().map_err(|_| format!("{what}: “{}” is not a number", field.trim()))
}

/// The last line-follower write and what became of it, in words.
fn last_write(recent: &[CommandRecord]) -> Option<String> {
    let r = recent.iter().rev().find(|r| matches!(r.cmd, Command::SetLineFollow { .. }))?;
    Some(match &r.state {
        CommandState::Sending { attempt } if *attempt > 1 => format!("{}: sending ({attempt}. try)", r.cmd),
        CommandState::Sending { .. } => format!("{}: sending", r.cmd),
        CommandState::Confirmed { .. } => format!("{}: ok", r.cmd),
        CommandState::Failed(f) => format!("{}: {f}", r.cmd),
    })
}

pub fn line_ui(ui: &mut Ui, form: &mut LineForm, state: &LineState<'_>) -> Vec<Intent> {
    let mut intents = Vec::new();
    let p = state.params.unwrap_or(LineParams {
        following: false,
        base_speed_rad_s: station::line::LAB_BASE_SPEED_RAD_S,
        k: station::line::LAB_K,
    });
    if !form.edited {
        form.base_speed = p.base_speed_rad_s.to_string();
        form.k = p.k.to_string();
    }
    cells_ui(ui, state.now.map(|l| l.line));
    match state.now {
        Some(l) => ui.label(
            RichText::new(format!(
                "esl {:+.1} mm · yaw error {:+.3} · yaw command {}",
                station::line::esl_m(l.line) * 1000.0,
                l.yaw_error,
                // A MATLAB file holds the byte alone: its command is not known.
                if l.yaw_command.is_finite() { format!("{:+.2}", l.yaw_command) } else { "not recorded".into() }
            ))
            .monospace(),
        ),
        None => ui.small("no line ticks yet: they come while the robot follows the line"),
    };
    yaw_plot_ui(ui, state.series, state.at_t_s);
    ui.label(if p.following { "following the line" } else { "not following" });
    ui.add_enabled_ui(state.enabled, |ui| {
        egui::Grid::new("line form").num_columns(2).show(ui, |ui| {
            let base = ui.label("base speed [rad/s]").id;
            let r = ui.add(TextEdit::singleline(&mut form.base_speed).desired_width(56.0)).labelled_by(base);
            form.edited |= r.changed();
            ui.end_row();
            let k = ui.label("K").id;
            let r = ui.add(TextEdit::singleline(&mut form.k).desired_width(56.0)).labelled_by(k);
            form.edited |= r.changed();
            ui.end_row();
        });
        ui.horizontal(|ui| {
            let follow = ui.button(if p.following { "Set" } else { "Follow the line" }).clicked();
            let stop = p.following && ui.button("Stop").clicked();
            if follow || stop {
                match (parse(&form.base_speed, "base speed"), parse(&form.k, "K")) {
                    (Ok(base_speed_rad_s), Ok(k)) => {
                        intents.push(Intent::Send(Command::SetLineFollow { following: !stop, base_speed_rad_s, k }));
                        form.edited = false;
                    }
                    (Err(e), _) | (_, Err(e)) => {
                        ui.colored_label(Color32::RED, e);
                    }
                }
            }
            if ui.button("Lap (L)").on_hover_text("Mark a lap here: laps are timed between marks").clicked() {
                intents.push(Intent::MarkLap);
            }
        });
        if let Some((n, t)) = state.last_lap_mark {
            ui.small(format!("lap mark {n} at {t:.2} s (Laps times the laps between marks)"));
        }
    });
    if let Some(w) = last_write(state.recent) {
        ui.small(w);
    }
    intents
}

/// Yaw error and yaw command over the [`TRACE_S`] before the moment.
fn yaw_plot_ui(ui: &mut Ui, series: &LineSeries, at_t_s: Option<f64>) {
    let end = at_t_s.or_else(|| series.t_s.last().copied()).unwrap_or(0.0);
    let (i, j) = (series.t_s.partition_point(|&t| t < end - TRACE_S), series.t_s.partition_point(|&t| t <= end));
    let pts = |v: &[f32]| -> PlotPoints {
        (i..j).filter(|&k| v[k].is_finite()).map(|k| [series.t_s[k], f64::from(v[k])]).collect::<Vec<[f64; 2]>>().into()
    };
    // In the side panel the wheel scrolls the panel: the plot follows the moment and takes no
    // zoom or pan of its own (the traces would vanish and it would stop following).
    let (error, command) = (Color32::from_rgb(80, 170, 250), Color32::from_rgb(250, 130, 60));
    let id = super::legend::row(ui, "yaw", &[Entry::line("yaw error", error), Entry::line("yaw command", command)]);
    let plot = Plot::new("yaw").id(id).height(110.0).allow_scroll(false).allow_zoom(false).allow_drag(false);
    super::axes::with_axes(plot, "t [s]", "yaw").show(ui, |plot| {
        plot.line(Line::new("yaw error", pts(&series.yaw_error)).color(error));
        plot.line(Line::new("yaw command", pts(&series.yaw_command)).color(command));
    });
}
