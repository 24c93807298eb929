//! The Tune panel: the fitted model of each motor, a target, and the predicted step for the
//! proposed gains, the gains in use and whatever is being typed (updated as it is typed), then
//! Send gains through the same acknowledged write as the gains panel.

use egui::{Color32, Ui};
use egui_plot::{Line, Plot, PlotPoints};
use protocol::Params;
use station::analysis::MotorAnalysis;
use station::analysis::steps::StepMetrics;
use station::analysis::tune::{self, Target};

use super::Intent;
use super::legend::Entry;

/// What is typed, and the last proposal per motor.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TuneForm {
    pub motor: usize,
    pub to_rad_s: String,
    pub overshoot_pct: String,
    pub kp: String,
    pub ki: String,
    pub proposed: [Option<(f64, f64)>; 2],
    /// The predictions drawn last frame: made again only when their gains, target or model
    /// change, not on every frame.
    pub cache: PredictionCache,
    /// What became of the last Export C header.
    pub exported: Option<String>,
}

impl TuneForm {
    /// A design for motor index `motor` came back: it is proposed and put in the fields.
    pub fn proposed(&mut self, motor: usize, kp: f64, ki: f64) {
        if let Some(p) = self.proposed.get_mut(motor) {
            *p = Some((kp, ki));
            self.kp = kp.to_string();
            self.ki = ki.to_string();
        }
    }
}

/// What a prediction was made from: motor, gains, target, and the analysis' generation.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PredictionKey {
    motor: usize,
    kp: f64,
    ki: f64,
    target: Target,
    model_generation: u64,
}

/// Step predictions by what they were made from, kept while they are drawn.
#[derive(Debug, Clone, Default)]
pub struct PredictionCache {
    entries: Vec<(PredictionKey, tune::Predicted)>,
    /// How many predictions were computed (not found): the tests count them.
    pub computed: u64,
}

impl PartialEq for PredictionCache {
    /// A cache says nothing about the form: two forms are alike whatever they cached.
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl PredictionCache {
    /// The prediction for `key`, made on `model` if it was not kept; only this frame's keys are
    /// kept for the next.
    fn get(
        &mut self,
        key: PredictionKey,
        model: &station::analysis::MotorModel,
        kept: &mut Vec<(PredictionKey, tune::Predicted)>,
    ) {
        let p = match self.entries.iter().position(|(k, _)| *k == key) {
            Some(i) => self.entries.swap_remove(i).1,
            None => {
                self.computed += 1;
                tune::predict_step(model, key.kp, key.ki, &key.target)
            }
        };
        kept.push((key, p));
    }
}

/// What the panel reads.
#[derive(Debug, Clone, Copy)]
pub struct TuneState<'a> {
    /// The analysed motors (`None`: not analysed yet).
    pub motors: Option<&'a [MotorAnalysis]>,
    pub params: Option<&'a Params>,
    pub can_send: bool,
    /// The session, for the measured step under its prediction.
    pub store: &'a station::store::Store,
    /// The motor a gain design runs for (in the background).
    pub designing: Option<protocol::Wheel>,
    /// Which analysis the models are from (predictions made on an older one are stale).
    pub model_generation: u64,
}

fn target_of(form: &TuneForm) -> Target {
    let mut t = Target::default();
    if let Ok(v) = form.to_rad_s.trim().parse::<f64>()
        && v.is_finite()
        && v != 0.0
        && v.abs() <= f64::from(protocol::Limits::FIRMWARE.max_reference_rad_s)
    {
        t.to_rad_s = v;
    }
    if let Ok(v) = form.overshoot_pct.trim().parse::<f64>()
        && v.is_finite()
        && v >= 0.0
    {
        t.overshoot_pct = v;
    }
    t
}

fn summary(m: Option<&StepMetrics>) -> String {
    let Some(m) = m else { return "—".into() };
    let o = |x: Option<f64>, d: usize| x.map_or_else(|| "—".to_owned(), |v| format!("{v:.d$}"));
    format!(
        "overshoot {} %, settling {}, IAE {:.2}",
        o(m.overshoot_percent, 1),
        if m.settled { format!("{} s", o(m.settling_s, 2)) } else { "never".into() },
        m.iae
    )
}

