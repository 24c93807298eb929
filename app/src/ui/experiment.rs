//! The Experiment panel: pick a plan, motor and maximum voltage, see the plan drawn with its
//! length, Start; while it runs, a big Abort in the top bar (Escape too) and the phase with the
//! time left; afterwards, how it ended, the references to restore after an abort (on request
//! only: an abort leaves references 0) and an offer to analyse it.

use egui::{Color32, RichText, Ui};
use egui_plot::{Line, Plot, PlotPoints};
use protocol::Motor;
use station::experiment::plan::{Plan, PlanKind};
use station::experiment::{Progress, Run};

use super::Intent;

/// The user's choices.
#[derive(Debug, Clone, PartialEq)]
pub struct ExperimentForm {
    pub plan: PlanKind,
    pub motor: Motor,
    pub max_voltage_v: f64,
    /// The plan as drawn, rebuilt when a choice changes, and its trace (the robot's
    /// generator run tick by tick: computed once, not every frame).
    preview: Option<Plan>,
    trace: Vec<[f64; 2]>,
    /// The connected robot's protocol: a v4 robot generates a chirp, PRBS or multisine itself,
    /// an older one gets the laptop's levels, and the preview shows which.
    pub robot_protocol: u16,
}

impl Default for ExperimentForm {
    fn default() -> Self {
        ExperimentForm {
            plan: PlanKind::Ramp,
            motor: Motor::Both,
            max_voltage_v: 6.0,
            preview: None,
            trace: Vec::new(),
            robot_protocol: protocol::PROTOCOL_VERSION,
        }
    }
}

impl ExperimentForm {
    /// The plan the choices describe.
    pub fn plan(&mut self) -> &Plan {
        let fresh = || Plan::for_robot(self.plan, self.max_voltage_v, self.robot_protocol);
        let stale = self.preview.as_ref().is_none_or(|p| {
            p.kind != self.plan
                || p.max_voltage_v != self.max_voltage_v
                || p.on_robot != self.plan.on_robot(self.robot_protocol)
        });
        if stale {
            let plan = fresh();
            self.trace = plan.trace();
            self.preview = Some(plan);
        }
        self.preview.get_or_insert_with(fresh)
    }
}

/// What the panel shows besides the form.
#[derive(Debug, Clone, Copy)]
pub struct ExperimentState<'a> {
    pub running: Option<&'a Run>,
    /// Why Start is not possible now (`None`: it is).
    pub blocked: Option<&'a str>,
    pub note: Option<&'a str>,
    /// The references held before an experiment that stopped early (which left them 0).
    pub restorable: Option<[f32; 2]>,
    /// The segments the last experiment entered (name, session time), each analysable alone.
    pub segments: &'a [(String, f64)],
}

/// The running experiment, as a bar of its own under the top bar: the big Abort button, the
/// plan and its progress. Outside every scrolled panel, so it is on screen wherever the side
/// panel was scrolled to reach Start.
pub fn running_ui(ui: &mut Ui, run: &Run) -> Option<Intent> {
    let Progress { phase, elapsed_s, total_s } = run.progress();
    ui.horizontal(|ui| {
        let abort = egui::Button::new(RichText::new("ABORT (Esc)").size(22.0).color(Color32::WHITE).strong())
            .fill(Color32::from_rgb(190, 30, 30))
            .min_size(egui::vec2(220.0, 44.0));
        let clicked = ui.add(abort).on_hover_text("0 V and references 0: the robot stops").clicked();
        ui.vertical(|ui| {
            ui.label(
                RichText::new(format!("Experiment: {} on motor {}", run.plan().kind, run.motor().name())).strong(),
            );
            if let Some(side) = run.side_sentence() {
                ui.small(side);
            }
            ui.add(
                egui::ProgressBar::new((elapsed_s / total_s.max(1e-9)).clamp(0.0, 1.0) as f32)
                    .text(format!("{phase} · {:.0} s left", (total_s - elapsed_s).max(0.0))),
            );
        });
        clicked.then_some(Intent::AbortExperiment)
    })
    .inner
}

