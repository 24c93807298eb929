//! "Save PNG + CSV" for a plot view: the view makes its figure (axes, legend) and the table of
//! exactly the traces and span it shows; the session writes both into the recordings folder's
//! `exports/`; the sentence beside the button says where, or why not.

use egui::{Color32, Ui};
use station::export::{Figure, Saved, Table};
use station::session::Session;

/// The last export of a view, said beside its button.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Exported(pub Option<Result<Saved, String>>);

/// The PNG's size, px: wide enough for two panels side by side with their legends.
const PNG_SIZE: (u32, u32) = (1600, 900);

/// The button; `what` makes the figure and the table when it is pressed.
pub fn export_ui(
    ui: &mut Ui,
    exported: &mut Exported,
    session: &Session,
    stem: &str,
    what: impl FnOnce() -> (Figure, Table),
) {
    let hover = "What this view shows: a PNG with axes and legend, and a CSV of its traces over the span shown \
                 (one column per trace, named with its unit), saved in the recordings folder's exports/";
    if ui.button("Save PNG + CSV").on_hover_text(hover).clicked() {
        let (figure, table) = what();
        let png = figure.png(PNG_SIZE.0, PNG_SIZE.1);
        exported.0 = Some(session.export_view(stem, png.as_deref(), &table).map_err(|e| e.to_string()));
    }
    match &exported.0 {
        Some(Ok(s)) => {
            let png = s
                .png
                .as_ref()
                .map_or_else(|| " (the PNG could not be drawn)".to_owned(), |p| format!(" and {}", file(p)));
            ui.small(format!("saved {}{png}, {} rows, in {}", file(&s.csv), s.rows, folder(&s.csv)));
        }
        Some(Err(e)) => {
            ui.colored_label(Color32::from_rgb(200, 60, 60), e);
        }
        None => {}
    }
}

fn file(p: &std::path::Path) -> String {
    p.file_name().map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into_owned())
}

fn folder(p: &std::path::Path) -> String {
    p.parent().map_or_else(String::new, |d| d.display().to_string())
}
