//! The spectrum of any trace between cursors A and B: Hann/Welch, in dB or linear, over time
//! (hertz) or over the wheel's angle (orders, where an eccentric wheel sits at 1), with the
//! wheel's rotation frequency and its harmonics drawn as bands from the speed measured over
//! the selection (it varies, so a line would lie). Computed once per selection, not per frame.

use egui::{Color32, Ui};
use egui_plot::{Line, Plot, PlotPoints, Polygon};
use station::analysis::spectrum::{self, Domain, RotationBand, Spectrum};
use station::store::{Signal, Store};

use super::legend::{Entry, Mark};

/// Samples per Welch segment in time (5.12 s at 100 Hz: 0.2 Hz resolution).
const SEGMENT: usize = 512;
/// Revolutions per segment in angle (orders resolved to 1/8).
const SEGMENT_REVS: usize = 8;
/// Harmonics of the rotation drawn as bands.
const HARMONICS: usize = 3;
const BAND: Color32 = Color32::from_rgba_premultiplied(60, 50, 10, 60);

/// What the panel shows, and the last result with what it was computed for.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectrumView {
    pub show: bool,
    pub signal: Signal,
    pub db: bool,
    pub angle: bool,
    cache: Option<(Key, Result<Shown, String>)>,
    exported: super::export::Exported,
}

impl Default for SpectrumView {
    fn default() -> Self {
        SpectrumView {
            show: false,
            signal: Signal::Speed(0),
            db: true,
            angle: false,
            cache: None,
            exported: super::export::Exported::default(),
        }
    }
}

/// What a spectrum was computed for: the trace, the domain, the selection and how many
/// samples the store held (a live session grows).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Key {
    signal: Signal,
    angle: bool,
    a_t_s: f64,
    b_t_s: f64,
    samples: usize,
}

#[derive(Debug, Clone, PartialEq)]
struct Shown {
    spectrum: Spectrum,
    rotation: Option<RotationBand>,
    /// The wheel whose speed gives the rotation (the trace's own motor).
    motor: usize,
}

/// The spectrum of `key`'s trace in `store`, or why there is none.
fn compute(store: &Store, key: Key) -> Result<Shown, String> {
    let s = &store.series;
    let (lo, hi) = (key.a_t_s.min(key.b_t_s), key.a_t_s.max(key.b_t_s));
    let (a, b) = (s.t_s.partition_point(|&t| t < lo), s.t_s.partition_point(|&t| t <= hi));
    let values = |sig: Signal| s.trace(sig).values()[a..b].iter().map(|v| f64::from(*v)).collect::<Vec<f64>>();
    let x = values(key.signal);
    let motor = key.signal.motor();
    let speed = values(Signal::Speed(motor));
    if x.len() < 32 {
        return Err(format!("only {} samples between A and B: place them further apart", x.len()));
    }
    let dt_s = (s.t_s[b - 1] - s.t_s[a]) / (b - a - 1) as f64;
    let rotation = spectrum::rotation_band(&speed);
    let result = if key.angle {
        spectrum::angle_spectrum(&x, &speed, dt_s, SEGMENT_REVS).ok_or_else(|| {
            format!(
                "the wheel turned too little between A and B for an angle spectrum (at least {} revolutions)",
                2 * SEGMENT_REVS
            )
        })
    } else {
        spectrum::time_spectrum(&x, dt_s, SEGMENT).ok_or_else(|| "a gap in the trace between A and B".to_owned())
    };
    result.map(|spectrum| Shown { spectrum, rotation, motor })
}

