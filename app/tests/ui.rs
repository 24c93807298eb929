#![allow(clippy::unwrap_used)] // test code: a panic is the failure report
//! The real station UI, rendered headless with egui_kittest, driven by clicks and keys against
//! the in-process simulated robot on a stepped clock (every pump step = one 10 ms tick), so
//! the data — and the snapshot — are the same on every run.

use std::sync::Arc;

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use groundstation::link::{Clock, LinkConfig, LinkHandle, Source};
use groundstation::store::Signal;
use groundstation::ui::{Settings, StationApp};
use model::EffectsSpec;

fn app(seed: u64) -> StationApp {
    let mut app = StationApp::new(Arc::new(|| {}), Settings::default());
    let source = Source::Sim { effects: EffectsSpec::lab(), seed, clock: Clock::Stepped, demo: false };
    let config = LinkConfig { source, legacy: None };
    app.attach(LinkHandle::stepped(config.clone()).unwrap(), config);
    app
}

fn harness(app: StationApp) -> Harness<'static, StationApp> {
    Harness::builder().with_size([1280.0, 760.0]).build_ui_state(|ui, app: &mut StationApp| app.show(ui), app)
}

/// Lets the robot run `ticks` × 10 ms, then draws a few frames so the UI takes it in.
fn advance(h: &mut Harness<'static, StationApp>, ticks: usize) {
    for _ in 0..ticks.div_ceil(100) {
        h.state_mut().link_mut().unwrap().pump(ticks.min(100));
        h.run_steps(1);
    }
    h.run_steps(2);
}

fn press(h: &mut Harness<'static, StationApp>, key: &str) {
    h.get_by_role_and_label(Role::Button, key).click();
    h.run_steps(1);
    advance(h, 5);
}

#[test]
fn keypad_10_hash_sets_both_references_and_the_speed_follows() {
    let mut h = harness(app(3));
    advance(&mut h, 50);
    assert!(h.state().store.robot.is_some(), "Hello answered");
    h.get_by_label_contains("turtlebot-shim");

    for key in ["1", "0"] {
        press(&mut h, key);
    }
    assert_eq!(h.state().store.params.unwrap().entry, 10, "the robot's pending number");
    press(&mut h, "#");
    let p = h.state().store.params.unwrap();
    assert_eq!(p.reference_rad_s, [10.0, 10.0]);
    assert_eq!(p.entry, 0);
    // The read-back panel shows what the robot now holds.
    h.get_by_label_contains("motor 1: kp 3.980  ki 10.000  reference 10.00 rad/s");
    h.get_by_label_contains("motor 2: kp 3.600  ki 6.900  reference 10.00 rad/s");
    h.get_by_label_contains("last ack: #3 Ok");

    advance(&mut h, 400);
    let store = &h.state().store;
    let t = store.last_t_s();
    let speed_1 = store.series.value_at(Signal::Speed(0), t).unwrap();
    let speed_2 = store.series.value_at(Signal::Speed(1), t).unwrap();
    assert!((speed_1 - 10.0).abs() < 1.0 && (speed_2 - 10.0).abs() < 1.0, "speeds {speed_1}, {speed_2}");
    assert!(
        store.markers.iter().any(|m| matches!(m.kind, groundstation::store::MarkerKind::Reference { to: 10.0, .. }))
    );
    h.snapshot("main_view");
}

#[test]
fn keys_typed_on_the_keyboard_press_the_keypad() {
    let mut h = harness(app(4));
    advance(&mut h, 20);
    h.event(egui::Event::Text("7".into()));
    h.run_steps(1);
    advance(&mut h, 5);
    h.event(egui::Event::Text("D".into()));
    h.run_steps(1);
    advance(&mut h, 5);
    h.event(egui::Event::Text("c".into()));
    h.run_steps(1);
    advance(&mut h, 5);
    assert_eq!(h.state().store.params.unwrap().reference_rad_s, [0.0, -7.0]);
}

