//! The record toggle, and what is being recorded or was saved, on rows of their own.

use egui::RichText;

use super::Intent;

/// The record toggle. What is being recorded, or what was saved, is on a row of its own
/// ([`rec_ui`], [`saved_ui`]).
pub(super) fn record_ui(ui: &mut egui::Ui, recording: bool) -> Option<Intent> {
    if recording {
        ui.button("Stop recording").clicked().then_some(Intent::StopRecording)
    } else {
        ui.button("Record")
            .on_hover_text("Record this session to MCAP (recordings/)")
            .clicked()
            .then_some(Intent::StartRecording)
    }
}

/// What became of the last recording (saved where, or why not), and a button that opens the
/// folder it was saved in.
pub(super) fn saved_ui(ui: &mut egui::Ui, note: &str, saved: Option<&std::path::Path>) -> Option<Intent> {
    ui.small(note);
    let folder = saved.and_then(std::path::Path::parent)?;
    ui.small_button("Open folder")
        .on_hover_text(folder.display().to_string())
        .clicked()
        .then(|| Intent::OpenFolder(folder.to_owned()))
}

/// A recording in progress, on a row of its own in the status bar (where a narrow window
/// cannot push it off the edge, as the top bar's row did): a red REC, the file's name, the time and the size so far,
/// the full path on hover.
pub(super) fn rec_ui(ui: &mut egui::Ui, status: &station::record::live::RecordingStatus) {
    // A red "REC" block (the UI font has no ● glyph), then file, time and size.
    let red = egui::Color32::from_rgb(210, 40, 40);
    let mut job = egui::text::LayoutJob::default();
    let (style, font, align) = (ui.style(), egui::FontSelection::Default, egui::Align::Center);
    RichText::new(" REC ").strong().color(egui::Color32::WHITE).background_color(red).append_to(
        &mut job,
        style,
        font.clone(),
        align,
    );
    RichText::new(format!(" {}", status.describe())).color(red).strong().append_to(&mut job, style, font, align);
    ui.label(job).on_hover_text(status.path.display().to_string());
}
