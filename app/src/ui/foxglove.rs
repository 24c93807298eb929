//! The Foxglove switch in the status bar: serve the session over the Foxglove WebSocket
//! protocol at an address the user gives, and show where, to how many clients, and what the
//! slow ones missed.

use egui::{Color32, Ui};

use super::Intent;

/// The address being typed (whether the server is on is the session's: [`FoxgloveState`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FoxgloveForm {
    pub addr: String,
}

impl Default for FoxgloveForm {
    fn default() -> Self {
        // Loopback: nothing outside this machine sees the robot unless the user says so.
        FoxgloveForm { addr: "127.0.0.1:8765".into() }
    }
}

/// What the panel shows of a running server.
#[derive(Debug, Clone, PartialEq)]
pub struct FoxgloveState {
    /// `Some(address)` while serving.
    pub serving: Option<std::net::SocketAddr>,
    pub clients: Vec<station::foxglove::ClientStats>,
    pub dropped: u64,
    /// Why it could not start.
    pub note: Option<String>,
}

pub fn foxglove_ui(ui: &mut Ui, form: &mut FoxgloveForm, state: &FoxgloveState) -> Option<Intent> {
    let mut intent = None;
    match state.serving {
        Some(addr) => {
            if ui.button("Stop Foxglove").on_hover_text("Stop serving; clients are disconnected").clicked() {
                intent = Some(Intent::Foxglove(None));
            }
            let n = state.clients.len();
            ui.label(format!("Foxglove ws://{addr} · {n} client{}", if n == 1 { "" } else { "s" }));
            if state.dropped > 0 {
                let per: Vec<String> =
                    state.clients.iter().map(|c| format!("{}: {} dropped", c.peer, c.dropped)).collect();
                ui.colored_label(Color32::YELLOW, format!("{} dropped for slow clients", state.dropped)).on_hover_text(
                    format!(
                        "A client that reads too slowly misses messages; the store and the recording miss none.\n{}",
                        per.join("\n")
                    ),
                );
            }
        }
        None => {
            ui.add(egui::TextEdit::singleline(&mut form.addr).desired_width(110.0))
                .on_hover_text("Where to serve: 127.0.0.1 keeps it on this machine");
            if ui.button("Serve Foxglove").on_hover_text("Open ws://ADDRESS in Foxglove (Foxglove WebSocket)").clicked()
            {
                intent = Some(Intent::Foxglove(Some(form.addr.trim().to_owned())));
            }
            if let Some(n) = &state.note {
                ui.colored_label(Color32::RED, n);
            }
        }
    }
    intent
}
