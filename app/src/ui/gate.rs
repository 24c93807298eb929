//! "Send these gains anyway?": the gate's refusal, in the window.

use egui::Context;
use station::analysis::gate::{GateCheck, GateDecision};

use super::Intent;

/// The refusal, with what it is judged on, and the two ways on: keep the gains in force, or
/// send these anyway (recorded as forced). `tuned`: the Tune panel's step, when they came
/// from it.
pub fn gate_ui(ctx: &Context, refused: &[(GateCheck, Option<station::analysis::tune::Target>)]) -> Option<Intent> {
    let mut intent = None;
    let modal = egui::Modal::new(egui::Id::unique("gate refused")).show(ctx, |ui| {
        ui.set_max_width(520.0);
        ui.heading("Gains not sent");
        for (check, _) in refused {
            ui.label(crate::words::gate(check, GateDecision::Refused));
            ui.small(format!(
                "The margins are of the loop linearised where the wheel turns ({:.2} rad/s per V, {:.0} ms time \
                 constant, {:.0} ms delay): the dead zone and the ceiling are outside them.",
                check.plant.0,
                check.plant.1 * 1000.0,
                check.plant.2 * 1000.0
            ));
        }
        ui.horizontal(|ui| {
            if ui.button("Keep the gains in force").clicked() {
                intent = Some(Intent::DismissGate);
            }
            let hover = "Sent, and recorded as forced past the gate";
            if ui.button("Send anyway").on_hover_text(hover).clicked() {
                intent = Some(Intent::SendRefusedAnyway);
            }
        });
    });
    if modal.should_close() && intent.is_none() {
        intent = Some(Intent::DismissGate);
    }
    intent
}

/// The gate's limits, as settings kept between sessions.
pub fn limits_ui(ui: &mut egui::Ui, limits: station::analysis::gate::GateLimits) -> Option<Intent> {
    let mut l = limits;
    egui::CollapsingHeader::new("Gate before sending gains").default_open(false).show(ui, |ui| {
        ui.small("Gains that break a limit are not sent without asking; a forced send is recorded.");
        egui::Grid::new("gate limits").num_columns(2).show(ui, |ui| {
            ui.label("phase margin at least [°]");
            ui.add(egui::DragValue::new(&mut l.min_phase_margin_deg).range(0.0..=90.0).speed(1.0));
            ui.end_row();
            ui.label("gain margin at least [dB]");
            ui.add(egui::DragValue::new(&mut l.min_gain_margin_db).range(0.0..=40.0).speed(0.5));
            ui.end_row();
            ui.label("swing after the step at most [rad/s]");
            ui.add(egui::DragValue::new(&mut l.max_oscillation_rad_s).range(0.05..=10.0).speed(0.05));
            ui.end_row();
            ui.label("voltage swing after the step at most [V]");
            ui.add(egui::DragValue::new(&mut l.max_voltage_swing_v).range(0.1..=6.0).speed(0.05));
            ui.end_row();
            ui.label("on the ±6 V clamp at most [s]");
            ui.add(egui::DragValue::new(&mut l.max_clamped_s).range(0.1..=3.0).speed(0.1));
            ui.end_row();
        });
        if ui.button("Defaults").clicked() {
            l = station::analysis::gate::GateLimits::default();
        }
    });
    (l != limits).then_some(Intent::SetGateLimits(l))
}
