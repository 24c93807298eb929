//! The Analysis view: the session (live or replayed) analysed like `groundstation analyze`,
//! with measured vs baseline vs extended overlaid per motor and the findings listed.

use egui::{Color32, RichText, Ui};
use egui_plot::{Line, Plot, PlotPoints};

use super::Intent;
use super::legend::Entry;
use station::analysis;
use station::analysis::session::{Overlay, Scope};

/// Whether the central view shows the analysis; the analysis itself is the session's.
#[derive(Debug, Default)]
pub struct AnalysisView {
    pub show: bool,
    /// The session's step metrics, when last measured.
    pub steps: Option<Vec<station::analysis::steps::StepMetrics>>,
    /// Per motor: whether its plots were zoomed or panned last frame (they offer a reset).
    pub zoomed: [bool; 2],
    /// Per motor: give its plots back their whole data next frame.
    pub reset: [bool; 2],
    /// Counts the sessions shown, so a new one starts the page at its top (the scroll
    /// position is egui's, kept per id).
    pub epoch: u64,
    /// Per motor, the last "Save PNG + CSV" of its Bode plots.
    pub bode_exported: [super::export::Exported; 2],
}

pub(super) const MEASURED: Color32 = Color32::from_rgb(150, 150, 150);
pub(super) const BASELINE: Color32 = Color32::from_rgb(0xff, 0x7f, 0x0e);
pub(super) const EXTENDED: Color32 = Color32::from_rgb(0x1f, 0x77, 0xb4);

fn pts(t: &[f64], y: &[f64]) -> PlotPoints<'static> {
    PlotPoints::from(t.iter().zip(y).map(|(a, b)| [*a, *b]).collect::<Vec<_>>())
}

/// Resets the plot if asked; says whether the user has zoomed or panned it.
fn zoom_state(p: &mut egui_plot::PlotUi<'_>, reset: bool) -> bool {
    if reset {
        p.set_auto_bounds(true);
    }
    !p.auto_bounds().all()
}

fn residual_ui(ui: &mut Ui, o: &Overlay, height: f32, reset: bool) -> bool {
    let (before, after) = (o.residual(&o.baseline), o.residual(&o.extended));
    let entries = [Entry::line("baseline error", BASELINE), Entry::line("extended error", EXTENDED)];
    let id = super::legend::row(ui, ("analysis_residual", o.motor), &entries);
    let plot = Plot::new(("analysis_residual", o.motor))
        .id(id)
        .height(height)
        // The wheel scrolls the page; Ctrl+wheel zooms, drag pans, double-click resets.
        .allow_scroll(false)
        .link_axis(egui::Id::unique(("analysis_x", o.motor)), egui::Vec2b::new(true, false));
    super::axes::with_axes(plot, "t [s]", "error [rad/s]")
        .show(ui, |p| {
            p.line(Line::new("baseline error", pts(&o.t_s, &before)).color(BASELINE));
            p.line(Line::new("extended error", pts(&o.t_s, &after)).color(EXTENDED));
            zoom_state(p, reset)
        })
        .inner
}

fn overlay_ui(ui: &mut Ui, o: &Overlay, height: f32, reset: bool) -> bool {
    let entries = [
        Entry::line("measured", MEASURED),
        Entry::line("baseline (FOPTD)", BASELINE),
        Entry::line("extended", EXTENDED),
    ];
    let id = super::legend::row(ui, ("analysis_overlay", o.motor), &entries);
    let plot = Plot::new(("analysis_overlay", o.motor))
        .id(id)
        .height(height)
        // The wheel scrolls the page; Ctrl+wheel zooms, drag pans, double-click resets.
        .allow_scroll(false)
        .link_axis(egui::Id::unique(("analysis_x", o.motor)), egui::Vec2b::new(true, false));
    super::axes::with_axes(plot, "t [s]", "speed [rad/s]")
        .show(ui, |p| {
            p.line(Line::new("measured", pts(&o.t_s, &o.measured)).color(MEASURED));
            p.line(Line::new("baseline (FOPTD)", pts(&o.t_s, &o.baseline)).color(BASELINE));
            p.line(Line::new("extended", pts(&o.t_s, &o.extended)).color(EXTENDED));
            zoom_state(p, reset)
        })
        .inner
}

