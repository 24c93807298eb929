//! Reading values off the plots: the values under the mouse (live as in replay), and two
//! cursors A and B with Δt and each trace's mean, RMS, min and max between them.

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
pub fn cursors_ui(ui: &mut Ui, c: &mut Cursors, store: &Store) {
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
    // Its own row, always there so the plots do not jump when the mouse enters them, and
    // truncated to the width there is so a long readout cannot widen the plots' area.
    let text = match c.hover_t_s {
        Some(t) => RichText::new(super::replay::readout(store, t)).monospace(),
        None => RichText::new("hover a plot to read its values").weak(),
    };
    let full = text.text().to_owned();
    ui.add(egui::Label::new(text).truncate()).on_hover_text(full);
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
}
