//! Excitation generated on the robot (protocol v4), end to end: `groundstation experiment`
//! against the real `firmware-shim` over a pty, a v2 or v3 robot that gets the laptop's levels
//! and is told so, the watchdog stopping a robot-side chirp when the station is killed, and
//! the frequency response such a run measures.

use std::process::Command;
use std::time::Duration;

use e2e_tests::{binary, experiment_ok, kill_after, shim_on_pty, watchdog_stop};
use firmware_shim::excite::{Exciter, chirp_at};
use protocol::{Downlink, Motor, Uplink, Waveform};
use station::link::{Event, Inbound};
use station::record::read::{read_messages, to_inbound};

fn station() -> Command {
    Command::new(binary("groundstation", "groundstation"))
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("gs-excite-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("run.mcap")
}

fn events(path: &std::path::Path) -> Vec<Inbound> {
    let messages = read_messages(path).unwrap();
    assert!(messages.complete);
    messages.messages.iter().filter_map(to_inbound).collect()
}

/// The robot computes the chirp: one `Excite` goes out for the forward sweep, and every tick
/// the robot applies exactly the generator's value, reports the sweep's frequency and the
/// tick, all read back from the recording of real bytes over a pty.
#[test]
fn a_v4_robot_generates_the_chirp_itself_every_tick() {
    let (_shim, path) = shim_on_pty(&["--seed", "6"]);
    let out = tmp("v4");
    let stderr = experiment_ok(&path, "chirp", "left", "5", &out);
    assert!(stderr.contains("robot-side chirp: the robot generates it itself (protocol v4)"), "{stderr}");
    let events = events(&out);
    let excites: Vec<protocol::Excitation> = events
        .iter()
        .filter_map(|e| match e.event {
            Event::Downlink(Downlink::Excite { motor: Motor::Left, excitation, .. }) => Some(excitation),
            _ => None,
        })
        .collect();
    assert_eq!(excites.len(), 1, "one command for the whole sweep");
    let excitation = excites[0];
    let Waveform::Chirp { f0_hz, f1_hz, duration_s } = excitation.waveform else { panic!("{excitation:?}") };
    let levels = events.iter().filter(|e| matches!(e.event, Event::Downlink(Downlink::SetVoltage { .. }))).count();
    assert!(levels <= 3, "no laptop-side levels: {levels}");

    let mut voltage_by_seq = std::collections::HashMap::new();
    for e in &events {
        if let Event::Uplink(Uplink::Sample(s)) = &e.event {
            voltage_by_seq.insert(s.seq, s.voltage_v[0]);
        }
    }
    let mut want = Exciter::new(excitation);
    let ticks: Vec<protocol::ExciteSample> = events
        .iter()
        .filter_map(|e| match &e.event {
            Event::Uplink(Uplink::Excite(x)) => Some(*x),
            _ => None,
        })
        .collect();
    assert!(ticks.len() >= 350, "about 4 s of the sweep reported tick by tick: {}", ticks.len());
    for (k, x) in ticks.iter().enumerate() {
        assert_eq!((x.active, x.tick[0]), ([true, false], k as u32), "consecutive ticks");
        let step = want.next().unwrap();
        assert_eq!(voltage_by_seq.get(&x.seq), Some(&step.voltage_v), "tick {k}: applied what the generator makes");
        let (_, f) = chirp_at(f0_hz, f1_hz, duration_s, k as f32 * protocol::PERIOD_S);
        assert_eq!(x.frequency_hz[0], Some(f));
    }
    // A new value on (nearly) every tick: what 50 ms levels from the laptop cannot do.
    let v: Vec<f32> = ticks.iter().filter_map(|x| voltage_by_seq.get(&x.seq).copied()).collect();
    let moved = v.windows(2).filter(|w| w[0] != w[1]).count();
    assert!(moved * 10 >= v.len() * 9, "{moved} of {} ticks changed", v.len());
    // The early stop ended it: 0 V, and no generator tick after the 0 V was acknowledged.
    let zero = events
        .iter()
        .position(|e| matches!(e.event, Event::Downlink(Downlink::SetVoltage { voltage_v, .. }) if voltage_v == 0.0))
        .unwrap();
    let late = events[zero..].iter().filter(|e| matches!(e.event, Event::Uplink(Uplink::Excite(_)))).count();
    assert!(late <= 2, "{late} generator ticks after the stop");
    let _ = std::fs::remove_dir_all(out.parent().unwrap());
}

/// A v2 or v3 robot has no generator: the station sends the chirp as levels every 50 ms and
/// says so.
#[test]
fn an_older_robot_gets_the_laptop_side_chirp_with_a_sentence_that_says_so() {
    for version in ["2", "3"] {
        let (_shim, path) = shim_on_pty(&["--protocol", version, "--seed", "7"]);
        let out = tmp(&format!("v{version}"));
        let stderr = experiment_ok(&path, "chirp", "right", "3", &out);
        let said = format!(
            "laptop-side chirp: the robot speaks protocol v{version}, so the station sends it as a level every 50 ms"
        );
        assert!(stderr.contains(&said), "{stderr}");
        let events = events(&out);
        assert!(!events.iter().any(|e| matches!(e.event, Event::Downlink(Downlink::Excite { .. }))));
        let levels = events
            .iter()
            .filter(|e| matches!(e.event, Event::Downlink(Downlink::SetVoltage { motor: Motor::Right, .. })))
            .count();
        assert!(levels >= 30, "v{version}: 2 s of the sweep at 20 levels a second: {levels}");
        let _ = std::fs::remove_dir_all(out.parent().unwrap());
    }
}

/// SIGKILL the station during a robot-side chirp: the robot's watchdog ends the excitation
/// within 500 ms of the last frame, and the motor stays at 0 V with no generator ticks after.
#[test]
fn the_watchdog_stops_a_robot_side_chirp_when_the_station_dies() {
    let (_shim, path) = shim_on_pty(&["--seed", "8"]);
    let out = tmp("kill");
    // The working point for 1 s, then the sweep; kill it 1.5 s into the sweep.
    kill_after(
        station().args(["experiment", "--port", &path, "--plan", "chirp", "--motor", "right", "--out"]).arg(&out),
        Duration::from_millis(2500),
    );
    let (msgs, stop) = watchdog_stop(&path, 1);
    // Before the stop the generator was running (the station's death did not end it).
    assert!(msgs[..stop].iter().any(|m| matches!(m, Uplink::Excite(x) if x.active[1])), "sweeping when killed");
    let driven = msgs[..stop].iter().filter(|m| matches!(m, Uplink::Sample(_))).count();
    assert!(driven <= 50, "{driven} samples before the stop: the last frame came at most 500 ms before it");
    assert!(!msgs[stop..].iter().any(|m| matches!(m, Uplink::Excite(_))), "no generator ticks after the stop");
    let _ = std::fs::remove_dir_all(out.parent().unwrap());
}

/// What the robot's generator is for: on the simulated lab robot the response is coherent
/// well past the 2 Hz a laptop-side chirp reaches, and `frf` does not take the tick-by-tick
/// voltage for a controller's.
#[test]
fn a_robot_side_chirp_measures_the_response_past_five_hertz() {
    let out = tmp("frf");
    let run = station()
        .args(["experiment", "--sim", "--plan", "chirp", "--motor", "left", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let frf = station().arg("frf").arg(&out).arg("--json").output().unwrap();
    assert!(frf.status.success(), "{}", String::from_utf8_lossy(&frf.stderr));
    let json: serde_json::Value = serde_json::from_slice(&frf.stdout).unwrap();
    let m = &json["motors"][0];
    assert_eq!(m["motor"], 1);
    assert!(m["warning"].is_null(), "open loop, not a controller: {}", m["warning"]);
    let coherent: Vec<f64> = m["points"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["coherence"].as_f64().unwrap() > 0.9)
        .map(|p| p["hz"].as_f64().unwrap())
        .collect();
    let top = coherent.iter().copied().fold(0.0, f64::max);
    assert!(top > 5.0, "coherent up to {top} Hz");
    assert!(coherent.iter().filter(|f| **f > 2.0).count() >= 15, "{coherent:?}");
    let delay = m["delay_interval_s"].as_array().unwrap();
    assert!(delay[1].as_f64().unwrap() - delay[0].as_f64().unwrap() < 0.01, "a delay pinned to 10 ms: {delay:?}");
    let _ = std::fs::remove_dir_all(out.parent().unwrap());
}
