#![allow(clippy::unwrap_used)] // test code: a panic is the failure report
//! `groundstation tune` on the built-in lab robot's own recordings: a lab experiment (for the
//! model) and the step-response plan (the steps to try the gains on).

use std::process::Command;

use e2e_tests::binary;

fn station() -> Command {
    Command::new(binary("groundstation", "groundstation"))
}

#[test]
fn tune_proposes_gains_that_meet_the_target_and_tries_them_on_the_recording() {
    let dir = std::env::temp_dir().join(format!("gs-tune-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (steps, lab) = (dir.join("steps.mcap"), dir.join("lab.mcap"));
    for (plan, out) in [("step-response", &steps), ("lab", &lab)] {
        let run = station().args(["experiment", "--sim", "--plan", plan, "--out"]).arg(out).output().unwrap();
        assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    }
    let out = station().args(["tune", "--json"]).arg(&steps).arg(&lab).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let motors = v["motors"].as_array().unwrap();
    assert_eq!(motors.len(), 2);
    for m in motors {
        let p = &m["proposed"];
        let (kp, ki) = (p["kp"].as_f64().unwrap(), p["ki"].as_f64().unwrap());
        assert!((0.0..=50.0).contains(&kp) && (0.0..=200.0).contains(&ki), "{p}");
        assert_eq!(p["predicted"]["settled"], true, "{p}");
        assert!(p["predicted"]["overshoot_percent"].as_f64().unwrap() <= 5.0, "{p}");
        // The gains in use are the recording's (the lab's), predicted too.
        let cur = &m["current"];
        assert!(cur["kp"] == 3.98 || cur["kp"] == 3.6, "{cur}");
        assert!(cur["predicted"]["iae"].as_f64().is_some());
        assert!(m["linear"]["predicted"].is_object() && m["linear_on_its_model"].is_object());
        assert!(m["terms"].as_array().unwrap().iter().any(|t| t == "dead_zone"), "{m}");
        // Try before send: every recorded step, and the model with the gains in use predicts
        // the recorded IAE within 20 % (the model is worth trusting for the proposal).
        let tried = m["try"].as_array().unwrap();
        assert_eq!(tried.len(), 5);
        for t in tried {
            let (rec, model) = (t["recorded"]["iae"].as_f64().unwrap(), t["current"]["iae"].as_f64().unwrap());
            assert!((model / rec - 1.0).abs() < 0.2, "{t}");
            assert!(t["proposed"]["iae"].as_f64().is_some());
        }
    }
    // A bad target says why.
    let out = station().args(["tune", "--target", "speed=3"]).arg(&steps).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a target key"));
    let _ = std::fs::remove_dir_all(dir);
}
