//! The Compare view: two runs recorded in the window (anti-windup on, then off) ticked in the
//! open dialog and laid over each other at the step down from the clamp.

use super::*;

/// Records motor 1 driven to 20 rad/s (past its ceiling, the PI on the clamp) then down to
/// 5 rad/s, after `lead` ticks of rest. Returns the file.
fn record_windup_step(h: &mut Harness<'static, StationApp>, lead: usize) -> std::path::PathBuf {
    h.get_by_role_and_label(Role::Button, "Record").click();
    h.run_steps(1);
    let path = h.state().session.recording().expect("recording").to_owned();
    // `advance` pumps whole hundreds of ticks, and then the rest.
    advance(h, lead / 100 * 100);
    advance(h, lead % 100);
    for k in ["2", "0", "B"] {
        press(h, k);
    }
    advance(h, 300);
    for k in ["5", "B"] {
        press(h, k);
    }
    advance(h, 300);
    h.get_by_role_and_label(Role::Button, "Stop recording").click();
    h.run_steps(2);
    path
}

fn wait_compared(h: &mut Harness<'static, StationApp>) {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    while h.state().session.comparison().running() {
        assert!(std::time::Instant::now() < deadline, "the comparison did not finish");
        std::thread::sleep(std::time::Duration::from_millis(5));
        h.run_steps(1);
    }
    h.run_steps(3);
}

#[test]
fn two_runs_ticked_in_the_dialog_are_laid_over_each_other_at_their_step() {
    let dir = std::env::temp_dir().join(format!("gs-ui-compare-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut app = app(5);
    app.session.set_recordings_dir(dir.clone());
    let mut h = harness(app);
    advance(&mut h, 20);
    let first = record_windup_step(&mut h, 100);
    // Anti-windup off, the wheel back at rest, then the same steps 1.37 s later in the run.
    h.get_by_role_and_label(Role::CheckBox, "anti-windup (back-calculation)").click();
    for k in ["0", "B"] {
        press(&mut h, k);
    }
    advance(&mut h, 200);
    let second = record_windup_step(&mut h, 237);
    assert_ne!(first, second, "two recordings in one second are two files");
    h.get_by_role_and_label(Role::Button, "Compare").click();
    h.run_steps(2);
    h.get_by_label_contains("Pick 2 to 8 runs");
    h.get_by_role_and_label(Role::Button, "Add runs recorded here (2)");
    drop(h);
    // Named for what they are, so the figure reads the same on every run.
    let (with, without) = (dir.join("anti-windup.mcap"), dir.join("windup.mcap"));
    std::fs::rename(&first, &with).unwrap();
    std::fs::rename(&second, &without).unwrap();

    // A window with no robot: the runs are ticked in the open dialog.
    let mut app = StationApp::new(Arc::new(|| {}), Settings::default());
    app.session.set_recordings_dir(dir.clone());
    let mut h = tall_harness(app, 1000.0);
    h.get_by_role_and_label(Role::Button, "Compare").click();
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "Pick runs…").click();
    h.run_steps(3);
    assert_eq!(h.get_all_by_role_and_label(Role::CheckBox, "compare").count(), 2, "one tick per recording");
    // Newest first: tick the anti-windup run first, so it is A.
    h.get_all_by_role_and_label(Role::CheckBox, "compare").nth(1).unwrap().click();
    h.run_steps(1);
    h.get_all_by_role_and_label(Role::CheckBox, "compare").next().unwrap().click();
    h.run_steps(1);
    h.get_by_role_and_label(Role::Button, "Compare ticked (2)").click();
    h.run_steps(2);
    wait_compared(&mut h);
    assert_eq!(h.state().session.comparison().outcome().unwrap().comparison.align.spec, "step:1");
    // Step 2 is the step down from the clamp, where windup shows.
    h.get_by_role_and_label(Role::TextInput, "align at").focus();
    h.run_steps(1);
    h.key_press(egui::Key::Backspace);
    h.get_by_role_and_label(Role::TextInput, "align at").type_text("2");
    h.run_steps(1);
    h.get_by_role_and_label(Role::Button, "Compare runs").click();
    h.run_steps(1);
    wait_compared(&mut h);

    let o = h.state().session.comparison().outcome().expect("compared");
    assert_eq!(o.request.files, [with.clone(), without.clone()]);
    assert_eq!(o.comparison.align.spec, "step:2");
    assert_eq!(o.traces.len(), 2, "both runs drawn");
    let [a, b] = [o.comparison.runs[0].t0_s.unwrap(), o.comparison.runs[1].t0_s.unwrap()];
    assert!((b - a - 1.37).abs() <= 0.011, "aligned within a tick: {a} and {b}");
    // What the window shows is what `groundstation compare` measures on the same files.
    let direct = station::compare::compare(
        &station::compare::load_inputs(&[with.clone(), without.clone()]).ok,
        &"step:2".parse().unwrap(),
        protocol::Wheel::Left,
    );
    for r in &direct.runs {
        let m = r.metrics.as_ref().expect("a step measured");
        h.get_by_label(&format!("{:.2}", r.t0_s.unwrap()));
        h.get_by_label(&format!("{:.3}", m.iae));
    }
    h.get_by_label("Differences from A");
    let iae = direct.differences.iter().find(|d| d.metric == "iae").expect("IAE compared");
    assert!(iae.value > 0.0, "without anti-windup the step down from the clamp errs longer: {iae:?}");
    h.get_by_label(&format!("{:+.3}", iae.value));
    assert!(h.get_all_by_label("B − A").count() >= 3);
    // The docs' comparison figure (docs/compare.md): anti-windup against windup, at the step.
    h.snapshot("compare_view");
    let _ = std::fs::remove_dir_all(dir);
}