/// The Analysis page; `ab` is the A–B cursors' span, where both are set.
pub fn analysis_ui(
    ui: &mut Ui,
    view: &mut AnalysisView,
    session: &station::session::Session,
    samples: usize,
    ab: Option<[f64; 2]>,
) -> Option<Intent> {
    let state = session.analysis();
    let mut intent = None;
    ui.horizontal(|ui| {
        ui.heading("Analysis");
        let running = state.running();
        if ui.add_enabled(!running, egui::Button::new("Analyse this session")).clicked() {
            intent = Some(Intent::RunAnalysis(Scope::Session));
        }
        if let Some([a, b]) = ab {
            let label = format!("Analyse A–B ({a:.1}–{b:.1} s)");
            if ui.add_enabled(!running, egui::Button::new(label)).clicked() {
                intent = Some(Intent::RunAnalysis(Scope::Span { from_t_s: a, to_t_s: b }));
            }
        }
        if running {
            ui.spinner();
            ui.label(format!("analysing {samples} samples..."));
        }
        if ui.button("Back to plots").clicked() {
            intent = Some(Intent::ShowAnalysis(false));
        }
    });
    if let Some(e) = state.error() {
        ui.colored_label(Color32::RED, e.to_string());
    }
    let Some(o) = state.outcome() else {
        if !state.running() && state.error().is_none() {
            ui.label("Fits each motor's first-order-plus-delay model on simulation error, names what it misses, and scores every model on data it was not fitted on.");
        }
        return intent;
    };
    let r = &o.report;
    ui.label(format!(
        "{} samples, fit figures by {} validation",
        r.runs.iter().map(|x| x.t_s.len()).sum::<usize>(),
        r.validation()
    ));
    if r.runs.len() > 1 {
        let names = |idx: &[usize]| {
            idx.iter().filter_map(|&i| r.runs.get(i)).map(|x| x.name.as_str()).collect::<Vec<_>>().join(", ")
        };
        if r.sessions.len() > 1 {
            ui.small(format!(
                "{} runs from {} sessions; below is session 1: {}.",
                r.runs.len(),
                r.sessions.len(),
                names(&r.analysed)
            ));
            for (i, sess) in r.sessions.iter().enumerate().skip(1) {
                let cause = sess.cause.as_deref().map(|c| format!(" ({c})")).unwrap_or_default();
                ui.small(format!("Session {}: {}, another battery or load{cause}: analysed apart, on the command line (`groundstation analyze`).", i + 1, names(&sess.runs)));
            }
        } else {
            ui.small(format!("{} runs analysed together: {}.", r.runs.len(), names(&r.analysed)));
        }
    }
    for (path, why) in &o.unreadable {
        ui.colored_label(Color32::from_rgb(0xd0, 0x70, 0x00), format!("{}: not analysed: {why}", path.display()));
    }
    egui::ScrollArea::vertical().id_salt(("analysis page", view.epoch)).show(ui, |ui| {
        for a in &r.motors {
            motor_ui(ui, view, session, o, a);
        }
    });
    intent
}

/// One motor's part of the Analysis page: its baseline, what it names, leaves undecided or
/// rules out, the extended model, and its overlay, Bode and pair plots.
fn motor_ui(
    ui: &mut Ui,
    view: &mut AnalysisView,
    session: &station::session::Session,
    o: &station::analysis::session::Outcome,
    a: &station::analysis::MotorAnalysis,
) {
    let r = &o.report;
    let b = &a.baseline;
    ui.label(RichText::new(format!("Motor {}", a.motor + 1)).strong());
    ui.label(format!(
        "baseline: gain {:.3} rad/s/V, T {:.3} s, delay {:.0} ms, fit {}{}",
        b.gain_rad_s_per_v,
        b.time_constant_s,
        b.delay_s * 1000.0,
        analysis::percent(a.baseline_fit_percent),
        analysis::in_sample_text(a.baseline_in_sample_percent)
    ));
    if let Some(why) = a.unscored.as_ref().or(a.fit_gap.as_ref()) {
        ui.small(why);
    }
    for d in r.disagreements(a) {
        ui.colored_label(Color32::from_rgb(0xd0, 0x70, 0x00), d);
    }
    for f in &a.findings {
        ui.label(format!(
            "{} (motor {}): fit {} -> {}",
            f.effect,
            a.motor + 1,
            analysis::percent(f.fit_before_percent),
            analysis::percent(f.fit_after_percent)
        ));
        ui.small(analysis::parameters_text(f).join(", "));
        ui.small(&f.evidence);
    }
    for u in &a.undecided {
        ui.label(RichText::new(format!("{} (motor {}): undecided", u.effect, a.motor + 1)).italics());
        ui.small(format!("{}.", u.reason));
        ui.small(format!("To decide: {}.", u.suggestion));
    }
    for c in a.considered.iter().filter(|c| !analysis::listed(a, c)) {
        ui.label(RichText::new(format!("{} (motor {}): {}", c.effect, a.motor + 1, c.verdict.name())).weak());
        ui.small(format!("{}.", c.reason));
        if let Some(s) = &c.suggestion {
            ui.small(format!("To decide: {s}."));
        }
    }
    let terms = a.term_labels();
    ui.label(format!(
        "extended: foptd{}{}, fit {}{}",
        if terms.is_empty() { "" } else { " + " },
        terms.join(" + "),
        analysis::percent(a.extended_fit_percent),
        analysis::in_sample_text(a.extended_in_sample_percent)
    ));
    if let Some(ov) = o.overlays.iter().find(|x| x.motor.index() == a.motor) {
        let m = a.motor.min(1);
        ui.horizontal(|ui| {
            ui.small("Wheel: scroll the page · Ctrl+wheel: zoom · drag: pan · double-click: reset");
            if view.zoomed[m] && ui.small_button("Reset zoom").clicked() {
                view.reset[m] = true;
            }
        });
        let reset = std::mem::take(&mut view.reset[m]);
        let zoomed = overlay_ui(ui, ov, 200.0, reset);
        view.zoomed[m] = residual_ui(ui, ov, 110.0, reset) || zoomed;
    }
    if let Some(f) = o.frfs.iter().find(|f| f.motor.index() == a.motor) {
        super::bode::bode_ui(ui, f, session, &mut view.bode_exported[a.motor.min(1)]);
    }
    if let Some(p) = o.pairs.iter().find(|p| p.small.motor.index() == a.motor) {
        super::bode::pair_ui(ui, p);
    }
    ui.separator();
}
