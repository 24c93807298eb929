//! Gains and setpoints per motor, each write confirmed by the robot's read-back.

use egui::{Color32, RichText, TextEdit, Ui};
use protocol::{Motor, Params};

use super::Intent;
use station::link::Command;
use station::store::{CommandRecord, CommandState};

/// What the user is typing, per motor (index 0 = motor 1 = left).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GainsForm {
    pub kp: [String; 2],
    pub ki: [String; 2],
    pub reference: [String; 2],
    /// Fields are seeded once from the first read-back, then left to the user.
    seeded: bool,
}

/// What the panel shows.
#[derive(Debug, Clone, Copy)]
pub struct GainsState<'a> {
    pub params: Option<&'a Params>,
    pub recent: &'a [CommandRecord],
    pub enabled: bool,
}

const MOTORS: [Motor; 2] = [Motor::Left, Motor::Right];

fn parse(field: &str, what: &str) -> Result<f32, String> {
    field.trim().replace(',', ".").parse::<f32>().map_err(|_| format!("{what}: “{field}” is not a number"))
}

pub fn gains_ui(ui: &mut Ui, form: &mut GainsForm, state: &GainsState<'_>) -> Option<Intent> {
    let mut intent = None;
    if let (false, Some(p)) = (form.seeded, state.params) {
        for m in 0..2 {
            form.kp[m] = p.kp[m].to_string();
            form.ki[m] = p.ki[m].to_string();
            form.reference[m] = p.reference_rad_s[m].to_string();
        }
        form.seeded = true;
    }
    ui.heading("Gains and setpoints");
    let mut error = None;
    ui.add_enabled_ui(state.enabled, |ui| {
        egui::Grid::new("gains").num_columns(4).striped(true).show(ui, |ui| {
            ui.label("");
            let headers = [ui.label("kp").id, ui.label("ki").id, ui.label("reference [rad/s]").id];
            ui.end_row();
            for (m, motor) in MOTORS.into_iter().enumerate() {
                let row = ui.label(protocol::Motor::label(m)).id;
                // Named "motor 1 (left) kp" etc. for screen readers (and UI tests).
                let fields = [(&mut form.kp[m], "kp"), (&mut form.ki[m], "ki"), (&mut form.reference[m], "ref")];
                for ((text, salt), header) in fields.into_iter().zip(headers) {
                    ui.add(TextEdit::singleline(text).desired_width(56.0).id_salt((salt, m)))
                        .labelled_by(row)
                        .labelled_by(header);
                }
                ui.end_row();
                ui.label("");
                if ui.button(format!("set gains {}", m + 1)).clicked() {
                    match (parse(&form.kp[m], "kp"), parse(&form.ki[m], "ki")) {
                        (Ok(kp), Ok(ki)) => intent = Some(Intent::Send(Command::SetGains { motor, kp, ki })),
                        (Err(e), _) | (_, Err(e)) => error = Some(e),
                    }
                }
                ui.label("");
                if ui.button(format!("set reference {}", m + 1)).clicked() {
                    match parse(&form.reference[m], "reference") {
                        Ok(rad_s) => intent = Some(Intent::Send(Command::SetReference { motor, rad_s })),
                        Err(e) => error = Some(e),
                    }
                }
                ui.end_row();
            }
        });
        let mut aw = state.params.is_none_or(|p| p.anti_windup);
        if ui.checkbox(&mut aw, "anti-windup (back-calculation)").changed() {
            intent = Some(Intent::Send(Command::SetAntiWindup(aw)));
        }
    });
    if let Some(e) = error {
        ui.colored_label(Color32::RED, e);
    }
    ui.separator();
    readback_ui(ui, state.params);
    ui.separator();
    recent_ui(ui, state.recent);
    intent
}

/// What the robot says it holds: the only truth about its gains.
fn readback_ui(ui: &mut Ui, params: Option<&Params>) {
    ui.label(RichText::new("Read-back from the robot").strong());
    let Some(p) = params else {
        ui.label("– (no Params received yet)");
        return;
    };
    for m in 0..2 {
        ui.monospace(format!(
            "motor {}: kp {:.3}  ki {:.3}  reference {:.2} rad/s",
            m + 1,
            p.kp[m],
            p.ki[m],
            p.reference_rad_s[m]
        ));
    }
    ui.monospace(format!("anti-windup {}", if p.anti_windup { "on" } else { "off" }));
}

fn recent_ui(ui: &mut Ui, recent: &[CommandRecord]) {
    ui.label(RichText::new("Writes").strong());
    if recent.is_empty() {
        ui.label("–");
    }
    for r in recent.iter().rev().take(6) {
        let seq = r.seq.map_or_else(|| "  –".to_owned(), |s| format!("#{s}"));
        let (text, color) = match &r.state {
            CommandState::Sending { attempt: 1 } => ("waiting for ack".to_owned(), Color32::GRAY),
            CommandState::Sending { attempt } => (format!("resent ({attempt}. try)"), Color32::YELLOW),
            CommandState::Confirmed { attempts: 1 } => ("confirmed".to_owned(), Color32::GREEN),
            CommandState::Confirmed { attempts } => (format!("confirmed after {attempts} tries"), Color32::GREEN),
            CommandState::Failed(f) => (f.to_string(), Color32::RED),
        };
        ui.horizontal_wrapped(|ui| {
            ui.monospace(format!("{seq} {}", r.cmd));
            ui.colored_label(color, text);
        });
    }
}