pub fn tune_ui(ui: &mut Ui, form: &mut TuneForm, state: &TuneState<'_>) -> Option<Intent> {
    let mut intent = None;
    let Some(motors) = state.motors.filter(|m| !m.is_empty()) else {
        ui.label("The design needs the fitted model of each motor.");
        if ui.button("Analyse this session").clicked() {
            intent = Some(Intent::RunAnalysis(station::analysis::session::Scope::Session));
        }
        // A replay shows the predictions it recorded, analysed or not.
        for p in &state.store.predictions {
            measured_ui(ui, p, state.store);
        }
        return intent;
    };
    if !motors.iter().any(|a| a.motor == form.motor) {
        form.motor = motors[0].motor;
    }
    ui.horizontal(|ui| {
        for a in motors {
            ui.selectable_value(&mut form.motor, a.motor, station::analysis::tune::wheel_of(a.motor).label());
        }
    });
    let Some(a) = motors.iter().find(|a| a.motor == form.motor) else { return intent };
    let terms = a.term_labels();
    ui.small(format!("model: foptd{}{}", if terms.is_empty() { "" } else { " + " }, terms.join(" + ")));
    if let Some(why) = untrusted(a) {
        ui.colored_label(Color32::from_rgb(230, 160, 40), why);
    }
    ui.horizontal(|ui| {
        ui.label("step 0 to");
        ui.add(egui::TextEdit::singleline(&mut form.to_rad_s).desired_width(36.0).hint_text("8"));
        ui.label("rad/s, overshoot at most");
        ui.add(egui::TextEdit::singleline(&mut form.overshoot_pct).desired_width(28.0).hint_text("5"));
        ui.label("%");
    });
    let target = target_of(form);
    let m = form.motor;
    let wheel = station::analysis::tune::wheel_of(m);
    ui.horizontal(|ui| {
        let button = egui::Button::new("Propose gains");
        let hover = "Searched on the nonlinear closed loop, in the background";
        if ui.add_enabled(state.designing.is_none(), button).on_hover_text(hover).clicked() {
            intent = Some(Intent::ProposeGains { motor: wheel, target });
        }
        if let Some(d) = state.designing {
            ui.spinner();
            ui.small(format!("designing for motor {}…", d.number()));
        }
    });
    textbook_ui(ui, form, a);
    ui.horizontal(|ui| {
        ui.label("kp");
        ui.add(egui::TextEdit::singleline(&mut form.kp).desired_width(52.0));
        ui.label("ki");
        ui.add(egui::TextEdit::singleline(&mut form.ki).desired_width(52.0));
    });
    let typed = match (form.kp.trim().parse::<f64>(), form.ki.trim().parse::<f64>()) {
        (Ok(kp), Ok(ki)) if kp.is_finite() && ki.is_finite() => Some((kp, ki)),
        _ => None,
    };
    predictions_ui(ui, form, state, a, (target, typed));
    if typed.is_none() && !(form.kp.is_empty() && form.ki.is_empty()) {
        ui.colored_label(Color32::from_rgb(230, 160, 40), "kp and ki must be numbers");
    }
    if let Some(why) = typed.and_then(|(kp, ki)| thin_margin(a, kp, ki)) {
        ui.colored_label(Color32::from_rgb(230, 160, 40), why);
    }
    ui.add_enabled_ui(state.can_send && typed.is_some(), |ui| {
        if ui.button("Send gains").on_hover_text("Acknowledged write, as the gains panel").clicked()
            && let Some((kp, ki)) = typed
        {
            intent = Some(Intent::SendTuned { motor: wheel, kp, ki, target, force: false });
        }
    });
    let export = ui.add_enabled(typed.is_some(), egui::Button::new("Export C header")).on_hover_text(
        "tuned_gains.h in the recordings folder: these gains for this motor, the proposal (or the gains in use) for \
         the other, with the model, predicted step and margins, and limits checked at compile time",
    );
    if export.clicked()
        && let Some(typed) = typed
    {
        intent = Some(Intent::ExportHeader { gains: header_gains(form, state, motors, typed), target });
    }
    if let Some(note) = &form.exported {
        ui.small(note);
    }
    if let Some(p) = state.store.predictions.iter().rev().find(|p| p.motor == wheel) {
        measured_ui(ui, p, state.store);
    } else if state.can_send {
        ui.small("After Send gains, the next setpoint change is drawn over its prediction.");
    }
    intent
}

