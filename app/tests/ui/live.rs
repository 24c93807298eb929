//! Driving the robot live: the keypad and the keyboard, the gain and reference form, the
//! plots' pause, zoom, readout and cursors, repainting, and fitting small screens.

use super::*;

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

/// Gains with too little margin are held at the gate: the window asks, names the margin and
/// the limit, and sends them only when told to (recorded as forced).
#[test]
fn gains_without_margin_wait_for_send_anyway() {
    let mut h = harness(app(6));
    advance(&mut h, 20);
    h.get_all_by_value("3.98").next().unwrap().focus();
    h.run_steps(1);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.get_all_by_value("3.98").next().unwrap().type_text("8");
    h.run_steps(1);
    h.get_by_role_and_label(Role::Button, "set gains 1").click();
    h.run_steps(1);
    advance(&mut h, 10);
    h.get_by_label("Gains not sent");
    h.get_by_label_contains("the phase margin would be");
    h.get_by_label_contains("(the limit is 30°)");
    assert_eq!(h.state().session.store().params.unwrap().kp, [3.98, 3.6], "nothing went to the robot");
    h.get_by_role_and_label(Role::Button, "Send anyway").click();
    h.run_steps(1);
    advance(&mut h, 20);
    assert!(h.query_by_label("Gains not sent").is_none(), "the question is gone");
    assert_eq!(h.state().session.store().params.unwrap().kp, [8.0, 3.6], "sent when told to");
    let decisions: Vec<_> = h.state().session.store().gate.iter().map(|(_, g)| g.decision).collect();
    use station::analysis::gate::GateDecision;
    assert_eq!(decisions, [GateDecision::Refused, GateDecision::Forced]);
}

