//! Reading values off the plots: the values under the mouse (live as in replay), and two
//! cursors A and B with Δt and each trace's mean, RMS, min and max between them, and the
//! spectrum of any trace between them.

use egui::{Color32, RichText, Ui};
use egui_plot::{LineStyle, VLine};

use station::store::{Signal, Store};

/// Where the mouse is and where the cursors are; survives frames.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Cursors {
    /// The time under the mouse in the last frame, if it was over a plot.
    pub hover_t_s: Option<f64>,
    /// Clicks on a plot place A, then B, then A again…
    pub placing: bool,
    pub a_t_s: Option<f64>,
    pub b_t_s: Option<f64>,
    /// The spectrum of a trace between A and B.
    pub spectrum: super::spectrum::SpectrumView,
}

const A_COLOR: Color32 = Color32::from_rgb(0xe0, 0xc0, 0x30);
const B_COLOR: Color32 = Color32::from_rgb(0x30, 0xc0, 0xe0);

impl Cursors {
    /// A click on a plot at `t_s`, while placing: A first, then B, then A again.
    pub fn click(&mut self, t_s: f64) {
        if !self.placing {
            return;
        }
        match (self.a_t_s, self.b_t_s) {
            (None, _) | (Some(_), Some(_)) => {
                self.a_t_s = Some(t_s);
                self.b_t_s = None;
            }
            (Some(_), None) => self.b_t_s = Some(t_s),
        }
    }

    /// The cursor lines to draw on every plot.
    pub fn lines(&self) -> Vec<VLine> {
        [(self.a_t_s, "A", A_COLOR), (self.b_t_s, "B", B_COLOR)]
            .into_iter()
            .filter_map(|(t, name, c)| t.map(|t| VLine::new(name, t).color(c).style(LineStyle::Solid).width(1.5)))
            .collect()
    }
}

/// The controls and the readouts, above the plots.
pub fn cursors_ui(ui: &mut Ui, c: &mut Cursors, session: &station::session::Session) {
    let store = session.store();
    ui.horizontal(|ui| {
        if ui
            .toggle_value(&mut c.placing, "A/B cursors")
            .on_hover_text("Click a plot to place A, click again to place B")
            .clicked()
            && c.placing
        {
            (c.a_t_s, c.b_t_s) = (None, None);
        }
        if (c.a_t_s.is_some() || c.b_t_s.is_some()) && ui.button("Clear A/B").clicked() {
            (c.a_t_s, c.b_t_s) = (None, None);
        }
    });
    readout_ui(ui, store, c.hover_t_s);
    if c.placing && c.a_t_s.is_none() {
        ui.small("click a plot to place cursor A");
    } else if c.placing && c.b_t_s.is_none() {
        ui.small("click a plot to place cursor B");
    }
    let (Some(a), Some(b)) = (c.a_t_s, c.b_t_s) else { return };
    ui.label(RichText::new(format!("A {a:.3} s   B {b:.3} s   Δt {:.3} s", (b - a).abs())).monospace().strong());
    egui::Grid::new("ab stats").striped(true).num_columns(6).show(ui, |ui| {
        for h in ["between A and B", "mean", "RMS", "min", "max", "samples"] {
            ui.strong(h);
        }
        ui.end_row();
        for s in Signal::ALL {
            let Some(st) = store.series.stats_between(s, a, b) else { continue };
            ui.label(s.label());
            for v in [st.mean, st.rms, st.min, st.max] {
                ui.monospace(format!("{v:.3}"));
            }
            ui.monospace(st.samples.to_string());
            ui.end_row();
        }
    });
    super::spectrum::spectrum_ui(ui, &mut c.spectrum, session, a, b);
}

/// A column of the readout: its name (with the unit) and its signal for a motor index.
type Column = (&'static str, fn(usize) -> Signal);

/// The quantities of the readout, in its columns.
const READOUT: [Column; 4] = [
    ("speed [rad/s]", Signal::Speed),
    ("reference [rad/s]", Signal::Reference),
    ("voltage [V]", Signal::Voltage),
    ("PI command [V]", Signal::Command),
];

/// The values under the pointer as a compact table — a row per motor, a column per quantity —
/// so all of them are readable on a 1024 px window (one line of them was cut off after four).
/// Always the same three rows, with dashes when no plot is hovered, so the plots below do
/// not jump when the pointer enters them.
fn readout_ui(ui: &mut Ui, store: &Store, hover_t_s: Option<f64>) {
    egui::Grid::new("hover readout").num_columns(READOUT.len() + 1).spacing([14.0, 1.0]).show(ui, |ui| {
        match hover_t_s {
            Some(t) => ui.monospace(format!("t {t:.2} s")),
            None => ui.weak("hover a plot"),
        };
        for (name, _) in READOUT {
            ui.small(name);
        }
        ui.end_row();
        for m in 0..2 {
            ui.small(format!("motor {}", m + 1));
            for (_, signal) in READOUT {
                let v = hover_t_s.and_then(|t| store.series.value_at(signal(m), t)).filter(|v| v.is_finite());
                ui.monospace(v.map_or_else(|| "—".to_owned(), |v| format!("{v:.2}")));
            }
            ui.end_row();
        }
    });
}
