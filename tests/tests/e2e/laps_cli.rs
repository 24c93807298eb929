//! `groundstation laps` on runs whose laps are known: a steady turn closes a circle every
//! period, and the whole run reads as the lab's Table 7 computes it.

use std::process::Command;

use e2e_tests::binary;
use serde_json::Value;

/// A CSV of `secs` at 100 Hz with the wheels at `w1`, `w2` rad/s (and 3 V on each motor).
fn csv(name: &str, secs: f64, w1: f64, w2: f64) -> std::path::PathBuf {
    let path = std::env::temp_dir().join(format!("gs-laps-{}-{name}.csv", std::process::id()));
    let mut text = String::from("t,w1,w2,u1,u2\n");
    for k in 0..(secs * 100.0) as usize {
        text.push_str(&format!("{},{w1},{w2},3,3\n", k as f64 * 0.01));
    }
    std::fs::write(&path, text).unwrap();
    path
}

fn laps_of(file: &std::path::Path) -> Value {
    let out =
        Command::new(binary("groundstation", "groundstation")).arg("laps").arg(file).arg("--json").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn a_steady_turn_gives_a_lap_a_period_and_the_whole_run_in_table_7s_form() {
    // Left 4, right 6 rad/s: a circle of radius 0.4125 m every 2π/(0.034·2/0.165) s.
    let period_s = std::f64::consts::TAU / (0.034 * 2.0 / 0.165);
    let file = csv("circle", 2.5 * period_s, 4.0, 6.0);
    let j = laps_of(&file);
    let run = &j["runs"][0];
    for key in [
        "file",
        "layout",
        "layout_note",
        "duration_s",
        "mean_wheel_speed_rad_s",
        "mean_speed_m_s",
        "distance_m",
        "odometry_distance_m",
    ] {
        assert!(run.get(key).is_some(), "{key} in {run}");
    }
    assert!((run["mean_wheel_speed_rad_s"].as_f64().unwrap() - 5.0).abs() < 1e-9);
    assert!((run["mean_speed_m_s"].as_f64().unwrap() - 0.17).abs() < 1e-9);
    let laps = run["laps"].as_array().unwrap();
    assert_eq!(laps.len(), 2, "{laps:?}");
    for l in laps {
        assert!((l["time_s"].as_f64().unwrap() - period_s).abs() <= 0.011, "within a tick: {l}");
        for key in [
            "lap",
            "start_s",
            "best",
            "distance_m",
            "odometry_distance_m",
            "line_lost",
            "line_lost_s",
            "yaw_error_rms",
            "clamped_s",
        ] {
            assert!(l.get(key).is_some(), "{key} in {l}");
        }
        assert_eq!(l["clamped_s"], 0.0, "3 V is off the clamp");
    }
    assert_eq!(laps.iter().filter(|l| l["best"] == true).count(), 1);

    // Straight ahead it never closes: the whole run alone.
    let straight = laps_of(&csv("straight", 10.0, 6.0, 6.0));
    assert!(straight["runs"][0]["laps"].as_array().unwrap().is_empty());
    assert!((straight["runs"][0]["distance_m"].as_f64().unwrap() - 0.034 * 6.0 * 9.99).abs() < 1e-6);
}

/// The lab's controller driven from the station: `record --fast --line-follow` on every
/// simulated track at the lab's base speed, then `laps` on the recording: laps timed from the
/// start line in the line byte, each with its line figures, and the file sound to the
/// independent reader, every message valid against its schema.
#[test]
fn the_station_starts_the_line_follower_and_times_laps_on_every_track() {
    let mut kept = Vec::new();
    for track in ["oval", "circuit-a", "circuit-b"] {
        let file = std::env::temp_dir().join(format!("gs-laps-{}-{track}.mcap", std::process::id()));
        let out = Command::new(binary("groundstation", "groundstation"))
            .args(["record", "--sim", "--track", track, "--fast", "--duration", "60", "--line-follow", "--out"])
            .arg(&file)
            .output()
            .unwrap();
        assert!(out.status.success(), "{track}: {}", String::from_utf8_lossy(&out.stderr));
        let j = laps_of(&file);
        let run = &j["runs"][0];
        assert_eq!(run["laps_from"], "start_line", "{track}: {run}");
        let laps = run["laps"].as_array().unwrap();
        assert!(laps.len() >= 2, "{track}: {} laps in 60 s", laps.len());
        assert_eq!(laps.iter().filter(|l| l["best"] == true).count(), 1);
        for l in laps {
            assert_eq!(l["line_lost"], 0, "{track}: {l}");
            assert!(l["yaw_error_rms"].as_f64().unwrap() > 0.0);
            assert!((l["odometry_distance_m"].as_f64().unwrap() - l["distance_m"].as_f64().unwrap()).abs() < 0.1);
        }
        assert!(run["effective_track"]["effective_m"].as_f64().is_some(), "{run}");
        let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("python/check_recording.py");
        let check = Command::new("python3").arg(script).arg(&file).output().unwrap();
        assert!(check.status.success(), "{track}: {}", String::from_utf8_lossy(&check.stdout));
        let v: Value = serde_json::from_slice(&check.stdout).unwrap();
        assert_eq!(v["schema_errors"], 0, "{v}");
        assert!(v["topics"]["/uplink/line"].as_u64().unwrap() > 5900, "{v}");
        kept.push((file, laps.clone()));
    }
    // Circuit A against circuit B, at each one's second lap: `laps`' own lap, side by side on
    // the distance from its start, and the difference of their times.
    let (a, b) = (&kept[1], &kept[2]);
    let out = Command::new(binary("groundstation", "groundstation"))
        .arg("compare")
        .args([&a.0, &b.0])
        .args(["--align", "lap:2", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let c: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!((c["align"]["kind"].as_str(), c["align"]["axis"].as_str()), (Some("lap"), Some("distance_m")));
    for (run, (_, laps)) in c["runs"].as_array().unwrap().iter().zip([a, b]) {
        assert_eq!(run["lap"]["source"], "start_line", "{run}");
        assert_eq!(run["lap"]["time_s"], laps[1]["time_s"], "the lap `laps` times: {run}");
        assert_eq!(run["lap"]["start_s"], laps[1]["start_s"]);
    }
    let d = c["differences"].as_array().unwrap().iter().find(|d| d["metric"] == "lap_time_s").unwrap().clone();
    let want = b.1[1]["time_s"].as_f64().unwrap() - a.1[1]["time_s"].as_f64().unwrap();
    assert!((d["value"].as_f64().unwrap() - want).abs() < 1e-9, "{d}");
    for (file, _) in kept {
        let _ = std::fs::remove_file(file);
    }
}
