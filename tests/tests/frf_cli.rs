#![allow(clippy::unwrap_used)] // test code: a panic is the failure report
//! `groundstation frf` on a PRBS experiment of the built-in robot: the response, its
//! coherence, and the bandwidth and delay read off it, as JSON a script can take.

use std::process::Command;

use e2e_tests::binary;
use serde_json::Value;

fn station() -> Command {
    Command::new(binary("groundstation", "groundstation"))
}

#[test]
fn a_prbs_run_gives_a_coherent_response_with_its_bandwidth_and_delay() {
    let out = std::env::temp_dir().join(format!("gs-frf-{}.mcap", std::process::id()));
    let run = station()
        .args(["experiment", "--sim", "--seed", "3", "--plan", "prbs", "--motor", "1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let res = station().arg("frf").arg(&out).args(["--motor", "1", "--json"]).output().unwrap();
    assert!(res.status.success(), "{}", String::from_utf8_lossy(&res.stderr));
    let j: Value = serde_json::from_slice(&res.stdout).unwrap();
    let m = &j["motors"][0];
    assert_eq!(m["motor"], 1);
    assert!(m["warning"].is_null(), "an open-loop PRBS needs no closed-loop warning: {}", m["warning"]);
    let points = m["points"].as_array().unwrap();
    assert!(points.len() >= 20, "{}", points.len());
    for key in ["hz", "magnitude_db", "phase_deg", "coherence", "flagged"] {
        assert!(points[0].get(key).is_some(), "{key} in {}", points[0]);
    }
    let coherent = points.iter().filter(|p| p["hz"].as_f64().unwrap() < 3.0 && p["flagged"] == false).count();
    let below_3_hz = points.iter().filter(|p| p["hz"].as_f64().unwrap() < 3.0).count();
    assert!(coherent * 10 >= below_3_hz * 8, "the PRBS excites the motor below 3 Hz: {coherent}/{below_3_hz}");
    // The lab motor's corner (T ≈ 0.3–0.7 s) is near 0.2–0.6 Hz; the delay a few ticks.
    let bw = m["bandwidth_hz"].as_f64().unwrap();
    assert!((0.15..1.5).contains(&bw), "{bw}");
    let [lo, hi] = [m["bandwidth_interval_hz"][0].as_f64().unwrap(), m["bandwidth_interval_hz"][1].as_f64().unwrap()];
    assert!(lo <= bw && bw <= hi);
    let delay = m["delay_s"].as_f64().unwrap();
    assert!((0.0..0.2).contains(&delay), "{delay}");
    // The fitted models beside it, at the same frequencies: the extended one (simulated at
    // this run's amplitude) nearer the measurement than the linear baseline below 2 Hz.
    let (base, ext) = (m["models"]["baseline"].as_array().unwrap(), m["models"]["extended"].as_array().unwrap());
    assert_eq!(base.len(), points.len());
    assert_eq!(ext.len(), points.len());
    let miss = |model: &[Value]| -> f64 {
        points
            .iter()
            .zip(model)
            .filter(|(p, _)| p["hz"].as_f64().unwrap() < 2.0)
            .map(|(p, q)| (p["magnitude_db"].as_f64().unwrap() - q["magnitude_db"].as_f64().unwrap()).abs())
            .sum()
    };
    assert!(miss(ext) < miss(base), "extended {} against baseline {}", miss(ext), miss(base));

    // A run that holds one voltage excites nothing: said, not a table of noise.
    let still = std::env::temp_dir().join(format!("gs-frf-still-{}.csv", std::process::id()));
    let mut text = String::from("t,w1,w2,u1,u2\n");
    for k in 0..1000 {
        text.push_str(&format!("{},5,5,3,3\n", f64::from(k) * 0.01));
    }
    std::fs::write(&still, text).unwrap();
    let res = station().arg("frf").arg(&still).output().unwrap();
    assert!(!res.status.success());
    assert!(
        String::from_utf8_lossy(&res.stderr).contains("nothing excites"),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
}