/// The gains the header holds: the typed ones for the motor shown (named `proposed` when they
/// are the proposal), and for each other motor its proposal, else the gains in use.
fn header_gains(
    form: &TuneForm,
    state: &TuneState<'_>,
    motors: &[MotorAnalysis],
    typed: (f64, f64),
) -> Vec<(usize, String, f64, f64)> {
    motors
        .iter()
        .filter_map(|a| {
            let m = a.motor;
            let proposed = form.proposed.get(m).copied().flatten();
            let (design, (kp, ki)) = if m == form.motor {
                (if proposed == Some(typed) { "proposed" } else { "typed in the Tune panel" }, typed)
            } else if let Some(p) = proposed {
                ("proposed", p)
            } else {
                let p = state.params?;
                ("in use", (f64::from(p.kp[m]), f64::from(p.ki[m])))
            };
            Some((m, design.to_owned(), kp, ki))
        })
        .collect()
}

/// The predicted step of the proposal, the gains in use and the typed gains: a line of
/// figures and margins each, and their curves in one plot.
fn predictions_ui(
    ui: &mut Ui,
    form: &mut TuneForm,
    state: &TuneState<'_>,
    a: &MotorAnalysis,
    (target, typed): (Target, Option<(f64, f64)>),
) {
    let m = form.motor;
    let in_use = state.params.map(|p| (f64::from(p.kp[m]), f64::from(p.ki[m])));
    let curves = [
        ("proposed", form.proposed[m], Color32::from_rgb(0x2c, 0xa0, 0x2c)),
        ("in use", in_use, Color32::from_rgb(150, 150, 150)),
        ("typed", typed.filter(|t| Some(*t) != form.proposed[m]), Color32::from_rgb(0x1f, 0x77, 0xb4)),
    ];
    // One prediction per curve serves both its line of figures and its plotted step; each is
    // made once for its inputs, not every frame.
    let mut kept = Vec::new();
    let mut shown: Vec<(&str, Color32)> = Vec::new();
    for (name, gains, color) in &curves {
        let Some((kp, ki)) = *gains else { continue };
        let key = PredictionKey { motor: m, kp, ki, target, model_generation: state.model_generation };
        form.cache.get(key, &a.extended, &mut kept);
        if let Some((_, p)) = kept.last() {
            ui.small(format!("{name} kp {kp:.3} ki {ki:.3}: {}", summary(p.metrics.as_ref())));
        }
        ui.small(format!("  {}", crate::words::margins(&sampled_margins(a, kp, ki))));
        shown.push((name, *color));
    }
    let b = &a.baseline;
    ui.small(format!(
        "Margins on the fitted first-order model ({:.2} rad/s/V, {:.2} s, {:.0} ms), sampled as the robot runs the loop.",
        b.gain_rad_s_per_v,
        b.time_constant_s,
        b.delay_s * 1000.0
    ));
    let entries: Vec<Entry<'_>> = shown.iter().map(|(name, color)| Entry::line(name, *color)).collect();
    let id = super::legend::row(ui, ("tune prediction", m), &entries);
    let plot = Plot::new(("tune prediction", m)).id(id).height(140.0).allow_scroll(false);
    super::axes::with_axes(plot, "t [s] from the step", "speed [rad/s]").show(ui, |plot| {
        for ((name, color), (_, p)) in shown.iter().zip(&kept) {
            let pts: Vec<[f64; 2]> = p.trace_t_s.iter().zip(&p.trace_speed_rad_s).map(|(&a, &b)| [a, b]).collect();
            plot.line(Line::new(*name, PlotPoints::from(pts)).color(*color));
        }
    });
    form.cache.entries = kept;
}

