//! The Compare view: two to eight runs laid over each other at an event, each in its own
//! colour, with their step metrics side by side and each difference from the first run with
//! its interval. The same comparison as `groundstation compare`; the session computes it.

use std::path::PathBuf;

use egui::{Color32, RichText, Ui};
use egui_plot::{Line, LineStyle, Plot, PlotPoints, VLine};
use protocol::Wheel;
use station::compare::export::Aligned;
use station::compare::job::{Drawn, Outcome};
use station::compare::{Align, ComparedRun, MAX_RUNS, label};
use station::export::{Figure, Table};
use station::recorded::StepMetrics;
use station::session::Session;
use station::store::{decimate_columns, plan};

use super::Intent;
use super::legend::Entry;
use crate::words;

/// One colour per run, in the legend's order (A, B, C…).
pub const RUN_COLOURS: [Color32; MAX_RUNS] = {
    const fn c(rgb: [u8; 3]) -> Color32 {
        Color32::from_rgb(rgb[0], rgb[1], rgb[2])
    }
    let p = station::compare::RUN_RGB;
    [c(p[0]), c(p[1]), c(p[2]), c(p[3]), c(p[4]), c(p[5]), c(p[6]), c(p[7])]
};

/// What the Compare view holds between frames: the runs picked, the alignment as typed, the
/// motor, and which comparison the plot last fitted itself to.
#[derive(Debug, Clone)]
pub struct CompareForm {
    pub show: bool,
    pub files: Vec<PathBuf>,
    pub align: String,
    pub motor: Wheel,
    /// Also draw each run's voltage, on a plot of its own.
    pub voltage: bool,
    fitted: u64,
    /// The time span shown (from the alignment point), as the user left it last frame.
    x_range: Option<(f64, f64)>,
    /// The points drawn last frame, per run speed, reference and voltage, and the range and
    /// width they were decimated for: a frame that shows the same span (a hover, a table
    /// scrolled) draws them again instead of decimating eight hour-long runs anew.
    drawn: Option<(DrawnKey, Vec<RunPoints>)>,
    /// How many runs the last add could not take (the list was full).
    left_out: usize,
    /// The last "Save PNG + CSV" of the comparison.
    exported: super::export::Exported,
}

/// What decimated points depend on: the comparison, the x range and the plot's width.
type DrawnKey = (u64, u64, u64, u32);
/// One run's decimated speed, reference, voltage and the predicted speed (empty without a prediction).
type RunPoints = [Vec<[f64; 2]>; 4];

impl Default for CompareForm {
    fn default() -> Self {
        CompareForm {
            show: false,
            files: Vec::new(),
            align: "step:1".into(),
            motor: Wheel::Left,
            voltage: true,
            fitted: 0,
            x_range: None,
            drawn: None,
            left_out: 0,
            exported: super::export::Exported::default(),
        }
    }
}

impl CompareForm {
    /// Adds `files` to the runs picked (a file already picked is not picked twice), at most
    /// [`MAX_RUNS`]; says how many did not fit, and keeps that to show beside the list.
    pub fn add(&mut self, files: impl IntoIterator<Item = PathBuf>) -> usize {
        let mut left_out = 0;
        self.left_out = 0;
        for f in files {
            if self.files.contains(&f) {
                continue;
            }
            if self.files.len() < MAX_RUNS {
                self.files.push(f);
            } else {
                left_out += 1;
            }
        }
        self.left_out = left_out;
        left_out
    }

    /// The comparison the form asks for, or why the alignment cannot be read.
    pub fn request(&self) -> Result<Intent, String> {
        let align: Align = self.align.trim().parse().map_err(|e: station::compare::AlignError| e.to_string())?;
        Ok(Intent::Compare { files: self.files.clone(), align, motor: self.motor })
    }
}

fn file_name(p: &std::path::Path) -> String {
    p.file_name().map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into_owned())
}

