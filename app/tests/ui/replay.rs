//! Recording from the window, replaying recordings and MATLAB files dropped on it, and opening one while live.

use super::*;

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
    wait_listed(&mut h);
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

/// A course-stream recording with two signals of the student's own replays with a plot of
/// them under the four, each named with its unit, the NaNs counted as missing in its legend.
#[test]
fn a_students_own_signals_get_a_plot_of_their_own() {
    use station::link::{Event, Inbound, LinkConfig, Source};
    let dir = std::env::temp_dir().join(format!("gs-ui-user-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("user.mcap");
    let layout: protocol::legacy::Layout = "w1,w2,u1,u2,integral1[V],error1[rad/s]".parse().unwrap();
    let config =
        LinkConfig { source: Source::Serial { path: "/dev/ttyACM0".into(), baud: 115_200 }, legacy: Some(layout) };
    let mut rec = station::record::Recorder::create_with(&path, &config, Default::default()).unwrap();
    for k in 0..500u32 {
        let mut sample = protocol::legacy::LegacySample {
            speed_rad_s: [Some(5.0), Some(5.0)],
            voltage_v: [Some(2.0), Some(2.0)],
            ..Default::default()
        };
        sample.user[0] = Some(0.01 * k as f32);
        sample.user[1] = Some(if k % 100 == 3 { f32::NAN } else { (k as f32 * 0.05).sin() });
        let t_us = u64::from(k) * 10_000;
        rec.record(&Inbound::at(1_000_000 + t_us * 1000, Event::Legacy { seq: k, t_us, sample: Box::new(sample) }))
            .unwrap();
    }
    rec.finish().unwrap();
    let h = dropped_on_the_window(path);
    h.get_by_label("your signals");
    h.get_by_label("integral1 [V]");
    h.get_by_label("error1 [rad/s], 5 missing");
    assert_eq!(h.state().session.store().user.missing, [0, 5]);
    let _ = std::fs::remove_dir_all(dir);
}
