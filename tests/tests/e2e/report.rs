//! `groundstation report` on a folder of runs of the simulated lab robot: three open-loop
//! steps of motor 1 and a closed-loop pair (anti-windup against windup), written as the lab
//! writes its files, plus a file that is not a recording. The report must hold each lab part
//! the files support, leave out the rest with why, list every file, and be the same bytes
//! when made twice. And the route the docs show: the built-in robot's own experiments, recorded
//! to MCAP and reported.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use e2e_tests::binary;
use model::{Pi, RobotConfig, SimRobot};
use serde_json::Value;

fn station() -> Command {
    Command::new(binary("groundstation", "groundstation"))
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gs-report-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// One logged tick: time, speeds, voltages and, in closed loop, references.
type Row = (f64, [f32; 2], [f32; 2], Option<[f32; 2]>);

/// Writes `t,w1,w2,u1,u2[,r1,r2]` rows as the station's CSV import reads them.
fn write_csv(path: &Path, rows: &[Row]) {
    let refs = rows.first().is_some_and(|r| r.3.is_some());
    let mut s = String::from(if refs { "t,w1,w2,u1,u2,r1,r2\n" } else { "t,w1,w2,u1,u2\n" });
    for (t, w, u, r) in rows {
        s.push_str(&format!("{t:.2},{},{},{},{}", w[0], w[1], u[0], u[1]));
        if let Some(r) = r {
            s.push_str(&format!(",{},{}", r[0], r[1]));
        }
        s.push('\n');
    }
    std::fs::write(path, s).unwrap();
}

/// Motor 1 at `v` volts from rest at 1 s for 8 s; gives the mean true speed of the last second.
fn open_step(path: &Path, v: f32, seed: u64) -> f64 {
    let mut robot = SimRobot::new(RobotConfig::lab(seed));
    let (mut rows, mut speed, mut truth) = (Vec::new(), [0.0f32; 2], Vec::new());
    for k in 0..900 {
        let u = if k >= 100 { [v, 0.0] } else { [0.0, 0.0] };
        rows.push((k as f64 * 0.01, speed, u, None));
        truth.push(robot.true_speed_rad_s()[0]);
        speed = robot.step(u);
    }
    write_csv(path, &rows);
    truth[800..].iter().sum::<f64>() / 100.0
}

/// Both motors under the firmware's PI: 20 rad/s (past the ceiling) for 3 s, then 5 rad/s.
fn pi_run(path: &Path, anti_windup: bool) {
    let mut robot = SimRobot::new(RobotConfig::lab(3));
    let mut pi = [Pi::new(3.98, 10.0), Pi::new(3.6, 6.9)];
    for p in &mut pi {
        p.anti_windup = anti_windup;
    }
    let (mut rows, mut speed) = (Vec::new(), [0.0f32; 2]);
    for k in 0..800 {
        let r = if k < 50 {
            0.0
        } else if k < 350 {
            20.0
        } else {
            5.0
        };
        let u = [0, 1].map(|m| pi[m].step(r, speed[m], 0.01).voltage_v);
        rows.push((k as f64 * 0.01, speed, u, Some([r, r])));
        speed = robot.step(u);
    }
    write_csv(path, &rows);
}

fn report(args: &[&Path], out: &Path) -> Output {
    station().arg("report").args(args).arg("--out").arg(out).arg("--json").output().unwrap()
}

#[test]
fn a_folder_of_lab_runs_gives_each_part_it_supports_and_the_same_bytes_twice() {
    let runs = dir("runs");
    let truth: Vec<(f32, f64)> = [2.5f32, 3.5, 4.5]
        .iter()
        .enumerate()
        .map(|(i, &v)| (v, open_step(&runs.join(format!("dataM1_{}M2_0.csv", (v * 10.0) as u32)), v, i as u64 + 1)))
        .collect();
    pi_run(&runs.join("pi20.csv"), true);
    pi_run(&runs.join("pi20_WINDUP.csv"), false);
    std::fs::write(runs.join("notes.csv"), "what,where\nbattery,charged\n").unwrap();

    let out = dir("out");
    let first = report(&[&runs], &out);
    assert!(first.status.success(), "{}", String::from_utf8_lossy(&first.stderr));
    let v: Value = serde_json::from_slice(&first.stdout).unwrap();

    // Lab 2: one row per step, its steady speed that of the wheel, μ = ω/u.
    let rows = v["per_run"].as_array().unwrap();
    assert_eq!(rows.len(), 3, "{rows:?}");
    for (row, (volts, w)) in rows.iter().zip(&truth) {
        assert_eq!(row["motor"], 1);
        assert!((row["input_v"].as_f64().unwrap() - f64::from(*volts)).abs() < 1e-6);
        let omega = row["omega_rad_s"].as_f64().unwrap();
        assert!((omega - w).abs() < 0.1, "{volts} V: {omega} against the wheel's {w}");
        assert!((row["mu"].as_f64().unwrap() - omega / f64::from(*volts)).abs() < 1e-9);
        // The station's own fit beside the tangent: its gain near μ, inside its own interval,
        // and a delay interval that never goes below 0.
        let fit = &row["fit"];
        let (gain, [lo, hi]) =
            (fit["gain"].as_f64().unwrap(), [0, 1].map(|i| fit["intervals"]["gain"][i].as_f64().unwrap()));
        assert!(lo <= gain && gain <= hi && (gain - omega / f64::from(*volts)).abs() < 0.1 * gain, "{fit}");
        assert!(fit["intervals"]["delay_s"][0].as_f64().unwrap() >= 0.0, "{fit}");
        assert!(fit["effective_samples"].as_f64().unwrap() > 3.0, "{fit}");
    }
    assert!(v["gap"].as_array().unwrap().iter().any(|g| g["effect"] == "quantization"), "{}", v["gap"]);
    // Every effect gets a verdict, the named ones those of the gap, an undecided one with the
    // experiment that would decide it.
    let verdicts = v["verdicts"].as_array().unwrap();
    for g in v["gap"].as_array().unwrap() {
        assert!(verdicts.iter().any(|x| x["effect"] == g["effect"] && x["verdict"] == "named"), "{g}");
    }
    assert!(verdicts.iter().any(|x| x["verdict"] == "not seen"), "{verdicts:?}");
    for x in verdicts.iter().filter(|x| x["verdict"] == "undecided") {
        assert!(!x["suggestion"].as_str().unwrap_or("").is_empty(), "{x}");
    }

    // Table 5 over the lab's 9–12 rad/s: only the 4.5 V step settles there; one run, no interval.
    let avg = v["averaged"].as_array().unwrap();
    assert_eq!(avg.len(), 1, "{avg:?}");
    assert_eq!(avg[0]["runs"], serde_json::json!(["dataM1_45M2_0.csv"]));
    assert_eq!(avg[0]["range_rad_s"], serde_json::json!([9.0, 12.0]));
    assert!(avg[0]["intervals"].is_null());
    assert!((avg[0]["mu"].as_f64().unwrap() - rows[2]["mu"].as_f64().unwrap()).abs() < 1e-9);

    // Table 6: each design for motor 1, in the lab's order, each with its predicted steps.
    let designs = v["designs"].as_array().unwrap();
    let names: Vec<&str> = designs.iter().map(|d| d["design"].as_str().unwrap()).collect();
    assert_eq!(names, ["zn", "margin", "simc", "nonlinear", "in_use"], "{designs:?}");
    let design = |name: &str| designs.iter().find(|d| d["design"] == name).unwrap();
    let margin = design("margin");
    assert!(margin["kp"].as_f64().unwrap() > 0.0 && margin["ki"].as_f64().unwrap() > 0.0, "{margin}");
    assert!(margin["predicted_linear"]["settled"].as_bool().unwrap(), "{margin}");
    // The station's design meets its target on the extended model; the gains in use are the
    // course firmware's, said so, as CSV files hold no gains; no run recorded gains to measure.
    let nonlinear = design("nonlinear");
    assert!(nonlinear["predicted_extended"]["settled"].as_bool().unwrap(), "{nonlinear}");
    assert!(nonlinear["predicted_extended"]["overshoot_percent"].as_f64().unwrap() <= 5.0 + 1e-9, "{nonlinear}");
    let in_use = design("in_use");
    assert_eq!(in_use["kp"].as_f64().unwrap() as f32, 3.98);
    assert!(in_use["note"].as_str().unwrap().contains("not in the files"), "{in_use}");
    assert!(designs.iter().all(|d| d["measured"].is_null()));

    // Lab 3: the windup pair, found by name, compared on both motors at both steps: the same
    // up to the clamp, and windup errs far longer on the step down after it.
    let pairs = v["pairs"].as_array().unwrap();
    assert_eq!(pairs.len(), 4, "{pairs:?}");
    let at = |motor: u64, step: u64| {
        let p = pairs.iter().find(|p| p["motor"] == motor && p["step"] == step).unwrap();
        assert_eq!(
            (p["kind"].as_str(), p["a"].as_str(), p["b"].as_str()),
            (Some("windup"), Some("pi20.csv"), Some("pi20_WINDUP.csv"))
        );
        let d = p["differences"].as_array().unwrap().iter().find(|d| d["metric"] == "iae").unwrap().clone();
        d["value"].as_f64().unwrap()
    };
    assert!(at(1, 1).abs() < 0.5, "the step up is the same: {}", at(1, 1));
    assert!(at(1, 2) > 5.0, "the step down from the clamp: {}", at(1, 2));

    // What is not there is said, and every file is listed, the foreign one with why.
    let omitted: Vec<&str> = v["omitted"].as_array().unwrap().iter().map(|o| o["reason"].as_str().unwrap()).collect();
    assert!(omitted.iter().any(|r| r.contains("no Lab 4 section")), "{omitted:?}");
    let files = v["provenance"]["files"].as_array().unwrap();
    assert_eq!(files.len(), 6);
    let notes = files.iter().find(|f| f["file"] == "notes.csv").unwrap();
    assert_eq!(notes["read"], false);
    assert!(!notes["reason"].as_str().unwrap().is_empty());
    assert!(files.iter().all(|f| f["gains"].is_null()), "a CSV holds no read-back of the gains");

    // The same content in Markdown and HTML, a CSV per table; twice, the same bytes.
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let page = std::fs::read_to_string(out.join("report.html")).unwrap();
    for heading in [
        "Open-loop identification (Lab 2)",
        "The averaged model (Table 5)",
        "The gap",
        "PI design (Table 6)",
        "Closed loop (Lab 3)",
        "Left out",
        "Provenance",
    ] {
        assert!(md.contains(&format!("## {heading}")) && page.contains(heading), "{heading}");
    }
    // The steps' rows, the built-in robot's beside them, the averaged model's runs, provenance.
    assert_eq!(md.matches("| dataM1_").count(), 3 + 3 + 1 + 3);
    assert_eq!(page.matches("<td>dataM1_").count(), 3 + 3 + 1 + 3);
    // The built-in robot driven by each run's voltages settles where the wheel did: it is the
    // same simulated robot (another seed).
    for row in rows {
        let twin = row["built_in"]["omega_rad_s"].as_f64().unwrap();
        let omega = row["omega_rad_s"].as_f64().unwrap();
        assert!((twin - omega).abs() < 0.3, "{row}");
    }
    // A figure per run: a PNG, named in both pages.
    let pngs: Vec<String> =
        truth.iter().map(|(v, _)| format!("run_dataM1_{}M2_0_motor1.png", (v * 10.0) as u32)).collect();
    for png in &pngs {
        let bytes = std::fs::read(out.join(png)).unwrap_or_else(|e| panic!("{png}: {e}"));
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n") && bytes.len() > 5_000, "{png}");
        assert!(md.contains(&format!("]({png})")) && page.contains(&format!("src=\"{png}\"")), "{png}");
    }
    // Each pair laid over each other, as `compare` draws it.
    for i in 1..=4 {
        let png = format!("pair_{i}.png");
        let bytes = std::fs::read(out.join(&png)).unwrap_or_else(|e| panic!("{png}: {e}"));
        assert!(bytes.starts_with(b"\x89PNG") && md.contains(&format!("]({png})")), "{png}");
    }
    // Every step's row says what the tangent misreads there, or that the fit disputes nothing.
    assert!(rows.iter().all(|r| r["note"].is_string()), "{rows:?}");
    let written = [
        "report.md",
        "report.html",
        "per_run.csv",
        "averaged.csv",
        "gap.csv",
        "built_in.csv",
        "designs.csv",
        "pairs.csv",
        "provenance.csv",
        "verdicts.csv",
        pngs[0].as_str(),
    ];
    let before: Vec<Vec<u8>> = written.iter().map(|f| std::fs::read(out.join(f)).unwrap()).collect();
    assert!(report(&[&runs], &out).status.success());
    for (f, a) in written.iter().zip(before) {
        assert!(a == std::fs::read(out.join(f)).unwrap(), "{f} differs between two runs of the same command");
    }
    assert!(!out.join("laps.csv").exists(), "no lap table, no lap CSV");
    for d in [runs, out] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn bad_input_gets_one_sentence_and_exit_code_2() {
    let empty = dir("empty");
    let out = dir("bad-out");
    let o = report(&[&empty], &out);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("no recordings given"), "{err}");

    std::fs::write(empty.join("photo.mcap"), b"\x89PNG not a recording").unwrap();
    let o = report(&[&empty], &out);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("none of the 1 files could be read"));

    let good = dir("good");
    open_step(&good.join("dataM1_35M2_0.csv"), 3.5, 1);
    let blocked = good.join("report-here");
    std::fs::write(&blocked, b"a file where the folder should go").unwrap();
    let o = report(&[&good.join("dataM1_35M2_0.csv")], &blocked);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("report-here") && err.lines().count() == 1, "{err}");
    for d in [empty, out, good] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// `experiment --sim ARGS --out DIR/OUT`, which must succeed.
