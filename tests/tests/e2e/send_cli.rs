//! `groundstation send` as a script would use it, against the `firmware-shim` binary on a pty.

use std::process::Command;

use e2e_tests::{binary, shim_on_pty};
use serde_json::Value;

fn send(args: &[&str]) -> (i32, Vec<Value>, String) {
    let out = Command::new(binary("groundstation", "groundstation")).arg("send").args(args).output().unwrap();
    let lines = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not JSON: {l}: {e}")))
        .collect();
    (out.status.code().unwrap_or(-1), lines, String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn send_prints_each_ack_and_the_read_back_as_json() {
    let (_shim, path) = shim_on_pty(&[]);
    let (code, lines, stderr) = send(&[
        "--port",
        &path,
        "--json",
        "--key",
        "1",
        "--key",
        "2",
        "--key",
        "B",
        "--gains",
        "both=2.5,4",
        "--reference",
        "right=-3.5",
        "--anti-windup",
        "off",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let events: Vec<&str> = lines.iter().map(|l| l["event"].as_str().unwrap()).collect();
    assert_eq!(events, ["hello", "gate", "gate", "ack", "ack", "ack", "ack", "ack", "ack", "params"]);
    // The gate judged the gains for each wheel before anything went, and let them pass.
    for (g, motor) in lines[1..3].iter().zip([1, 2]) {
        assert_eq!(g["decision"], "sent", "{g}");
        assert_eq!(g["check"]["motor"], motor, "{g}");
        assert_eq!(g["check"]["model"]["kind"], "built_in", "{g}");
        assert!(g["check"]["margins"]["phase_margin_deg"].as_f64().unwrap() > 30.0, "{g}");
    }
    // The writes went out in command-line order, each with a fresh seq.
    let kinds: Vec<&str> = lines[3..9].iter().map(|l| l["command"]["type"].as_str().unwrap()).collect();
    assert_eq!(kinds, ["key", "key", "key", "gains", "reference", "anti_windup"]);
    let seqs: Vec<u64> = lines[3..9].iter().map(|l| l["seq"].as_u64().unwrap()).collect();
    assert_eq!(seqs, [1, 2, 3, 4, 5, 6]);
    let p = &lines[9];
    assert_eq!(p["reference_rad_s"], serde_json::json!([12.0, -3.5]));
    assert_eq!(p["kp"], serde_json::json!([2.5, 2.5]));
    assert_eq!(p["ki"], serde_json::json!([4.0, 4.0]));
    assert_eq!(p["anti_windup"], Value::Bool(false));
}

#[test]
fn send_exits_non_zero_when_a_write_fails() {
    let (_shim, path) = shim_on_pty(&[]);
    // 25 on the keypad: only the robot knows to refuse it.
    let (code, lines, _) = send(&["--port", &path, "--json", "--key", "2", "--key", "5", "--key", "#"]);
    assert_eq!(code, 1);
    let failed: Vec<_> = lines.iter().filter(|l| l["event"] == "failed").collect();
    assert_eq!(failed.len(), 1);
    assert!(failed[0]["reason"].as_str().unwrap().contains("out of range"));
    assert_eq!(lines.last().unwrap()["reference_rad_s"], serde_json::json!([0.0, 0.0]));

    // Out of the firmware's limits: refused before connecting, nothing sent.
    let (code, lines, stderr) = send(&["--port", &path, "--gains", "left=51,1"]);
    assert_eq!(code, 2);
    assert!(lines.is_empty());
    assert!(stderr.contains("nothing was sent"), "{stderr}");

    // A port that does not exist: a clear error, no panic.
    let (code, _, stderr) = send(&["--port", "/dev/does-not-exist", "--key", "1"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("cannot open"), "{stderr}");
    assert!(stderr.contains("/dev/does-not-exist"), "the error names the port it tried: {stderr}");
    assert!(stderr.contains("ports present") || stderr.contains("no serial ports"), "and what exists: {stderr}");
    assert_eq!(stderr.lines().count(), 1, "said once: {stderr}");
}

/// Gains past the gate's limits are not sent, in one sentence that names the margin and the
/// limit; `--force` sends them, said as forced; `--gate` sets the limits.
#[test]
fn the_gate_refuses_gains_without_margin_and_force_sends_them() {
    let (_shim, path) = shim_on_pty(&[]);
    // Twice the lab's kp on motor 1: about 4° of phase margin on the built-in robot.
    let (code, lines, stderr) = send(&["--port", &path, "--json", "--gains", "left=8,10", "--reference", "left=5"]);
    assert_eq!(code, 2, "{stderr}");
    let events: Vec<&str> = lines.iter().map(|l| l["event"].as_str().unwrap()).collect();
    assert_eq!(events, ["hello", "gate"], "nothing of the batch went: {lines:?}");
    assert_eq!(lines[1]["decision"], "refused");
    assert!(stderr.contains("the phase margin would be") && stderr.contains("the limit is 30°"), "{stderr}");
    assert!(stderr.contains("nothing was sent") && stderr.contains("--force"), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "said once: {stderr}");

    let (code, lines, stderr) = send(&["--port", &path, "--json", "--force", "--gains", "left=8,10"]);
    assert_eq!(code, 0, "{stderr}");
    let gate = lines.iter().find(|l| l["event"] == "gate").expect("the gate's judgement");
    assert_eq!(gate["decision"], "forced", "{gate}");
    assert!(gate["sentence"].as_str().unwrap().contains("sent anyway"), "{gate}");
    assert_eq!(lines.last().unwrap()["kp"][0], serde_json::json!(8.0), "the robot took them");

    // A looser limit lets them through unforced.
    let (code, lines, stderr) =
        send(&["--port", &path, "--json", "--gate", "phase_margin_deg=2,gain_margin_db=0.1", "--gains", "left=8,10"]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(lines.iter().find(|l| l["event"] == "gate").unwrap()["decision"], "sent");
    let (code, _, stderr) = send(&["--port", &path, "--gate", "pm=3", "--gains", "left=8,10"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("not a gate limit"), "{stderr}");
}

#[test]
fn send_starts_the_line_follower_and_prints_its_read_back() {
    let (_shim, path) = shim_on_pty(&["--track", "oval"]);
    let (code, lines, stderr) =
        send(&["--port", &path, "--json", "--line-follow", "on", "--base-speed", "6", "--line-k", "7.2"]);
    assert_eq!(code, 0, "{stderr}");
    let events: Vec<&str> = lines.iter().map(|l| l["event"].as_str().unwrap()).collect();
    assert_eq!(events, ["hello", "ack", "params", "line_params"]);
    assert_eq!(lines[1]["command"]["type"], "line_follow");
    let l = &lines[3];
    assert_eq!(l["following"], Value::Bool(true));
    assert_eq!(l["base_speed_rad_s"], serde_json::json!(6.0));
    assert!((l["k"].as_f64().unwrap() - 7.2).abs() < 1e-6);
    // A base speed beyond the firmware's 20 rad/s: refused before connecting.
    let (code, _, stderr) = send(&["--port", &path, "--line-follow", "on", "--base-speed", "25"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("line follower's limits"), "{stderr}");
}

#[test]
fn a_v2_robot_refuses_the_line_follower_before_anything_is_sent() {
    let (_shim, path) = shim_on_pty(&["--protocol", "2"]);
    let (code, lines, stderr) = send(&["--port", &path, "--json", "--line-follow", "on"]);
    assert_eq!(code, 1, "{stderr}");
    let failed: Vec<_> = lines.iter().filter(|l| l["event"] == "failed").collect();
    assert_eq!(failed.len(), 1, "{lines:?}");
    let reason = failed[0]["reason"].as_str().unwrap();
    assert!(reason.contains("v3") || reason.contains("protocol"), "{reason}");
}