/// The panel; `a_t_s`, `b_t_s` are the cursors.
pub fn spectrum_ui(ui: &mut Ui, view: &mut SpectrumView, session: &station::session::Session, a_t_s: f64, b_t_s: f64) {
    let store = session.store();
    ui.horizontal(|ui| {
        ui.toggle_value(&mut view.show, "Spectrum A–B").on_hover_text("The spectrum of a trace between the cursors");
        if !view.show {
            return;
        }
        egui::ComboBox::from_id_salt("spectrum signal").selected_text(view.signal.label()).show_ui(ui, |ui| {
            for s in Signal::ALL {
                ui.selectable_value(&mut view.signal, s, s.label());
            }
        });
        ui.selectable_value(&mut view.db, true, "dB");
        ui.selectable_value(&mut view.db, false, "linear");
        ui.checkbox(&mut view.angle, "over wheel angle")
            .on_hover_text("Resampled by the wheel's angle: a ripple locked to the wheel sits at order 1");
    });
    if !view.show {
        return;
    }
    let key = Key { signal: view.signal, angle: view.angle, a_t_s, b_t_s, samples: store.series.t_s.len() };
    if view.cache.as_ref().is_none_or(|(k, _)| *k != key) {
        view.cache = Some((key, compute(store, key)));
    }
    let Some((_, result)) = &view.cache else { return };
    match result {
        Err(why) => {
            ui.colored_label(Color32::from_rgb(0xd0, 0x70, 0x00), why);
        }
        Ok(shown) => {
            let mut exported = std::mem::take(&mut view.exported);
            let (db, signal) = (view.db, view.signal);
            super::export::export_ui(ui, &mut exported, session, "spectrum", || figure(shown, signal, db));
            view.exported = exported;
            shown_ui(ui, view, shown);
        }
    }
}

/// The axes' names for `signal` in `domain`, in dB or linear.
fn axis_names(domain: Domain, signal: Signal, db: bool) -> (&'static str, String) {
    let unit = match signal {
        Signal::Speed(_) | Signal::Reference(_) => "rad/s",
        Signal::Voltage(_) | Signal::Command(_) => "V",
    };
    let x = if domain == Domain::Time { "frequency [Hz]" } else { "order [per wheel revolution]" };
    (x, if db { format!("amplitude [dB re 1 {unit}]") } else { format!("amplitude [{unit}]") })
}

/// The amplitudes as shown: in dB re 1 unit, or linear.
fn shown_amplitude(s: &Spectrum, db: bool) -> Vec<f64> {
    if db { s.amplitude.iter().map(|a| 20.0 * a.max(1e-6).log10()).collect() } else { s.amplitude.clone() }
}

/// The spectrum as a figure and a table: frequency (or order) and amplitude, as shown.
fn figure(shown: &Shown, signal: Signal, db: bool) -> (station::export::Figure, station::export::Table) {
    use station::export::{Figure, FigureLine, FigurePanel, Table};
    let s = &shown.spectrum;
    let (x_name, y_name) = axis_names(s.domain, signal, db);
    let y = shown_amplitude(s, db);
    let line =
        FigureLine { name: signal.label(), x: s.x.clone(), y: y.clone(), rgb: [31, 119, 180], width: 2.0, dots: false };
    let panel = FigurePanel {
        title: format!("spectrum of {} ({} segments averaged)", signal.label(), s.averages),
        x_name: x_name.to_owned(),
        y_name: y_name.clone(),
        lines: vec![line],
        x_span: None,
    };
    let mut table = Table::default();
    table.push(x_name, s.x.clone());
    table.push(y_name, y);
    (Figure { panels: vec![panel], cols: 1 }, table)
}

/// The rotation's band and its harmonics' in the spectrum's unit (hertz or orders).
fn bands(shown: &Shown) -> Vec<(f64, f64)> {
    match (shown.rotation, shown.spectrum.domain) {
        (Some(r), Domain::Time) => (1..=HARMONICS).map(|h| (h as f64 * r.low_hz, h as f64 * r.high_hz)).collect(),
        (Some(_), Domain::Angle) => (1..=HARMONICS).map(|h| (h as f64 - 0.05, h as f64 + 0.05)).collect(),
        (None, _) => Vec::new(),
    }
}

