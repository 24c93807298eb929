#![allow(clippy::unwrap_used)] // test code: a panic is the failure report
//! The real station UI, rendered headless with egui_kittest, driven by clicks and keys against
//! the in-process simulated robot on a stepped clock (every pump step = one 10 ms tick), so
//! the data — and the snapshot — are the same on every run.

use std::sync::Arc;

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use groundstation::ui::{Settings, StationApp};
use model::EffectsSpec;
use station::link::{Clock, LinkConfig, LinkHandle, Source};
use station::store::{LinkState, Signal};

fn app(seed: u64) -> StationApp {
    let mut app = StationApp::new(Arc::new(|| {}), Settings::default());
    let source = Source::Sim { effects: EffectsSpec::lab(), seed, clock: Clock::Stepped, demo: false, track: None };
    let config = LinkConfig { source, legacy: None };
    app.session.attach(LinkHandle::stepped(config.clone()).unwrap(), config);
    app
}

fn harness(app: StationApp) -> Harness<'static, StationApp> {
    tall_harness(app, 760.0)
}

/// A window `height` px tall, so a side-panel section is on screen without scrolling.
fn tall_harness(app: StationApp, height: f32) -> Harness<'static, StationApp> {
    sized_harness(app, [1280.0, height])
}

/// The window at `size` px (the issue's small screen is 1024×700).
fn sized_harness(app: StationApp, size: [f32; 2]) -> Harness<'static, StationApp> {
    Harness::builder().with_size(size).build_ui_state(|ui, app: &mut StationApp| app.show(ui), app)
}

/// Steps both ways on both motors, as an identification run should have.
fn identification_steps(h: &mut Harness<'static, StationApp>) {
    for (keys, ticks) in
        [(&["1", "0", "#"][..], 300), (&["5", "#"][..], 300), (&["8", "A"][..], 300), (&["0", "#"][..], 200)]
    {
        for k in keys {
            press(h, k);
        }
        advance(h, ticks);
    }
}

/// Lets the robot run `ticks` × 10 ms, then draws a few frames so the UI takes it in.
fn advance(h: &mut Harness<'static, StationApp>, ticks: usize) {
    for _ in 0..ticks.div_ceil(100) {
        h.state_mut().session.link_mut().unwrap().pump(ticks.min(100));
        h.run_steps(1);
    }
    h.run_steps(2);
}

/// As [`advance`], drawing a frame every `step` ticks.
fn advance_by(h: &mut Harness<'static, StationApp>, ticks: usize, step: usize) {
    for _ in 0..ticks.div_ceil(step) {
        h.state_mut().session.link_mut().unwrap().pump(step);
        h.run_steps(1);
    }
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
    assert!(h.state().session.store().robot.is_some(), "Hello answered");
    h.get_by_label_contains("turtlebot-shim");

    for key in ["1", "0"] {
        press(&mut h, key);
    }
    assert_eq!(h.state().session.store().params.unwrap().entry, 10, "the robot's pending number");
    press(&mut h, "#");
    let p = h.state().session.store().params.unwrap();
    assert_eq!(p.reference_rad_s, [10.0, 10.0]);
    assert_eq!(p.entry, 0);
    // The read-back panel shows what the robot now holds.
    h.get_by_label_contains("motor 1: kp 3.980  ki 10.000  reference 10.00 rad/s");
    h.get_by_label_contains("motor 2: kp 3.600  ki 6.900  reference 10.00 rad/s");
    h.get_by_label_contains("last answer: #3 ok");

    advance(&mut h, 400);
    let store = h.state().session.store();
    let t = store.last_t_s();
    let speed_1 = store.series.value_at(Signal::Speed(0), t).unwrap();
    let speed_2 = store.series.value_at(Signal::Speed(1), t).unwrap();
    assert!((speed_1 - 10.0).abs() < 1.0 && (speed_2 - 10.0).abs() < 1.0, "speeds {speed_1}, {speed_2}");
    assert!(store.markers.iter().any(|m| matches!(m.kind, station::store::MarkerKind::Reference { to: 10.0, .. })));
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
    assert_eq!(h.state().session.store().params.unwrap().reference_rad_s, [0.0, -7.0]);
}

/// Keys typed faster than the window draws: several arrive in one frame, and every one is sent,
/// in order, and confirmed. `8 # 4 #` in one burst, then `1 2 #` one 20 ms frame apart.
#[test]
fn keys_typed_quickly_are_all_sent_in_order() {
    let mut h = harness(app(5));
    advance(&mut h, 20);
    for k in ["8", "#", "4", "#"] {
        h.event(egui::Event::Text(k.into()));
    }
    h.run_steps(1);
    advance(&mut h, 20);
    assert_eq!(h.state().session.store().params.unwrap().reference_rad_s, [4.0, 4.0], "the last # set 4, not 84");
    for k in ["1", "2", "#"] {
        h.event(egui::Event::Text(k.into()));
        h.run_steps(1);
        h.state_mut().session.link_mut().unwrap().pump(2); // 20 ms of robot time per key
    }
    advance(&mut h, 20);
    let store = h.state().session.store();
    assert_eq!(store.params.unwrap().reference_rad_s, [12.0, 12.0], "12, not 1");
    let confirmed =
        store.commands.iter().filter(|c| matches!(c.state, station::store::CommandState::Confirmed { .. })).count();
    assert_eq!(confirmed, 7, "every key sent and confirmed: {:?}", store.commands);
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
    // In the writes list, and beside the field, which keeps what was typed, marked edited.
    h.get_by_label_contains("motor 1 (left): gains not sent: outside the firmware's limits kp in [0, 50]");
    assert_eq!(h.query_all_by_label_contains("not sent: outside the firmware's limits kp in [0, 50]").count(), 2);
    assert_eq!(h.state().session.store().params.unwrap().kp, [3.98, 3.6], "nothing changed on the robot");
    assert_eq!(h.state().gains.kp[0], "60");
    assert!(h.state().gains.edited[0][0]);

    // A number only the robot can refuse: 25 typed on the keypad.
    for key in ["2", "5", "#"] {
        press(&mut h, key);
    }
    h.get_by_label_contains("refused by the robot: out of range");
    assert_eq!(h.state().session.store().params.unwrap().reference_rad_s, [0.0, 0.0]);
}

/// The fields show the robot's read-back until the user types; a typed field keeps its text
/// (marked) until the robot takes it; "abc" says why at once.
#[test]
fn the_form_follows_the_robot_until_edited() {
    let mut h = harness(app(13));
    advance(&mut h, 20);
    for key in ["8", "#"] {
        press(&mut h, key);
    }
    advance(&mut h, 20);
    assert_eq!(h.state().gains.reference, ["8".to_owned(), "8".to_owned()], "the keypad's 8 shows in the fields");
    let field = h.get_by_role_and_label(Role::TextInput, "motor 2 (right) reference [rad/s]");
    field.focus();
    h.run_steps(1);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.get_by_role_and_label(Role::TextInput, "motor 2 (right) reference [rad/s]").type_text("abc");
    h.run_steps(2);
    h.get_by_label_contains("motor 2 (right): reference: “abc” is not a number");
    assert!(h.state().gains.edited[1][2]);
    // The robot moves on (keypad 4 #); the edited field keeps its text, the other follows.
    for key in ["4", "#"] {
        press(&mut h, key);
    }
    advance(&mut h, 20);
    assert_eq!(h.state().gains.reference, ["4".to_owned(), "abc".to_owned()]);
    // Typed and sent: once the robot holds it, the field follows the robot again.
    h.get_by_role_and_label(Role::TextInput, "motor 2 (right) reference [rad/s]").focus();
    h.run_steps(1);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.get_by_role_and_label(Role::TextInput, "motor 2 (right) reference [rad/s]").type_text("6");
    h.run_steps(1);
    h.run_steps(1);
    h.get_by_role_and_label(Role::Button, "set reference 2").click();
    h.run_steps(1);
    advance(&mut h, 30);
    assert_eq!(h.state().session.store().params.unwrap().reference_rad_s, [4.0, 6.0]);
    assert!(!h.state().gains.edited[1][2], "taken by the robot");
    assert!(h.query_by_label_contains("is not a number").is_none());
}