fn experiment(dir: &Path, args: &[&str], out: &str) {
    let o = station().args(["experiment", "--sim", "--out"]).arg(dir.join(out)).args(args).output().unwrap();
    assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
}

/// The docs' own route (docs/report-example.md): the lab's open-loop runs made by
/// `experiment --plan voltage-step` on the built-in robot, recorded to MCAP, and a closed-loop
/// run with the lab's gains; the report reads them back as Lab 2 and measures the gains in use.
#[test]
fn a_report_of_the_built_in_robots_own_experiments_reads_them_as_the_lab_does() {
    let runs = dir("sim-experiments");
    let experiment = |args: &[&str], out: &str| experiment(&runs, args, out);
    experiment(&["--plan", "voltage-step", "--motor", "1", "--max-voltage", "4.5"], "dataM1_45M2_0.mcap");
    experiment(&["--plan", "voltage-step", "--motor", "2", "--max-voltage", "2.5"], "dataM1_0M2_25.mcap");
    experiment(&["--plan", "step-response"], "pi_steps.mcap");
    let out = dir("sim-experiments-out");
    let o = report(&[&runs], &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = v["per_run"].as_array().unwrap();
    // The lab's Tables 2–3 at these voltages: 10.32 and 9.23 rad/s, within 3 %.
    for (motor, volts, lab) in [(1, 4.5, 10.32), (2, 2.5, 9.23)] {
        let row = rows.iter().find(|r| r["motor"] == motor).unwrap_or_else(|| panic!("motor {motor}: {rows:?}"));
        assert!((row["input_v"].as_f64().unwrap() - volts).abs() < 1e-6, "{row}");
        let omega = row["omega_rad_s"].as_f64().unwrap();
        assert!((omega / lab - 1.0).abs() < 0.03, "motor {motor}: {omega} against the lab's {lab}");
        assert!(row["fit"]["intervals"]["delay_s"][1].as_f64().unwrap() < 0.064, "no 64 ms delay: {row}");
    }
    let files = v["provenance"]["files"].as_array().unwrap();
    let pi = files.iter().find(|f| f["file"] == "pi_steps.mcap").unwrap();
    assert!(pi["reason"].as_str().unwrap().contains("closed-loop"), "{pi}");
    let in_use: Vec<&Value> = v["designs"].as_array().unwrap().iter().filter(|d| d["design"] == "in_use").collect();
    assert_eq!(in_use.len(), 2, "{in_use:?}");
    assert!(in_use.iter().all(|d| d["measured"]["iae"].as_f64().is_some()), "the recorded gains' step: {in_use:?}");
    for png in ["run_dataM1_45M2_0_motor1.png", "run_dataM1_0M2_25_motor2.png"] {
        assert!(std::fs::read(out.join(png)).is_ok_and(|b| b.starts_with(b"\x89PNG")), "{png}");
    }
    for d in [runs, out] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// Forward&Coast against Forward&Brake, as a student records them: `--drive-mode` on each
/// experiment labels the recording (and sets the built-in robot's driver). The report keeps
/// the two apart: each row says its mode, each mode's runs are analysed apart, the coast is
/// named on the coasting runs only, and the two closed-loop runs are compared as a pair.
#[test]
fn runs_of_each_drive_mode_are_kept_apart_and_the_coast_named_where_it_coasts() {
    let runs = dir("drive-modes");
    let experiment = |args: &[&str], out: &str| experiment(&runs, args, out);
    for (mode, tag) in [("coast", "FC"), ("brake", "FB")] {
        for volts in ["3.5", "4.5", "5.5"] {
            let name = format!("dataM1_{}M2_0{tag}.mcap", volts.replace('.', ""));
            experiment(
                &["--drive-mode", mode, "--plan", "voltage-step", "--motor", "1", "--max-voltage", volts],
                &name,
            );
        }
        experiment(&["--drive-mode", mode, "--plan", "step-response"], &format!("pi_steps_{mode}.mcap"));
    }
    let out = dir("drive-modes-out");
    let o = report(&[&runs], &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = v["per_run"].as_array().unwrap();
    assert_eq!(rows.len(), 6, "{rows:?}");
    for row in rows {
        let tag = if row["file"].as_str().unwrap().contains("FC") { "coast" } else { "brake" };
        assert_eq!(row["drive_mode"], tag, "{row}");
    }
    let coast = |mode: &str| {
        v["verdicts"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["effect"] == "coast" && c["motor"] == 1 && c["drive_mode"] == mode)
            .unwrap_or_else(|| panic!("no coast verdict on the {mode} runs: {}", v["verdicts"]))
            .clone()
    };
    assert_eq!(coast("coast")["verdict"], "named", "{}", coast("coast"));
    assert_eq!(coast("brake")["verdict"], "not seen", "{}", coast("brake"));
    let gap = v["gap"].as_array().unwrap();
    assert!(gap.iter().any(|g| g["effect"] == "coast" && g["drive_mode"] == "coast"), "{gap:?}");
    assert!(!gap.iter().any(|g| g["effect"] == "coast" && g["drive_mode"] == "brake"), "{gap:?}");
    let pairs = v["pairs"].as_array().unwrap();
    let pair =
        pairs.iter().find(|p| p["kind"] == "drive_mode").unwrap_or_else(|| panic!("no drive-mode pair: {pairs:?}"));
    assert_eq!((pair["a"].as_str(), pair["b"].as_str()), (Some("pi_steps_coast.mcap"), Some("pi_steps_brake.mcap")));
    // `compare` says each run's mode, and that they differ.
    let o = station()
        .arg("compare")
        .args([runs.join("pi_steps_coast.mcap"), runs.join("pi_steps_brake.mcap")])
        .arg("--json")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let c: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(c["drive_modes_differ"], serde_json::json!([["A", "coast"], ["B", "brake"]]), "{c}");
    assert_eq!(c["runs"][0]["drive_mode"], "coast");
    let o =
        station().arg("compare").args([runs.join("pi_steps_coast.mcap"), runs.join("pi_steps_brake.mcap")]).output();
    let text = String::from_utf8_lossy(&o.unwrap().stdout).into_owned();
    assert!(text.contains("different drive modes (A Forward&Coast, B Forward&Brake)"), "{text}");
    for d in [runs, out] {
        let _ = std::fs::remove_dir_all(d);
    }
}