/// The form, the preview and Start.
pub fn experiment_ui(ui: &mut Ui, form: &mut ExperimentForm, state: &ExperimentState<'_>) -> Option<Intent> {
    let mut intent = None;
    ui.add_enabled_ui(state.running.is_none(), |ui| {
        ui.horizontal(|ui| {
            let plan = ui.label("plan").id;
            egui::ComboBox::from_id_salt("experiment plan")
                .selected_text(form.plan.name())
                .show_ui(ui, |ui| {
                    for k in PlanKind::ALL {
                        ui.selectable_value(&mut form.plan, k, k.name()).on_hover_text(k.purpose());
                    }
                })
                .response
                .labelled_by(plan);
            let motor = ui.label("on").id;
            egui::ComboBox::from_id_salt("experiment motor")
                .selected_text(motor_text(form.motor))
                .show_ui(ui, |ui| {
                    for m in [Motor::Left, Motor::Right, Motor::Both] {
                        ui.selectable_value(&mut form.motor, m, motor_text(m));
                    }
                })
                .response
                .labelled_by(motor);
        });
        ui.horizontal(|ui| {
            ui.label("max");
            ui.add(egui::DragValue::new(&mut form.max_voltage_v).range(0.25..=6.0).speed(0.05).suffix(" V"));
        });
        let plan = form.plan().clone();
        ui.small(format!("{} — {:.0} s, {} commands", plan.kind.purpose(), plan.duration_s, plan.setpoints.len()));
        if let Some(side) = plan.side_sentence(form.robot_protocol) {
            ui.small(side);
        }
        preview_plot(ui, &plan, &form.trace);
        match state.blocked {
            Some(why) => {
                ui.add_enabled(false, egui::Button::new("Start"));
                ui.colored_label(Color32::from_rgb(230, 160, 40), why);
            }
            None => {
                if ui.button("Start").on_hover_text("Records into recordings/; Escape aborts").clicked() {
                    intent = Some(Intent::StartExperiment { plan, motor: form.motor });
                }
            }
        }
    });
    if let Some(note) = state.note {
        ui.label(note);
        if state.running.is_none() {
            if let Some([r1, r2]) = state.restorable {
                let text = format!("Restore references ({r1:.1}, {r2:.1} rad/s)");
                let hover = "Sends the references held before the experiment: the wheels spin up to them";
                if ui.button(text).on_hover_text(hover).clicked() {
                    intent = Some(Intent::RestoreReferences);
                }
            }
            if ui.button("Analyse the experiment").clicked() {
                intent = Some(Intent::RunAnalysis(station::analysis::session::Scope::Experiment));
            }
            // A plan of several parts (the Lab plan, the frf-pair) analyses each alone too.
            if state.segments.len() > 1 {
                ui.horizontal_wrapped(|ui| {
                    ui.small("or only:");
                    for (index, (name, _)) in state.segments.iter().enumerate() {
                        if ui.small_button(name).on_hover_text("Analyse this segment of the experiment alone").clicked()
                        {
                            intent = Some(Intent::RunAnalysis(station::analysis::session::Scope::Segment { index }));
                        }
                    }
                });
            }
        }
    }
    intent
}

fn motor_text(m: Motor) -> &'static str {
    match m {
        Motor::Left => "motor 1 (left)",
        Motor::Right => "motor 2 (right)",
        Motor::Both => "both motors",
    }
}

/// The plan's voltage (or reference) against time, as steps.
fn preview_plot(ui: &mut Ui, plan: &Plan, trace: &[[f64; 2]]) {
    let points = trace.to_vec();
    let unit = if plan.open_loop() { "voltage [V]" } else { "reference [rad/s]" };
    let plot = Plot::new(("experiment preview", plan.kind.name()))
        .height(110.0)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false);
    super::axes::with_axes(plot, "t [s]", unit)
        // Drawn as a line, not as egui_plot's band: the band joins the two ends of each
        // vertical step to the next step's, and drew the steps as a slanted ribbon.
        .show(ui, |p| p.line(Line::new(plan.kind.name(), PlotPoints::from(points)).allow_band(false)));
}