#[test]
fn pause_freezes_the_view_and_zoom_narrows_it() {
    let mut h = harness(app(6));
    advance(&mut h, 1500);
    assert!(h.state().view.follow);
    let following = h.state().view.x_range;
    let last = h.state().session.store().last_t_s();
    assert!((following.1 - last).abs() < 0.2, "follow ends at the latest sample: {following:?} vs {last}");
    assert!((following.1 - following.0 - 10.0).abs() < 0.1, "the default window is 10 s");

    h.get_by_role_and_label(Role::Button, "Pause").click();
    h.run_steps(2);
    assert!(!h.state().view.follow, "a paused view does not claim to follow");
    let frozen = h.state().view.x_range;
    let samples = h.state().session.store().series.len();
    advance(&mut h, 300);
    assert!(h.state().session.store().series.len() > samples + 250, "data keeps arriving while paused");
    let still = h.state().view.x_range;
    assert!((still.0 - frozen.0).abs() < 1e-6 && (still.1 - frozen.1).abs() < 1e-6, "{still:?} vs {frozen:?}");

    h.get_by_role_and_label(Role::Button, "Resume").click();
    h.run_steps(2);
    assert!(h.state().view.follow, "resuming follows again");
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
    app.session.set_recordings_dir(dir.clone());
    let mut h = harness(app);
    advance(&mut h, 10);
    h.get_by_role_and_label(Role::Button, "Record").click();
    h.run_steps(1);
    let path = h.state().session.recording().expect("recording").to_owned();
    advance(&mut h, 200);
    press(&mut h, "5");
    press(&mut h, "B");
    advance(&mut h, 100);
    // Issue #23 item 3: while recording, a red REC with the file's name, time and size, on
    // screen (in the status bar), and the Stop button.
    let name = path.file_name().unwrap().to_string_lossy().into_owned();
    let rec = h.get_by_label_contains(&format!(" REC  {name} · 0:0")).rect();
    let screen = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(1280.0, 760.0));
    assert!(screen.contains_rect(rec), "REC at {rec:?}");
    let stop = h.get_by_role_and_label(Role::Button, "Stop recording").rect();
    assert!(screen.contains_rect(stop), "Stop at {stop:?}");
    h.get_by_role_and_label(Role::Button, "Stop recording").click();
    h.run_steps(2);
    assert!(h.state().session.recording().is_none());
    h.get_by_label_contains("saved ");
    h.get_by_role_and_label(Role::Button, "Open folder");
    assert_eq!(h.state().session.last_saved(), Some(path.as_path()));
    let (info, store) = station::record::read::info(&path).unwrap();
    assert!(info.complete);
    assert!(info.samples >= 290, "{info:?}");
    assert_eq!(info.topics.get("/downlink").copied(), Some(2), "the two keys sent");
    assert_eq!(store.params.unwrap().reference_rad_s, [5.0, 0.0]);
    let _ = std::fs::remove_dir_all(dir);
}

/// Records a session with two setpoint changes through the UI: motor 1 to 5 rad/s at ~2 s,
/// both to 10 rad/s at ~11 s, 18 s in all. Returns the file.
fn record_two_changes(dir: &std::path::Path) -> std::path::PathBuf {
    let mut app = app(11);
    app.session.set_recordings_dir(dir.to_owned());
    let mut h = harness(app);
    h.get_by_role_and_label(Role::Button, "Record").click();
    h.run_steps(1);
    let path = h.state().session.recording().expect("recording").to_owned();
    advance(&mut h, 200);
    press(&mut h, "5");
    press(&mut h, "B");
    advance(&mut h, 890);
    for key in ["1", "0", "#"] {
        press(&mut h, key);
    }
    advance(&mut h, 690);
    h.get_by_role_and_label(Role::Button, "Stop recording").click();
    h.run_steps(2);
    path
}

/// Draws frames until the replay thread has delivered the whole file (at most 10 s).
fn wait_loaded(h: &mut Harness<'static, StationApp>) {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
    while !matches!(h.state().session.store().link, LinkState::Replay { loading: false, .. }) {
        assert!(std::time::Instant::now() < deadline, "replay did not load: {:?}", h.state().session.store().link);
        std::thread::sleep(std::time::Duration::from_millis(5));
        h.run_steps(1);
    }
    h.run_steps(2);
}

fn cursor(h: &Harness<'static, StationApp>) -> f64 {
    h.state().session.shown_moment_t_s().expect("replaying")
}

/// The readout under the timeline names the plotted values at the cursor: check them against
/// the store, and the read-only panels against the moment.
fn assert_shows_moment(h: &Harness<'static, StationApp>, reference: [f32; 2]) {
    let t = cursor(h);
    let store = h.state().session.store();
    let speed_1 = store.series.value_at(Signal::Speed(0), t).unwrap();
    h.get_by_label_contains(&format!("t {t:.2} s  speed 1 [rad/s] {speed_1:.2}"));
    h.get_by_label_contains(&format!("motor 1: kp 3.980  ki 10.000  reference {:.2} rad/s", reference[0]));
    h.get_by_label_contains(&format!("motor 2: kp 3.600  ki 6.900  reference {:.2} rad/s", reference[1]));
    assert_eq!(store.series.value_at(Signal::Reference(0), t), Some(reference[0]), "at {t}");
    let field = h.get_by_role_and_label(Role::TextInput, "motor 2 (right) reference [rad/s]");
    assert_eq!(field.value().as_deref(), Some(reference[1].to_string().as_str()), "the form shows the moment");
}

