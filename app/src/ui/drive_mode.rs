//! The motor driver's mode the recordings are labelled with (the lab's Forward&Coast and
//! Forward&Brake): a choice beside Record, fixed while a recording runs (a recording is of
//! one mode).

use station::recorded::DriveMode;

use super::intent::Intent;

fn label(mode: Option<DriveMode>) -> &'static str {
    mode.map_or("Driver: not set", |m| match m {
        DriveMode::Coast => "Driver: coast (FC)",
        DriveMode::Brake => "Driver: brake (FB)",
    })
}

pub fn drive_mode_ui(ui: &mut egui::Ui, current: Option<DriveMode>, recording: bool) -> Option<Intent> {
    let mut chosen = current;
    ui.add_enabled_ui(!recording, |ui| {
        egui::ComboBox::from_id_salt("drive_mode")
            .selected_text(label(current))
            .show_ui(ui, |ui| {
                for mode in [None, Some(DriveMode::Coast), Some(DriveMode::Brake)] {
                    ui.selectable_value(&mut chosen, mode, label(mode));
                }
            })
            .response
            .on_hover_text(
                "The motor driver's mode, recorded with each run: Forward&Coast leaves the winding open where it would \
                 brake, Forward&Brake shorts it. The report and Compare keep runs of the two apart.",
            )
            .on_disabled_hover_text("A recording is of one drive mode: stop it to change the mode.");
    });
    (chosen != current).then_some(Intent::SetDriveMode(chosen))
}
