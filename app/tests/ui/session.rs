//! The session around the robot: experiments and their abort, a new session, the path view,
//! Foxglove, disconnecting.

use super::*;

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
    assert!(h.state().session.experiment().is_some(), "{:?}", h.state().session.experiment_end());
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
    // No reference is drawn while the plan drives the voltage: the firmware's held one is
    // not in force.
    let r = store.series.value_at(Signal::Reference(0), store.last_t_s());
    assert!(r.is_some_and(f32::is_nan), "reference {r:?} during the open-loop ramp");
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
    assert!(h.state().session.experiment().is_some(), "{:?}", h.state().session.experiment_end());
    assert!(h.state().analysis.steps.as_ref().is_some_and(|s| !s.is_empty()));
    h.state_mut().apply(groundstation::ui::Intent::OpenReplayConfirmed(path));
    wait_loaded(&mut h);
    let s = h.state();
    assert!(s.analysis.steps.is_none(), "the step table was the live session's");
    assert_eq!(s.tune.proposed, [None, None]);
    assert!(s.tune.kp.is_empty());
    assert!(s.session.experiment_end().is_none());
    assert!(s.session.analysis().outcome().is_none());
    assert!(h.query_by_label("Analyse the experiment").is_none());
    let _ = std::fs::remove_dir_all(dir);
}

/// After a plan of two parts (the frf-pair), the Experiment panel offers each part alone
/// beside "Analyse the experiment", and the analysis covers that part only.
#[test]
fn each_segment_of_an_experiment_can_be_analysed_alone() {
    let dir = std::env::temp_dir().join(format!("gs-ui-segment-{}", std::process::id()));
    let mut app = app(5);
    app.session.set_recordings_dir(dir.clone());
    let mut h = tall_harness(app, 1300.0);
    advance(&mut h, 20);
    h.get_by_label("Experiment").click();
    h.run_steps(2);
    let plan = station::experiment::plan::Plan::new(station::experiment::plan::PlanKind::FrfPair, 6.0);
    h.state_mut().apply(groundstation::ui::Intent::StartExperiment { plan, motor: protocol::Motor::Left });
    advance_by(&mut h, 3700, 10);
    for _ in 0..50 {
        if h.state().session.experiment().is_none() {
            break;
        }
        advance_by(&mut h, 100, 10);
    }
    assert!(
        h.state().session.experiment().is_none(),
        "the frf-pair ran to its end: {:?}",
        h.state().session.store().last_t_s()
    );
    h.get_by_role_and_label(Role::Button, "Analyse the experiment");
    h.get_by_role_and_label(Role::Button, "frf-pair small");
    h.get_by_role_and_label(Role::Button, "frf-pair large").click();
    h.run_steps(1);
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while h.state().session.analysis().outcome().is_none() {
        assert!(std::time::Instant::now() < deadline, "the analysis did not finish");
        std::thread::sleep(std::time::Duration::from_millis(20));
        h.run_steps(1);
    }
    let run = &h.state().session.analysis().outcome().unwrap().report.runs[0];
    assert!(run.name.starts_with("frf-pair large of the frf-pair experiment"), "{}", run.name);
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

    // A recording started mid-run is replayed from where the robot was when it began, not
    // from the origin facing +x (which drew it rotated and shifted against the track).
    let dir = std::env::temp_dir().join(format!("gs-ui-path-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("mid-run.mcap");
    h.state_mut().session.start_recording_to(&file);
    advance(&mut h, 200);
    h.state_mut().session.stop_recording();
    let live = groundstation::ui::path::poses(h.state().session.store(), None);
    h.state_mut().session.open_replay(&file, 60.0);
    super::wait_loaded(&mut h);
    let replayed = groundstation::ui::path::poses(h.state().session.store(), None);
    let (first, last) = (replayed[0], *replayed.last().unwrap());
    let near = |a: &station::odometry::Pose, b: &station::odometry::Pose| {
        (a.x_m - b.x_m).hypot(a.y_m - b.y_m) < 0.01 && (a.heading_rad - b.heading_rad).abs() < 0.01
    };
    assert!(near(&first, &end), "the replay starts at {first:?}, the robot was at {end:?}");
    assert!(near(&last, live.last().unwrap()), "the replay ends at {last:?}, the robot at {:?}", live.last());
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

/// The step-response preview is the plan's steps: egui_plot's band drawing (for dense
/// traces) joined each vertical step to the next and drew a slanted ribbon. The snapshot
/// holds the steps.
#[test]
fn the_step_response_preview_draws_the_plans_steps() {
    let mut h = tall_harness(app(8), 1300.0);
    advance(&mut h, 20);
    h.get_by_label("Experiment").click();
    h.run_steps(2);
    h.state_mut().experiment.plan = station::experiment::plan::PlanKind::StepResponse;
    h.run_steps(3);
    h.get_by_label_contains("closed-loop reference steps, like the lab's PI tests");
    h.snapshot("step_response_preview");
}

/// The drive-mode choice showing `shown` (its label is its hover text).
fn driver(shown: &str) -> egui_kittest::kittest::By<'_> {
    egui_kittest::kittest::By::new().role(Role::ComboBox).value(shown)
}

/// The drive mode beside Record: the built-in robot brakes unless told, a student's choice of
/// Forward&Coast goes into the recording's metadata, and the choice is fixed while a
/// recording runs (a recording is of one mode).
#[test]
fn the_drive_mode_chosen_beside_record_labels_the_recording_and_holds_while_it_runs() {
    let dir = std::env::temp_dir().join(format!("gs-ui-drive-{}", std::process::id()));
    let mut app = app(9);
    app.session.set_recordings_dir(dir.clone());
    let mut h = harness(app);
    advance(&mut h, 10);
    h.get(driver("Driver: brake (FB)")).click();
    h.run_steps(2);
    h.get_by_label("Driver: coast (FC)").click();
    h.run_steps(2);
    assert_eq!(h.state().session.drive_mode(), Some(DriveMode::Coast));
    h.get_by_role_and_label(Role::Button, "Record").click();
    h.run_steps(1);
    let path = h.state().session.recording().expect("recording").to_owned();
    h.run_steps(1);
    assert!(h.get(driver("Driver: coast (FC)")).accesskit_node().is_disabled(), "fixed while recording");
    advance(&mut h, 100);
    h.get_by_role_and_label(Role::Button, "Stop recording").click();
    h.run_steps(2);
    assert_eq!(station::record::read::drive_mode_of(&path), Some(DriveMode::Coast));
    assert!(!h.get(driver("Driver: coast (FC)")).accesskit_node().is_disabled());
    let _ = std::fs::remove_dir_all(dir);
}