#[derive(Debug)]
struct Dropped(std::path::PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &std::path::Path {
        &self.0
    }
    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

#[test]
fn a_recording_replays_with_timeline_jumps_and_scrubbing() {
    let dir = std::env::temp_dir().join(format!("gs-ui-replay-{}", std::process::id()));
    let path = record_two_changes(&dir);

    // Open it the way a user does: the dialog lists the recordings folder.
    let mut app = StationApp::new(Arc::new(|| {}), Settings::default());
    app.session.set_recordings_dir(dir.clone());
    let mut h = harness(app);
    h.get_by_role_and_label(Role::Button, "Open recording").click();
    h.run_steps(3);
    let name = path.file_name().unwrap().to_string_lossy().into_owned();
    h.get_by_label_contains(&name).click();
    h.run_steps(1);
    wait_loaded(&mut h);
    let end = h.state().session.store().last_t_s();
    assert!((17.5..19.0).contains(&end), "18 s recorded, {end}");
    // It opens paused on the first window: the panels show the robot before any change.
    assert!((cursor(&h) - 10.0).abs() < 1e-9);
    // Before the second change, motor 2 was still at 0.
    assert_shows_moment(&h, [5.0, 0.0]);
    h.get_by_label_contains("Replay: the panels show the robot as it was at the cursor.");
    // Commands are off during replay; the writes list shows what was sent by then.
    let sent = h.state().session.store().history.sent.len();
    h.get_by_role_and_label(Role::Button, "#").click();
    h.run_steps(2);
    assert_eq!(h.state().session.store().history.sent.len(), sent);
    assert!(h.state().session.store().commands.is_empty(), "nothing was sent or refused: the button is off");
    h.get_by_label_contains("key B");
    assert!(h.query_by_label_contains("key #").is_none(), "# was sent later");

    // Jump to each change: the cursor lands on the change (the panels show the robot then),
    // the change in the middle of the 10 s window, even when the plots had been zoomed
    // elsewhere, and the row says where it is.
    h.get_by_role_and_label(Role::Button, "Zoom in").click();
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "Zoom in").click();
    h.run_steps(2);
    assert!(!h.state().view.follow);
    h.get_by_role_and_label(Role::Button, "Previous change").click();
    h.run_steps(3);
    let first =
        h.state().session.store().markers.iter().find(|m| station::record::replay::is_jump_target(m)).unwrap().t_s;
    assert!((cursor(&h) - first).abs() < 1e-9, "cursor {} first change {first}", cursor(&h));
    let (x0, x1) = h.state().view.x_range;
    assert!(x0 <= first - 1.0 && first + 4.0 < x1 && x1 - x0 > 9.9, "the change in view: {x0}..{x1}, change {first}");
    h.get_by_label_contains(&format!("the cursor is on the change at {first:.2} s: the panels show the robot then"));
    h.get_by_role_and_label(Role::Button, "Next change").click();
    h.run_steps(2);
    let second = h.state().session.store().markers.iter().filter(|m| station::record::replay::is_jump_target(m)).nth(1);
    let second = second.unwrap().t_s;
    assert!((cursor(&h) - second).abs() < 1e-9 && second > 10.0, "on the second change at ~11 s: {}", cursor(&h));
    // "Next" went strictly forward; "Previous" from here goes back to the first.
    h.get_by_role_and_label(Role::Button, "Previous change").click();
    h.run_steps(2);
    assert!((cursor(&h) - first).abs() < 1e-9, "back on the first: {}", cursor(&h));
    h.get_by_role_and_label(Role::Button, "Next change").click();
    h.run_steps(2);
    // Just after the second change the robot holds what it set.
    h.get_by_role_and_label(Role::Slider, "position").set_value_accesskit(second + 0.5);
    h.run_steps(2);
    assert_shows_moment(&h, [10.0, 10.0]);
    h.get_by_label_contains("key #");

    // Seek with the position slider (accessibility action), then scrub it with the mouse.
    h.get_by_role_and_label(Role::Slider, "position").set_value_accesskit(1.0);
    h.run_steps(2);
    assert!((cursor(&h) - 1.0).abs() < 0.01, "{}", cursor(&h));
    assert_shows_moment(&h, [0.0, 0.0]);
    assert!(h.query_by_label_contains("s before the cursor").is_none(), "the jump's note goes with the jump");
    let rail = h.get_by_role_and_label(Role::Slider, "position").rect();
    h.drag_at(rail.left_center() + egui::vec2(0.15 * rail.width(), 0.0));
    h.run_steps(1);
    h.drop_at(rail.left_center() + egui::vec2(0.6 * rail.width(), 0.0));
    h.run_steps(2);
    let scrubbed = cursor(&h);
    assert!(scrubbed > 4.0 && scrubbed < end, "scrubbed to {scrubbed}");
    // The plots end at the cursor: a replay does not show what has not happened yet.
    let shown = station::store::shown_t_s(h.state().session.store(), Some(scrubbed));
    assert!(shown.last().is_some_and(|&t| t <= scrubbed && t > scrubbed - 0.02));

    // Play at 2x: the cursor moves on by itself, by twice the clock's time, frame rate or not.
    h.get_by_role_and_label(Role::Button, "Play").click();
    let mut tl = h.state().session.timeline().unwrap().clone();
    tl.speed = 2.0;
    h.state_mut().session.set_timeline(tl);
    // The click lands after this frame's play step; the next frame starts the clock.
    h.run_steps(2);
    let (c0, t0) = (cursor(&h), h.ctx.input(|i| i.time));
    h.run_steps(3);
    let (c1, t1) = (cursor(&h), h.ctx.input(|i| i.time));
    assert!(c1 > scrubbed, "playing moves the cursor");
    assert!(((c1 - c0) - 2.0 * (t1 - t0)).abs() < 1e-6, "2x: {} s of replay in {} s", c1 - c0, t1 - t0);
    h.get_by_role_and_label(Role::Button, "Pause replay").click();
    h.run_steps(1);
    let paused = cursor(&h);
    h.run_steps(5);
    assert_eq!(cursor(&h), paused);

    // A file dropped on the window replays too; a broken one says why instead of crashing.
    let junk = dir.join("junk.mcap");
    std::fs::write(&junk, b"not an mcap file").unwrap();
    h.input_mut().dropped_files.push(Arc::new(Dropped(junk)));
    // The replay thread reports the bad file; give it time on a busy machine.
    for _ in 0..100 {
        h.run_steps(1);
        if h.query_by_label_contains("neither an MCAP recording nor a MATLAB file").is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    h.get_by_label_contains("neither an MCAP recording nor a MATLAB file");
    h.input_mut().dropped_files.push(Arc::new(Dropped(path)));
    h.run_steps(1);
    wait_loaded(&mut h);
    assert!((h.state().session.store().last_t_s() - end).abs() < 1e-9);
    // A replay is closed, not disconnected; the plots keep what was shown.
    assert!(h.query_by_label("Disconnect").is_none());
    h.get_by_role_and_label(Role::Button, "Close replay").click();
    h.run_steps(2);
    assert!(h.state().session.timeline().is_none() && h.state_mut().session.link_mut().is_none());
    h.get_by_role_and_label(Role::Button, "Connect");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn the_analysis_view_analyses_the_session_and_overlays_the_models() {
    let mut h = harness(app(21));
    advance(&mut h, 50);
    identification_steps(&mut h);
    h.get_by_role_and_label(Role::Button, "Analysis").click();
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "Analyse this session").click();
    h.run_steps(1);
    wait_for_analysis(&mut h);
    h.get_by_label_contains("fit figures by leave-one-block-out validation");
    assert_eq!(h.query_all_by_label_contains("baseline: gain").count(), 2, "one line per motor");
    h.get_by_label_contains("quantization (motor 1)");
    h.get_by_label_contains("quantization (motor 2)");
    let report = &h.state().session.analysis().outcome().unwrap().report;
    assert_eq!(report.motors.len(), 2);
    for a in &report.motors {
        // A session of steps moves enough for every held-out block to be scored.
        let (ext, base) = (a.extended_fit_percent.unwrap(), a.baseline_fit_percent.unwrap());
        assert!(ext >= base - 1e-9, "{a:?}");
        assert!(base > 50.0, "the baseline follows the session: {base}");
    }
    // The lab robot has a dead zone and a ceiling: the extended model must add something.
    assert!(
        report.motors.iter().any(|a| !a.terms.is_empty()),
        "{:?}",
        report.motors.iter().map(|a| &a.findings).collect::<Vec<_>>()
    );
    assert_eq!(h.query_all_by_label_contains("extended: foptd").count(), 2);
    // Each finding shows its parameters with their 95 % intervals, each undecided effect the
    // experiment that would decide it.
    for a in &report.motors {
        for f in &a.findings {
            let shown = station::analysis::parameters_text(f).join(", ");
            assert!(shown.contains('–'), "an interval: {shown}");
            assert!(h.query_all_by_label_contains(&shown).count() >= 1, "{shown} shown");
        }
        for u in &a.undecided {
            let line = format!("To decide: {}", u.suggestion);
            assert!(h.query_all_by_label_contains(&line).count() >= 1, "{line} shown");
        }
        // Every effect of the catalogue has its verdict on the page, not only the findings.
        assert!(a.considered.len() >= 8, "{:?}", a.considered);
        for c in &a.considered {
            let line = format!("{} (motor {})", c.effect, a.motor + 1);
            assert!(h.query_all_by_label_contains(&line).count() >= 1, "{line} shown");
        }
        for c in a.considered.iter().filter(|c| !station::analysis::listed(a, c)) {
            let line = format!("{} (motor {}): {}", c.effect, a.motor + 1, c.verdict.name());
            assert!(h.query_all_by_label_contains(&line).count() >= 1, "{line} shown");
        }
    }
    let overlays = &h.state().session.analysis().outcome().unwrap().overlays;
    assert_eq!(overlays.len(), 2);
    assert_eq!(overlays[0].t_s.len(), overlays[0].extended.len());
    // Each motor's frequency response from the session's steps, as `frf` measures it, with
    // what is read off it on the page.
    let frfs = &h.state().session.analysis().outcome().unwrap().frfs;
    assert_eq!(frfs.len(), 2);
    for f in frfs {
        assert!(f.points.len() >= 10 && f.models.is_some(), "{f:?}");
        let line = format!("Frequency response (motor {}", f.motor.number());
        assert_eq!(h.query_all_by_label_contains(&line).count(), 1, "{line} shown");
    }
    wheel_scrolls_the_page_and_ctrl_wheel_zooms(&mut h);
    h.get_by_role_and_label(Role::Button, "Back to plots").click();
    h.run_steps(2);
    assert!(!h.state().analysis.show);
}

/// Draws frames until the analysis thread has answered (at most 60 s), and two more.
fn wait_for_analysis(h: &mut Harness<'static, StationApp>) {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while h.state().session.analysis().outcome().is_none() {
        assert!(h.state().session.analysis().error().is_none(), "{:?}", h.state().session.analysis().error());
        assert!(std::time::Instant::now() < deadline, "the analysis did not finish");
        std::thread::sleep(std::time::Duration::from_millis(20));
        h.run_steps(1);
    }
    h.run_steps(2);
}

