//! The Bode panel of the Analysis view: one motor's measured frequency response (gain with
//! its 95 % band, phase, coherence) against frequency on a log axis, the baseline's and the
//! extended model's responses over it, and what is read off it. Flagged points (coherence
//! below the limit) are drawn as hollow markers: shown, not trusted.

use egui::{Color32, Ui};
use egui_plot::{HLine, Line, MarkerShape, Plot, PlotPoints, Points, VLine};
use station::analysis::bode::{MotorFrf, Pair, SHIFT_BELOW_HZ};
use station::analysis::frf::{FrfPoint, ModelPoint};

use super::analysis::{BASELINE, EXTENDED, MEASURED};
use super::legend::{Entry, Mark};

const BAND: Color32 = Color32::from_rgb(200, 200, 200);
const LOW_COHERENCE: Color32 = Color32::from_rgb(0xd0, 0x40, 0x40);

fn line(points: impl Iterator<Item = [f64; 2]>) -> PlotPoints<'static> {
    PlotPoints::from(points.collect::<Vec<_>>())
}

fn measured(f: &MotorFrf, y: fn(&FrfPoint) -> f64) -> PlotPoints<'static> {
    line(f.points.iter().map(|p| [p.hz.log10(), y(p)]))
}

fn flagged(f: &MotorFrf, y: fn(&FrfPoint) -> f64) -> PlotPoints<'static> {
    line(f.points.iter().filter(|p| p.flagged).map(|p| [p.hz.log10(), y(p)]))
}

fn model(points: &[ModelPoint], y: fn(&ModelPoint) -> f64) -> PlotPoints<'static> {
    line(points.iter().map(|p| [p.hz.log10(), y(p)]))
}

/// The id of one of motor `motor`'s Bode plots.
fn plot_id(ui: &Ui, id: &str, motor: usize) -> egui::Id {
    ui.make_persistent_id((id, motor))
}

fn plot(ui: &Ui, id: &str, motor: usize, height: f32) -> Plot<'static> {
    Plot::new((id.to_owned(), motor))
        .id(plot_id(ui, id, motor))
        .height(height)
        // The wheel scrolls the page, as on the other Analysis plots.
        .allow_scroll(false)
        .link_axis(egui::Id::unique(("bode_x", motor)), egui::Vec2b::new(true, false))
}

fn interval(v: Option<f64>, i: Option<[f64; 2]>, unit: &str, scale: f64) -> String {
    station::analysis::bode::reading(v, i, unit, scale).unwrap_or_else(|| "not read off this session".to_owned())
}

/// Draws motor `f.motor`'s frequency response.
pub fn bode_ui(ui: &mut Ui, f: &MotorFrf, session: &station::session::Session, exported: &mut super::export::Exported) {
    let motor = f.motor.index();
    if let Some(t) = &f.too_short {
        ui.label(format!(
            "Frequency response (motor {}): {}.",
            f.motor.number(),
            station::analysis::bode::too_short_sentence(t)
        ));
        return;
    }
    ui.label(format!(
        "Frequency response (motor {}, segments averaged: {}): −3 dB bandwidth {}, delay {}",
        f.motor.number(),
        f.averages,
        interval(f.bandwidth_hz, f.bandwidth_interval_hz, "Hz", 1.0),
        interval(f.delay_s, f.delay_interval_s, "ms", 1000.0)
    ));
    if let Some(w) = &f.warning {
        ui.small(format!("Note: {w}."));
    }
    let shown = f.points.iter().filter(|p| p.flagged).count();
    if shown > 0 {
        ui.small(format!(
            "{shown} of {} frequencies have a coherence below {}: drawn hollow, mostly not the voltage's doing.",
            f.points.len(),
            f.coherence_limit
        ));
    }
    let stem = format!("bode-motor{}", f.motor.number());
    super::export::export_ui(ui, exported, session, &stem, || figure(f));
    let hz = "frequency [Hz]";
    let ids = ["bode_magnitude", "bode_phase", "bode_coherence"].map(|id| plot_id(ui, id, motor));
    let mut entries = vec![Entry { name: "95 % band", color: BAND, mark: Mark::Line }];
    if f.models.is_some() {
        entries
            .extend([Entry::line("baseline (FOPTD)", BASELINE), Entry::line("extended, at this amplitude", EXTENDED)]);
    }
    entries.push(Entry { name: "measured", color: MEASURED, mark: Mark::Line });
    if shown > 0 {
        entries.push(Entry { name: "low coherence", color: LOW_COHERENCE, mark: Mark::Hollow });
    }
    entries.extend([Entry::line("coherence", MEASURED), Entry::line("limit", LOW_COHERENCE)]);
    super::legend::legend_ui(ui, &ids, &entries);
    super::axes::with_log_hz_axes(plot(ui, "bode_magnitude", motor, 150.0), hz, "gain [dB]").show(ui, |p| {
        p.line(Line::new("95 % band", measured(f, |q| q.magnitude_band_db[0])).color(BAND));
        p.line(Line::new("95 % band", measured(f, |q| q.magnitude_band_db[1])).color(BAND));
        if let Some(m) = &f.models {
            p.line(Line::new("baseline (FOPTD)", model(&m.baseline, |q| q.magnitude_db)).color(BASELINE));
            p.line(Line::new("extended, at this amplitude", model(&m.extended, |q| q.magnitude_db)).color(EXTENDED));
        }
        p.line(Line::new("measured", measured(f, |q| q.magnitude_db)).color(MEASURED).width(2.0));
        p.points(
            Points::new("low coherence", flagged(f, |q| q.magnitude_db))
                .shape(MarkerShape::Circle)
                .filled(false)
                .radius(3.0)
                .color(LOW_COHERENCE),
        );
    });
    super::axes::with_log_hz_axes(plot(ui, "bode_phase", motor, 130.0), hz, "phase [°]").show(ui, |p| {
        if let Some(m) = &f.models {
            p.line(Line::new("baseline (FOPTD)", model(&m.baseline, |q| q.phase_deg)).color(BASELINE));
            p.line(Line::new("extended, at this amplitude", model(&m.extended, |q| q.phase_deg)).color(EXTENDED));
        }
        p.line(Line::new("measured", measured(f, |q| q.phase_deg)).color(MEASURED).width(2.0));
    });
    super::axes::with_log_hz_axes(plot(ui, "bode_coherence", motor, 100.0), hz, "coherence").show(ui, |p| {
        p.hline(HLine::new("limit", f.coherence_limit).color(LOW_COHERENCE));
        p.line(Line::new("coherence", measured(f, |q| q.coherence)).color(MEASURED).width(2.0));
    });
}

