//! `groundstation steps` on recordings the station made: the step-response plan on the
//! built-in robot, its CSV export, and a file without references.

use std::process::Command;

use e2e_tests::binary;

fn station() -> Command {
    Command::new(binary("groundstation", "groundstation"))
}

#[test]
fn the_step_response_plan_measures_every_step_of_both_motors() {
    let dir = std::env::temp_dir().join(format!("gs-steps-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mcap = dir.join("steps.mcap");
    // The motors as the recordings show them, without the ripple, noise and encoder, so a step
    // can settle into one count. (`none`, the lab's Table 5 model, rings with the lab's gains.)
    let run = station()
        .args([
            "experiment",
            "--sim",
            "--effects",
            "dead_zone,saturation,unequal_motors",
            "--plan",
            "step-response",
            "--out",
        ])
        .arg(&mcap)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let out = station().args(["steps", "--json"]).arg(&mcap).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let steps = v["steps"].as_array().unwrap();
    // 0 → 4 → 8 → 0 → −8 → 0 on both motors (the plan's first level, 0, is no change).
    let want = [(0.0, 4.0), (4.0, 8.0), (8.0, 0.0), (0.0, -8.0), (-8.0, 0.0)];
    for motor in [1, 2] {
        let mine: Vec<&serde_json::Value> = steps.iter().filter(|s| s["motor"] == motor).collect();
        let pairs: Vec<(f64, f64)> =
            mine.iter().map(|s| (s["from_rad_s"].as_f64().unwrap(), s["to_rad_s"].as_f64().unwrap())).collect();
        assert_eq!(pairs, want, "motor {motor}");
        let up = mine[0];
        for key in [
            "t_s",
            "rise_s",
            "overshoot_percent",
            "settling_s",
            "settled",
            "steady_error_rad_s",
            "steady_sd_rad_s",
            "peak_voltage_v",
            "clamped_s",
            "peak_command_v",
            "iae",
        ] {
            assert!(up.get(key).is_some(), "{key} missing in {up}");
        }
        // The lab gains on the lab robot: a fast rise, settled within the 3 s hold.
        let rise = up["rise_s"].as_f64().unwrap();
        assert!(rise > 0.02 && rise < 1.0, "{up}");
        assert_eq!(up["settled"], true, "{up}");
        assert!(up["steady_error_rad_s"].as_f64().unwrap().abs() < 0.2, "{up}");
        assert!(up["peak_command_v"].as_f64().unwrap().abs() >= up["peak_voltage_v"].as_f64().unwrap().abs() - 1e-6);
        assert!(up["iae"].as_f64().unwrap() > 0.0);
    }
    // The same through its CSV export (no PI command column: null, not a made-up number).
    let csv = dir.join("steps.csv");
    assert!(station().arg("export").arg(&mcap).arg("--csv").arg(&csv).status().unwrap().success());
    let out = station().args(["steps", "--json"]).arg(&csv).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["steps"].as_array().unwrap().len(), 10);
    // A CSV without references: one sentence naming the file, exit code 2.
    let bare = dir.join("bare.csv");
    let mut text = String::from("t,w1,w2,u1,u2\n");
    for k in 0..100 {
        text.push_str(&format!("{},0,0,0,0\n", f64::from(k) * 0.01));
    }
    std::fs::write(&bare, text).unwrap();
    let out = station().arg("steps").arg(&bare).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("bare.csv") && err.contains("no reference column"), "{err}");
    // Motor 1's eccentric wheel wobbles ±0.25 rad/s: at 8 rad/s (1.3 revolutions a second,
    // too fast for the PI to follow) it leaves the ±1-count band, so the step never settles by
    // that definition, and the steady sd shows it. (At 4 rad/s the PI holds the ripple down.)
    let lab = dir.join("lab.mcap");
    let run = station().args(["experiment", "--sim", "--plan", "step-response", "--out"]).arg(&lab).output().unwrap();
    assert!(run.status.success());
    let out = station().args(["steps", "--json"]).arg(&lab).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let steps = v["steps"].as_array().unwrap();
    let up = steps.iter().find(|s| s["motor"] == 1 && s["from_rad_s"] == 4.0 && s["to_rad_s"] == 8.0).unwrap();
    assert_eq!(up["settled"], false, "{up}");
    assert!(up["settling_s"].is_null());
    let sd = up["steady_sd_rad_s"].as_f64().unwrap();
    assert!(sd > 0.05 && sd < 0.4, "{up}");
    let _ = std::fs::remove_dir_all(dir);
}