fn wheel(h: &mut Harness<'static, StationApp>, at: egui::Pos2, dy: f32, modifiers: egui::Modifiers) {
    h.hover_at(at);
    h.run_steps(1);
    h.event(egui::Event::MouseWheel {
        unit: egui::MouseWheelUnit::Point,
        delta: egui::vec2(0.0, dy),
        phase: egui::TouchPhase::Move,
        source: egui::MouseWheelSource::Unknown,
        modifiers,
    });
    // egui spreads a wheel step over a few frames.
    h.run_steps(20);
}

/// Issue #14: on the Analysis page the wheel over a plot scrolls the page and leaves the plot
/// alone; Ctrl+wheel zooms it, and then a button (not only a double-click) resets it.
fn wheel_scrolls_the_page_and_ctrl_wheel_zooms(h: &mut Harness<'static, StationApp>) {
    let hint = "Wheel: scroll the page";
    let y = |h: &Harness<'static, StationApp>| h.query_all_by_label_contains(hint).next().unwrap().rect().top();
    let top = y(h);
    // Just below the hint: the first motor's overlay plot.
    let over_plot = h.query_all_by_label_contains(hint).next().unwrap().rect().left_bottom() + egui::vec2(150.0, 60.0);
    wheel(h, over_plot, -120.0, egui::Modifiers::NONE);
    let scrolled = y(h);
    assert!(scrolled < top - 50.0, "the page scrolled: {top} -> {scrolled}");
    assert!(h.query_by_label("Reset zoom").is_none(), "the plot did not zoom or pan");
    assert_eq!(h.state().analysis.zoomed, [false, false]);

    let over_plot = h.query_all_by_label_contains(hint).next().unwrap().rect().left_bottom() + egui::vec2(150.0, 60.0);
    wheel(h, over_plot, -120.0, egui::Modifiers::CTRL);
    assert!((y(h) - scrolled).abs() < 1.0, "Ctrl+wheel leaves the page where it was");
    assert_eq!(h.state().analysis.zoomed, [true, false], "motor 1's plots zoomed");
    h.get_by_role_and_label(Role::Button, "Reset zoom").click();
    h.run_steps(3);
    assert_eq!(h.state().analysis.zoomed, [false, false]);
    assert!(h.query_by_label("Reset zoom").is_none());
}

/// The Experiment panel: Start runs the ramp open loop (recorded, with the plan in the file),
/// the big Abort shows the phase, Escape aborts, and the robot is back at 0 V and references
/// 0, confirmed, before the panel says so and offers the analysis.
#[test]
fn an_experiment_starts_from_the_panel_and_escape_aborts_it_safely() {
    let dir = std::env::temp_dir().join(format!("gs-ui-exp-{}", std::process::id()));
    let mut app = app(8);
    app.session.set_recordings_dir(dir.clone());
    // Tall enough that the panel's Experiment section is on screen without scrolling.
    let mut h = tall_harness(app, 1300.0);
    advance(&mut h, 20);
    h.get_by_label("Experiment").click();
    h.run_steps(2);
    h.get_by_label_contains("slow voltage ramp");
    h.get_by_role_and_label(Role::Button, "Start").click();
    h.run_steps(1);
    assert!(h.state().session.experiment().is_some(), "{:?}", h.state().session.experiment_note());
    let path = h.state().session.recording().expect("the experiment records").to_owned();
    // A frame every 10 ticks: the station keeps the watchdog fed as a window drawing at the
    // sample rate does (one frame per 100 ticks would be a station gone quiet for a second).
    advance_by(&mut h, 400, 10);
    h.get_by_label_contains("ramp forward");
    h.get_by_role_and_label(Role::Button, "ABORT (Esc)");
    let store = h.state().session.store();
    let v = store.series.value_at(Signal::Voltage(0), store.last_t_s()).unwrap();
    assert!(v > 0.5 && v < 3.0, "4 s into the ramp: {v} V");

    assert_eq!(store.open_loop, [true, true]);
    h.key_press(egui::Key::Escape);
    advance_by(&mut h, 30, 10);
    let s = &h.state().session;
    assert!(s.experiment().is_none());
    assert_eq!(s.store().open_loop, [false, false], "the references closed the loops again");
    assert_eq!(s.store().params.unwrap().reference_rad_s, [0.0, 0.0]);
    h.get_by_label_contains("stopped (aborted); 0 V and references 0 were confirmed");
    assert!(h.query_by_label_contains("Restore references").is_none(), "they were 0 before it too");
    h.get_by_role_and_label(Role::Button, "Analyse the experiment");
    assert!(s.recording().is_none(), "the recording it started is finished");
    let (info, _) = station::record::read::info(&path).unwrap();
    assert!(info.complete && info.topics.get("/uplink/mode").copied().unwrap_or(0) >= 2, "{info:?}");
    let messages = station::record::read::read_messages(&path).unwrap();
    assert!(messages.messages.iter().any(|m| m.topic == "/downlink" && m.data.starts_with(b"{\"SetVoltage\"")));
    let _ = std::fs::remove_dir_all(dir);
}

