//! Step metrics of the session, as `groundstation steps` prints them: one row per reference
//! step and motor, "—" where the data gives no figure.

use egui::Ui;
use station::analysis::steps::StepMetrics;

use super::Intent;

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "—".to_owned(), |v| format!("{v:.digits$}"))
}

pub fn steps_ui(ui: &mut Ui, steps: Option<&[StepMetrics]>) -> Option<Intent> {
    let mut intent = None;
    egui::CollapsingHeader::new("Step metrics").default_open(true).show(ui, |ui| {
        ui.horizontal(|ui| {
            if ui.button("Measure steps").on_hover_text("Every reference step of this session, per motor").clicked() {
                intent = Some(Intent::MeasureSteps);
            }
            ui.small("on the speed as measured; band 2 % or one encoder step; — where the data gives no figure");
        });
        let Some(steps) = steps else { return };
        if steps.is_empty() {
            ui.label("no reference steps in this session yet");
            return;
        }
        egui::ScrollArea::vertical().id_salt("steps").max_height(180.0).show(ui, |ui| {
            egui::Grid::new("step metrics").striped(true).show(ui, |ui| {
                for h in [
                    "t s",
                    "motor",
                    "from -> to",
                    "rise s",
                    "over %",
                    "settle s",
                    "steady err",
                    "peak V",
                    "clamp s",
                    "peak cmd V",
                    "IAE",
                ] {
                    ui.strong(h);
                }
                ui.end_row();
                for m in steps {
                    ui.label(format!("{:.2}", m.t_s));
                    ui.label(m.motor.to_string());
                    ui.label(format!("{:.2} -> {:.2}", m.from_rad_s, m.to_rad_s));
                    ui.label(opt(m.rise_s, 3));
                    ui.label(opt(m.overshoot_percent, 1));
                    ui.label(if m.settled { opt(m.settling_s, 3) } else { "never".to_owned() });
                    ui.label(match (m.steady_error_rad_s, m.steady_sd_rad_s) {
                        (Some(e), Some(sd)) => format!("{e:+.3} ± {sd:.3}"),
                        _ => "—".to_owned(),
                    });
                    ui.label(opt(m.peak_voltage_v, 2));
                    ui.label(opt(m.clamped_s, 2));
                    ui.label(opt(m.peak_command_v, 1));
                    ui.label(format!("{:.2}", m.iae));
                    ui.end_row();
                }
            });
        });
    });
    intent
}
