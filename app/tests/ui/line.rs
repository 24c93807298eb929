//! Line following: the sensor panel, the track under the path, and laps.

use super::*;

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
    // The read-back says who sets the references now, rather than the 0 the robot holds.
    assert_eq!(h.query_all_by_label_contains("reference: the line follower's").count(), 2, "both motors");
    h.get_by_label_contains("The line follower sets both wheel references every tick");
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
    // It is seen: in the panel, and in the log (the panel may be closed).
    h.run_steps(1);
    h.get_by_label_contains(&format!("lap mark 1 at {:.2} s", marks[0]));
    assert!(h.state().session.store().log.iter().any(|(_, t)| t == "lap mark 1"));
    // A track chosen while connected says it waits for the next Connect.
    assert!(h.query_by_label_contains("takes effect when you connect again").is_none());
    h.state_mut().connect.source.track = "oval".into();
    h.run_steps(1);
    h.get_by_label_contains("changed: takes effect when you connect again");
    h.state_mut().connect.source.track = "circuit-a".into();
    h.run_steps(1);
    assert!(h.query_by_label_contains("takes effect when you connect again").is_none());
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
    // Saved as shown: the lap table's figures, then each lap's Δt along its distance.
    let dir = std::env::temp_dir().join(format!("gs-ui-laps-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    h.state_mut().session.set_recordings_dir(dir.clone());
    h.get_by_role_and_label(Role::Button, "Save PNG + CSV").click();
    h.run_steps(2);
    let (png, csv) = super::xy::saved(&dir.join("exports"), "laps");
    assert!(tiny_skia::Pixmap::decode_png(&std::fs::read(png).unwrap()).is_ok());
    let mut reader = csv::Reader::from_path(&csv).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(str::to_owned).collect();
    assert_eq!(header[..3], ["lap", "start [s]", "time [s]"]);
    assert!(header.contains(&"lap 2 Δt against the best [s]".to_owned()), "{header:?}");
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    let laps = rows.iter().filter(|r| !r[0].is_empty()).count();
    assert!(laps >= 2 && rows.len() > 100, "{laps} laps, {} rows of Δt", rows.len());
    let _ = std::fs::remove_dir_all(dir);
}
