//! Legends outside the data: a row above a plot with each item's mark and name, wrapping
//! where the plot is narrow. egui_plot's own legend sits inside the plot and covered a third
//! to a half of it (the Bode plot's hollow low-coherence points among them). A click on an
//! entry hides or shows that item, as egui_plot's legend did: the row writes the plot's
//! memory, which the plot reads when it draws.

use egui::{Color32, Pos2, Rect, Sense, Stroke, Ui, Vec2};
use egui_plot::{ItemId, PlotMemory};

/// How an item is drawn, for its mark in the legend.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    Line,
    Dashed,
    /// Hollow circles (points shown, not trusted).
    Hollow,
    /// A shaded band.
    Fill,
    /// Filled dots (samples, levels).
    Dot,
}

/// One item of a plot's legend: its name (the item's name in the plot, which is its id), its
/// colour and its mark.
#[derive(Debug, Clone, Copy)]
pub struct Entry<'a> {
    pub name: &'a str,
    pub color: Color32,
    pub mark: Mark,
}

impl<'a> Entry<'a> {
    pub fn line(name: &'a str, color: Color32) -> Self {
        Entry { name, color, mark: Mark::Line }
    }
}

/// The row of `entries` for the plots whose ids are `plot_ids` (plots that share their
/// colours, as the Bode plots do, share one row); a click on an entry hides or shows that
/// item in all of them.
pub fn legend_ui(ui: &mut Ui, plot_ids: &[egui::Id], entries: &[Entry<'_>]) {
    let Some(&first) = plot_ids.first() else { return };
    let memory = PlotMemory::load(ui.ctx(), first);
    let mut toggled = Vec::new();
    ui.horizontal_wrapped(|ui| {
        ui.spacing_mut().item_spacing.x = 4.0;
        for e in entries {
            let id = ItemId::new(e.name);
            let hidden = memory.as_ref().is_some_and(|m| m.hidden_items.contains(&id));
            let (rect, mark) = ui.allocate_exact_size(Vec2::new(16.0, 10.0), Sense::click());
            paint_mark(ui, rect, if hidden { Color32::GRAY } else { e.color }, e.mark);
            let text = egui::RichText::new(e.name).small();
            let label = ui.add(egui::Label::new(if hidden { text.weak() } else { text }).sense(Sense::click()));
            let clicked = label.clicked() || mark.clicked();
            label.on_hover_text(if hidden { "Click to show" } else { "Click to hide" });
            if clicked {
                toggled.push((id, hidden));
            }
            ui.add_space(6.0);
        }
    });
    // Each plot's memory exists once it has been drawn: a click comes after that.
    for &plot_id in plot_ids {
        let Some(mut m) = PlotMemory::load(ui.ctx(), plot_id) else { continue };
        for &(id, was_hidden) in &toggled {
            if was_hidden {
                m.hidden_items.remove(&id);
            } else {
                m.hidden_items.insert(id);
            }
        }
        m.store(ui.ctx(), plot_id);
    }
}

fn paint_mark(ui: &Ui, rect: Rect, color: Color32, mark: Mark) {
    let p = ui.painter();
    let (l, r, y) = (rect.left() + 1.0, rect.right() - 1.0, rect.center().y);
    match mark {
        Mark::Line => {
            p.line_segment([Pos2::new(l, y), Pos2::new(r, y)], Stroke::new(2.0, color));
        }
        Mark::Dashed => {
            p.extend(egui::Shape::dashed_line(&[Pos2::new(l, y), Pos2::new(r, y)], Stroke::new(2.0, color), 4.0, 2.0));
        }
        Mark::Hollow => {
            p.circle_stroke(rect.center(), 3.0, Stroke::new(1.0, color));
        }
        Mark::Dot => {
            p.circle_filled(rect.center(), 3.0, color);
        }
        Mark::Fill => {
            p.rect_filled(rect.shrink2(Vec2::new(1.0, 2.0)), 1.0, color);
        }
    }
}

/// The legend row of one plot, made from `salt` as the plot's own id: draws the row and
/// returns the id to give the plot (`Plot::id`).
pub fn row(ui: &mut Ui, salt: impl egui::AsIdSalt, entries: &[Entry<'_>]) -> egui::Id {
    let id = ui.make_persistent_id(salt);
    legend_ui(ui, &[id], entries);
    id
}