/// Issue #23 items 4 and 5, at 1024×700: with the side panel scrolled to its end (where
/// Start is), the running experiment's ABORT is on screen in its own bar; pressing it leaves
/// the robot still (references 0, not the 12 rad/s held before), says so, and the old
/// references go back only through "Restore references".
#[test]
fn abort_is_on_screen_however_scrolled_and_leaves_the_robot_still() {
    let dir = std::env::temp_dir().join(format!("gs-ui-abort-{}", std::process::id()));
    let mut app = app(16);
    app.session.set_recordings_dir(dir.clone());
    let mut h = sized_harness(app, [1024.0, 700.0]);
    advance(&mut h, 20);
    for key in ["1", "2", "#"] {
        press(&mut h, key);
    }
    advance(&mut h, 100);
    assert_eq!(h.state().session.store().params.unwrap().reference_rad_s, [12.0, 12.0]);
    // Scroll the side panel down to the Experiment section, open it, and on to Start.
    h.get_by_label("Experiment").scroll_to_me();
    h.run_steps(3);
    h.get_by_label("Experiment").click();
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "Start").scroll_to_me();
    h.run_steps(3);
    let start = h.get_by_role_and_label(Role::Button, "Start").rect();
    let screen = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(1024.0, 700.0));
    assert!(screen.contains_rect(start), "Start at {start:?}");
    h.get_by_role_and_label(Role::Button, "Start").click();
    h.run_steps(1);
    advance_by(&mut h, 200, 10);
    let abort = h.get_by_role_and_label(Role::Button, "ABORT (Esc)").rect();
    assert!(screen.contains_rect(abort) && abort.top() < 150.0, "ABORT at {abort:?}: in the bar under the top bar");
    h.get_by_role_and_label(Role::Button, "ABORT (Esc)").click();
    advance_by(&mut h, 40, 10);
    let s = &h.state().session;
    assert!(s.experiment().is_none());
    assert_eq!(s.store().params.unwrap().reference_rad_s, [0.0, 0.0], "the robot is left still");
    h.get_by_label_contains("0 V and references 0 were confirmed, so the wheels stay still");
    h.get_by_role_and_label(Role::Button, "Restore references (12.0, 12.0 rad/s)").scroll_to_me();
    h.run_steps(3);
    h.get_by_role_and_label(Role::Button, "Restore references (12.0, 12.0 rad/s)").click();
    h.run_steps(1);
    advance(&mut h, 30);
    assert_eq!(h.state().session.store().params.unwrap().reference_rad_s, [12.0, 12.0]);
    assert!(h.query_by_label_contains("Restore references").is_none(), "restored once");
    let _ = std::fs::remove_dir_all(dir);
}

/// Issue #23 item 8: what belongs to a session goes when another starts — the step table,
/// Tune's proposed gains, the experiment's note with its "Analyse the experiment", the
/// analysis.
#[test]
fn a_new_session_forgets_the_old_ones_state() {
    let dir = std::env::temp_dir().join(format!("gs-ui-forget-{}", std::process::id()));
    let path = record_two_changes(&dir);
    let mut h = harness(app(17));
    advance(&mut h, 50);
    for key in ["5", "#"] {
        press(&mut h, key);
    }
    advance(&mut h, 200);
    h.state_mut().apply(groundstation::ui::Intent::MeasureSteps);
    h.state_mut().tune.proposed[0] = Some((1.5, 2.5));
    h.state_mut().tune.kp = "1.5".into();
    // A real experiment, running when the replay opens: what is said of it is the live
    // session's.
    h.state_mut().session.set_recordings_dir(dir.join("live"));
    let plan = station::experiment::plan::Plan::step(0.0, 4.0, 1.0, 3.0);
    h.state_mut().apply(groundstation::ui::Intent::StartExperiment { plan, motor: protocol::Motor::Left });
    h.run_steps(2);
    assert!(h.state().session.experiment().is_some(), "{:?}", h.state().session.experiment_note());
    assert!(h.state().analysis.steps.as_ref().is_some_and(|s| !s.is_empty()));
    h.state_mut().apply(groundstation::ui::Intent::OpenReplayConfirmed(path));
    wait_loaded(&mut h);
    let s = h.state();
    assert!(s.analysis.steps.is_none(), "the step table was the live session's");
    assert_eq!(s.tune.proposed, [None, None]);
    assert!(s.tune.kp.is_empty());
    assert!(s.session.experiment_note().is_none());
    assert!(s.session.analysis().outcome().is_none());
    assert!(h.query_by_label("Analyse the experiment").is_none());
    let _ = std::fs::remove_dir_all(dir);
}

/// The Path view integrates the wheel speeds: after `10#` and 3 s, the robot has driven
/// forward (+x), the readout says where it is, and the plot is the track.
#[test]
fn the_path_view_shows_where_the_robot_went() {
    let mut h = harness(app(12));
    advance(&mut h, 20);
    for key in ["1", "0", "#"] {
        press(&mut h, key);
    }
    advance(&mut h, 300);
    h.get_by_role_and_label(Role::Button, "Path").click();
    h.run_steps(2);
    let poses = groundstation::ui::path::poses(h.state().session.store(), None);
    let end = *poses.last().unwrap();
    assert!(end.x_m > 0.5 && end.x_m < 1.2, "{end:?}");
    // Both wheels at 10 rad/s, but unequal motors start unequally: it turns, a little.
    assert!(end.heading_rad.abs() > 0.01 && end.heading_rad.abs() < 1.0, "{end:?}");
    h.get_by_label_contains(&format!("x {:.3} m, y {:.3} m", end.x_m, end.y_m));
    h.snapshot("path_view");
}

/// The Tune panel: after the analysis, Propose fills in gains designed on the model, the
/// predictions for them and for the gains in use are shown, typing changes the prediction, and
/// Send gains writes them through the acknowledged path.
#[test]
fn the_tune_panel_proposes_predicts_and_sends_gains() {
    let app = app(22);
    let mut h = tall_harness(app, 1500.0);
    advance(&mut h, 50);
    identification_steps(&mut h);
    h.get_by_label("Tune").click();
    h.run_steps(2);
    h.get_by_label_contains("needs the fitted model");
    h.state_mut().apply(groundstation::ui::Intent::RunAnalysis);
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while h.state().session.analysis().outcome().is_none() {
        assert!(std::time::Instant::now() < deadline, "the analysis did not finish");
        std::thread::sleep(std::time::Duration::from_millis(20));
        h.run_steps(1);
    }
    h.state_mut().analysis.show = false;
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "Propose gains").click();
    h.run_steps(2);
    // The design runs in the background: the frames go on meanwhile.
    h.get_by_label_contains("designing for motor 1");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    while h.state().tune.proposed[0].is_none() {
        assert!(std::time::Instant::now() < deadline, "the design did not finish");
        std::thread::sleep(std::time::Duration::from_millis(20));
        h.run_steps(1);
    }
    let (kp, ki) = h.state().tune.proposed[0].expect("a proposal for motor 1");
    // Each prediction is made once for its gains, not on every frame.
    let computed = h.state().tune.cache.computed;
    h.run_steps(5);
    assert_eq!(h.state().tune.cache.computed, computed, "no prediction made again for the same inputs");
    h.get_by_label_contains(&format!("proposed kp {kp:.3} ki {ki:.3}: overshoot"));
    h.get_by_label_contains("in use kp 3.980 ki 10.000");
    // Typing other gains adds their prediction.
    h.state_mut().tune.kp = "2.5".into();
    h.run_steps(2);
    h.get_by_label_contains("typed kp 2.500");
    let dir = std::env::temp_dir().join(format!("gs-ui-tune-{}", std::process::id()));
    h.state_mut().session.set_recordings_dir(dir.clone());
    h.state_mut().apply(groundstation::ui::Intent::StartRecording);
    h.get_by_role_and_label(Role::Button, "Send gains").click();
    h.run_steps(1);
    advance(&mut h, 20);
    let p = h.state().session.store().params.unwrap();
    assert_eq!((p.kp[0], p.ki[0]), (2.5, ki as f32), "the robot holds what was sent");
    // The next setpoint change is predicted, then drawn under the measured step.
    press(&mut h, "5");
    press(&mut h, "B");
    advance_by(&mut h, 350, 10);
    let preds = &h.state().session.store().predictions;
    assert_eq!(preds.len(), 1, "{preds:?}");
    assert_eq!(
        (preds[0].motor, preds[0].from_rad_s, preds[0].to_rad_s, preds[0].kp),
        (protocol::Wheel::Left, 0.0, 5.0, 2.5)
    );
    h.get_by_label_contains("step 0.00 to 5.00 rad/s");
    let measured = station::analysis::steps::window(
        h.state().session.store(),
        protocol::Wheel::Left,
        preds[0].t_s - 0.5,
        preds[0].t_s + 3.0,
    );
    let (pi, mi) = (preds[0].predicted.as_ref().unwrap().iae, measured[0].iae);
    assert!((mi / pi - 1.0).abs() < 0.3, "predicted IAE {pi}, measured {mi}");
    // Recorded on /station/prediction, so a replay has it too.
    let path = h.state().session.recording().unwrap().to_owned();
    h.state_mut().apply(groundstation::ui::Intent::StopRecording);
    let messages = station::record::read::read_messages(&path).unwrap();
    let recorded: Vec<_> = messages
        .messages
        .iter()
        .filter(|m| m.topic == "/station/prediction")
        .filter_map(station::record::read::to_inbound)
        .collect();
    use station::recorded::StationRecord;
    assert!(
        matches!(&recorded[..], [station::link::Inbound { event: station::link::Event::Recorded(StationRecord::Prediction(p)), .. }] if p.to_rad_s == 5.0),
        "{recorded:?}"
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// Measure steps in the Analysis view: the session's reference steps, one row per motor.
#[test]
fn measure_steps_lists_the_sessions_steps() {
    let mut h = harness(app(23));
    advance(&mut h, 20);
    for key in ["8", "#"] {
        press(&mut h, key);
    }
    advance(&mut h, 300);
    h.get_by_role_and_label(Role::Button, "Analysis").click();
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "Measure steps").click();
    h.run_steps(2);
    let steps = h.state().analysis.steps.clone().unwrap();
    assert_eq!(steps.len(), 2, "{steps:?}");
    assert!(steps.iter().all(|s| s.from_rad_s == 0.0 && s.to_rad_s == 8.0 && s.rise_s.is_some()));
    assert_eq!(h.query_all_by_label("0.00 -> 8.00").count(), 2);
}

