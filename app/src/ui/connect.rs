//! Choosing the robot: the built-in simulation, a serial port, or UDP; v1 or the course stream.

use egui::{Color32, ComboBox, TextEdit, Ui};
use serde::{Deserialize, Serialize};

use super::Intent;
use station::link::ports::PortInfo;
use station::link::{Clock, LinkConfig, Source};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SourceKind {
    Sim,
    Serial,
    Udp,
}

/// The connection form; remembered between sessions (last port, baud, layout…).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ConnectForm {
    pub kind: SourceKind,
    pub port: String,
    pub baud: u32,
    pub udp_listen: String,
    pub udp_robot: String,
    pub legacy: bool,
    pub layout: String,
    pub effects: String,
    pub seed: u64,
    /// The simulated robot presses its keypad on a script until the first command.
    pub demo: bool,
    #[serde(skip)]
    pub error: Option<String>,
}

impl Default for ConnectForm {
    fn default() -> Self {
        ConnectForm {
            kind: SourceKind::Sim,
            port: String::new(),
            baud: protocol::BAUD_RATE,
            udp_listen: String::new(),
            udp_robot: String::new(),
            legacy: false,
            layout: "w1,w2,u1,u2".into(),
            effects: "lab".into(),
            seed: 1,
            demo: true,
            error: None,
        }
    }
}

impl ConnectForm {
    /// The form as the config a connection needs, or what is wrong with it.
    pub fn config(&self) -> Result<LinkConfig, String> {
        let source = match self.kind {
            SourceKind::Sim => Source::Sim {
                effects: self.effects.parse().map_err(|e| format!("effects: {e}"))?,
                seed: self.seed,
                clock: Clock::RealTime,
                demo: self.demo,
            },
            SourceKind::Serial => {
                if self.port.trim().is_empty() {
                    return Err("choose a serial port".into());
                }
                Source::Serial { path: self.port.trim().to_owned(), baud: self.baud }
            }
            SourceKind::Udp => Source::Udp {
                listen: self
                    .udp_listen
                    .trim()
                    .parse()
                    .map_err(|_| format!("listen address “{}” is not IP:PORT", self.udp_listen))?,
                robot: self
                    .udp_robot
                    .trim()
                    .parse()
                    .map_err(|_| format!("robot address “{}” is not IP:PORT", self.udp_robot))?,
            },
        };
        let legacy = if self.legacy { Some(self.layout.parse().map_err(|e| format!("layout: {e}"))?) } else { None };
        Ok(LinkConfig { source, legacy })
    }

    /// Fills the form from a config given on the command line.
    pub fn set_from(&mut self, config: &LinkConfig) {
        match &config.source {
            Source::Sim { effects, seed, demo, .. } => {
                self.kind = SourceKind::Sim;
                self.effects = effects.to_string();
                self.seed = *seed;
                self.demo = *demo;
            }
            Source::Serial { path, baud } => {
                self.kind = SourceKind::Serial;
                self.port.clone_from(path);
                self.baud = *baud;
            }
            Source::Udp { listen, robot } => {
                self.kind = SourceKind::Udp;
                self.udp_listen = listen.to_string();
                self.udp_robot = robot.to_string();
            }
        }
        self.legacy = config.legacy.is_some();
        if let Some(l) = &config.legacy {
            self.layout = l.to_string();
        }
    }
}

const BAUDS: [u32; 6] = [9_600, 38_400, 57_600, 115_200, 230_400, 921_600];

pub fn connect_ui(ui: &mut Ui, form: &mut ConnectForm, ports: &[PortInfo], connected: bool) -> Option<Intent> {
    let mut intent = None;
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
            SourceKind::Sim => {
                ui.label("effects");
                ui.add(
                    TextEdit::singleline(&mut form.effects).desired_width(120.0).hint_text("lab | none | dead_zone,…"),
                );
                let seed = ui.label("seed").id;
                ui.add(egui::DragValue::new(&mut form.seed)).labelled_by(seed);
                ui.checkbox(&mut form.demo, "demo keys")
                    .on_hover_text("The robot presses its own keypad on a script until you send a command");
            }
            SourceKind::Serial => {
                let selected = ports
                    .iter()
                    .find(|p| p.path == form.port)
                    .map_or(form.port.clone(), |p| format!("{} – {}", p.path, p.label));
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
            }
            SourceKind::Udp => {
                ui.label("listen on");
                ui.add(TextEdit::singleline(&mut form.udp_listen).desired_width(130.0).hint_text("e.g. 0.0.0.0:9090"));
                ui.label("robot at");
                ui.add(
                    TextEdit::singleline(&mut form.udp_robot).desired_width(130.0).hint_text("e.g. 192.168.4.1:9090"),
                );
            }
        }
        ui.checkbox(&mut form.legacy, "course stream")
            .on_hover_text("The course firmware's bare floats ('A' starts, 'B' stops)");
        if form.legacy {
            ui.add(TextEdit::singleline(&mut form.layout).desired_width(110.0).hint_text("w1,w2,u1,u2"))
                .on_hover_text("w = speed, r = reference, u = voltage, c = PI command, _ = ignore");
        }
        if connected {
            if ui.button("Disconnect").clicked() {
                intent = Some(Intent::Disconnect);
            }
        } else if ui.button("Connect").clicked() {
            match form.config() {
                Ok(c) => {
                    form.error = None;
                    intent = Some(Intent::Connect(c));
                }
                Err(e) => form.error = Some(e),
            }
        }
    });
    if let Some(e) = &form.error {
        ui.colored_label(Color32::RED, e);
    }
    intent
}
