//! `groundstation runs` on a folder the station recorded into: a simulated experiment, its CSV
//! export, a damaged file and a foreign one; the index kept, reused, and lost without loss.

use std::path::PathBuf;
use std::process::{Command, Output};

use e2e_tests::binary;
use serde_json::Value;

fn station() -> Command {
    Command::new(binary("groundstation", "groundstation"))
}

fn folder() -> PathBuf {
    let d = std::env::temp_dir().join(format!("gs-runs-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ok(out: Output) -> Output {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    out
}

fn runs_json(dir: &std::path::Path) -> Value {
    let out = ok(station().arg("runs").arg(dir).arg("--json").output().unwrap());
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn runs_lists_a_folder_of_recordings_and_keeps_an_index_that_is_never_the_only_copy() {
    let dir = folder();
    let mcap = dir.join("step.mcap");
    ok(station()
        .args(["experiment", "--sim", "--plan", "step-response", "--motor", "2", "--out"])
        .arg(&mcap)
        .output()
        .unwrap());
    ok(station().arg("export").arg(&mcap).arg("--csv").arg(dir.join("step.csv")).output().unwrap());
    std::fs::write(dir.join("broken.mcap"), b"\x89MCAP0\r\n and then nothing").unwrap();
    std::fs::write(dir.join("notes.txt"), "not a run").unwrap();

    let v = runs_json(&dir);
    let runs = v["runs"].as_array().unwrap();
    let names: Vec<&str> = runs.iter().map(|r| r["file"].as_str().unwrap()).collect();
    assert_eq!(names, ["broken.mcap", "step.csv", "step.mcap"], "{v}");
    let step = &runs[2];
    assert_eq!(step["format"], "mcap");
    assert_eq!(step["source"], "simulated", "{step}");
    assert_eq!(step["plan"], "step-response", "{step}");
    assert_eq!(step["plan_motor"], "right", "motor 2 is the right wheel: {step}");
    assert!(step["firmware"].as_str().is_some_and(|f| !f.is_empty()), "{step}");
    assert!(step["protocol"].as_u64().is_some_and(|p| p >= 4), "{step}");
    assert!(step["start"].as_str().is_some_and(|s| s.starts_with("20")), "{step}");
    assert!(step["duration_s"].as_f64().unwrap() > 3.0, "{step}");
    assert!(step["gains"]["kp"][1].as_f64().is_some(), "{step}");
    let csv = &runs[1];
    assert_eq!(csv["source"], "imported", "{csv}");
    assert!((csv["duration_s"].as_f64().unwrap() - step["duration_s"].as_f64().unwrap()).abs() < 0.1, "{v}");
    assert!(runs[0]["unreadable"].as_str().is_some_and(|w| !w.is_empty()), "{v}");
    assert_eq!(v["index"]["read_again"], 3, "{v}");

    // The second listing reads nothing again; deleting the index loses nothing.
    let again = runs_json(&dir);
    assert_eq!(again["index"]["reused"], 3, "{again}");
    assert_eq!(again["runs"], v["runs"]);
    std::fs::remove_file(dir.join(".groundstation-runs.json")).unwrap();
    let rebuilt = runs_json(&dir);
    assert_eq!(rebuilt["runs"], v["runs"]);
    assert_eq!(rebuilt["index"]["read_again"], 3, "{rebuilt}");

    // The table names each run on a line of its own, and the damaged one with why.
    let table = ok(station().arg("runs").arg(&dir).output().unwrap());
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(text.lines().any(|l| l.starts_with("broken.mcap") && l.contains("not readable")), "{text}");
    assert!(text.lines().any(|l| l.starts_with("step.mcap") && l.contains("step-response")), "{text}");
}

#[test]
fn runs_of_a_missing_folder_is_one_sentence_and_exit_2() {
    let out = station().arg("runs").arg("/nonexistent/recordings").output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("/nonexistent/recordings") && err.contains("not a folder"), "{err}");
}