/// Writes a lab `.mat` file with SciPy as the course's DataLogTest saves it: a `data` struct
/// whose `signals` is a 2×1 cell, NaN padded far beyond the run's `n` samples. `rows` is
/// Python that fills `w` (speeds) and `x` (the second pair), each 2×N, from `k = arange(n)`.
fn lab_mat(dir: &std::path::Path, name: &str, n: usize, rows: &str) -> std::path::PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let mat = dir.join(name);
    let script = format!(
        "import sys, numpy as np, scipy.io as sio\n\
         N, n = 100000, {n}\n\
         k = np.arange(n)\n\
         t = np.full((1, N), np.nan); t[0, :n] = (k + 1) * 0.01\n\
         w = np.full((2, N), np.nan); x = np.full((2, N), np.nan)\n\
         {rows}\
         c = np.empty((2, 1), dtype=object); c[0, 0] = w; c[1, 0] = x\n\
         sio.savemat(sys.argv[1], {{'data': {{'time': t, 'signals': c, 'size': np.array([[2.0, 2.0]])}}}}, \
         do_compression=True)\n"
    );
    let out = std::process::Command::new("python3").args(["-c", &script]).arg(&mat).output().unwrap();
    assert!(out.status.success(), "python3 with scipy: {}", String::from_utf8_lossy(&out.stderr));
    mat
}

/// A window with no link, `file` dropped on it and read to its end.
fn dropped_on_the_window(file: std::path::PathBuf) -> Harness<'static, StationApp> {
    let mut h = harness(StationApp::new(Arc::new(|| {}), Settings::default()));
    h.input_mut().dropped_files.push(Arc::new(Dropped(file)));
    h.run_steps(1);
    wait_loaded(&mut h);
    h
}

/// The lab's MATLAB file (written by SciPy as DataLogTest saves it: a `data` struct, NaN
/// padded, the second pair holding references), dropped on the window, replays like a
/// recording, and the status bar says which layout was read.
#[test]
fn a_dropped_matlab_file_replays_and_says_its_layout() {
    let dir = std::env::temp_dir().join(format!("gs-ui-mat-{}", std::process::id()));
    let rows = "r = np.where(k < 100, 0.0, 6.0)\n\
        w[0, :n] = r * (1 - np.exp(-np.maximum(k - 100, 0) * 0.05)); w[1, :n] = w[0, :n]\n\
        x[0, :n] = r; x[1, :n] = r\n";
    let h = dropped_on_the_window(lab_mat(&dir, "lap.mat", 600, rows));
    assert_eq!(h.state().session.store().series.len(), 600, "the padding is not replayed");
    assert_eq!(h.state().session.store().series.value_at(Signal::Reference(0), 5.0), Some(6.0));
    h.get_by_label_contains("layout w1,w2,r1,r2");
    let _ = std::fs::remove_dir_all(dir);
}

/// Issue #23 item 7: a lab file whose second pair is the PI command before the clamp (40 V
/// while the integrator winds up) is read once, the same way for the window and `analyze`:
/// the voltage plotted and analysed is the command clamped to ±6 V, the raw command is the PI
/// command trace, and the window says so.
#[test]
fn a_pi_command_log_is_clamped_in_the_window_as_on_the_command_line() {
    let dir = std::env::temp_dir().join(format!("gs-ui-matpi-{}", std::process::id()));
    let rows = "w[0, :n] = 12 * (1 - np.exp(-k * 0.02)); w[1, :n] = w[0, :n]\n\
        x[0, :n] = 40 * np.cos(k * 0.01) + 0.3 * np.sin(k * 0.7); x[1, :n] = x[0, :n] / 2\n";
    let mat = lab_mat(&dir, "windup.mat", 800, rows);
    let h = dropped_on_the_window(mat.clone());
    h.get_by_label_contains("commands c1,c2; the voltage is that command clamped to ±6 V");
    let store = h.state().session.store();
    let (u, c) = (store.series.trace(Signal::Voltage(0)).values(), store.series.trace(Signal::Command(0)).values());
    assert!(c.iter().any(|v| *v > 39.0), "the raw command is kept as the PI command");
    assert!(u.iter().all(|v| v.abs() <= 6.0) && u.contains(&6.0), "the voltage is clamped");
    // The command line's loader reads the same voltages.
    let run = station::analysis::load_with(&mat, &station::analysis::LoadOptions::default()).unwrap();
    let window: Vec<f64> = u.iter().map(|v| f64::from(*v)).collect();
    assert_eq!(run.voltage_v[0], window, "analyze and the window read one voltage");
    let _ = std::fs::remove_dir_all(dir);
}

/// The Foxglove switch serves the session where the user says, and the status bar shows the
/// address and the clients.
#[test]
fn the_foxglove_switch_serves_and_the_status_bar_says_where() {
    let mut h = harness(app(3));
    h.state_mut().foxglove.addr = "127.0.0.1:0".into();
    h.get_by_role_and_label(Role::Button, "Serve Foxglove").click();
    h.run_steps(2);
    let addr = h.state().session.foxglove().expect("serving").addr();
    assert!(addr.ip().is_loopback() && addr.port() != 0);
    h.get_by_label_contains(&format!("Foxglove ws://{addr} · 0 clients"));
    let _client = std::net::TcpStream::connect(addr).unwrap();
    h.get_by_role_and_label(Role::Button, "Stop Foxglove").click();
    h.run_steps(2);
    assert!(h.state().session.foxglove().is_none());
    assert!(std::net::TcpListener::bind(addr).is_ok(), "the port is free again");
    // A taken address is said beside the switch.
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    h.state_mut().foxglove.addr = taken.local_addr().unwrap().to_string();
    h.get_by_role_and_label(Role::Button, "Serve Foxglove").click();
    h.run_steps(2);
    h.get_by_label_contains("cannot serve Foxglove on");
}