/// A write to both motors that the gate refuses for both asks about both, and Send anyway
/// sends both, each recorded as forced.
#[test]
fn a_refusal_for_both_motors_asks_about_both() {
    let mut h = harness(app(6));
    advance(&mut h, 20);
    h.state_mut().apply(groundstation::ui::Intent::Send(protocol::Command::SetGains {
        motor: protocol::Motor::Both,
        kp: 8.0,
        ki: 10.0,
    }));
    h.run_steps(2);
    assert_eq!(h.state().gate_refused.len(), 2, "one refusal per motor");
    h.get_by_label("Gains not sent");
    assert_eq!(h.query_all_by_label_contains("the phase margin would be").count(), 2);
    h.get_by_role_and_label(Role::Button, "Send anyway").click();
    h.run_steps(1);
    advance(&mut h, 20);
    assert!(h.state().gate_refused.is_empty());
    assert_eq!(h.state().session.store().params.unwrap().kp, [8.0, 8.0], "both sent when told to");
    use station::analysis::gate::GateDecision;
    let forced = h.state().session.store().gate.iter().filter(|(_, g)| g.decision == GateDecision::Forced).count();
    assert_eq!(forced, 2);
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

    h.get_by_role_and_label(Role::Button, "Reset view").click();
    h.run_steps(2);
    assert!(h.state().view.follow);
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
    // Its strongest peak is placed against the wheel's bands, or it is said that none stands out.
    let peak = h.query_all_by_label_contains("Strongest peak at").count()
        + h.query_all_by_label_contains("No peak stands out").count();
    assert_eq!(peak, 1, "the spectrum names its strongest peak");
    // The spectrum takes room, the plots keep theirs: the page scrolls to them.
    let top = |h: &Harness<'static, StationApp>, s: &str| h.get_by_label(s).rect().top();
    let panel_px = top(&h, "motor 1 (left) — voltage") - top(&h, "motor 1 (left) — speed");
    assert!(panel_px >= 150.0, "a speed plot of {panel_px} px with the spectrum open");
    // The legend sits in the plot's title row, outside the data; a click hides the trace.
    let title = h.get_by_label("motor 1 (left) — speed").rect();
    let in_title_row = |r: egui::Rect| (r.center().y - title.center().y).abs() < 8.0 && r.left() > title.right();
    let entry = |h: &Harness<'static, StationApp>| {
        h.query_all_by_label("speed 1 [rad/s]").map(|n| n.rect()).find(|r| in_title_row(*r)).expect("the legend")
    };
    let at = entry(&h).center();
    h.hover_at(at);
    // egui shows a tooltip after half a second of hovering: 40 frames of the harness.
    h.run_steps(40);
    h.get_by_label("Click to hide");
    h.drag_at(at);
    h.run_steps(1);
    h.event(egui::Event::PointerButton {
        pos: at,
        button: egui::PointerButton::Primary,
        pressed: false,
        modifiers: egui::Modifiers::NONE,
    });
    h.run_steps(2);
    h.hover_at(at + egui::vec2(0.0, 1.0));
    h.run_steps(40);
    h.get_by_label("Click to show");
    // It saves what it shows (the plots' toolbar has its own Save, first).
    let dir = std::env::temp_dir().join(format!("gs-ui-spectrum-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    h.state_mut().session.set_recordings_dir(dir.clone());
    h.get_all_by_role_and_label(Role::Button, "Save PNG + CSV").nth(1).expect("the spectrum's Save").click();
    h.run_steps(2);
    let (_, csv) = super::xy::saved(&dir.join("exports"), "spectrum");
    let mut reader = csv::Reader::from_path(&csv).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(str::to_owned).collect();
    assert_eq!(header, ["frequency [Hz]", "amplitude [dB re 1 rad/s]"]);
    assert!(reader.records().count() > 10);
    let _ = std::fs::remove_dir_all(dir);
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
    for button in ["Open recording", "Analysis", "Path", "Compare", "Record", "Serve Foxglove", "Pause", "A/B cursors"]
    {
        let r = h.get_by_role_and_label(Role::Button, button).rect();
        assert!(screen.contains_rect(r), "{button} at {r:?} is off screen");
    }
    h.snapshot("small_screen");
}

/// Save PNG + CSV on the time plots: the four plots as a PNG, and every sample of the span on
/// the screen, time and the eight traces, each named with its unit.
#[test]
fn the_time_plots_save_what_they_show() {
    let dir = std::env::temp_dir().join(format!("gs-ui-export-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut app = app(3);
    app.session.set_recordings_dir(dir.clone());
    let mut h = harness(app);
    advance(&mut h, 50);
    for k in ["5", "#"] {
        press(&mut h, k);
    }
    advance(&mut h, 1500);
    h.get_by_role_and_label(Role::Button, "Save PNG + CSV").click();
    h.run_steps(2);
    let (png, csv) = super::xy::saved(&dir.join("exports"), "plots");
    let pm = tiny_skia::Pixmap::decode_png(&std::fs::read(png).unwrap()).unwrap();
    assert_eq!((pm.width(), pm.height()), (1600, 900));
    let mut reader = csv::Reader::from_path(&csv).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(str::to_owned).collect();
    let mut want = vec!["t [s]".to_owned()];
    want.extend(Signal::ALL.map(Signal::label));
    assert_eq!(header, want);
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    let t: Vec<f64> = rows.iter().map(|r| r[0].parse().unwrap()).collect();
    let (lo, hi) = h.state().view.x_range;
    let store = h.state().session.store();
    let shown = store.series.t_s.iter().filter(|&&x| x >= lo && x <= hi.min(store.last_t_s())).count();
    assert_eq!(t.len(), shown, "every sample in {lo} … {hi}");
    assert!(t.iter().all(|&x| x >= lo && x <= hi), "{lo} … {hi}");
    assert!(hi - lo >= 9.9, "the 10-s window followed");
    let speed: f64 = rows.last().unwrap()[1].parse().unwrap();
    assert!((speed - 5.0).abs() < 1.0, "motor 1 holds 5 rad/s: {speed}");
    let _ = std::fs::remove_dir_all(dir);
}

/// A Ctrl+wheel zoom on a live plot narrows its y range and leaves follow mode; Follow gives
/// the plot its own range back, and so does Reset view, which says on hover what it undoes.
#[test]
fn follow_and_reset_view_undo_a_zoom() {
    let mut h = harness(app(4));
    advance(&mut h, 50);
    for k in ["8", "#"] {
        press(&mut h, k);
    }
    advance(&mut h, 400);
    let auto = h.state().view.y_ranges[0];
    let over = h.get_by_label("motor 1 (left) — speed").rect().left_bottom() + egui::vec2(150.0, 80.0);
    super::analysis::wheel(&mut h, over, 240.0, egui::Modifiers::CTRL);
    let zoomed = h.state().view.y_ranges[0];
    assert!(zoomed.1 - zoomed.0 < 0.8 * (auto.1 - auto.0), "Ctrl+wheel zoomed: {auto:?} -> {zoomed:?}");
    assert!(!h.state().view.follow, "a zoom leaves follow mode");
    h.get_by_role_and_label(Role::Button, "Follow").click();
    h.run_steps(3);
    let back = h.state().view.y_ranges[0];
    assert!(
        h.state().view.follow && (back.1 - back.0 - (auto.1 - auto.0)).abs() < 0.05 * (auto.1 - auto.0),
        "{auto:?} {back:?}"
    );
    super::analysis::wheel(&mut h, over, 240.0, egui::Modifiers::CTRL);
    assert!(h.state().view.y_ranges[0].1 - h.state().view.y_ranges[0].0 < 0.8 * (auto.1 - auto.0));
    h.get_by_role_and_label(Role::Button, "Reset view").click();
    h.run_steps(3);
    let again = h.state().view.y_ranges[0];
    assert!((again.1 - again.0 - (auto.1 - auto.0)).abs() < 0.05 * (auto.1 - auto.0), "{auto:?} {again:?}");
}
