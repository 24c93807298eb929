//! Recording from the `firmware-shim` binary over a pty, read back by an independent reader
//! (PyPI `mcap`); a recorder killed with SIGKILL; a corpus of mutated files.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use e2e_tests::{binary, shim_on_pty};
use serde_json::Value;

fn station() -> PathBuf {
    binary("groundstation", "groundstation")
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("gs-rec-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The PyPI reader's verdict on a file (see tests/python/check_recording.py).
fn python_check(file: &Path, indexed: bool) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("python/check_recording.py");
    let mut cmd = Command::new("python3");
    cmd.arg(script).arg(file);
    if indexed {
        cmd.arg("--indexed");
    }
    let out = cmd.output().expect("python3 runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "independent reader: {stdout} {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_str(stdout.trim()).unwrap()
}

fn run_info(file: &Path) -> (i32, Option<Value>, String) {
    let out = Command::new(station()).arg("info").arg("--json").arg(file).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let code = out.status.code().unwrap_or(-1);
    (code, serde_json::from_str(stdout.trim()).ok(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn a_recording_over_a_pty_holds_every_sample_the_robot_sent() {
    let (_shim, path) = shim_on_pty(&["--seed", "8"]);
    let file = tmp("pty.mcap");
    let status = Command::new(station())
        .args(["record", "--port", &path, "--out"])
        .arg(&file)
        .args(["--duration", "3"])
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let check = python_check(&file, true);
    assert_eq!(check["mismatches"], 0, "{check}");
    assert_eq!(check["seq_gaps"], 0, "{check}");
    let samples = check["samples"].as_u64().unwrap();
    assert!(samples >= 250, "{samples} samples in 3 s");
    assert_eq!(check["topics"]["/uplink/hello"], 1);
    // Every JSON message holds to the schema derived from its type (hello, sample, params, downlink at least).
    assert_eq!(check["schema_errors"], 0, "{check}");
    assert!(check["schemas"].as_u64().unwrap() >= 4, "{check}");
    assert!(check["topics"]["/downlink"].as_u64().unwrap() >= 1, "the Hello sent is recorded");
    let (code, info, _) = run_info(&file);
    assert_eq!(code, 0);
    let info = info.unwrap();
    assert_eq!(info["complete"], true);
    assert_eq!(info["samples"].as_u64().unwrap(), samples);
    assert_eq!(info["lost_samples"], 0);
    assert!((info["duration_s"].as_f64().unwrap() - 3.0).abs() < 0.5);

    // CSV export: one row per sample, the documented columns.
    let csv = tmp("pty.csv");
    assert!(
        Command::new(station())
            .arg("export")
            .arg(&file)
            .arg("--csv")
            .arg(&csv)
            .stderr(Stdio::null())
            .status()
            .unwrap()
            .success()
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t_s,seq,speed1_rad_s,speed2_rad_s,reference1_rad_s,reference2_rad_s,voltage1_v,voltage2_v,command1_v,command2_v"
    );
    assert_eq!(lines.count() as u64, samples);
}

#[test]
fn a_killed_recorder_loses_at_most_the_last_second() {
    let (_shim, path) = shim_on_pty(&["--seed", "9"]);
    let file = tmp("killed.mcap");
    let mut rec = Command::new(station())
        .args(["record", "--port", &path, "--out"])
        .arg(&file)
        .args(["--duration", "60"])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    std::thread::sleep(Duration::from_millis(3500));
    rec.kill().unwrap(); // SIGKILL: no chance to finish the file
    let ran_s = started.elapsed().as_secs_f64();
    rec.wait().unwrap();

    let (code, info, stderr) = run_info(&file);
    assert_eq!(code, 0, "{stderr}");
    let info = info.unwrap();
    assert_eq!(info["complete"], false);
    assert!(info["recovered_messages"].as_u64().unwrap() > 0);
    let samples = info["samples"].as_u64().unwrap() as f64;
    // Start-up (process, port, Hello) takes a few hundred ms; beyond that, at most 1 s is lost.
    assert!(samples >= (ran_s - 1.0 - 0.6) * 100.0, "{samples} samples kept of {ran_s:.1} s");
    // The replay recovers the same samples and says the file was cut short.
    let (store, note) = replay(&file).unwrap();
    assert_eq!(store.series.len() as f64, samples);
    assert!(note.as_deref().is_some_and(|n| n.contains("recovered")), "{note:?}");

    let clean = tmp("recovered.mcap");
    assert!(
        Command::new(station()).arg("recover").arg(&file).arg(&clean).stderr(Stdio::null()).status().unwrap().success()
    );
    let check = python_check(&clean, true);
    assert_eq!(check["mismatches"], 0, "{check}");
    assert_eq!(check["samples"].as_u64().unwrap() as f64, samples);
    let (_, again, _) = run_info(&clean);
    assert_eq!(again.unwrap()["complete"], true);
}

/// Replays `file` the way the window does (the replay thread, `Store::ingest`) to its end:
/// the store and the replay's note, or why it could not open.
fn replay(file: &Path) -> Result<(station::store::Store, Option<String>), String> {
    use station::link::{Event, Inbound, Lifecycle};
    let link = station::record::replay::open(file, std::sync::Arc::new(|| {})).unwrap();
    let mut store = station::store::Store::new();
    loop {
        match link.recv_timeout(Duration::from_secs(10)) {
            Some(Inbound { event: Event::Link(Lifecycle::OpenFailed { reason }), .. }) => return Err(reason),
            Some(Inbound { event: Event::Link(Lifecycle::ReplayLoaded { note }), .. }) => return Ok((store, note)),
            Some(e) => store.ingest(e),
            None => panic!("the replay of {} ended without saying so (a panic in its thread?)", file.display()),
        }
    }
}

/// A tiny deterministic generator for the corpus.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        self.0 >> 33
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

#[test]
fn mutated_files_give_an_error_or_a_partial_recovery_never_a_crash() {
    let file = tmp("corpus-source.mcap");
    let ok = Command::new(station())
        .args(["record", "--sim", "--no-demo", "--out"])
        .arg(&file)
        .args(["--duration", "1.5"])
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(ok.success());
    let original = std::fs::read(&file).unwrap();
    let mut rng = Lcg(0x5eed);
    let mut outcomes = [0usize; 2]; // [clean error, read (maybe partially)]
    for i in 0..120 {
        let mut bytes = original.clone();
        match i % 4 {
            0 => {
                for _ in 0..1 + rng.below(8) {
                    let at = rng.below(bytes.len());
                    bytes[at] ^= 1 << rng.below(8);
                }
            }
            1 => bytes.truncate(rng.below(bytes.len())),
            // Absurd lengths: 0xFF over a length field somewhere (record headers are 1+8 bytes).
            2 => {
                let at = rng.below(bytes.len().saturating_sub(8));
                bytes[at..at + 8].copy_from_slice(&[0xff; 8]);
            }
            _ => {
                let at = 8 + rng.below(bytes.len() - 16);
                let len = 1 + rng.below(64);
                let junk: Vec<u8> = (0..len).map(|_| rng.next() as u8).collect();
                bytes.splice(at..at, junk);
            }
        }
        let mutated = tmp(&format!("mutated-{i}.mcap"));
        std::fs::write(&mutated, &bytes).unwrap();
        let (code, json, stderr) = run_info(&mutated);
        assert!(code == 0 || code == 2, "mutation {i}: exit {code} (a panic is 101, an abort a signal): {stderr}");
        if code == 0 {
            assert!(json.is_some(), "mutation {i}: exit 0 must print the summary");
            outcomes[1] += 1;
        } else {
            assert!(stderr.starts_with("groundstation: "), "mutation {i}: a clear error, got {stderr}");
            outcomes[0] += 1;
        }
        // The window's replay survives the same file: it opens it or says why, never panics.
        match replay(&mutated) {
            Ok((store, _)) if code == 0 => {
                let samples = json.as_ref().and_then(|j| j["samples"].as_u64()).unwrap_or(0);
                // A damaged message can still be whole to MCAP yet not parse: replay skips it.
                assert!(store.series.len() as u64 <= samples, "mutation {i}: replay shows no sample info lacks");
            }
            Ok(_) => {}
            Err(reason) => assert!(!reason.is_empty()),
        }
        let _ = std::fs::remove_file(&mutated);
    }
    assert!(outcomes[1] > 0, "most damage still leaves something to recover: {outcomes:?}");
}

#[test]
fn gui_replay_of_a_missing_file_says_so_before_opening_a_window() {
    let out = Command::new(station()).args(["gui", "--replay", "/nonexistent/run.mcap"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("cannot replay /nonexistent/run.mcap: no such file"), "{stderr}");
}

/// A recording started long after the robot said Hello (as the window's REC does) opens with
/// what is in force: the Hello, the gains just set and the mode, before its first sample, as
/// the PyPI reader reads the file.
#[test]
fn a_recording_started_mid_session_opens_with_the_settings_in_force() {
    use station::link::{LinkConfig, Source};
    use station::session::Session;
    let (_shim, port) = shim_on_pty(&["--seed", "3"]);
    let mut s = Session::new(std::sync::Arc::new(|| {}));
    let source = Source::Serial { path: port, baud: 115_200 };
    let pace = s.connect_for_run(LinkConfig { source, legacy: None }, true).unwrap();
    s.wait_for_robot(pace, Duration::from_secs(5));
    let gains = protocol::Command::SetGains { motor: protocol::Motor::Left, kp: 2.5, ki: 7.0 };
    let answers = s.send_and_await(&[gains], Duration::from_secs(3), |s| s.pump(pace));
    assert!(answers.done(), "{answers:?}");
    let settle = Instant::now();
    while settle.elapsed() < Duration::from_millis(500) {
        s.pump(pace);
    }
    let file = tmp("mid-session.mcap");
    s.start_recording_to(&file);
    let rec = Instant::now();
    while rec.elapsed() < Duration::from_secs(1) {
        s.pump(pace);
    }
    s.stop_recording();
    s.close();
    let script = r#"
import json, sys
from mcap.reader import make_reader
first = {}
order = []
with open(sys.argv[1], "rb") as f:
    for _s, ch, m in make_reader(f).iter_messages(log_time_order=True):
        if ch.topic not in first:
            first[ch.topic] = json.loads(m.data) if ch.message_encoding == "json" else None
            order.append(ch.topic)
print(json.dumps({"order": order, "first": first}))
"#;
    let out = Command::new("python3").arg("-c").arg(script).arg(&file).output().expect("python3 runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let order: Vec<&str> = v["order"].as_array().unwrap().iter().filter_map(Value::as_str).collect();
    let at = |topic: &str| order.iter().position(|t| *t == topic);
    let sample = at("/uplink/sample").expect("samples recorded");
    for topic in ["/uplink/hello", "/uplink/params", "/uplink/mode"] {
        assert!(at(topic).is_some_and(|k| k < sample), "{topic} before the first sample: {order:?}");
    }
    let params = &v["first"]["/uplink/params"];
    assert!((params["kp"][0].as_f64().unwrap() - 2.5).abs() < 1e-6, "{params}");
    assert!((params["ki"][0].as_f64().unwrap() - 7.0).abs() < 1e-6, "{params}");
    assert!(v["first"]["/uplink/hello"]["firmware"].as_str().is_some_and(|f| !f.is_empty()), "{v}");
}

/// `record --sim --fast --duration SECS` into the scratch folder's `name`.
fn fast_recording(name: &str, secs: u32) -> PathBuf {
    let out = tmp(name);
    let rec = Command::new(station())
        .args(["record", "--sim", "--fast", "--duration", &secs.to_string(), "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(rec.status.success(), "{}", String::from_utf8_lossy(&rec.stderr));
    out
}

/// `record --sim --fast`: the built-in robot as fast as it computes, its demo script playing
/// on the robot's ticks, and the file stamped with the robot's clock, so it reads as the ten
/// seconds it was (to `info`), every sample intact (the PyPI reader).
#[test]
fn a_fast_recording_plays_the_demo_and_reads_as_the_run_it_was() {
    let out = fast_recording("fast-demo.mcap", 10);
    let (code, info, stderr) = run_info(&out);
    assert_eq!(code, 0, "{stderr}");
    let info = info.unwrap();
    let duration = info["duration_s"].as_f64().unwrap();
    assert!((duration - 10.0).abs() < 0.1, "a 10 s run read as {duration} s");
    let params = info["topics"]["/uplink/params"].as_u64().unwrap();
    assert!(params > 2, "the demo's keypad presses read back: {params} Params");
    let checked = python_check(&out, true);
    assert_eq!((checked["mismatches"].as_u64(), checked["seq_gaps"].as_u64()), (Some(0), Some(0)), "{checked}");
    let _ = std::fs::remove_file(&out);
}

/// A printing command whose reader stops early (`info … | head -1`) ends as `cat` would,
/// without a panic on the closed pipe.
#[test]
fn info_into_a_closed_pipe_ends_without_a_panic() {
    let out = fast_recording("pipe.mcap", 1);
    let mut child =
        Command::new(station()).arg("info").arg(&out).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    drop(child.stdout.take());
    let done = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    let _ = std::fs::remove_file(&out);
}