/// What the strongest peak is, against the wheel's bands: the wheel's own (an eccentric
/// wheel, or whatever turns with it), or a fixed frequency (in closed loop most often the
/// loop's own oscillation), or that nothing stands out.
fn peak_sentence(peak: Option<spectrum::Peak>, shown: &Shown, signal: Signal) -> String {
    let Some(p) = peak else {
        return "No peak stands out of the spectrum (none 10 dB above its surroundings).".to_owned();
    };
    let unit = match signal {
        Signal::Speed(_) | Signal::Reference(_) => "rad/s",
        Signal::Voltage(_) | Signal::Command(_) => "V",
    };
    let wheel = shown.motor + 1;
    let (at, what) = match (shown.spectrum.domain, p.harmonic) {
        (Domain::Time, Some(1)) => (
            format!("{:.2} Hz", p.x),
            format!(
                "inside wheel {wheel}'s rotation band: turning with the wheel (an eccentric wheel) or a fixed frequency \
                 that happens to sit there; the spectrum over the wheel's angle, on a run whose speed changes, tells them apart"
            ),
        ),
        (Domain::Time, Some(h)) => (
            format!("{:.2} Hz", p.x),
            format!("inside harmonic {h} of wheel {wheel}'s rotation: turning with the wheel"),
        ),
        (Domain::Time, None) => (
            format!("{:.2} Hz", p.x),
            format!(
                "outside wheel {wheel}'s rotation and its harmonics, so not the wheel: a fixed frequency, in closed loop most \
                 often the loop's own oscillation near its crossover (less phase margin shows as a taller peak)"
            ),
        ),
        (Domain::Angle, Some(h)) => {
            (format!("order {h}"), "locked to the wheel's angle: it turns with the wheel".to_owned())
        }
        (Domain::Angle, None) => (
            format!("order {:.2}", p.x),
            "not at a whole order: not locked to the wheel's angle (a fixed frequency smears over orders)".to_owned(),
        ),
    };
    format!("Strongest peak at {at}: {:.3} {unit}, {:.0} dB above its surroundings, {what}.", p.amplitude, p.above_db)
}

fn shown_ui(ui: &mut Ui, view: &SpectrumView, shown: &Shown) {
    let s = &shown.spectrum;
    let y = shown_amplitude(s, view.db);
    let (x_name, y_name) = axis_names(s.domain, view.signal, view.db);
    let rotation_text = match (shown.rotation, s.domain) {
        (Some(r), Domain::Time) => format!(
            "wheel {} turns at {:.2}–{:.2} Hz here (mean {:.2}): the bands are it and its harmonics",
            shown.motor + 1,
            r.low_hz,
            r.high_hz,
            r.mean_hz
        ),
        (Some(r), Domain::Angle) => format!(
            "over wheel {}'s angle (turning at {:.2}–{:.2} Hz): an eccentric wheel sits at order 1",
            shown.motor + 1,
            r.low_hz,
            r.high_hz
        ),
        (None, _) => format!("wheel {} hardly turns here: no rotation frequency to mark", shown.motor + 1),
    };
    ui.small(format!("{} segments averaged (Hann, half overlap); {rotation_text}.", s.averages));
    let (y_lo, y_hi) = y.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
    let bands = bands(shown);
    ui.small(peak_sentence(spectrum::strongest_peak(s, &bands), shown, view.signal));
    // Over time the axis is logarithmic: the loop and the wheel live in 0.2–5 Hz, which a
    // linear 0–50 Hz axis squeezes into a tenth of the width.
    let log = s.domain == Domain::Time;
    let at = move |x: f64| if log { x.log10() } else { x };
    const LINE: Color32 = Color32::from_rgb(0x1f, 0x77, 0xb4);
    const BANDS: &str = "rotation and harmonics";
    let name = view.signal.label();
    let mut entries = vec![Entry::line(&name, LINE)];
    if !bands.is_empty() {
        entries.push(Entry { name: BANDS, color: BAND, mark: Mark::Fill });
    }
    let id = super::legend::row(ui, "spectrum", &entries);
    let plot = Plot::new("spectrum").id(id).height(180.0).allow_scroll(false);
    let plot = if log {
        super::axes::with_log_hz_axes(plot, x_name, &y_name)
    } else {
        let y_unit = super::axes::axis_unit(&y_name).to_owned();
        super::axes::with_axes(plot, x_name, &y_name)
            .label_formatter(move |pos| super::axes::hover_text(pos, false, "per revolution", &y_unit))
    };
    plot.show(ui, |p| {
        if y_lo.is_finite() && y_hi > y_lo {
            for (lo, hi) in &bands {
                let corners = vec![[at(*lo), y_lo], [at(*hi), y_lo], [at(*hi), y_hi], [at(*lo), y_hi]];
                p.polygon(Polygon::new(BANDS, PlotPoints::from(corners)).fill_color(BAND).stroke((0.0, BAND)));
            }
        }
        let points: Vec<[f64; 2]> = s.x.iter().zip(&y).filter(|(a, _)| **a > 0.0).map(|(a, b)| [at(*a), *b]).collect();
        p.line(Line::new(name, PlotPoints::from(points)).color(LINE));
    });
}