/// The Bode plots as a figure (on log10 of the frequency, the PNG's axes being linear) and a
/// table: each measured frequency with its gain, band, phase and coherence, then the models'.
fn figure(f: &MotorFrf) -> (station::export::Figure, station::export::Table) {
    use station::export::{Figure, FigureLine, FigurePanel, Table};
    let rgb = |c: Color32| [c.r(), c.g(), c.b()];
    let lg = |hz: f64| hz.max(1e-9).log10();
    let measured_x: Vec<f64> = f.points.iter().map(|p| lg(p.hz)).collect();
    let line = |name: &str, x: &[f64], y: Vec<f64>, c: Color32| FigureLine {
        name: name.to_owned(),
        x: x.to_vec(),
        y,
        rgb: rgb(c),
        width: 2.0,
        dots: false,
    };
    let col = |g: fn(&FrfPoint) -> f64| f.points.iter().map(g).collect::<Vec<f64>>();
    let mut gain = vec![line("measured", &measured_x, col(|q| q.magnitude_db), Color32::from_gray(90))];
    let mut phase = vec![line("measured", &measured_x, col(|q| q.phase_deg), Color32::from_gray(90))];
    let mut table = Table::default();
    table.push("frequency [Hz]", col(|q| q.hz));
    table.push("gain [dB]", col(|q| q.magnitude_db));
    table.push("gain band low [dB]", col(|q| q.magnitude_band_db[0]));
    table.push("gain band high [dB]", col(|q| q.magnitude_band_db[1]));
    table.push("phase [°]", col(|q| q.phase_deg));
    table.push("coherence", col(|q| q.coherence));
    if let Some(m) = &f.models {
        for (name, pts, c) in [("baseline (FOPTD)", &m.baseline, BASELINE), ("extended", &m.extended, EXTENDED)] {
            let x: Vec<f64> = pts.iter().map(|p| lg(p.hz)).collect();
            gain.push(line(name, &x, pts.iter().map(|p| p.magnitude_db).collect(), c));
            phase.push(line(name, &x, pts.iter().map(|p| p.phase_deg).collect(), c));
            table.push(format!("{name} frequency [Hz]"), pts.iter().map(|p| p.hz).collect());
            table.push(format!("{name} gain [dB]"), pts.iter().map(|p| p.magnitude_db).collect());
            table.push(format!("{name} phase [°]"), pts.iter().map(|p| p.phase_deg).collect());
        }
    }
    let panel = |title: String, y: &str, lines| FigurePanel {
        title,
        x_name: "log10 of frequency [Hz]".into(),
        y_name: y.into(),
        lines,
        x_span: None,
    };
    let panels = vec![
        panel(format!("motor {}: frequency response", f.motor.number()), "gain [dB]", gain),
        panel(String::new(), "phase [°]", phase),
    ];
    (Figure { panels, cols: 1 }, table)
}

const SMALL: Color32 = Color32::from_rgb(0x30, 0x80, 0xd0);
const LARGE: Color32 = Color32::from_rgb(0xe0, 0x80, 0x20);

/// `frf-pair`'s two responses of one motor on one gain plot, and what they differ by and why:
/// the describing function's view of a motor whose gain depends on the amplitude.
pub fn pair_ui(ui: &mut Ui, p: &Pair) {
    let motor = p.small.motor.index();
    ui.label(format!("Amplitude dependence (frf-pair): {}", p.sentence));
    let labels = [(&p.small, "small swing", SMALL), (&p.large, "large swing", LARGE)]
        .map(|(f, name, color)| (f, station::analysis::bode::swing(f).unwrap_or_else(|| name.to_owned()), color));
    let shift = format!("shift read below {SHIFT_BELOW_HZ} Hz");
    let mut entries: Vec<Entry<'_>> = labels.iter().map(|(_, l, c)| Entry::line(l, *c)).collect();
    entries.push(Entry::line(&shift, BAND));
    super::legend::legend_ui(ui, &[plot_id(ui, "bode_pair", motor)], &entries);
    let plot = plot(ui, "bode_pair", motor, 150.0);
    super::axes::with_log_hz_axes(plot, "frequency [Hz]", "gain [dB]").show(ui, |plot| {
        plot.vline(VLine::new(shift.as_str(), SHIFT_BELOW_HZ.log10()).color(BAND));
        for (f, label, color) in labels {
            plot.line(Line::new(label.clone(), measured(f, |q| q.magnitude_db)).color(color).width(2.0));
            plot.points(
                Points::new(label, flagged(f, |q| q.magnitude_db))
                    .shape(MarkerShape::Circle)
                    .filled(false)
                    .radius(3.0)
                    .color(color),
            );
        }
    });
}