/// Issue #23 item 2: every value under the pointer — speed, reference, voltage and PI command
/// of both motors — has a label inside the window, with its column's name and unit.
fn every_value_is_on_screen(h: &Harness<'static, StationApp>, t: f64, size: [f32; 2]) {
    let screen = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(size[0], size[1]));
    for name in ["speed [rad/s]", "reference [rad/s]", "voltage [V]", "PI command [V]", "motor 1", "motor 2"] {
        assert!(h.query_all_by_label(name).any(|n| screen.contains_rect(n.rect())), "{name} is not on screen");
    }
    let store = h.state().session.store();
    for s in Signal::ALL {
        let v = format!("{:.2}", store.series.value_at(s, t).unwrap());
        let on_screen = h.query_all_by_label(&v).any(|n| screen.contains_rect(n.rect()));
        assert!(on_screen, "{} = {v} at {t} s is not on screen", s.label());
    }
}

/// At 1024×700 the readout's values are all there too (one line of them showed four).
#[test]
fn the_readout_fits_a_small_window() {
    let mut h = sized_harness(app(9), [1024.0, 700.0]);
    advance(&mut h, 20);
    for key in ["8", "#"] {
        press(&mut h, key);
    }
    advance(&mut h, 300);
    h.get_by_role_and_label(Role::Button, "Pause").click();
    h.run_steps(2);
    h.get_by_label("hover a plot");
    let title = h.get_by_label("motor 1 (left) — speed").rect();
    h.hover_at(title.left_bottom() + egui::vec2(150.0, 60.0));
    h.run_steps(2);
    let t = h.state().view.cursors.hover_t_s.expect("the mouse is over a plot");
    every_value_is_on_screen(&h, t, [1024.0, 700.0]);
}

/// Live, the values under the mouse are read out, and two cursors placed by clicking give Δt
/// and each trace's mean, RMS, min and max between them.
#[test]
fn live_plots_read_values_under_the_mouse_and_between_two_cursors() {
    let mut h = harness(app(8));
    advance(&mut h, 600);
    h.get_by_role_and_label(Role::Button, "Pause").click();
    h.run_steps(2);
    let title = h.get_by_label("motor 1 (left) — speed").rect();
    let (p1, p2) = (title.left_bottom() + egui::vec2(120.0, 90.0), title.left_bottom() + egui::vec2(300.0, 90.0));
    h.hover_at(p1);
    h.run_steps(2);
    let t = h.state().view.cursors.hover_t_s.expect("the mouse is over a plot");
    h.get_by_label(&format!("t {t:.2} s"));
    every_value_is_on_screen(&h, t, [1280.0, 760.0]);

    h.get_by_role_and_label(Role::Button, "A/B cursors").click();
    h.run_steps(1);
    for p in [p1, p2] {
        h.hover_at(p);
        h.run_steps(1);
        h.drag_at(p);
        h.run_steps(1);
        h.event(egui::Event::PointerButton {
            pos: p,
            button: egui::PointerButton::Primary,
            pressed: false,
            modifiers: egui::Modifiers::NONE,
        });
        h.run_steps(2);
    }
    let c = h.state().view.cursors.clone();
    let (a, b) = (c.a_t_s.expect("A placed"), c.b_t_s.expect("B placed"));
    assert!(b > a + 0.5, "B right of A: {a} {b}");
    h.get_by_label_contains(&format!("Δt {:.3} s", b - a));
    let st = h.state().session.store().series.stats_between(Signal::Speed(0), a, b).unwrap();
    assert!(st.samples > 50);
    for v in [st.mean, st.rms, st.min, st.max] {
        assert!(h.query_all_by_label(&format!("{v:.3}")).count() >= 1, "{v:.3} shown");
    }
    assert!(h.query_all_by_label(&st.samples.to_string()).count() >= 1);

    // The spectrum of a trace between them: motor 1's speed by default, in dB.
    h.get_by_role_and_label(Role::Button, "Spectrum A–B").click();
    h.run_steps(2);
    h.get_by_label_contains("segments averaged (Hann, half overlap)");
    // Over the wheel's angle: drawn where the wheel turned 16 revolutions between A and B,
    // otherwise said so.
    let turned_rev = st.mean.abs() * (b - a) / std::f64::consts::TAU;
    h.get_by_label("over wheel angle").click();
    h.run_steps(2);
    if turned_rev < 15.0 {
        h.get_by_label_contains("the wheel turned too little between A and B");
    } else if turned_rev > 17.0 {
        h.get_by_label_contains("an eccentric wheel sits at order 1");
    }
}

/// New data asks for a frame at most 30 times a second (10 on a software renderer; a setting),
/// and a paused live view only every 5 s, to move data on (it redraws on input).
#[test]
fn new_data_repaints_at_the_set_pace_and_a_paused_view_hardly_at_all() {
    let mut h = harness(app(9));
    advance(&mut h, 50);
    assert_eq!(h.state().repaint_pace(), 33, "30 Hz by default");
    // On a software renderer the automatic pace is 10 Hz, and the settings row says why.
    h.state_mut().redraw.software = Some("llvmpipe (LLVM 15.0.6, 256 bits)".into());
    h.run_steps(1);
    assert_eq!(h.state().repaint_pace_ms.load(std::sync::atomic::Ordering::Relaxed), 100);
    h.get_by_label("(software renderer)");
    // The user's choice wins, is remembered, and "auto" gives it back to the renderer.
    h.state_mut().redraw.chosen_hz = Some(20.0);
    h.run_steps(1);
    assert_eq!(h.state().repaint_pace_ms.load(std::sync::atomic::Ordering::Relaxed), 50);
    assert_eq!(h.state().settings().redraw_hz, Some(20.0));
    h.get_by_role_and_label(Role::Button, "auto").click();
    h.run_steps(2);
    assert_eq!(h.state().settings().redraw_hz, None);
    // An older build's saved 30 Hz (saved whether chosen or not) leaves the pace automatic.
    let old: Settings = serde_json::from_str(r#"{"window_s": 10.0, "max_repaint_hz": 30.0}"#).unwrap();
    assert_eq!(StationApp::new(Arc::new(|| {}), old).redraw.chosen_hz, None);
    assert_eq!(h.state().repaint_pace_ms.load(std::sync::atomic::Ordering::Relaxed), 100);
    h.get_by_role_and_label(Role::Button, "Pause").click();
    h.run_steps(2);
    assert_eq!(h.state().repaint_pace_ms.load(std::sync::atomic::Ordering::Relaxed), 5000);
    // Paused for 30 s of robot time: every sample still reaches the store.
    let before = h.state().session.store().series.len();
    advance(&mut h, 3000);
    assert!(h.state().session.store().series.len() >= before + 2990, "nothing lost while paused");
    assert_eq!(h.state().session.store().link_dropped, 0);
}

/// After Disconnect the firmware name is shown as the last robot seen, not as the current one.
#[test]
fn after_disconnect_the_robot_is_history() {
    let mut h = harness(app(10));
    advance(&mut h, 50);
    let said = format!("turtlebot-shim 0.1.0 · protocol v{}", protocol::PROTOCOL_VERSION);
    h.get_by_label_contains(&said);
    h.get_by_role_and_label(Role::Button, "Disconnect").click();
    h.run_steps(3);
    h.get_by_label_contains("last robot: turtlebot-shim 0.1.0 (not connected)");
    assert!(h.query_by_label_contains(&said).is_none());
}

/// Issue #23 item 10: the ki fields are as wide as the kp and reference fields (the ki
/// column used to stay at its first frame's width, clipping them).
#[test]
fn the_gain_fields_are_not_clipped() {
    let mut h = harness(app(18));
    advance(&mut h, 30);
    for m in ["motor 1 (left)", "motor 2 (right)"] {
        let width = |what: &str| h.get_by_role_and_label(Role::TextInput, &format!("{m} {what}")).rect().width();
        let (kp, ki, r) = (width("kp"), width("ki"), width("reference [rad/s]"));
        assert!((ki - kp).abs() < 1.0 && (ki - r).abs() < 1.0, "{m}: kp {kp} ki {ki} reference {r}");
    }
}

/// At 1024×700 every control is on screen: the top bar's buttons, the status bar, and the
/// side panel's sections (by scrolling).
#[test]
fn a_small_screen_shows_everything() {
    let mut h = sized_harness(app(14), [1024.0, 700.0]);
    advance(&mut h, 100);
    let screen = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(1024.0, 700.0));
    for button in ["Open recording", "Analysis", "Path", "Record", "Serve Foxglove", "Pause", "A/B cursors"] {
        let r = h.get_by_role_and_label(Role::Button, button).rect();
        assert!(screen.contains_rect(r), "{button} at {r:?} is off screen");
    }
    h.snapshot("small_screen");
}