/// The runs picked, each removable, and where to add more.
fn picked_ui(ui: &mut Ui, form: &mut CompareForm, recorded: &[PathBuf]) -> Vec<Intent> {
    let mut intents = Vec::new();
    let mut remove = None;
    for (i, f) in form.files.iter().enumerate() {
        ui.horizontal(|ui| {
            ui.label(RichText::new(label(i)).strong().color(RUN_COLOURS[i % MAX_RUNS]));
            ui.label(file_name(f)).on_hover_text(f.display().to_string());
            if ui.small_button("remove").clicked() {
                remove = Some(i);
            }
        });
    }
    if let Some(i) = remove {
        form.files.remove(i);
    }
    if form.left_out > 0 {
        ui.colored_label(
            Color32::from_rgb(200, 160, 60),
            format!(
                "{} more runs not added: a comparison lays at most {MAX_RUNS} over each other (remove one to add another)",
                form.left_out
            ),
        );
    }
    ui.horizontal(|ui| {
        if ui.button("Pick runs…").on_hover_text("Tick runs in the recordings folder").clicked() {
            intents.push(Intent::ShowOpenDialog);
        }
        let fresh: Vec<PathBuf> = recorded.iter().filter(|p| !form.files.contains(p)).cloned().collect();
        let add =
            ui.add_enabled(!fresh.is_empty(), egui::Button::new(format!("Add runs recorded here ({})", fresh.len())));
        if add.on_disabled_hover_text("nothing recorded since the station started").clicked() {
            form.add(fresh);
        }
        if !form.files.is_empty()
            && ui
                .button("Analyse these together")
                .on_hover_text("Fit the models on all of them, as `analyze` does")
                .clicked()
        {
            intents.push(Intent::AnalyseFiles(form.files.clone()));
        }
        if !form.files.is_empty() && ui.button("Clear").clicked() {
            form.files.clear();
            form.left_out = 0;
        }
    });
    intents
}

/// The alignment, the motor and the Compare button.
fn request_ui(ui: &mut Ui, form: &mut CompareForm, running: bool) -> Option<Intent> {
    let mut intent = None;
    let parsed = form.align.trim().parse::<Align>();
    ui.horizontal(|ui| {
        let label = ui.label("align at").id;
        ui.add(egui::TextEdit::singleline(&mut form.align).desired_width(140.0)).labelled_by(label).on_hover_text(
            "step:N (the N-th reference change; the start of motion where none are recorded), \
             trigger:speed>5 or trigger:voltage<1, offset:1.5, gain:N (the N-th gain change), \
             segment:ramp reverse (an experiment segment's start), lap:N (a lap's start, on the distance from it)",
        );
        let motor = ui.label("motor").id;
        egui::ComboBox::from_id_salt("compare_motor")
            .selected_text(format!("motor {}", form.motor.number()))
            .show_ui(ui, |ui| {
                for w in Wheel::ALL {
                    ui.selectable_value(&mut form.motor, w, w.label());
                }
            })
            .response
            .labelled_by(motor);
        ui.checkbox(&mut form.voltage, "voltage");
        let can = !form.files.is_empty() && parsed.is_ok() && !running;
        if ui.add_enabled(can, egui::Button::new("Compare runs")).clicked() {
            intent = form.request().ok();
        }
    });
    if let Err(e) = parsed {
        ui.colored_label(Color32::from_rgb(200, 60, 60), e.to_string());
    }
    intent
}

/// The whole Compare view.
pub fn compare_ui(ui: &mut Ui, form: &mut CompareForm, session: &Session) -> Vec<Intent> {
    let (run, recorded) = (session.comparison(), session.saved_recordings());
    ui.heading("Runs laid over each other");
    let mut intents = picked_ui(ui, form, recorded);
    if form.files.is_empty() {
        ui.label(format!(
            "Pick 2 to {MAX_RUNS} runs (MCAP, MATLAB or CSV) to lay over each other, aligned at a step, a trigger or \
             a shift."
        ));
    }
    intents.extend(request_ui(ui, form, run.running()));
    if run.running() {
        ui.horizontal(|ui| {
            ui.spinner();
            ui.label("reading and comparing…");
        });
    }
    if let Some(e) = run.error() {
        ui.colored_label(Color32::from_rgb(200, 60, 60), e.to_string());
    }
    if let Some(o) = run.outcome() {
        ui.separator();
        if form.fitted != run.generation() {
            form.fitted = run.generation();
            form.x_range = None;
        }
        egui::ScrollArea::vertical().show(ui, |ui| outcome_ui(ui, o, form, session));
    }
    intents
}

/// The first view of a comparison (see [`station::compare::export::first_view`]).
fn first_view(traces: &[Drawn]) -> (f64, f64) {
    station::compare::export::first_view(traces.iter().filter_map(Drawn::span_s))
}

/// Each run's speed, reference and voltage over `range`, decimated to the plot's width (one
/// column plan per run serves its three traces).
fn decimated(traces: &[Drawn], width: f32, range: (f64, f64)) -> Vec<RunPoints> {
    traces
        .iter()
        .map(|d| {
            let plan = plan(width, &d.t_rel_s, range);
            let [a, b, c] =
                [&d.speed_rad_s, &d.reference_rad_s, &d.voltage_v].map(|t| decimate_columns(&d.t_rel_s, t, &plan));
            let predicted = d.predicted_speed_rad_s.as_ref().map(|t| decimate_columns(&d.t_rel_s, t, &plan));
            [a, b, c, predicted.unwrap_or_default()]
        })
        .collect()
}