/// The lab's textbook designs on the fitted first-order model, each a button that types its
/// gains into the fields (their step is then predicted on the extended model below, and
/// Send gains takes them through the gate like any other).
fn textbook_ui(ui: &mut Ui, form: &mut TuneForm, a: &MotorAnalysis) {
    use station::analysis::rules;
    let b = &a.baseline;
    let fit = (b.gain_rad_s_per_v, b.time_constant_s, b.delay_s);
    let designs = [
        (
            "Ziegler–Nichols",
            "The lab's Eqs 2–3 (none where the fitted delay is under a tick)",
            rules::ziegler_nichols(fit.0, fit.1, fit.2),
        ),
        ("60° margin", "The phase-margin design MATLAB's pidtune makes", rules::phase_margin_design(fit, 60.0)),
        ("SIMC", "Skogestad's rules", Some(rules::simc(b))),
    ];
    ui.horizontal(|ui| {
        ui.small("on the first-order fit:");
        for (name, hover, gains) in designs {
            let button = ui.add_enabled(gains.is_some(), egui::Button::new(name).small()).on_hover_text(hover);
            if let (true, Some((kp, ki))) = (button.clicked(), gains) {
                form.kp = format!("{kp:.3}");
                form.ki = format!("{ki:.3}");
            }
        }
    });
}

/// The step the robot made after gains were sent, over what the model predicted for it.
fn measured_ui(ui: &mut Ui, p: &station::analysis::tune::Prediction, store: &station::store::Store) {
    let m = p.motor.index();
    let measured = station::analysis::steps::window(store, p.motor, p.t_s - 0.5, p.t_s + 3.0)
        .into_iter()
        .find(|s| (s.t_s - p.t_s).abs() < 0.05);
    ui.label(format!(
        "step {:.2} to {:.2} rad/s at {:.2} s with kp {:.3} ki {:.3}:",
        p.from_rad_s, p.to_rad_s, p.t_s, p.kp, p.ki
    ));
    ui.small(format!("predicted: {}", summary(p.predicted.as_ref())));
    if let Some(s) = &p.spread.as_ref().filter(|s| s.phases > 1) {
        ui.small(format!("  from {} places on the wheel: {}", s.phases, s.describe()));
    }
    ui.small(format!("measured:  {}", measured.as_ref().map_or_else(|| "still running".into(), |x| summary(Some(x)))));
    if let (Some(s), Some(x)) = (&p.spread, &measured) {
        if s.confirms(x) {
            ui.small("the measurement is within the prediction");
        } else {
            ui.colored_label(Color32::from_rgb(230, 160, 40), "the measurement is outside the prediction");
        }
    }
    let s = &store.series;
    let (a, b) = (s.t_s.partition_point(|&t| t < p.t_s - 0.5), s.t_s.partition_point(|&t| t <= p.t_s + 3.0));
    let w = s.trace(station::store::Signal::Speed(m)).values();
    let meas: Vec<[f64; 2]> = (a..b).map(|k| [s.t_s[k] - p.t_s, f64::from(w[k])]).collect();
    let pred: Vec<[f64; 2]> = p.trace_t_s.iter().zip(&p.trace_speed_rad_s).map(|(t, v)| [*t, *v]).collect();
    let (green, blue) = (Color32::from_rgb(0x2c, 0xa0, 0x2c), Color32::from_rgb(0x1f, 0x77, 0xb4));
    let id =
        super::legend::row(ui, ("tune measured", m), &[Entry::line("predicted", green), Entry::line("measured", blue)]);
    let plot = Plot::new(("tune measured", m)).id(id).height(120.0).allow_scroll(false);
    super::axes::with_axes(plot, "t [s] from the step", "speed [rad/s]").show(ui, |pl| {
        pl.line(Line::new("predicted", PlotPoints::from(pred)).color(green));
        pl.line(Line::new("measured", PlotPoints::from(meas)).color(blue));
    });
}

