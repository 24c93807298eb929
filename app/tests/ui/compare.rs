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
    wait_listed(&mut h);
    assert_eq!(h.get_all_by_role_and_label(Role::CheckBox, "compare").count(), 2, "one tick per recording");
    // Each run as `runs` lists it, and the filters narrow the list: both drove motor 1 only.
    let listed = h.state().open_dialog.runs().to_vec();
    assert_eq!(listed.len(), 2);
    for r in &listed {
        assert_eq!(r.source, "simulated", "{r:?}");
        assert!(h.query_all_by_label_contains(&format!("{} · ", r.file)).count() >= 1, "{} listed", r.file);
    }
    h.state_mut().open_dialog.filter.motor = Some(1);
    h.run_steps(2);
    h.get_by_label("0 of 2 runs match the filters");
    assert_eq!(h.query_all_by_role_and_label(Role::CheckBox, "compare").count(), 0);
    h.state_mut().open_dialog.filter.motor = Some(0);
    h.run_steps(2);
    assert_eq!(h.get_all_by_role_and_label(Role::CheckBox, "compare").count(), 2);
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

    // Analysed together, then compared again: each run beside the model's prediction of it,
    // driven with its own anti-windup setting, and the model reproduces what windup costs.
    h.get_by_role_and_label(Role::Button, "Analyse these together").click();
    h.run_steps(1);
    super::analysis::wait_for_analysis(&mut h);
    h.get_by_role_and_label(Role::Button, "Compare").click();
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "Compare runs").click();
    h.run_steps(1);
    wait_compared(&mut h);
    let o = h.state().session.comparison().outcome().expect("compared");
    let runs = &o.comparison.runs;
    let predicted: Vec<&station::recorded::StepMetrics> =
        runs.iter().map(|r| r.prediction.as_ref().expect("each run predicted")).collect();
    assert!(predicted[1].iae > predicted[0].iae, "the model's windup errs longer too: {predicted:?}");
    let (measured_b, predicted_b) = (runs[1].metrics.as_ref().unwrap(), predicted[1]);
    assert!(
        (measured_b.iae - predicted_b.iae).abs() < 0.5 * measured_b.iae,
        "windup's IAE predicted: {} against {}",
        predicted_b.iae,
        measured_b.iae
    );
    assert!(o.traces.iter().all(|d| d.predicted_speed_rad_s.is_some()), "dotted lines to draw");
    let pm = runs[0].prediction_model.as_ref().unwrap();
    assert!(pm.fitted_on.starts_with("the last analysis"), "{pm:?}");
    h.get_by_label_contains(&format!("each run as {} fitted on {}", pm.model, pm.fitted_on));
    h.get_by_label("A'");
    h.get_by_label("B'");
    h.get_by_label(&format!("{:.3}", predicted_b.iae));
    // The docs' comparison figure (docs/compare.md): anti-windup against windup, at the step,
    // each beside its prediction.
    h.snapshot("compare_view");
    // Saved as shown: each run's samples over the span on the screen, its prediction beside.
    h.get_by_role_and_label(Role::Button, "Save PNG + CSV").click();
    h.run_steps(2);
    let (png, csv) = super::xy::saved(&dir.join("exports"), "compare");
    assert!(tiny_skia::Pixmap::decode_png(&std::fs::read(png).unwrap()).is_ok());
    let mut reader = csv::Reader::from_path(&csv).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(str::to_owned).collect();
    for name in ["A t from the alignment [s]", "A speed m1 [rad/s]", "B predicted speed m1 [rad/s]"] {
        assert!(header.contains(&name.to_owned()), "{name} in {header:?}");
    }
    // A's own axis: its column ends where its samples do (B's may run on).
    let t: Vec<f64> = reader.records().filter_map(|r| r.unwrap()[0].parse::<f64>().ok()).collect();
    let (lo, hi) = (t.first().copied().unwrap(), t.last().copied().unwrap());
    // The plot shows −5 s to 3 s (the figure); A's run starts 4.16 s before its step.
    assert!((lo + 4.16).abs() < 0.011 && (2.9..=3.1).contains(&hi), "the span shown: {lo} … {hi}");
    let _ = std::fs::remove_dir_all(dir);
}

/// The sweep's value of `xs` at the first sample at or after `t_rel`.
fn at(s: &station::compare::trigger::Sweep, xs: &[f64], t_rel: f64) -> f64 {
    xs[s.t_rel_s.partition_point(|&t| t < t_rel - 1e-9)]
}