/// Where the runs are aligned, and the files that could not be compared.
fn alignment_ui(ui: &mut Ui, o: &Outcome) {
    let c = &o.comparison;
    ui.label(if c.align.axis == "distance_m" {
        format!("Aligned at {} (motor {} shown): 0 m is each run's own lap start.", c.align.spec, c.align.motor)
    } else {
        format!("Aligned at {} of motor {}: t = 0 is each run's own alignment point.", c.align.spec, c.align.motor)
    });
    for (p, e) in &o.unreadable {
        ui.colored_label(Color32::from_rgb(200, 60, 60), format!("{}: not compared: {e}", file_name(p)));
    }
}

/// Each run's speed (solid), reference (dashed) and prediction (dotted) in its colour.
fn speed_lines(p: &mut egui_plot::PlotUi<'_>, o: &Outcome, points: &[RunPoints], colour: &dyn Fn(&Drawn) -> Color32) {
    for (d, [speed, reference, _, predicted]) in o.traces.iter().zip(points) {
        let col = colour(d);
        let run = d.label.as_str();
        p.line(Line::new(format!("{} speed", d.label), PlotPoints::from(speed.clone())).id(run).color(col).width(1.5));
        p.line(
            Line::new(format!("{} reference", d.label), PlotPoints::from(reference.clone()))
                .id(run)
                .color(col.gamma_multiply(0.7))
                .style(LineStyle::Dashed { length: 6.0 }),
        );
        if !predicted.is_empty() {
            p.line(
                Line::new(format!("{} predicted", d.label), PlotPoints::from(predicted.clone()))
                    .id(run)
                    .color(col)
                    .style(LineStyle::dotted_dense()),
            );
        }
    }
}

fn outcome_ui(ui: &mut Ui, o: &Outcome, form: &mut CompareForm, session: &Session) {
    let c = &o.comparison;
    alignment_ui(ui, o);
    let n = o.request.motor.number();
    let x_name = if c.align.axis == "distance_m" {
        "distance from the lap's start [m]"
    } else {
        "time from the alignment point [s]"
    };
    let refit = form.x_range.is_none();
    let range = *form.x_range.get_or_insert_with(|| first_view(&o.traces));
    let width = ui.available_width();
    let key = (form.fitted, range.0.to_bits(), range.1.to_bits(), width.to_bits());
    if form.drawn.as_ref().is_none_or(|(k, _)| *k != key) {
        form.drawn = Some((key, decimated(&o.traces, width, range)));
    }
    let points: &[RunPoints] = form.drawn.as_ref().map_or(&[], |(_, p)| p);
    let ids = ["compare_speed", "compare_voltage"].map(|id| ui.make_persistent_id(id));
    let labels: Vec<(&str, Color32)> =
        c.runs.iter().enumerate().map(|(i, r)| (r.label.as_str(), RUN_COLOURS[i % MAX_RUNS])).collect();
    ui.horizontal_wrapped(|ui| {
        let entries: Vec<Entry<'_>> = labels.iter().map(|(l, c)| Entry::line(l, *c)).collect();
        super::legend::legend_ui(ui, &ids, &entries);
        ui.small("(solid: speed, dashed: reference, dotted: predicted; click a run to hide it)");
    });
    let plot = |id: &str, y: &str, h: f32| {
        let pid = if id == "compare_speed" { ids[0] } else { ids[1] };
        let p = Plot::new(id).id(pid).height(h).allow_scroll(false);
        let p = super::axes::with_axes(p, x_name, y);
        let p = p.link_axis(egui::Id::unique("compare_x"), egui::Vec2b::new(true, false));
        if refit { p.reset() } else { p }
    };
    let colour = |d: &Drawn| {
        let i = c.runs.iter().position(|r| r.label == d.label).unwrap_or(0);
        RUN_COLOURS[i % MAX_RUNS]
    };
    let shown = plot("compare_speed", &format!("speed m{n} [rad/s]"), 240.0).show(ui, |p| {
        if refit {
            p.set_plot_bounds_x(range.0..=range.1);
        }
        p.vline(VLine::new("alignment point", 0.0).color(Color32::from_gray(140)));
        speed_lines(p, o, points, &colour);
    });
    let b = shown.transform.bounds();
    form.x_range = Some((b.min()[0], b.max()[0]));
    if form.voltage {
        plot("compare_voltage", &format!("voltage m{n} [V]"), 120.0).show(ui, |p| {
            if refit {
                p.set_plot_bounds_x(range.0..=range.1);
            }
            for (d, [_, _, voltage, _]) in o.traces.iter().zip(points) {
                let run = d.label.as_str();
                p.line(
                    Line::new(format!("{} voltage", d.label), PlotPoints::from(voltage.clone()))
                        .id(run)
                        .color(colour(d)),
                );
            }
        });
    }
    let span = form.x_range.unwrap_or(range);
    super::export::export_ui(ui, &mut form.exported, session, "compare", || figure(o, span, form.voltage));
    if c.align.kind == "lap" {
        laps_ui(ui, &c.runs);
    } else {
        ui.small(prediction_sentence(c));
        metrics_ui(ui, &c.runs, o.request.motor.index());
    }
    differences_ui(ui, c);
}