#[test]
fn out_of_range_gains_are_refused_before_sending_and_by_the_robot() {
    let mut h = harness(app(5));
    advance(&mut h, 20);
    // The kp field of motor 1 is the first widget showing 3.98 (the read-back shows 3.980).
    h.get_all_by_value("3.98").next().unwrap().focus();
    h.run_steps(1);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.get_all_by_value("3.98").next().unwrap().type_text("60");
    h.run_steps(1);
    h.get_by_role_and_label(Role::Button, "set gains 1").click();
    h.run_steps(1);
    advance(&mut h, 10);
    h.get_by_label_contains("not sent: outside the firmware's limits kp in [0, 50]");
    assert_eq!(h.state().store.params.unwrap().kp, [3.98, 3.6], "nothing changed on the robot");

    // A number only the robot can refuse: 25 typed on the keypad.
    for key in ["2", "5", "#"] {
        press(&mut h, key);
    }
    h.get_by_label_contains("refused by the robot: out of range");
    assert_eq!(h.state().store.params.unwrap().reference_rad_s, [0.0, 0.0]);
}

#[test]
fn pause_freezes_the_view_and_zoom_narrows_it() {
    let mut h = harness(app(6));
    advance(&mut h, 1500);
    assert!(h.state().view.follow);
    let following = h.state().view.x_range;
    let last = h.state().store.last_t_s();
    assert!((following.1 - last).abs() < 0.2, "follow ends at the latest sample: {following:?} vs {last}");
    assert!((following.1 - following.0 - 10.0).abs() < 0.1, "the default window is 10 s");

    h.get_by_role_and_label(Role::Button, "Pause").click();
    h.run_steps(2);
    let frozen = h.state().view.x_range;
    let samples = h.state().store.series.len();
    advance(&mut h, 300);
    assert!(h.state().store.series.len() > samples + 250, "data keeps arriving while paused");
    let still = h.state().view.x_range;
    assert!((still.0 - frozen.0).abs() < 1e-6 && (still.1 - frozen.1).abs() < 1e-6, "{still:?} vs {frozen:?}");

    h.get_by_role_and_label(Role::Button, "Resume").click();
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "Zoom in").click();
    h.run_steps(2);
    let zoomed = h.state().view.x_range;
    let (w0, w1) = (following.1 - following.0, zoomed.1 - zoomed.0);
    assert!((w1 - w0 / 2.0).abs() < 0.05 * w0, "zoom in halves the window: {w0} → {w1}");
    assert!(!h.state().view.follow, "zooming leaves follow mode");

    h.get_by_role_and_label(Role::Button, "Latest").click();
    h.run_steps(2);
    assert!(h.state().view.follow);
}

#[test]
fn the_record_toggle_writes_the_session_to_mcap() {
    let dir = std::env::temp_dir().join(format!("gs-ui-rec-{}", std::process::id()));
    let mut app = app(7);
    app.recordings_dir = dir.clone();
    let mut h = harness(app);
    advance(&mut h, 10);
    h.get_by_role_and_label(Role::Button, "Record").click();
    h.run_steps(1);
    let path = h.state().recording().expect("recording").to_owned();
    advance(&mut h, 200);
    press(&mut h, "5");
    press(&mut h, "B");
    advance(&mut h, 100);
    h.get_by_role_and_label(Role::Button, "Stop recording").click();
    h.run_steps(2);
    assert!(h.state().recording().is_none());
    h.get_by_label_contains("saved ");
    let (info, store) = groundstation::record::read::info(&path).unwrap();
    assert!(info.complete);
    assert!(info.samples >= 290, "{info:?}");
    assert_eq!(info.topics.get("/downlink").copied(), Some(2), "the two keys sent");
    assert_eq!(store.params.unwrap().reference_rad_s, [5.0, 0.0]);
    let _ = std::fs::remove_dir_all(dir);
}