#[test]
fn trigger_mode_lays_three_steps_with_three_gains_over_each_other_with_their_predictions() {
    let mut h = tall_harness(app(21), 900.0);
    advance(&mut h, 50);
    identification_steps(&mut h);
    h.get_by_role_and_label(Role::Button, "Analysis").click();
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "Analyse this session").click();
    h.run_steps(1);
    super::analysis::wait_for_analysis(&mut h);
    h.get_by_role_and_label(Role::Button, "Analysis").click();
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "Trigger").click();
    h.run_steps(1);
    h.run_steps(2);
    assert_eq!(h.query_all_by_label_contains("dashed: what the model fitted in Analysis").count(), 2, "per motor");
    let mut shown_kp = "3.98";
    for kp in ["2", "3.98", "6"] {
        // Typed over the kp field of motor 1 (the first widget showing its value).
        h.get_all_by_value(shown_kp).next().unwrap().focus();
        h.run_steps(1);
        h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
        h.get_all_by_value(shown_kp).next().unwrap().type_text(kp);
        h.run_steps(1);
        shown_kp = kp;
        h.get_by_role_and_label(Role::Button, "set gains 1").click();
        h.run_steps(1);
        if kp == "6" {
            // kp 6 rings on this robot: the gate, judging on the model Analysis fitted, asks.
            let (check, _) = h.state().gate_refused.first().cloned().expect("the gate asks");
            assert_eq!(check.model, station::analysis::gate::GateModel::Fitted, "{check:?}");
            h.run_steps(2);
            h.get_by_label("Gains not sent");
            h.get_by_role_and_label(Role::Button, "Send anyway").click();
            h.run_steps(1);
        }
        advance(&mut h, 20);
        for k in ["6", "B"] {
            press(&mut h, k);
        }
        advance(&mut h, 300);
        if kp == "6" {
            break;
        }
        for k in ["0", "B"] {
            press(&mut h, k);
        }
        advance(&mut h, 200);
    }
    let shown = h.state_mut().session.trigger_sweeps(
        protocol::Wheel::Left,
        &station::compare::trigger::Event::Step,
        5,
        station::compare::trigger::Span::default(),
    );
    let up: Vec<_> = shown.sweeps.iter().filter(|s| s.step_rad_s == Some((0.0, 6.0))).collect();
    assert_eq!(up.len(), 3, "three steps up among the last five events");
    for (s, kp) in up.iter().zip([2.0, 3.98, 6.0]) {
        let (got, ..) = s.gains.expect("gains reported");
        assert!((f64::from(got) - kp).abs() < 1e-6, "{got} vs {kp}");
        // Aligned within a tick: the reference is 0 just before t = 0 and 6 from it.
        assert_eq!(at(s, &s.reference_rad_s, -0.01), 0.0);
        assert_eq!(at(s, &s.reference_rad_s, 0.0), 6.0);
        // The prediction is on the same axis: a second after the step it is near the wheel.
        let p = s.prediction.as_ref().expect("predicted with the fitted model");
        let k = p.trace_t_s.partition_point(|&t| t < 1.0);
        let (predicted, measured) = (p.trace_speed_rad_s[k], at(s, &s.speed_rad_s, 1.0));
        assert!((predicted - measured).abs() < 1.0, "kp {kp}: predicted {predicted}, measured {measured}");
    }
    // The gains differ, so do the responses (kp 6 rings on this robot; both start on the
    // clamp, so their first ticks are the same).
    let iae = |s: &station::compare::trigger::Sweep| -> f64 {
        let k = |t: f64| s.t_rel_s.partition_point(|&x| x < t);
        (k(0.0)..k(1.5)).map(|i| (s.reference_rad_s[i] - s.speed_rad_s[i]).abs() * 0.01).sum()
    };
    assert!((iae(up[0]) - iae(up[2])).abs() > 0.2, "IAE kp 2 {} vs kp 6 {}", iae(up[0]), iae(up[2]));
    // Each is in the legend, with its gains.
    for kp in ["kp 2 ki 10", "kp 3.98 ki 10", "kp 6 ki 10"] {
        assert!(h.query_all_by_label_contains(kp).count() >= 1, "{kp} in the legend");
    }
    h.snapshot("trigger_view");
}