/// The comparison over `span`, as the station draws and tabulates it (the runs' traces back
/// from the drawn pyramids' samples).
fn figure(o: &Outcome, span: (f64, f64), voltage: bool) -> (Figure, Table) {
    let values = |t: &station::store::Trace| t.values().iter().map(|v| f64::from(*v)).collect::<Vec<f64>>();
    let aligned: Vec<Aligned> = o
        .traces
        .iter()
        .map(|d| Aligned {
            label: d.label.clone(),
            t_rel_s: d.t_rel_s.clone(),
            distance_rel_m: None,
            speed_rad_s: values(&d.speed_rad_s),
            reference_rad_s: values(&d.reference_rad_s),
            voltage_v: values(&d.voltage_v),
            predicted_speed_rad_s: d.predicted_speed_rad_s.as_ref().map(values),
        })
        .collect();
    station::compare::export::figure(&o.comparison, &aligned, span, voltage)
}

/// Where the dotted predictions and the ' rows come from, or how to get them.
fn prediction_sentence(c: &station::compare::Comparison) -> String {
    match c.runs.iter().find_map(|r| r.prediction_model.as_ref()) {
        Some(pm) => format!(
            "Dotted, and the rows marked ': each run as {} fitted on {} predicts it, driven as the run was (its gains, \
             anti-windup and references; an open-loop run's voltages), measured at the same point.",
            pm.model, pm.fitted_on
        ),
        None => {
            "Analyse the runs (Analyse these together), then Compare again, to see each run's prediction beside it."
                .to_owned()
        }
    }
}

/// One step's metrics as the table's cells, from `from` to the peak command.
fn metric_cells(ui: &mut Ui, m: &StepMetrics) {
    ui.label(format!("{:.2}", m.from_rad_s));
    ui.label(format!("{:.2}", m.to_rad_s));
    ui.label(words::value(m.rise_s, 3));
    ui.label(words::value(m.overshoot_percent, 1));
    ui.label(if m.settled { words::value(m.settling_s, 3) } else { "never".into() });
    ui.label(words::value(m.steady_error_rad_s, 3));
    ui.label(format!("{:.3}", m.iae));
    ui.label(words::value(m.peak_command_v, 1));
}

/// A row's message in place of its eight metric cells.
fn missing_cells(ui: &mut Ui, why: &str) {
    ui.label(why);
    for _ in 0..7 {
        ui.label("");
    }
}

/// Each run's step metrics, side by side (what `groundstation steps` measures at its point).
fn metrics_ui(ui: &mut Ui, runs: &[ComparedRun], m: usize) {
    ui.label(RichText::new("Step metrics at the alignment point").strong());
    egui::Grid::new("compare_metrics").striped(true).show(ui, |ui| {
        for h in ["run", "t0 s", "from rad/s", "to rad/s", "rise s", "overshoot %", "settling s", "steady error", "IAE"]
        {
            ui.label(RichText::new(h).strong());
        }
        ui.label(RichText::new("peak command V").strong());
        ui.label(RichText::new("gains").strong());
        ui.end_row();
        for (i, r) in runs.iter().enumerate() {
            // Which file is which letter is in the list above; the path on hover.
            ui.label(RichText::new(&r.label).strong().color(RUN_COLOURS[i % MAX_RUNS])).on_hover_text(&r.file);
            ui.label(words::value(r.t0_s, 2));
            match &r.metrics {
                Some(m) => metric_cells(ui, m),
                None => missing_cells(ui, r.missing.as_deref().unwrap_or("no step measured after the alignment point")),
            }
            ui.label(gains(r, m));
            ui.end_row();
            if r.prediction.is_none() && r.prediction_missing.is_none() {
                continue;
            }
            ui.label(RichText::new(format!("{}'", r.label)).color(RUN_COLOURS[i % MAX_RUNS]))
                .on_hover_text("the model's prediction of this run");
            ui.label("");
            match (&r.prediction, &r.prediction_missing) {
                (Some(p), _) => metric_cells(ui, p),
                (None, why) => missing_cells(ui, &format!("not predicted: {}", why.as_deref().unwrap_or("no step"))),
            }
            ui.label("predicted");
            ui.end_row();
        }
    });
}

