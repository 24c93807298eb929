//! Choosing the robot: the built-in simulation, a serial port, or UDP; v1 or the course stream.

use egui::{Color32, ComboBox, TextEdit, Ui};
use serde::{Deserialize, Serialize};

use super::Intent;
use station::link::ports::PortInfo;
use station::settings::{SourceKind, SourceSettings};

/// The connection form; remembered between sessions (last port, baud, layout…).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ConnectForm {
    /// What the user typed: the same settings type the command line fills.
    #[serde(flatten)]
    pub source: SourceSettings,
    #[serde(skip)]
    pub error: Option<String>,
    /// The settings the link in use was made with: a field changed since then takes effect only
    /// on the next Connect, and the bar says so.
    #[serde(skip)]
    pub applied: Option<SourceSettings>,
}

const BAUDS: [u32; 6] = [9_600, 38_400, 57_600, 115_200, 230_400, 921_600];

/// The top bar's connection form: the source and its fields, the course stream's layout, and
/// Connect or Disconnect; a form that does not make a link says why under it.
pub fn connect_ui(ui: &mut Ui, form: &mut ConnectForm, ports: &[PortInfo], connected: bool) -> Option<Intent> {
    let mut intent = None;
    let ConnectForm { source: form, error, applied } = form;
    if !connected {
        *applied = None;
    } else if applied.is_none() {
        *applied = Some(form.clone());
    }
    ui.horizontal_wrapped(|ui| {
        let robot_label = ui.label("Robot:").id;
        ComboBox::from_id_salt("source")
            .selected_text(match form.kind {
                SourceKind::Sim => "Simulated robot",
                SourceKind::Serial => "Serial port",
                SourceKind::Udp => "UDP (Wi-Fi bridge)",
            })
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut form.kind, SourceKind::Sim, "Simulated robot");
                ui.selectable_value(&mut form.kind, SourceKind::Serial, "Serial port");
                ui.selectable_value(&mut form.kind, SourceKind::Udp, "UDP (Wi-Fi bridge)");
            })
            .response
            .labelled_by(robot_label);
        match form.kind {
            SourceKind::Sim => sim_fields(ui, form),
            SourceKind::Serial => intent = serial_fields(ui, form, ports),
            SourceKind::Udp => udp_fields(ui, form),
        }
        ui.checkbox(&mut form.legacy, "course stream")
            .on_hover_text("The course firmware's bare floats ('A' starts, 'B' stops)");
        if form.legacy {
            ui.add(TextEdit::singleline(&mut form.layout).desired_width(110.0).hint_text("w1,w2,u1,u2"))
                .on_hover_text("w = speed, r = reference, u = voltage, c = PI command, _ = ignore");
        }
        if connected {
            if applied.as_ref().is_some_and(|a| a != form) {
                ui.colored_label(Color32::from_rgb(0xd0, 0xa0, 0x30), "changed: takes effect when you connect again")
                    .on_hover_text("The link in use keeps the settings it was made with: Disconnect, then Connect");
            }
            if ui.button("Disconnect").clicked() {
                intent = Some(Intent::Disconnect);
            }
        } else if ui.button("Connect").clicked() {
            match form.config() {
                Ok(c) => {
                    *error = None;
                    intent = Some(Intent::Connect(c));
                }
                Err(e) => *error = Some(e.to_string()),
            }
        }
    });
    if let Some(e) = error {
        ui.colored_label(Color32::RED, e);
    }
    intent
}

/// The built-in robot's fields: its effects, seed, demo keys and track.
fn sim_fields(ui: &mut Ui, form: &mut SourceSettings) {
    ui.label("effects");
    // Wide enough for the list typed (the top bar wraps), the whole list on hover.
    let width = (form.effects.chars().count() as f32 * 7.5).clamp(120.0, 320.0);
    let hover = if form.effects.is_empty() { "lab | none | dead_zone,…".to_owned() } else { form.effects.clone() };
    ui.add(TextEdit::singleline(&mut form.effects).desired_width(width).hint_text("lab | none | dead_zone,…"))
        .on_hover_text(hover);
    let seed = ui.label("seed").id;
    ui.add(egui::DragValue::new(&mut form.seed)).labelled_by(seed);
    ui.checkbox(&mut form.demo, "demo keys")
        .on_hover_text("The robot presses its own keypad on a script until you send a command (on a track: it starts following the line)");
    let track = ui.label("track").id;
    let shown = if form.track.is_empty() { "none".to_owned() } else { form.track.clone() };
    ComboBox::from_id_salt("track")
        .selected_text(shown)
        .show_ui(ui, |ui| {
            ui.selectable_value(&mut form.track, String::new(), "none");
            for name in station::line::BUILT_IN {
                ui.selectable_value(&mut form.track, name.to_owned(), name);
            }
        })
        .response
        .labelled_by(track)
        .on_hover_text("A line-following track for the robot's line sensor (gui --track FILE for your own)");
}

/// A serial port's fields: the port (listed or typed), Refresh, the baud rate.
fn serial_fields(ui: &mut Ui, form: &mut SourceSettings, ports: &[PortInfo]) -> Option<Intent> {
    let mut intent = None;
    let selected =
        ports.iter().find(|p| p.path == form.port).map_or(form.port.clone(), |p| format!("{} – {}", p.path, p.label));
    ComboBox::from_id_salt("port").selected_text(selected).width(260.0).show_ui(ui, |ui| {
        for p in ports {
            ui.selectable_value(&mut form.port, p.path.clone(), format!("{} – {}", p.path, p.label));
        }
    });
    ui.add(TextEdit::singleline(&mut form.port).desired_width(120.0).hint_text("/dev/ttyACM0"));
    if ui.button("Refresh").on_hover_text("List the ports again").clicked() {
        intent = Some(Intent::RefreshPorts);
    }
    ComboBox::from_id_salt("baud").selected_text(form.baud.to_string()).show_ui(ui, |ui| {
        for b in BAUDS {
            ui.selectable_value(&mut form.baud, b, b.to_string());
        }
    });
    intent
}

/// The Wi-Fi bridge's fields: where to listen and where the robot is.
fn udp_fields(ui: &mut Ui, form: &mut SourceSettings) {
    ui.label("listen on");
    ui.add(TextEdit::singleline(&mut form.udp_listen).desired_width(130.0).hint_text("e.g. 0.0.0.0:9090"));
    ui.label("robot at");
    ui.add(TextEdit::singleline(&mut form.udp_robot).desired_width(130.0).hint_text("e.g. 192.168.4.1:9090"));
}