/// Opening a recording while live asks before the live session ends; "Stay live" keeps it.
#[test]
fn opening_a_recording_while_live_asks_first() {
    let dir = std::env::temp_dir().join(format!("gs-ui-ask-{}", std::process::id()));
    let path = record_two_changes(&dir);
    let mut h = harness(app(15));
    advance(&mut h, 50);
    h.input_mut().dropped_files.push(Arc::new(Dropped(path.clone())));
    h.run_steps(4);
    h.get_by_label_contains("This ends the live session");
    h.get_by_role_and_label(Role::Button, "Stay live").click();
    h.run_steps(2);
    assert!(h.query_by_label_contains("This ends the live session").is_none());
    assert!(!h.state().session.replaying(), "still live");
    advance(&mut h, 50);
    assert!(matches!(h.state().session.store().link, LinkState::Connected(_)));
    h.input_mut().dropped_files.push(Arc::new(Dropped(path)));
    h.run_steps(4);
    h.get_by_role_and_label(Role::Button, "End live session and open").click();
    h.run_steps(1);
    wait_loaded(&mut h);
    assert!(h.state().session.replaying());
    let _ = std::fs::remove_dir_all(dir);
}

/// The built-in robot on `track`, stepped, not following yet.
fn app_on_track(track: &str) -> StationApp {
    let mut app = StationApp::new(Arc::new(|| {}), Settings::default());
    let track = station::line::Track::built_in(track).map(Box::new);
    let source = Source::Sim { effects: EffectsSpec::lab(), seed: 4, clock: Clock::Stepped, demo: false, track };
    let config = LinkConfig { source, legacy: None };
    // The form shows the source, as `gui --track` fills it.
    app.connect.source = station::settings::SourceSettings::from_config(&config);
    app.session.attach(LinkHandle::stepped(config.clone()).unwrap(), config);
    app
}

/// The line follower panel: the robot says v3, "Follow the line" is a confirmed write, the
/// 8 cells light as the line passes under them (the two middle ones on a straight, all of them
/// on the start line), the `L` key marks a lap, and the path view draws the track under the
/// odometry, which follows it.
#[test]
fn the_line_follower_panel_lights_the_sensor_and_the_path_follows_the_track() {
    let mut h = tall_harness(app_on_track("circuit-a"), 1400.0);
    advance(&mut h, 50);
    // On a track the panel is open from the start.
    h.get_by_label("base speed [rad/s]");
    h.get_by_role_and_label(Role::Button, "Follow the line").click();
    h.run_steps(1);
    advance(&mut h, 10);
    let store = h.state().session.store();
    assert_eq!(store.line.params.map(|p| p.following), Some(true), "the robot read back following");
    assert_eq!(
        store.commands.back().map(|c| c.state.clone()),
        Some(station::store::CommandState::Confirmed { attempts: 1 })
    );
    h.get_by_label_contains("line following on, base speed 7.5 rad/s, K = 9: ok");
    // 15 cm before the start line at 0.2 m/s: on it within a second.
    let mut saw_start_line = false;
    for _ in 0..40 {
        advance_by(&mut h, 5, 5);
        let lit = (0..8).filter(|n| h.query_by_label(&format!("photodiode {n} lit")).is_some()).count();
        saw_start_line |= lit >= 6;
    }
    assert!(saw_start_line, "the start line lights every cell");
    advance(&mut h, 300);
    // On the long straight the line lies under the middle cells.
    let line = h.state().session.store().line.series.line.last().copied().unwrap();
    assert!(line & 0b0001_1000 != 0 && line.count_ones() <= 3, "{line:08b}");
    for n in 0..8 {
        let lit = line >> n & 1 == 1;
        h.get_by_label(&format!("photodiode {n} {}", if lit { "lit" } else { "dark" }));
    }
    h.get_by_label_contains("esl ");
    // `L` marks a lap.
    h.key_press(egui::Key::L);
    h.event(egui::Event::Text("l".into()));
    h.run_steps(1);
    let marks = h.state().session.store().lap_marks();
    assert_eq!(marks.len(), 1, "one mark per press");
    // On round the lap (circuit A takes about 18 s), then the path.
    advance(&mut h, 1600);
    h.get_by_role_and_label(Role::Button, "Path").click();
    h.run_steps(2);
    h.get_by_label("track circuit-a");
    // The odometry, placed where the robot started, runs along the track's first straight.
    let poses = groundstation::ui::path::poses(h.state().session.store(), None);
    assert!(!poses.is_empty());
    h.get_by_label_contains("colour by yaw error").click();
    h.run_steps(2);
    h.snapshot("line_follower");
}

/// The Laps view: two laps of circuit A timed from the start line, the best marked, and each
/// lap against the best along the lap.
#[test]
fn the_laps_view_times_laps_from_the_start_line() {
    let mut h = tall_harness(app_on_track("circuit-a"), 900.0);
    advance(&mut h, 50);
    h.get_by_role_and_label(Role::Button, "Follow the line").scroll_to_me();
    h.run_steps(3);
    h.get_by_role_and_label(Role::Button, "Follow the line").click();
    h.run_steps(1);
    advance(&mut h, 4000);
    h.get_by_role_and_label(Role::Button, "Laps").click();
    h.run_steps(2);
    h.get_by_label_contains("from the start line in the line byte");
    for lap in ["lap 1", "lap 2"] {
        assert!(h.query_all_by_label_contains(lap).count() >= 1, "{lap} in the delta plot's legend");
    }
    let best = (1..=4).filter(|n| h.query_by_label(&format!("{n} best")).is_some()).count();
    assert_eq!(best, 1, "one best lap in the table");
    h.get_by_label_contains("(best)");
    h.get_by_label_contains("track width:");
    h.snapshot("laps_view");
}

/// `experiment --plan frf-pair` recorded on the simulated lab robot, replayed and analysed:
/// the Analysis view draws both responses on one gain plot and says how far the large swing's
/// gain falls below the small one's, and why (the dead zone, the ceiling).
#[test]
fn the_analysis_view_shows_the_gain_shift_between_two_amplitudes() {
    let dir = std::env::temp_dir().join(format!("gs-ui-pair-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("pair.mcap");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_groundstation"))
        .args(["experiment", "--sim", "--plan", "frf-pair", "--motor", "left", "--out"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let mut h = harness(app(23));
    h.state_mut().apply(groundstation::ui::Intent::OpenReplayConfirmed(path));
    wait_loaded(&mut h);
    assert_eq!(h.state().session.store().frequency_responses.len(), 2, "both responses read back");
    h.get_by_role_and_label(Role::Button, "Analysis").click();
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "Analyse this session").click();
    wait_for_analysis(&mut h);
    let pairs = &h.state().session.analysis().outcome().unwrap().pairs;
    assert_eq!(pairs.len(), 1, "motor 1 only");
    let shift = pairs[0].shift_db.unwrap();
    assert!(shift < -3.0, "the large swing's gain is lower: {shift} dB");
    let sentence = pairs[0].sentence.clone();
    assert!(sentence.contains("dead zone") && sentence.contains("ceiling"), "{sentence}");
    h.get_by_label_contains(&format!("Amplitude dependence (frf-pair): {sentence}"));
    let _ = std::fs::remove_dir_all(dir);
}
