//! The Analysis view (fits, models, Bode and pair plots) and the Tune panel designing on it.

use super::*;

#[test]
fn the_analysis_view_analyses_the_session_and_overlays_the_models() {
    let dir = std::env::temp_dir().join(format!("gs-ui-analysed-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut h = harness(app(21));
    h.state_mut().session.set_recordings_dir(dir.clone());
    advance(&mut h, 50);
    h.state_mut().apply(groundstation::ui::Intent::StartRecording);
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
    // The session was being recorded: its findings went into the recording, and the listing
    // of the recordings says them.
    let kept = station::session::findings_metadata(report);
    h.state_mut().apply(groundstation::ui::Intent::StopRecording);
    h.run_steps(2);
    let listing = station::runs::list(&dir).unwrap();
    assert_eq!(listing.runs.len(), 1);
    let said = &listing.runs[0].findings;
    assert_eq!(said.len(), kept.len(), "{said:?}");
    assert!(said.iter().any(|f| f.starts_with("motor 1: ") && f.contains("quantization (step 0.16")), "{said:?}");
    let _ = std::fs::remove_dir_all(&dir);
    let report = &h.state().session.analysis().outcome().unwrap().report;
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
pub(super) fn wait_for_analysis(h: &mut Harness<'static, StationApp>) {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while h.state().session.analysis().outcome().is_none() {
        assert!(h.state().session.analysis().error().is_none(), "{:?}", h.state().session.analysis().error());
        assert!(std::time::Instant::now() < deadline, "the analysis did not finish");
        std::thread::sleep(std::time::Duration::from_millis(20));
        h.run_steps(1);
    }
    h.run_steps(2);
}

pub(super) fn wheel(h: &mut Harness<'static, StationApp>, at: egui::Pos2, dy: f32, modifiers: egui::Modifiers) {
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
    h.state_mut().apply(groundstation::ui::Intent::RunAnalysis(station::analysis::session::Scope::Session));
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
    // Each design's margins on the fitted first-order model, and which model they are on.
    assert!(h.query_all_by_label_contains("phase margin").count() >= 2, "the proposal's and the gains in use");
    h.get_by_label_contains("Margins on the fitted first-order model");
    // Gains that would ring are said before they are sent.
    h.state_mut().tune.kp = "45".into();
    h.state_mut().tune.ki = "150".into();
    h.run_steps(2);
    assert!(
        h.query_all_by_label_contains("expect the loop to ring").count()
            + h.query_all_by_label_contains("expect the wheel to oscillate").count()
            == 1
    );
    // The lab's textbook designs on the first-order fit type their gains into the fields.
    h.get_by_role_and_label(Role::Button, "60° margin").click();
    h.run_steps(2);
    let fit = {
        let b = &h.state().session.analysis().outcome().unwrap().report.motors[0].baseline;
        (b.gain_rad_s_per_v, b.time_constant_s, b.delay_s)
    };
    let (mkp, mki) = station::analysis::rules::phase_margin_design(fit, 60.0).unwrap();
    assert_eq!((h.state().tune.kp.clone(), h.state().tune.ki.clone()), (format!("{mkp:.3}"), format!("{mki:.3}")));
    h.get_by_label_contains(&format!("typed kp {mkp:.3}"));
    h.state_mut().tune.ki = format!("{ki}");
    // Typing other gains adds their prediction.
    h.state_mut().tune.kp = "2.5".into();
    h.run_steps(2);
    h.get_by_label_contains("typed kp 2.500");
    let dir = std::env::temp_dir().join(format!("gs-ui-tune-{}", std::process::id()));
    h.state_mut().session.set_recordings_dir(dir.clone());
    // Export C header writes the typed gains for motor 1 and the gains in use for motor 2
    // (it has no proposal), with their prediction and margins, into the recordings folder.
    h.get_by_role_and_label(Role::Button, "Export C header").click();
    h.run_steps(2);
    h.get_by_label_contains("tuned_gains.h: #include it");
    let header = std::fs::read_to_string(dir.join("tuned_gains.h")).expect("the header");
    let define = |name: &str| -> f32 {
        let line =
            header.lines().find(|l| l.starts_with(&format!("#define {name} "))).unwrap_or_else(|| panic!("{header}"));
        line.split_whitespace().nth(2).unwrap().trim_end_matches('f').parse().unwrap()
    };
    assert_eq!((define("TUNED_KP_M1"), define("TUNED_KI_M1")), (2.5, ki as f32), "{header}");
    assert_eq!((define("TUNED_KP_M2"), define("TUNED_KI_M2")), (3.6, 6.9), "{header}");
    assert!(header.contains("(design: typed in the Tune panel)") && header.contains("(design: in use)"), "{header}");
    assert!(header.contains("margins: phase") && header.contains("predicted step"), "{header}");
    h.state_mut().apply(groundstation::ui::Intent::StartRecording);
    h.get_by_role_and_label(Role::Button, "Send gains").click();
    h.run_steps(1);
    // The write waits behind what recording asked of the robot; under a loaded machine the
    // link's thread may take a few more ticks to pass it on.
    let sent = |h: &Harness<'static, StationApp>| h.state().session.store().params.is_some_and(|p| p.kp[0] == 2.5);
    for _ in 0..20 {
        advance(&mut h, 20);
        if sent(&h) {
            break;
        }
    }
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
    // The PRBS holds no voltage of its own: the ceiling's sentence names the highest applied,
    // and says its fastest half seconds swing, rather than a mean voltage as if held.
    let report = &h.state().session.analysis().outcome().unwrap().report;
    let ceiling = report.motors[0].findings.iter().find(|f| f.effect == "saturation").expect("the ceiling named");
    assert!(
        ceiling.evidence.contains("driven up to 5.7 V") && ceiling.evidence.contains("swinging"),
        "{}",
        ceiling.evidence
    );
    // The Bode plots save what they show: every measured frequency, and the models'.
    let frfs = &h.state().session.analysis().outcome().unwrap().frfs;
    let f = frfs.iter().find(|f| f.motor.number() == 1 && f.too_short.is_none()).expect("motor 1's response");
    let points = f.points.len();
    h.state_mut().session.set_recordings_dir(dir.clone());
    h.get_by_label_contains("Frequency response (motor 1").scroll_to_me();
    h.run_steps(3);
    h.get_all_by_role_and_label(Role::Button, "Save PNG + CSV").next().unwrap().click();
    h.run_steps(2);
    let (png, csv) = super::xy::saved(&dir.join("exports"), "bode-motor1");
    assert!(tiny_skia::Pixmap::decode_png(&std::fs::read(png).unwrap()).is_ok());
    let mut reader = csv::Reader::from_path(&csv).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(str::to_owned).collect();
    assert_eq!(header[..2], ["frequency [Hz]", "gain [dB]"]);
    assert!(header.contains(&"extended gain [dB]".to_owned()), "{header:?}");
    let rows = reader.records().filter(|r| !r.as_ref().unwrap()[0].is_empty()).count();
    assert_eq!(rows, points, "every measured frequency");
    let _ = std::fs::remove_dir_all(dir);
}

/// Motor 1 of the lab robot at `v` volts from rest at 1 s for 7 s, as a CSV the station reads.
fn open_step_csv(path: &std::path::Path, v: f32, seed: u64) {
    let mut robot = model::SimRobot::new(model::RobotConfig::lab(seed));
    let mut speed = [0.0f32; 2];
    let mut text = String::from("t,w1,w2,u1,u2\n");
    for k in 0..800 {
        let u = if k >= 100 { [v, 0.0] } else { [0.0, 0.0] };
        text.push_str(&format!("{:.2},{},{},{},{}\n", k as f64 * 0.01, speed[0], speed[1], u[0], u[1]));
        speed = robot.step(u);
    }
    std::fs::write(path, text).unwrap();
}

/// A folder of the lab's steps typed into the open dialog is analysed as one: the window then
/// names what the command line names on the same files.
#[test]
fn a_folder_of_runs_opened_in_the_dialog_is_analysed_together() {
    let dir = std::env::temp_dir().join(format!("gs-ui-folder-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for (i, v) in [2.5f32, 3.5, 4.5, 5.5].into_iter().enumerate() {
        open_step_csv(&dir.join(format!("dataM1_{}M2_0.csv", (v * 10.0) as u32)), v, i as u64 + 1);
    }
    std::fs::write(dir.join("notes.csv"), "what,where\nbattery,charged\n").unwrap();
    let mut h = tall_harness(StationApp::new(Arc::new(|| {}), Settings::default()), 1000.0);
    h.get_by_role_and_label(Role::Button, "Open recording").click();
    h.run_steps(3);
    wait_listed(&mut h);
    h.get_by_role_and_label(Role::TextInput, "file").focus();
    h.run_steps(1);
    h.get_by_role_and_label(Role::TextInput, "file").type_text(&dir.display().to_string());
    h.run_steps(1);
    h.get_by_role_and_label(Role::Button, "Open").click();
    h.run_steps(2);
    wait_for_analysis(&mut h);
    let o = h.state().session.analysis().outcome().unwrap();
    assert_eq!(o.report.runs.len(), 4, "the four steps, the notes not among them");
    assert_eq!(o.unreadable.len(), 1, "{:?}", o.unreadable);
    h.get_by_label_contains("4 runs analysed together");
    h.get_by_label_contains("notes.csv: not analysed");
    // What the command line's analysis of the same files names, the window names.
    let cli = station::analysis::analyse(
        ["dataM1_25M2_0", "dataM1_35M2_0", "dataM1_45M2_0", "dataM1_55M2_0"]
            .iter()
            .map(|n| station::analysis::load(&dir.join(format!("{n}.csv"))).unwrap())
            .collect(),
    );
    let named = |r: &station::analysis::Report| r.motors[0].findings.iter().map(|f| f.effect).collect::<Vec<_>>();
    assert_eq!(named(&o.report), named(&cli));
    assert!(named(&cli).contains(&"dead_zone"), "{:?}", named(&cli));
    for effect in named(&cli) {
        h.get_by_label_contains(&format!("{effect} (motor 1): fit"));
    }
    let _ = std::fs::remove_dir_all(dir);
}