/// Each run's lap at the alignment point, side by side (what `groundstation laps` finds).
fn laps_ui(ui: &mut Ui, runs: &[ComparedRun]) {
    ui.label(RichText::new("The lap at the alignment point").strong());
    egui::Grid::new("compare_laps").striped(true).show(ui, |ui| {
        for h in ["run", "lap", "start s", "time s", "mean speed m/s", "mean wheel speed rad/s", "distance m", "found"]
        {
            ui.label(RichText::new(h).strong());
        }
        ui.end_row();
        for (i, r) in runs.iter().enumerate() {
            ui.label(RichText::new(&r.label).strong().color(RUN_COLOURS[i % MAX_RUNS])).on_hover_text(&r.file);
            match &r.lap {
                Some(l) => {
                    let [t0, t1] = l.time_interval_s;
                    let [v0, v1] = l.mean_speed_interval_m_s;
                    ui.label(l.lap.to_string());
                    ui.label(format!("{:.2}", l.start_s));
                    ui.label(format!("{:.2}", l.time_s)).on_hover_text(format!("{t0:.2} … {t1:.2}"));
                    ui.label(format!("{:.4}", l.mean_speed_m_s)).on_hover_text(format!("{v0:.4} … {v1:.4}"));
                    ui.label(format!("{:.2}", l.mean_wheel_speed_rad_s));
                    ui.label(format!("{:.3}", l.distance_m));
                    ui.label(l.source.describe());
                }
                None => {
                    ui.label(r.missing.as_deref().unwrap_or("no lap there"));
                    for _ in 0..6 {
                        ui.label("");
                    }
                }
            }
            ui.end_row();
        }
    });
}

/// "kp 3.98 ki 10 · anti-windup off" for the compared motor, as the run reports them.
fn gains(r: &ComparedRun, m: usize) -> String {
    r.gains.map_or_else(
        || "not recorded".to_owned(),
        |g| {
            let aw = if g.anti_windup { "on" } else { "off" };
            format!("kp {} ki {} · anti-windup {aw}", g.kp[m], g.ki[m])
        },
    )
}

/// Each difference from the first run, with where it truly lies.
fn differences_ui(ui: &mut Ui, c: &station::compare::Comparison) {
    if let Some(s) = crate::words::drive_modes(c) {
        ui.label(s);
    }
    let Some(first) = c.differences.first() else {
        ui.label("No differences: fewer than two runs have a step measured at the alignment point.");
        return;
    };
    ui.label(RichText::new(format!("Differences from {}", first.against)).strong());
    ui.small(format!("{}.", capitalised(words::DIFFERENCE_CAVEAT)));
    egui::Grid::new("compare_differences").striped(true).show(ui, |ui| {
        for d in &c.differences {
            let digits = words::metric_digits(d.metric);
            ui.label(format!("{} − {}", d.run, d.against));
            ui.label(words::metric_name(d.metric));
            ui.label(format!("{:+.digits$}", d.value));
            ui.label(words::interval(&d.interval, digits));
            ui.end_row();
        }
    });
}

fn capitalised(s: &str) -> String {
    let mut c = s.chars();
    c.next().map(|f| f.to_uppercase().collect::<String>() + c.as_str()).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_are_picked_once_and_at_most_eight() {
        let mut f = CompareForm::default();
        assert_eq!(f.add((0..6).map(|i| PathBuf::from(format!("{i}.mcap")))), 0);
        assert_eq!(f.add((4..10).map(|i| PathBuf::from(format!("{i}.mcap")))), 2);
        assert_eq!(f.files.len(), MAX_RUNS);
        assert_eq!(f.left_out, 2, "kept, to be said beside the list");
        assert_eq!(f.files[6], PathBuf::from("6.mcap"));
    }

    #[test]
    fn an_alignment_that_cannot_be_read_is_said_not_sent() {
        let mut f = CompareForm { align: "step:two".into(), ..Default::default() };
        f.add([PathBuf::from("a.mcap")]);
        assert!(f.request().is_err());
        f.align = " trigger:speed>5 ".into();
        assert!(matches!(f.request(), Ok(Intent::Compare { .. })));
    }
}
