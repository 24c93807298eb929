//! `groundstation experiment` as a user runs it: on the built-in robot with the analysis, over a
//! pty against the real `firmware-shim` (v2 and v1), and killed mid-step to prove the robot's
//! watchdog stops the motor on its own.

use std::process::{Command, Stdio};
use std::time::Duration;

use e2e_tests::{binary, experiment_ok, kill_after, shim_on_pty, watchdog_stop};
use protocol::{Downlink, Motor, Status, Uplink};
use station::link::{Event, Inbound};
use station::record::read::{read_messages, to_inbound};

fn station() -> Command {
    Command::new(binary("groundstation", "groundstation"))
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("gs-experiment-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("run.mcap")
}

/// The acceptance run: the `lab` plan on the simulated lab robot recovers its dead
/// zone, ceiling and ripple on both motors within ±15 %, each interval holding the preset.
#[test]
fn the_lab_plan_recovers_the_presets_dead_zone_ceiling_and_ripple() {
    let out = tmp("lab");
    let run = station()
        .args(["experiment", "--sim", "--plan", "lab", "--motor", "both", "--analyze", "--json", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let (m1, m2) = (model::robot::LAB_MOTOR_1, model::robot::LAB_MOTOR_2);
    let presets = [
        // (effect, parameter, [motor 1, motor 2]) of model::RobotConfig::lab.
        ("dead_zone", "breakaway_v", [m1.breakaway_v, m2.breakaway_v]),
        ("saturation", "max_speed_rad_s", [m1.max_speed_rad_s, m2.max_speed_rad_s]),
        ("speed_ripple", "amplitude_rad_s", [m1.ripple_amplitude_rad_s, m2.ripple_amplitude_rad_s]),
    ];
    let findings = report["findings"].as_array().unwrap();
    for (effect, param, truth) in presets {
        for motor in [1, 2] {
            let f = findings
                .iter()
                .find(|f| f["effect"] == effect && f["motor"] == motor)
                .unwrap_or_else(|| panic!("motor {motor}: no {effect} in {findings:#?}"));
            let value = f["parameters"][param].as_f64().unwrap();
            let [lo, hi] = [0, 1].map(|i| f["intervals"][param][i].as_f64().unwrap());
            let want = truth[motor - 1];
            assert!((value / want - 1.0).abs() <= 0.15, "motor {motor} {param}: {value} vs {want}");
            assert!(lo <= want && want <= hi, "motor {motor} {param}: ({lo}, {hi}) misses {want}");
        }
    }
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("staircase forward") && stderr.contains("0 V and the references before it were confirmed"));
    let _ = std::fs::remove_dir_all(out.parent().unwrap());
}

#[test]
fn a_v1_robot_is_refused_with_exit_code_2_and_nothing_is_sent() {
    let (_shim, path) = shim_on_pty(&["--protocol", "1"]);
    let out = tmp("v1");
    let run = station().args(["experiment", "--port", &path, "--plan", "ramp", "--out"]).arg(&out).output().unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("speaks protocol v1") && stderr.contains("nothing was sent"), "{stderr}");
    assert!(!out.exists(), "no recording of an experiment that never started");
    // The legacy stream too.
    let (_shim, path) = shim_on_pty(&["--legacy"]);
    let run = station().args(["experiment", "--port", &path, "--plan", "ramp", "--out"]).arg(&out).output().unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("course firmware") && stderr.contains("cannot run experiments"), "{stderr}");
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(out.parent().unwrap());
}

