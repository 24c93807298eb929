//! `groundstation analyze` end to end: CSV runs with a dead zone hidden on motor 1, a run
//! recorded from the simulated robot as MCAP, and files that are wrong in the ways files are.

use std::path::{Path, PathBuf};
use std::process::Command;

use e2e_tests::binary;
use ident::experiment::{excitation, open_loop};
use model::{MotorParams, RobotConfig};
use serde_json::Value;

fn station() -> PathBuf {
    binary("groundstation", "groundstation")
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("gs-analyze-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Writes one open-loop run as the course's CSV (`t,w1,w2,u1,u2`), motor 1 with a 0.4 V dead zone.
fn write_run(path: &Path, seed: u64) {
    let plain = MotorParams::foptd(2.668, 0.6, 0.064);
    let mut sticky = plain;
    sticky.breakaway_v = 0.4;
    let config = RobotConfig { motors: [sticky, plain], noise_rms_rad_s: 0.03, counts_per_rev: Some(3840), seed };
    let v = [excitation(seed, 1500, 6.0), excitation(seed + 50, 1500, 6.0)];
    let run = open_loop(config, &v);
    let mut csv = String::from("t,w1,w2,u1,u2,comment\n");
    let (w1, w2) = (&run.measured[0].speed_rad_s, &run.measured[1].speed_rad_s);
    for (k, (u1, u2)) in v[0].iter().zip(&v[1]).enumerate() {
        csv.push_str(&format!("{:.2},{},{},{u1},{u2},x\n", k as f64 * 0.01, w1[k], w2[k]));
    }
    std::fs::write(path, csv).unwrap();
}

fn analyze(files: &[&Path], json: bool) -> (i32, String, String) {
    let mut cmd = Command::new(station());
    cmd.arg("analyze").args(files);
    if json {
        cmd.arg("--json");
    }
    let out = cmd.output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

/// Records `seconds` of the built-in robot (`sim_args` choose it) with `record --sim`, then
/// runs `analyze --json` on the file: the JSON and its text.
fn record_and_analyze(name: &str, sim_args: &[&str], seconds: u32) -> (Value, String) {
    let file = tmp(name);
    let ok = Command::new(station())
        .args(["record", "--sim"])
        .args(sim_args)
        .arg("--out")
        .arg(&file)
        .args(["--duration", &seconds.to_string()])
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(ok.success());
    let (code, stdout, stderr) = analyze(&[&file], true);
    assert_eq!(code, 0, "{stderr}");
    let json: Value = serde_json::from_str(&stdout).unwrap();
    one_truth(&json);
    (json, stdout)
}

/// `undecided` lists exactly the effects `considered` gives the verdict undecided, per motor:
/// one truth, two views of it.
fn one_truth(json: &Value) {
    let pairs = |key: &str, pick: &dyn Fn(&Value) -> bool| -> Vec<(String, u64)> {
        let mut v: Vec<(String, u64)> = json[key]
            .as_array()
            .unwrap()
            .iter()
            .filter(|e| pick(e))
            .map(|e| (e["effect"].as_str().unwrap().to_owned(), e["motor"].as_u64().unwrap()))
            .collect();
        v.sort();
        v
    };
    let undecided = pairs("undecided", &|_| true);
    let considered = pairs("considered", &|e| e["verdict"] == "undecided");
    assert_eq!(undecided, considered, "undecided against the undecided verdicts in considered");
}

fn findings_of(json: &Value, motor: u64) -> Vec<String> {
    json["findings"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["motor"] == motor)
        .map(|f| f["effect"].as_str().unwrap().to_owned())
        .collect()
}

#[test]
fn a_hidden_dead_zone_is_named_on_its_motor_from_csv_runs() {
    let files: Vec<PathBuf> = (0..3).map(|i| tmp(&format!("run{i}.csv"))).collect();
    for (i, f) in files.iter().enumerate() {
        write_run(f, 40 + i as u64);
    }
    let refs: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
    let (code, stdout, stderr) = analyze(&refs, true);
    assert_eq!(code, 0, "{stderr}");
    let json: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(json["validation"], "leave-one-run-out");
    assert_eq!(json["runs"].as_array().unwrap().len(), 3);
    assert_eq!(json["runs"][0]["loop"], "open");
    assert_eq!(json["runs"][0]["samples"], 1500);
    assert_eq!(json["baseline"]["model"], "foptd");
    let motors = json["baseline"]["motors"].as_array().unwrap();
    assert_eq!(motors.len(), 2);
    let m2 = &motors[1];
    assert_eq!(m2["motor"], 2);
    assert!((m2["gain_rad_s_per_v"].as_f64().unwrap() / 2.668 - 1.0).abs() < 0.05, "{m2}");
    assert!((m2["time_constant_s"].as_f64().unwrap() / 0.6 - 1.0).abs() < 0.1, "{m2}");
    assert!(m2["fit_percent"].as_f64().unwrap() > 95.0);

    assert_eq!(findings_of(&json, 1), ["dead_zone", "quantization"], "{stdout}");
    assert_eq!(findings_of(&json, 2), ["quantization"], "the clean motor: {stdout}");
    // The folder they are in, given instead of them: the same runs in the same order (by
    // name), the same analysis; a folder with no run in it is one sentence.
    let dir = files[0].parent().unwrap().join("runs-folder");
    std::fs::create_dir_all(&dir).unwrap();
    for f in &files {
        std::fs::copy(f, dir.join(f.file_name().unwrap())).unwrap();
    }
    std::fs::write(dir.join("notes.txt"), "not a run").unwrap();
    let copied: Vec<PathBuf> = files.iter().map(|f| dir.join(f.file_name().unwrap())).collect();
    let copied: Vec<&Path> = copied.iter().map(PathBuf::as_path).collect();
    let (_, of_files, _) = analyze(&copied, true);
    let (code, of_folder, stderr) = analyze(&[dir.as_path()], true);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(of_folder, of_files, "a folder is its runs");
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let (code, _, stderr) = analyze(&[empty.as_path()], true);
    assert_ne!(code, 0);
    assert!(stderr.contains("no recordings given"), "{stderr}");
    let dz = json["findings"].as_array().unwrap().iter().find(|f| f["effect"] == "dead_zone").unwrap();
    let threshold = dz["parameters"]["breakaway_v"].as_f64().unwrap();
    assert!((threshold / 0.4 - 1.0).abs() < 0.2, "{threshold}");
    assert!(dz["evidence"].as_str().unwrap().starts_with("Motor 1 does not move below about"));
    assert!(dz["fit_after_percent"].as_f64().unwrap() > dz["fit_before_percent"].as_f64().unwrap());
    let ext = &json["extended"]["motors"][0];
    assert_eq!(ext["terms"], serde_json::json!(["dead_zone"]));

    // The text says the same, readably.
    let (code, text, _) = analyze(&refs, false);
    assert_eq!(code, 0);
    assert!(text.contains("fit figures by leave-one-run-out validation"), "{text}");
    assert!(text.contains("* dead_zone (breakaway 0."), "{text}");
    assert!(text.contains("effective samples"), "the evidence says what it counted: {text}");
    assert!(text.contains("Motor 2 baseline (first order plus delay)"), "{text}");

    // The HTML report: the findings table and, per motor, the three plots as real PNGs.
    let dir = tmp("report");
    let out = Command::new(station()).arg("analyze").args(&refs).arg("--report").arg(&dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    assert!(html.contains("<td>1</td><td>dead_zone</td><td>breakaway 0."), "{html}");
    // Motor 2's dead zone is no finding (it stands among the effects not seen, further down).
    assert!(!html.contains("<td>2</td><td>dead_zone</td><td>breakaway "), "{html}");
    for motor in [1, 2] {
        for plot in ["fit", "residuals", "angle_spectrum"] {
            let name = format!("motor{motor}_{plot}.png");
            assert!(html.contains(&format!("<img src=\"{name}\"")), "{name} linked");
            let png = std::fs::read(dir.join(&name)).unwrap();
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{name}");
            assert!(png.len() > 2000, "{name} has a picture in it");
        }
    }

    // The finding gives its interval, and the interval holds the truth.
    // (Whether such intervals hold the truth 95 % of the time is for the suites in `model`,
    // over hundreds of datasets; one dataset can only show that the interval is there.)
    let [lo, hi] = [0, 1].map(|i| dz["intervals"]["breakaway_v"][i].as_f64().unwrap());
    assert!(lo < threshold && threshold < hi && lo > 0.0, "{lo}..{hi}");
    assert!(hi - lo < 0.2 * threshold, "{lo}..{hi} is an interval, not a shrug");
    assert!(json["undecided"].is_array(), "{stdout}");
    // No effect is dropped in silence: each of the catalogue's gets a verdict per motor, the
    // text says the same, and a "not seen" carries the number that rules it out.
    let considered = json["considered"].as_array().unwrap();
    for motor in [1, 2] {
        for effect in [
            "dead_zone",
            "saturation",
            "speed_ripple",
            "second_pole",
            "gain_drift",
            "direction_asymmetry",
            "periodic_disturbance",
            "quantization",
        ] {
            let c = considered.iter().find(|c| c["motor"] == motor && c["effect"] == effect);
            let c = c.unwrap_or_else(|| panic!("motor {motor}: no verdict on {effect}\n{stdout}"));
            let verdict = c["verdict"].as_str().unwrap();
            assert!(["named", "undecided", "not seen"].contains(&verdict), "{c}");
            assert!(!c["reason"].as_str().unwrap().is_empty(), "{c}");
            if verdict == "not seen" && effect != "quantization" {
                assert!(c["statistic"]["explained_rms_rad_s"].is_f64(), "{c}");
                assert!(c["statistic"]["floor_rad_s"].is_f64(), "{c}");
            }
        }
        let dz = considered.iter().find(|c| c["motor"] == motor && c["effect"] == "dead_zone").unwrap();
        assert_eq!(dz["verdict"], if motor == 1 { "named" } else { "not seen" }, "{dz}");
    }
    assert!(text.contains("second_pole not seen: "), "{text}");
    assert!(html.contains("<h2>Undecided and not seen</h2>") && html.contains("<td>not seen</td>"), "{html}");

    // One run: cut into blocks, each held out once.
    let (code, stdout, stderr) = analyze(&refs[..1], true);
    assert_eq!(code, 0, "{stderr}");
    let json: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(json["validation"], "leave-one-block-out");
}

/// The same run as Excel saves it in a decimal-comma locale: a BOM, a `sep=;` line, quoted
/// headers, `;` between cells, decimal commas and CRLF.
fn as_excel(csv: &str) -> String {
    let mut out = String::from("\u{feff}sep=;\r\n");
    for (i, line) in csv.lines().enumerate() {
        let cells: Vec<String> = line
            .split(',')
            .map(|c| if i == 0 { format!("\"{}\"", c.to_uppercase()) } else { c.replace('.', ",") })
            .collect();
        out.push_str(&cells.join(";"));
        out.push_str("\r\n");
    }
    out
}

#[test]
fn an_excel_csv_in_a_decimal_comma_locale_is_analysed_as_the_plain_one() {
    let (plain, excel) = (tmp("plain.csv"), tmp("excel.csv"));
    write_run(&plain, 44);
    std::fs::write(&excel, as_excel(&std::fs::read_to_string(&plain).unwrap())).unwrap();
    let (code, a, stderr) = analyze(&[&plain], true);
    assert_eq!(code, 0, "{stderr}");
    let (code, b, stderr) = analyze(&[&excel], true);
    assert_eq!(code, 0, "the Excel file: {stderr}");
    let (a, b): (Value, Value) = (serde_json::from_str(&a).unwrap(), serde_json::from_str(&b).unwrap());
    assert_eq!(b["runs"][0]["samples"], 1500);
    assert_eq!(a["baseline"], b["baseline"]);
    assert_eq!(a["findings"], b["findings"]);
}

#[test]
fn a_recording_of_the_simulated_robot_is_analysed_in_closed_loop() {
    let (json, stdout) = record_and_analyze("sim.mcap", &[], 6);
    assert_eq!(json["runs"][0]["loop"], "closed", "the demo script sets references");
    assert_eq!(json["validation"], "leave-one-block-out");
    let closed = json["closed_loop"].as_array().unwrap();
    assert!(!closed.is_empty(), "{stdout}");
    // Six seconds of the demo script: each held-out block is a short stretch, scored only
    // where it moves; either way the figure is a number or an explained absence.
    let ext = &closed[0]["extended_fit_percent"];
    assert!(ext.is_null() || ext.as_f64().unwrap().is_finite(), "{stdout}");
    assert!(json["comparison"]["summary"].as_str().unwrap().contains("Motor 2 (right)"));
}

#[test]
fn bad_files_get_an_error_naming_file_and_line() {
    let bad = tmp("bad.csv");
    std::fs::write(&bad, "t,w1,w2,u1,u2\n0,0,0,0,0\n0.01,0,0,1,1\n0.02,abc,0,1,1\n").unwrap();
    let (code, _, stderr) = analyze(&[&bad], false);
    assert_eq!(code, 2);
    assert!(stderr.contains("bad.csv:4: column w1: \"abc\" is not a number"), "{stderr}");

    let missing = tmp("missing.csv");
    std::fs::write(&missing, "t,w1,w2,u1\n0,0,0,0\n").unwrap();
    let (code, _, stderr) = analyze(&[&missing], false);
    assert_eq!(code, 2);
    assert!(stderr.contains("no column for voltage 2 (expected one named u2 or voltage2_v)"), "{stderr}");

    let short = tmp("short.csv");
    std::fs::write(&short, "t_s,speed1_rad_s,speed2_rad_s,voltage1_v,voltage2_v\n0,0,0,0,0\n").unwrap();
    let (code, _, stderr) = analyze(&[&short], false);
    assert_eq!(code, 2);
    assert!(stderr.contains("too short to analyse"), "{stderr}");

    let junk = tmp("junk.mcap");
    std::fs::write(&junk, b"\x89MCAP0\r\n\x01\xff\xff\xff\xff\xff\xff\xff\xff").unwrap();
    let (code, _, stderr) = analyze(&[&junk], false);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.starts_with("groundstation: "), "{stderr}");

    let (code, _, stderr) = analyze(&[Path::new("/nonexistent/run.csv")], false);
    assert_eq!(code, 2);
    assert!(stderr.contains("/nonexistent/run.csv"), "{stderr}");
}

/// The lab preset through the station, as a student would record it: a minute of the demo
/// script's setpoint steps (closed loop), then `analyze`. Dead zone, ceiling and ripple on
/// both motors and nothing else; the dead zone's interval holds the preset's breakaway, or it
/// is undecided with the experiment that would pin it.
#[test]
fn the_lab_robot_recorded_in_closed_loop_shows_what_the_lab_measured() {
    let (json, stdout) = record_and_analyze("lab-closed.mcap", &["--effects", "lab", "--seed", "3"], 60);
    assert_eq!(json["runs"][0]["loop"], "closed");
    let undecided = json["undecided"].as_array().unwrap();
    for (motor, breakaway_v) in [(1u64, 2.02), (2, 0.98)] {
        let mut names = findings_of(&json, motor);
        names.retain(|n| n != "quantization");
        names.sort();
        let allowed = ["dead_zone", "saturation", "speed_ripple"];
        assert!(names.iter().all(|n| allowed.contains(&n.as_str())), "motor {motor}: {names:?}\n{stdout}");
        for effect in ["saturation", "speed_ripple"] {
            assert!(names.iter().any(|n| n == effect), "motor {motor} lacks {effect}: {names:?}\n{stdout}");
        }
        let dz =
            json["findings"].as_array().unwrap().iter().find(|f| f["motor"] == motor && f["effect"] == "dead_zone");
        match dz {
            Some(f) => {
                let [lo, hi] = [0, 1].map(|i| f["intervals"]["breakaway_v"][i].as_f64().unwrap());
                assert!(lo <= breakaway_v && breakaway_v <= hi, "motor {motor}: {lo}..{hi} vs {breakaway_v}\n{stdout}");
            }
            None => {
                let u = undecided.iter().find(|u| u["motor"] == motor && u["effect"] == "dead_zone");
                let u = u.unwrap_or_else(|| panic!("motor {motor}: dead zone neither found nor undecided\n{stdout}"));
                assert!(u["suggestion"].as_str().unwrap().contains("ramp"), "{u}");
            }
        }
    }
}

/// Writes a closed-loop run of the lab robot as the course's PI-tuning builds log it: speeds
/// and the PI output *before* the clamp as "voltage", nothing else.
fn write_command_log(path: &Path, anti_windup: bool, seed: u64) -> f64 {
    let mut robot = model::SimRobot::new(RobotConfig::lab(seed));
    let mut pi = [model::Pi::new(3.98, 10.0), model::Pi::new(3.6, 6.9)];
    for p in &mut pi {
        p.anti_windup = anti_windup;
    }
    let mut csv = String::from("t,w1,w2,u1,u2\n");
    let mut speed = [0.0f32; 2];
    let mut peak = 0.0f64;
    for k in 0..3000 {
        // Steps both ways, one beyond the ceiling for 6 s.
        let r = match k / 500 {
            0 => 6.0,
            1 | 2 => 15.0,
            3 => 4.0,
            4 => -6.0,
            _ => 0.0,
        };
        let out = [0, 1].map(|m| pi[m].step(r, speed[m], 0.01));
        peak = peak.max(f64::from(out[0].command_v.abs()));
        csv.push_str(&format!(
            "{:.2},{},{},{},{}\n",
            k as f64 * 0.01,
            speed[0],
            speed[1],
            out[0].command_v,
            out[1].command_v
        ));
        speed = robot.step([out[0].voltage_v, out[1].voltage_v]);
    }
    std::fs::write(path, csv).unwrap();
    peak
}

/// A log whose "voltage" is the PI command: the analysis says so, clamps it to what the motor
/// got, and reports no ceiling above the speeds measured and no negative fit without a word.
#[test]
fn a_log_of_the_pi_command_is_clamped_and_said_so() {
    let with = tmp("command-aw.csv");
    let without = tmp("command-no-aw.csv");
    let peak_aw = write_command_log(&with, true, 5);
    let peak = write_command_log(&without, false, 6);
    assert!(peak_aw > 30.0 && peak > 100.0, "the logs are in the course's shape: {peak_aw} V, {peak} V");
    let (code, stdout, stderr) = analyze(&[&with, &without], true);
    assert_eq!(code, 0, "{stderr}");
    let json: Value = serde_json::from_str(&stdout).unwrap();
    for run in json["runs"].as_array().unwrap() {
        let note = run["note"].as_str().unwrap_or_default();
        assert!(note.contains("PI command before the clamp") && note.contains("clamped to ±6 V"), "{run}");
    }
    let fastest = 13.0;
    let lab = ["dead_zone", "saturation", "speed_ripple", "quantization"];
    for f in json["findings"].as_array().unwrap() {
        assert!(lab.contains(&f["effect"].as_str().unwrap()), "the lab robot has no {}: {f}", f["effect"]);
        if f["effect"] == "saturation" {
            // The knee's asymptote is a ceiling only where the runs pin it; where they show one
            // level (the clamp), the finding says so and quotes the level reached.
            let c = f["parameters"]["max_speed_rad_s"].as_f64().unwrap();
            let [lo, hi] = [0, 1].map(|i| f["intervals"]["max_speed_rad_s"][i].as_f64().unwrap());
            let unpinned = hi > 1.5 * lo && f["evidence"].as_str().unwrap().contains("not pinned");
            assert!(c < fastest * 1.25 || unpinned, "no ceiling quoted above the data: {f}");
            assert!(f["parameters"]["level_off_rad_s"].as_f64().unwrap() < fastest, "{f}");
        }
    }
    for m in json["baseline"]["motors"].as_array().unwrap() {
        let fit = &m["fit_percent"];
        assert!(fit.is_null() || fit.as_f64().unwrap() > 0.0, "motor {}: {fit}\n{stdout}", m["motor"]);
    }
    let (code, text, _) = analyze(&[&with, &without], false);
    assert_eq!(code, 0);
    assert!(text.contains("it is the PI command before the clamp"), "{text}");

    // Told the column is applied, the station believes it, and says that it did.
    let out =
        Command::new(station()).arg("analyze").arg(&with).args(["--voltage", "applied", "--json"]).output().unwrap();
    assert!(out.status.success());
    let json: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(json["runs"][0]["note"].as_str().unwrap().contains("taken as applied as asked"), "{json}");
    let out = Command::new(station()).arg("analyze").arg(&with).args(["--voltage", "bogus"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("expected auto, applied or command"));
}

/// A run whose held-out parts hold one level: no fit figure, and a sentence instead.
#[test]
fn a_steady_run_gets_no_fit_figure_but_a_sentence() {
    let path = tmp("steady.csv");
    let plain = MotorParams::foptd(2.668, 0.6, 0.064);
    let config = RobotConfig { motors: [plain, plain], noise_rms_rad_s: 0.03, counts_per_rev: Some(3840), seed: 9 };
    // Barely off one level for 40 s (0.42 / 0.58 V, a second each): the voltage varies, but no
    // held-out block moves by more than a few resolution floors.
    let v: Vec<f64> = (0..4000).map(|k| if (k / 100) % 2 == 0 { 0.42 } else { 0.58 }).collect();
    let run = open_loop(config, &[v.clone(), v.clone()]);
    let mut csv = String::from("t,w1,w2,u1,u2\n");
    for (k, u) in v.iter().enumerate() {
        let (w1, w2) = (run.measured[0].speed_rad_s[k], run.measured[1].speed_rad_s[k]);
        csv.push_str(&format!("{:.2},{w1},{w2},{u},{u}\n", k as f64 * 0.01));
    }
    std::fs::write(&path, csv).unwrap();
    let (code, stdout, stderr) = analyze(&[&path], true);
    assert_eq!(code, 0, "{stderr}");
    let json: Value = serde_json::from_str(&stdout).unwrap();
    let m = &json["baseline"]["motors"][0];
    assert!(m["fit_percent"].is_null(), "{m}");
    assert!(m["fit_note"].as_str().unwrap().contains("no held-out part moves enough"), "{m}");
    let (_, text, _) = analyze(&[&path], false);
    assert!(text.contains("fit not scored") && text.contains("no held-out part moves enough"), "{text}");
}
