//! The robot's keypad on screen, laid out like the real one, clickable and typeable.

use egui::{Button, RichText, Ui, vec2};
use protocol::{Key, Status};

use super::Intent;

/// What the keypad shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeypadState {
    /// The robot's pending number (`Params.entry`), once known.
    pub entry: Option<i32>,
    pub last_ack: Option<(u16, Status)>,
    /// False for a source that takes no commands (course firmware, replay).
    pub enabled: bool,
}

/// A robot's answer in words, with the allowed range where a value was refused.
pub fn ack_words(status: Status) -> String {
    let l = protocol::Limits::FIRMWARE;
    match status {
        Status::Ok => "ok".into(),
        Status::OutOfRange => format!(
            "refused: out of range (references within ±{} rad/s, kp {}–{}, ki {}–{})",
            l.max_reference_rad_s, l.kp.0, l.kp.1, l.ki.0, l.ki.1
        ),
        Status::Unsupported => "refused: the robot's firmware does not know this command".into(),
        Status::Malformed => "refused: the robot could not read the command".into(),
    }
}

/// The physical key a typed character means, for typing on the laptop's keyboard.
fn key_for_text(text: &str) -> Option<Key> {
    let mut chars = text.chars();
    let c = chars.next()?;
    if chars.next().is_some() {
        return None;
    }
    Key::from_char(c)
}

/// The keypad panel. Returns every key pressed this frame, in order: a frame can carry several
/// typed keys (a fast typist, or a window that repaints only on input), and each one counts.
pub fn keypad_ui(ui: &mut Ui, state: &KeypadState) -> Vec<Intent> {
    let mut intents = Vec::new();
    ui.heading("Keypad");
    ui.horizontal(|ui| {
        ui.label("pending:");
        let entry = state.entry.map_or_else(|| "–".to_owned(), |e| e.to_string());
        ui.label(RichText::new(entry).monospace().strong());
    });
    ui.add_enabled_ui(state.enabled, |ui| {
        egui::Grid::new("keypad").spacing(vec2(4.0, 4.0)).show(ui, |ui| {
            for row in Key::LAYOUT {
                for key in row {
                    let label = RichText::new(key.as_char().to_string()).monospace().size(18.0);
                    if ui.add(Button::new(label).min_size(vec2(40.0, 34.0))).clicked() {
                        intents.push(Intent::Key(key));
                    }
                }
                ui.end_row();
            }
        });
    });
    ui.small("# both · A -both · B motor 1 · C motor 2 · D ± · * clear");
    match state.last_ack {
        Some((seq, status)) => ui.small(format!("last answer: #{seq} {}", ack_words(status))),
        None => ui.small("last answer: –"),
    };
    // Typing on the keyboard presses keys too, unless a text field has the focus.
    let typing_elsewhere = ui.ctx().memory(|m| m.focused().is_some());
    if state.enabled && !typing_elsewhere {
        ui.input(|i| {
            intents.extend(i.events.iter().filter_map(|e| match e {
                egui::Event::Text(t) => key_for_text(t).map(Intent::Key),
                _ => None,
            }));
        });
    }
    intents
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn typed_characters_map_to_keys() {
        assert_eq!(key_for_text("7"), Some(Key::Digit7));
        assert_eq!(key_for_text("#"), Some(Key::Hash));
        assert_eq!(key_for_text("b"), Some(Key::B));
        assert_eq!(key_for_text("x"), None);
        assert_eq!(key_for_text("12"), None);
    }

    #[test]
    fn answers_are_words_with_the_range() {
        assert_eq!(ack_words(Status::Ok), "ok");
        assert_eq!(
            ack_words(Status::OutOfRange),
            "refused: out of range (references within ±20 rad/s, kp 0–50, ki 0–200)"
        );
    }
}
