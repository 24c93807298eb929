//! `groundstation compare` on recordings the station made: a step-response run of the lab
//! robot as MCAP against the same run's CSV export shifted by 1.37 s, a run of the fitted
//! first-order robot, and files that are wrong in the ways files are.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use e2e_tests::binary;
use serde_json::Value;

fn station() -> Command {
    Command::new(binary("groundstation", "groundstation"))
}

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("gs-compare-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ok(out: &Output) -> &Output {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    out
}

fn step_response(path: &Path, effects: &str) {
    ok(&station()
        .args(["experiment", "--sim", "--effects", effects, "--plan", "step-response", "--out"])
        .arg(path)
        .output()
        .unwrap());
}

/// The CSV export of `mcap` with every time moved on by `shift_s`.
fn shifted_export(mcap: &Path, csv: &Path, shift_s: f64) {
    let plain = csv.with_extension("plain.csv");
    ok(&station().arg("export").arg(mcap).arg("--csv").arg(&plain).output().unwrap());
    let text = std::fs::read_to_string(&plain).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("t_s,") || header.starts_with("t,"), "{header}");
    let mut out = format!("{header}\n");
    for line in lines {
        let (t, rest) = line.split_once(',').unwrap();
        let t: f64 = t.parse().unwrap();
        out.push_str(&format!("{:.6},{rest}\n", t + shift_s));
    }
    std::fs::write(csv, out).unwrap();
}

fn steps_of(file: &Path) -> Vec<Value> {
    let out = station().args(["steps", "--json"]).arg(file).output().unwrap();
    let v: Value = serde_json::from_slice(&ok(&out).stdout).unwrap();
    v["steps"].as_array().unwrap().clone()
}

fn compare_json(args: &[&str], files: &[&Path]) -> (Option<i32>, Value, String) {
    let out = station().arg("compare").args(files).args(args).arg("--json").output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let v = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}: {stderr}"));
    (out.status.code(), v, stderr)
}

/// The two metric sets are the same step: every key `steps` gives, equal (the CSV has no PI
/// command column, so that one is null there).
fn same_step(a: &Value, b: &Value, skip_command: bool) {
    for key in ["t_s", "from_rad_s", "to_rad_s", "rise_s", "overshoot_percent", "settling_s", "settled", "iae"] {
        assert_eq!(a[key], b[key], "{key}: {a} against {b}");
    }
    if !skip_command {
        assert_eq!(a["peak_command_v"], b["peak_command_v"]);
    }
}