/// Over a pty: every SetVoltage goes out as a v2 frame (tag 6), and the robot's samples apply
/// each acknowledged voltage within one control tick.
#[test]
fn over_a_pty_the_samples_follow_the_plan_within_one_tick() {
    let (_shim, path) = shim_on_pty(&["--seed", "4"]);
    let out = tmp("pty");
    experiment_ok(&path, "ramp", "left", "3", &out);
    let messages = read_messages(&out).unwrap();
    assert!(messages.complete);
    let raw_downlinks: Vec<&[u8]> =
        messages.messages.iter().filter(|m| m.topic == "/raw/downlink").map(|m| m.data.as_slice()).collect();
    let events: Vec<Inbound> = messages.messages.iter().filter_map(to_inbound).collect();
    let mut sent = std::collections::HashMap::new();
    for e in &events {
        if let Event::Downlink(msg @ Downlink::SetVoltage { seq, motor: Motor::Left, voltage_v }) = &e.event {
            sent.insert(*seq, *voltage_v);
            // The exact bytes: tag 6, seq, motor 0, the f32, then the CRC.
            let mut body = [0u8; protocol::MAX_BODY_LEN];
            let n = protocol::encode_body(msg, &mut body).unwrap();
            assert_eq!(body[0], 6);
            assert!(raw_downlinks.contains(&&body[..n]), "the recorded raw frame is the v2 encoding");
        }
    }
    assert!(sent.len() >= 40, "3 s of a ramp at 20 updates/s: {}", sent.len());
    // After each Ok ack the next samples carry the voltage (the one right after may still be the
    // previous tick's).
    let mut checked = 0;
    for (i, e) in events.iter().enumerate() {
        let Event::Uplink(Uplink::Ack { seq, status: Status::Ok }) = &e.event else { continue };
        let Some(&v) = sent.get(seq) else { continue };
        let samples: Vec<f32> = events[i..]
            .iter()
            .filter_map(|e| match &e.event {
                Event::Uplink(Uplink::Sample(s)) => Some(s.voltage_v[0]),
                _ => None,
            })
            .take(2)
            .collect();
        if samples.len() == 2 {
            assert!(samples.contains(&v), "seq {seq}: {v} V not applied by the next tick: {samples:?}");
            checked += 1;
        }
    }
    assert!(checked >= 40, "{checked}");
    let _ = std::fs::remove_dir_all(out.parent().unwrap());
}

/// SIGKILL the station in the middle of an open-loop step: the robot's own samples show 0 V
/// within 500 ms (50 ticks) of the last frame it received.
#[test]
fn a_killed_station_leaves_the_watchdog_to_stop_the_motor() {
    let (_shim, path) = shim_on_pty(&["--seed", "5"]);
    let out = tmp("kill");
    // Into the first step (0.25 V from 0 s, 2.5 s long); then SIGKILL: no goodbye of any kind.
    kill_after(
        station().args(["experiment", "--port", &path, "--plan", "staircase", "--motor", "right", "--out"]).arg(&out),
        Duration::from_millis(1500),
    );
    let (msgs, stop) = watchdog_stop(&path, 1);
    // The last frame the robot got is at its last Ack, or (if the station read that Ack before
    // it died) before the first byte read here: either way at most 50 ticks before the stop.
    let from = msgs[..stop].iter().rposition(|m| matches!(m, Uplink::Ack { .. })).unwrap_or(0);
    let driven = msgs[from..stop].iter().filter(|m| matches!(m, Uplink::Sample(_))).count();
    assert!(driven <= 50, "{driven} samples between the last frame and the stop");
    assert!(msgs[stop..].iter().any(|m| matches!(m, Uplink::Mode { open_loop: [false, true] })));
    let _ = std::fs::remove_dir_all(out.parent().unwrap());
}

/// Ctrl-C (SIGINT) in the middle of a plan: 0 V and references 0 are sent and confirmed
/// before the command exits, the file is finished, and it carries the plan.
#[test]
fn ctrl_c_ends_the_plan_safely_and_the_file_holds_the_plan() {
    let out = tmp("sigint");
    let child = station()
        .args(["experiment", "--sim", "--realtime", "--plan", "ramp", "--motor", "left", "--out"])
        .arg(&out)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(2000));
    let pid = child.id().to_string();
    assert!(Command::new("kill").args(["-INT", &pid]).status().unwrap().success());
    let done = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert_eq!(done.status.code(), Some(1), "stopped early: {stderr}");
    assert!(stderr.contains("stopped (aborted); 0 V and references 0 were confirmed"), "{stderr}");
    let messages = read_messages(&out).unwrap();
    assert!(messages.complete);
    let zero = messages.messages.iter().filter_map(to_inbound).any(|e| {
        matches!(e.event, Event::Downlink(Downlink::SetVoltage { motor: Motor::Left, voltage_v, .. }) if voltage_v == 0.0)
    });
    assert!(zero, "0 V was sent");
    // The plan is in the file's metadata (MCAP keeps metadata records outside the chunks).
    let bytes = std::fs::read(&out).unwrap();
    assert!(bytes.windows(16).any(|w| w == b"ramp forward@0.0"), "the experiment metadata");
    let _ = std::fs::remove_dir_all(out.parent().unwrap());
}
