//! Trigger mode of the live plots: per motor, each new event (a reference step by default, or
//! a trace crossing a level) laid at t = 0 over the last few, older ones fading, each labelled
//! with the gains it ran under, and the fitted model's prediction for each step dashed beside
//! it. Change the gains, step again, and the new response is drawn over the old ones.

use egui::{Color32, RichText, Ui};
use egui_plot::{Line, LineStyle, Plot, PlotPoints, VLine};
use protocol::Wheel;
use station::compare::trigger::{Event, Span, Sweep};
use station::session::{Predicted, Session, Triggered};

use super::compare::RUN_COLOURS;
use super::legend::Entry;

/// Trigger mode's settings and what it last computed.
#[derive(Debug, Clone)]
pub struct TriggerForm {
    /// The event as typed: `step`, `speed>5`, `voltage<1`.
    pub event: String,
    /// How many events are laid over each other.
    pub last: usize,
    pub span: Span,
    /// The sweeps last computed, and the samples and settings they are of: recomputed on
    /// every new sample (the newest sweep grows as the wheel answers), not on every frame.
    shown: Option<((usize, u64), [Triggered; 2])>,
}

impl Default for TriggerForm {
    fn default() -> Self {
        TriggerForm { event: "step".into(), last: 5, span: Span::default(), shown: None }
    }
}

/// Most events laid over each other: one colour each.
pub const MOST: usize = RUN_COLOURS.len();

fn controls_ui(ui: &mut Ui, form: &mut TriggerForm) -> Result<Event, String> {
    let parsed = form.event.trim().parse::<Event>().map_err(|e| e.to_string());
    ui.horizontal_wrapped(|ui| {
        let label = ui.label("trigger on").id;
        ui.add(egui::TextEdit::singleline(&mut form.event).desired_width(110.0))
            .labelled_by(label)
            .on_hover_text("step (a reference change), or a crossing: speed>5, voltage<1, command>6");
        let last = ui.label("last").id;
        ui.add(egui::DragValue::new(&mut form.last).range(1..=MOST)).labelled_by(last);
        let after = ui.label("seconds after").id;
        ui.add(egui::DragValue::new(&mut form.span.after_s).range(0.5..=20.0).speed(0.1)).labelled_by(after);
    });
    if let Err(e) = &parsed {
        ui.colored_label(Color32::from_rgb(200, 60, 60), e);
    }
    parsed
}

/// A sweep's legend name: when it happened and the gains it ran under.
fn name(s: &Sweep) -> String {
    let gains = s.gains.map_or_else(
        || "gains not reported".to_owned(),
        |(kp, ki, aw)| format!("kp {kp} ki {ki}{}", if aw { "" } else { " no anti-windup" }),
    );
    match s.step_rad_s {
        Some((from, to)) => format!("{:.1} s: {from:.1} to {to:.1}, {gains}", s.t0_s),
        None => format!("{:.1} s: {gains}", s.t0_s),
    }
}

fn points(t: &[f64], x: &[f64]) -> PlotPoints<'static> {
    PlotPoints::from(t.iter().zip(x).map(|(t, x)| [*t, if x.is_finite() { *x } else { f64::NAN }]).collect::<Vec<_>>())
}

/// One motor's sweeps, oldest faded, the newest drawn widest.
fn motor_plot(ui: &mut Ui, motor: Wheel, t: &Triggered, height: f32) {
    ui.label(format!("{} — speed from each event", motor.label()));
    ui.small(predicted_sentence(&t.predicted));
    let n = t.sweeps.len();
    let labels: Vec<(String, Color32)> = t
        .sweeps
        .iter()
        .enumerate()
        .map(|(i, s)| (name(s), RUN_COLOURS[i % MOST].gamma_multiply(0.3 + 0.7 * (i + 1) as f32 / n as f32)))
        .collect();
    let entries: Vec<Entry<'_>> = labels.iter().map(|(l, c)| Entry::line(l, *c)).collect();
    let id = super::legend::row(ui, ("trigger", motor.index()), &entries);
    let plot = Plot::new(("trigger", motor.index())).id(id).height(height).allow_scroll(false);
    super::axes::with_axes(plot, "time from the event [s]", "speed [rad/s]").show(ui, |p| {
        p.vline(VLine::new("event", 0.0).color(Color32::from_gray(140)));
        for (i, s) in t.sweeps.iter().enumerate() {
            let newest = i + 1 == n;
            let fade = 0.3 + 0.7 * (i + 1) as f32 / n as f32;
            let colour = RUN_COLOURS[i % MOST].gamma_multiply(fade);
            let label = name(s);
            p.line(Line::new(label.clone(), points(&s.t_rel_s, &s.speed_rad_s)).color(colour).width(if newest {
                2.5
            } else {
                1.2
            }));
            // One legend entry per event: its reference and prediction go under the same name.
            p.line(
                Line::new(label.clone(), points(&s.t_rel_s, &s.reference_rad_s))
                    .color(colour.gamma_multiply(0.6))
                    .style(LineStyle::dotted_dense()),
            );
            if let Some(pr) = &s.prediction {
                p.line(
                    Line::new(label.clone(), points(&pr.trace_t_s, &pr.trace_speed_rad_s))
                        .color(colour)
                        .style(LineStyle::Dashed { length: 8.0 }),
                );
            }
        }
    });
}

/// Where the predictions come from, in words.
fn predicted_sentence(p: &Predicted) -> String {
    match p {
        Predicted::Model { terms } => format!(
            "Solid: the wheel; dotted: its reference; dashed: what the model fitted in Analysis ({}) predicts \
             for each step with the gains it ran under.",
            terms.iter().fold("foptd".to_owned(), |acc, t| format!("{acc} + {t}"))
        ),
        Predicted::NoModel => {
            "Solid: the wheel; dotted: its reference. No prediction yet: analyse the session (Analysis, Analyse \
             this session) to fit a model."
                .to_owned()
        }
        Predicted::NotSteps => {
            "Solid: the wheel; dotted: its reference. No prediction for crossings: a prediction needs a step's \
             from and to."
                .to_owned()
        }
    }
}

/// The trigger view in place of the time plots.
pub fn trigger_ui(ui: &mut Ui, form: &mut TriggerForm, session: &mut Session) {
    let Ok(event) = controls_ui(ui, form) else { return };
    let samples = session.store().series.len();
    // What else the sweeps depend on: the event and span asked for, and the fitted model.
    let other = {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        (event.to_string(), form.last, form.span.before_s.to_bits(), form.span.after_s.to_bits()).hash(&mut h);
        session.analysis().generation().hash(&mut h);
        h.finish()
    };
    let (last, span) = (form.last, form.span);
    if form.shown.as_ref().is_none_or(|(key, _)| *key != (samples, other)) {
        let sweeps = Wheel::ALL.map(|w| session.trigger_sweeps(w, &event, last, span));
        form.shown = Some(((samples, other), sweeps));
    }
    let Some((_, shown)) = &form.shown else { return };
    if shown.iter().all(|t| t.sweeps.is_empty()) {
        ui.label(RichText::new(format!("No {event} event yet: each one is laid here at t = 0 as it happens.")));
    }
    let height = (ui.available_height() - 40.0).max(120.0);
    ui.columns(2, |cols| {
        for (w, ui) in Wheel::ALL.into_iter().zip(cols.iter_mut()) {
            motor_plot(ui, w, &shown[w.index()], height);
        }
    });
}