/// The margins of `kp`, `ki` on `a`'s fitted first-order model, the loop sampled as the robot
/// runs it.
fn sampled_margins(a: &MotorAnalysis, kp: f64, ki: f64) -> station::analysis::margins::Margins {
    station::analysis::margins::fitted(a, kp, ki).nominal
}

/// What to say before gains with a thin or negative phase margin are sent.
pub fn thin_margin(a: &MotorAnalysis, kp: f64, ki: f64) -> Option<String> {
    // Margins are the first-order model's: the dead zone and the ceiling it leaves out can hold
    // a loop it calls unstable (the lab's hand-tuned gains on its own Table 5 model), so the
    // warning says where the better guide is.
    const CAVEAT: &str = "unless the dead zone and the ceiling the first-order model leaves out hold it: the \
                          extended model's prediction above takes them in";
    let m = station::analysis::margins::fitted(a, kp, ki);
    if m.unstable_on_every_fit() {
        return Some(format!(
            "on the first-order model, sampled as the robot runs the loop, these gains are unstable on every fit of it \
             ({}): expect the wheel to oscillate, {CAVEAT}",
            m.range_text()
        ));
    }
    let pm = m.nominal.phase_margin_deg?;
    (pm < crate::words::THIN_PHASE_MARGIN_DEG).then(|| {
        if pm < 0.0 {
            format!(
                "on the first-order model these gains are unstable ({pm:.0}° of phase), though not on every refit of \
                 it: expect the wheel to oscillate, {CAVEAT}"
            )
        } else {
            format!(
                "these gains leave {pm:.0}° of phase margin on the first-order model: expect the loop to ring, {CAVEAT}"
            )
        }
    })
}

/// Why gains designed on `a`'s model are not to be trusted, if they are not: a model that
/// follows the motor worse than a constant would (a negative fit, held out where scored, else
/// in-sample) designs for another motor.
pub fn untrusted(a: &MotorAnalysis) -> Option<String> {
    a.extended_worse_than_constant().map(|fit| {
        format!(
            "the model fits motor {} worse than a constant ({fit:.1} %): gains proposed on it design for another \
             motor — run an identification experiment (Experiment: lab) and analyse it first",
            a.motor + 1
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use station::analysis::{RunData, analyse};

    /// Issue #23 item 10: Propose gains on a model that fits worse than a constant warns.
    #[test]
    fn a_model_worse_than_a_constant_is_not_trusted_for_design() {
        // A first-order motor (2 rad/s/V, 0.4 s) on voltage steps, as the robot would log it.
        let n = 1500;
        let v: Vec<f64> = (0..n).map(|k| [1.0, 3.0, -2.0, 4.0, 0.0][(k / 300) % 5]).collect();
        let mut w = vec![0.0; n];
        for k in 1..n {
            w[k] = w[k - 1] + 0.01 / 0.4 * (2.0 * v[k - 1] - w[k - 1]);
        }
        let t_s = (0..n).map(|k| k as f64 * 0.01).collect();
        let run =
            RunData::from_columns("steps", t_s, [w.clone(), w], [v.clone(), v], [vec![f64::NAN; n], vec![f64::NAN; n]]);
        let report = analyse(vec![run]);
        let mut a = report.motors[0].clone();
        assert_eq!(untrusted(&a), None, "a model that follows the motor: {:?}", a.extended_fit_percent);
        // The lab's gains leave a wide margin on this motor; gains ten times as high do not.
        assert_eq!(thin_margin(&a, 3.98, 10.0), None);
        let why = thin_margin(&a, 40.0, 100.0).expect("gains near the sampling's limit");
        assert!(why.contains("unstable") || why.contains("ring"), "{why}");
        a.extended_fit_percent = Some(-12.0);
        let why = untrusted(&a).unwrap();
        assert!(why.contains("worse than a constant (-12.0 %)"), "{why}");
    }
}
