//! The status bar: link, robot, and the health of the data.

use egui::{Color32, Ui};
use protocol::PROTOCOL_VERSION;

use station::store::{LinkState, Store};

pub fn status_ui(ui: &mut Ui, store: &Store) {
    ui.horizontal_wrapped(|ui| {
        match &store.link {
            LinkState::Idle => ui.label("not connected"),
            LinkState::Connected(d) => {
                // A long source (every effect of the simulator) is cut so the bar keeps one
                // line at 1280 px; the whole of it is on hover.
                let full = format!("connected: {d}");
                let short: String = if full.chars().count() > 64 {
                    full.chars().take(63).chain(std::iter::once('…')).collect()
                } else {
                    full.clone()
                };
                ui.colored_label(Color32::from_rgb(60, 170, 60), short).on_hover_text(full)
            }
            LinkState::Lost(why) => ui.colored_label(Color32::YELLOW, format!("link lost ({why}), reconnecting…")),
            LinkState::Failed(why) => ui.colored_label(Color32::RED, format!("cannot open: {why}")),
            LinkState::Mismatch { robot } => ui.colored_label(
                Color32::RED,
                format!("the robot speaks protocol v{robot}, this station v{PROTOCOL_VERSION}: update the older one"),
            ),
            LinkState::Replay { file, loading, note } => {
                let r = ui.label(format!("replay: {file}{}", if *loading { " (loading...)" } else { "" }));
                if let Some(n) = note {
                    ui.colored_label(Color32::YELLOW, n);
                }
                r
            }
        };
        ui.separator();
        let current = matches!(store.link, LinkState::Connected(_) | LinkState::Replay { .. });
        match &store.robot {
            // What the robot said while connected; once the link is gone it is history.
            Some(r) if current => ui.label(format!(
                "{} · protocol v{} · {} ms loop",
                r.firmware,
                r.protocol,
                f64::from(r.period_us) / 1000.0
            )),
            Some(r) => ui.weak(format!("last robot: {} (not connected)", r.firmware)),
            None => ui.label("robot: –"),
        };
        ui.separator();
        ui.label(format!("{} samples ({:.1} s)", store.series.len(), store.last_t_s()));
        ui.separator();
        let lost_color = if store.lost_samples > 0 { Color32::YELLOW } else { ui.visuals().text_color() };
        ui.colored_label(lost_color, format!("lost {}", store.lost_samples));
        ui.separator();
        match store.jitter.rms_max_us() {
            Some((rms, max)) => ui.label(format!("jitter {:.2} ms rms, {:.2} ms max", rms / 1000.0, max / 1000.0)),
            None => ui.label("jitter –"),
        };
        if store.link_dropped > 0 {
            ui.separator();
            ui.colored_label(
                Color32::YELLOW,
                format!("{} samples dropped: the window fell behind", store.link_dropped),
            )
            .on_hover_text("The link kept reading the port; the window could not take the samples in time");
        }
        if let (Some(short), Some(long)) = (store.quiet_gaps.short(), store.quiet_gaps.describe()) {
            ui.separator();
            ui.colored_label(Color32::YELLOW, short).on_hover_text(long);
        }
        if store.link_queued > 1_000 {
            ui.separator();
            ui.label(format!("{} events queued", store.link_queued));
        }
        if store.bad_frames > 0 {
            ui.separator();
            ui.colored_label(Color32::YELLOW, format!("{} bad frames", store.bad_frames));
        }
    });
}
