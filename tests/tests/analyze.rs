#![allow(clippy::unwrap_used)] // test code: a panic is the failure report
//! `groundstation analyze` end to end: CSV runs with a dead zone hidden on motor 1, a run
//! recorded from the simulated robot as MCAP, and files that are wrong in the ways files are.

use std::path::{Path, PathBuf};
use std::process::Command;

use e2e_tests::binary;
use model::ident::experiment::{excitation, open_loop};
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
    let dz = json["findings"].as_array().unwrap().iter().find(|f| f["effect"] == "dead_zone").unwrap();
    let threshold = dz["parameters"]["threshold_v"].as_f64().unwrap();
    assert!((threshold / 0.4 - 1.0).abs() < 0.2, "{threshold}");
    assert!(dz["evidence"].as_str().unwrap().starts_with("Motor 1 does not move below about"));
    assert!(dz["fit_after_percent"].as_f64().unwrap() > dz["fit_before_percent"].as_f64().unwrap());
    let ext = &json["extended"]["motors"][0];
    assert_eq!(ext["terms"], serde_json::json!(["dead_zone"]));

    // The text says the same, readably.
    let (code, text, _) = analyze(&refs, false);
    assert_eq!(code, 0);
    assert!(text.contains("fit figures by leave-one-run-out validation"), "{text}");
    assert!(text.contains("* dead_zone (threshold_v = 0."), "{text}");
    assert!(text.contains("Motor 2 baseline (first order plus delay)"), "{text}");

    // The HTML report: the findings table and, per motor, the three plots as real PNGs.
    let dir = tmp("report");
    let out = Command::new(station()).arg("analyze").args(&refs).arg("--report").arg(&dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    assert!(html.contains("<td>1</td><td>dead_zone</td><td>threshold_v = 0."), "{html}");
    assert!(!html.contains("<td>2</td><td>dead_zone</td>"));
    for motor in [1, 2] {
        for plot in ["fit", "residuals", "angle_spectrum"] {
            let name = format!("motor{motor}_{plot}.png");
            assert!(html.contains(&format!("<img src=\"{name}\"")), "{name} linked");
            let png = std::fs::read(dir.join(&name)).unwrap();
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{name}");
            assert!(png.len() > 2000, "{name} has a picture in it");
        }
    }

    // One run: the last 30 % is held out.
    let (code, stdout, stderr) = analyze(&refs[..1], true);
    assert_eq!(code, 0, "{stderr}");
    let json: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(json["validation"], "time-split");
}

#[test]
fn a_recording_of_the_simulated_robot_is_analysed_in_closed_loop() {
    let file = tmp("sim.mcap");
    let ok = Command::new(station())
        .args(["record", "--sim", "--out"])
        .arg(&file)
        .args(["--duration", "6"])
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(ok.success());
    let (code, stdout, stderr) = analyze(&[&file], true);
    assert_eq!(code, 0, "{stderr}");
    let json: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(json["runs"][0]["loop"], "closed", "the demo script sets references");
    assert_eq!(json["validation"], "time-split");
    let closed = json["closed_loop"].as_array().unwrap();
    assert!(!closed.is_empty(), "{stdout}");
    assert!(closed[0]["extended_fit_percent"].as_f64().unwrap().is_finite());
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