#[test]
fn runs_align_at_their_step_and_the_table_is_what_steps_measures() {
    let d = dir();
    let a = d.join("lab.mcap");
    step_response(&a, "lab");
    let b = d.join("lab-later.csv");
    shifted_export(&a, &b, 1.37);
    let fitted = d.join("fitted.mcap");
    step_response(&fitted, "none");

    let (code, v, stderr) = compare_json(&[], &[&a, &b, &fitted]);
    assert_eq!(code, Some(0), "{stderr}");
    assert_eq!(v["align"]["kind"], "step");
    assert_eq!(v["align"]["index"], 1);
    assert_eq!(v["align"]["motor"], 1);
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 3);
    let labels: Vec<&str> = runs.iter().map(|r| r["label"].as_str().unwrap()).collect();
    assert_eq!(labels, ["A", "B", "C"]);
    // 1.37 s apart, aligned within one tick.
    let (t_a, t_b) = (runs[0]["t0_s"].as_f64().unwrap(), runs[1]["t0_s"].as_f64().unwrap());
    assert!((t_b - t_a - 1.37).abs() <= 0.01, "{t_a} {t_b}");
    // Each run's metrics are `steps`' own first motor-1 step.
    for (run, file, csv) in [(&runs[0], &a, false), (&runs[1], &b, true), (&runs[2], &fitted, false)] {
        let first = steps_of(file).into_iter().find(|s| s["motor"] == 1).unwrap();
        same_step(&run["metrics"], &first, csv);
        assert_eq!(run["anchor"], "reference step");
        assert!(run["intervals"]["rise_s"].is_array(), "{run}");
    }
    // The same run moved in time differs from itself by nothing, and every interval says so.
    let diffs = v["differences"].as_array().unwrap();
    for d in diffs.iter().filter(|d| d["run"] == "B") {
        assert_eq!(d["against"], "A");
        let value = d["value"].as_f64().unwrap();
        assert!(value.abs() < 1e-3, "the CSV holds what the MCAP does, to its digits: {d}");
        let [lo, hi] = [&d["interval"][0], &d["interval"][1]];
        assert!(lo.as_f64().is_none_or(|lo| lo <= 0.0) && hi.as_f64().is_none_or(|hi| hi >= 0.0), "{d}");
    }
    assert!(diffs.iter().any(|d| d["run"] == "C" && d["metric"] == "iae"), "{v}");

    // The table says the same in words, and the CSV lays the traces on one axis.
    let csv = d.join("aligned.csv");
    let out = station().arg("compare").args([&a, &b]).arg("--csv").arg(&csv).output().unwrap();
    let text = String::from_utf8_lossy(&ok(&out).stdout).into_owned();
    assert!(text.contains("Aligned at step:1 of motor 1") && text.contains("Differences from A"), "{text}");
    let mut reader = csv::Reader::from_path(&csv).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(str::to_owned).collect();
    assert_eq!(header[0], "t_rel_s");
    assert_eq!(header[1], "A speed m1 [rad/s]");
    assert_eq!(header[4], "B speed m1 [rad/s]");
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    let zero = rows.iter().find(|r| r[0].parse::<f64>().unwrap().abs() < 1e-9).unwrap();
    assert_eq!(&zero[1], &zero[4], "the same run at the same aligned time: {zero:?}");
    assert_eq!(&zero[2], &zero[5]);

    // Part of one run against another part of it: step 1 against step 2.
    let spec2 = format!("{}@step:2", a.display());
    let out = station().arg("compare").arg(&a).arg(&spec2).arg("--json").output().unwrap();
    let v: Value = serde_json::from_slice(&ok(&out).stdout).unwrap();
    assert_eq!(v["runs"][1]["align"], "step:2");
    assert_eq!(v["runs"][1]["metrics"]["from_rad_s"], 4.0, "{v}");

    // Each run beside its prediction: the model fitted on these runs, driven with each run's
    // own gains; the CSV export keeps no gains, so its run is named with why it has none.
    let (code, v, stderr) = compare_json(&["--predict"], &[&fitted, &b]);
    assert_eq!(code, Some(0), "{stderr}");
    let runs = v["runs"].as_array().unwrap();
    let (m, p) = (&runs[0]["metrics"], &runs[0]["prediction"]);
    assert!(p.is_object(), "{v}");
    let (mr, pr) = (m["rise_s"].as_f64().unwrap(), p["rise_s"].as_f64().unwrap());
    assert!((mr - pr).abs() <= 0.05, "the fitted first-order robot's rise predicted: {pr} against {mr}");
    assert!(runs[0]["prediction_model"]["fitted_on"].as_str().unwrap().contains("in-sample"), "{v}");
    assert!(runs[1]["prediction"].is_null());
    assert!(runs[1]["prediction_missing"].as_str().unwrap().contains("not the gains"), "{v}");
    let csv = d.join("predicted.csv");
    let out = station().arg("compare").args([&fitted, &b]).arg("--predict").arg("--csv").arg(&csv).output().unwrap();
    let text = String::from_utf8_lossy(&ok(&out).stdout).into_owned();
    assert!(text.contains("\nA'") && text.contains("predicted") && text.contains("not predicted"), "{text}");
    let header = std::fs::read_to_string(&csv).unwrap().lines().next().unwrap().to_owned();
    assert!(header.contains("A predicted speed m1 [rad/s]") && !header.contains("B predicted"), "{header}");

    // --report: the table in Markdown beside its figure, the PNG, the figure's samples as CSV.
    let report = d.join("report");
    let out =
        station().arg("compare").args([&fitted, &b]).arg("--predict").arg("--report").arg(&report).output().unwrap();
    ok(&out);
    let md = std::fs::read_to_string(report.join("compare.md")).unwrap();
    assert!(md.starts_with("# Runs compared at step:1 (motor 1)") && md.contains("](compare.png)"), "{md}");
    assert!(md.contains("Differences from A") && md.contains("\nA'"), "the table as printed: {md}");
    let png = std::fs::read(report.join("compare.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let mut reader = csv::Reader::from_path(report.join("compare.csv")).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(str::to_owned).collect();
    assert_eq!(header[..2], ["A t from the alignment [s]", "A speed m1 [rad/s]"]);
    let t: Vec<f64> = reader.records().filter_map(|r| r.unwrap()[0].parse().ok()).collect();
    assert!(t.first().unwrap() >= &-5.0 && t.last().unwrap() <= &15.0, "the first view's span");
    let _ = std::fs::remove_dir_all(d);
}

#[test]
fn a_run_without_the_event_or_unreadable_is_named_and_the_rest_compared() {
    let d = dir().join("bad");
    std::fs::create_dir_all(&d).unwrap();
    let a = d.join("a.mcap");
    step_response(&a, "none");
    let foreign = d.join("photo.mcap");
    std::fs::write(&foreign, b"\x89PNG\r\n\x1a\n not a recording at all").unwrap();
    let missing = d.join("gone.csv");
    let (code, v, _) = compare_json(&[], &[&a, &foreign, &missing]);
    assert_eq!(code, Some(1), "a file not compared is an exit code, not silence");
    assert_eq!(v["runs"].as_array().unwrap().len(), 1);
    let unreadable = v["unreadable"].as_array().unwrap();
    assert_eq!(unreadable.len(), 2, "{v}");
    for u in unreadable {
        let reason = u["reason"].as_str().unwrap();
        assert!(!reason.is_empty() && !reason.contains('\n'), "{u}");
    }
    // Step 9 of a plan with five: named with how many it has.
    let (code, v, _) = compare_json(&["--align", "step:9"], &[&a]);
    assert_eq!(code, Some(0));
    assert_eq!(v["runs"][0]["missing"], "it has 5 reference change(s) on this motor, not 9");
    // A bad alignment or motor: one sentence, before anything is read.
    for (args, says) in [
        (["--align", "lap:x"], "N must be a whole number"),
        (["--motor", "both"], "not both"),
        (["--align", "wobble"], "not an alignment"),
    ] {
        let out = station().arg("compare").arg(&a).args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(says), "{err}");
    }
    let _ = std::fs::remove_dir_all(d);
}
