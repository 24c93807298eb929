//! The `firmware-shim` binary on a real pty, spoken to with the protocol crate's decoder.

use std::io::{Read, Write};
use std::time::Duration;

use e2e_tests::{collect_until, frame, open_port, shim_on_pty};
use protocol::legacy::{Layout, LegacyDecoder};
use protocol::{Downlink, FrameError, Key, Motor, Params, Status, Uplink};

fn reader(port: &mut serialport::TTYPort) -> impl FnMut(&mut [u8]) -> usize + '_ {
    |buf| port.read(buf).unwrap_or(0)
}

fn samples(got: &[Result<Uplink, FrameError>]) -> Vec<protocol::Sample> {
    got.iter()
        .filter_map(|r| match r {
            Ok(Uplink::Sample(s)) => Some(*s),
            _ => None,
        })
        .collect()
}

fn last_params(got: &[Result<Uplink, FrameError>]) -> Option<Params> {
    got.iter().rev().find_map(|r| match r {
        Ok(Uplink::Params(p)) => Some(*p),
        _ => None,
    })
}

#[test]
fn hello_samples_keypad_and_garbage_over_a_pty() {
    let (_shim, path) = shim_on_pty(&["--effects", "lab", "--seed", "4"]);
    let mut port = open_port(&path);

    // Streaming is on from boot: samples arrive at 100 Hz with consecutive seq.
    let got = collect_until(reader(&mut port), Duration::from_secs(5), |g| samples(g).len() >= 50);
    let s = samples(&got);
    assert!(s.len() >= 50, "only {} samples in 5 s", s.len());
    // The first sample read may be one the pty buffered before we opened it; from there on
    // seq must be consecutive, and t_us is the robot's timer: tick k at exactly k × 10 ms,
    // however the host scheduled it (late ticks are said in a Log, not stamped late).
    for w in s.windows(2) {
        assert_eq!(w[1].seq, w[0].seq + 1, "seq gap");
        assert_eq!(w[1].t_us - w[0].t_us, 10_000, "tick spacing");
    }
    assert!(s.iter().all(|x| x.t_us == u64::from(x.seq) * 10_000), "t_us is seq × 10 ms");
    assert!(got.iter().all(|r| r.is_ok()), "clean stream, got {:?}", got.iter().find(|r| r.is_err()));

    port.write_all(&frame(&Downlink::Hello { protocol: 1 })).unwrap();
    let got = collect_until(reader(&mut port), Duration::from_secs(3), |g| last_params(g).is_some());
    let hello = got.iter().find_map(|r| match r {
        Ok(Uplink::Hello { protocol, firmware, period_us }) => Some((*protocol, firmware.clone(), *period_us)),
        _ => None,
    });
    let (protocol, firmware, period_us) = hello.expect("Hello answered");
    assert_eq!((protocol, period_us), (1, 10_000));
    assert!(firmware.starts_with("turtlebot-shim"));
    let p = last_params(&got).unwrap();
    assert_eq!(p.kp, [3.98, 3.6]);

    // 1 0 # on the keypad, remotely: both references become 10 rad/s and the wheels follow.
    for (seq, key) in [(1, Key::Digit1), (2, Key::Digit0), (3, Key::Hash)] {
        port.write_all(&frame(&Downlink::Key { seq, key })).unwrap();
    }
    let got = collect_until(reader(&mut port), Duration::from_secs(3), |g| {
        last_params(g).is_some_and(|p| p.reference_rad_s == [10.0, 10.0])
    });
    let acks: Vec<_> = got
        .iter()
        .filter_map(|r| match r {
            Ok(Uplink::Ack { seq, status }) => Some((*seq, *status)),
            _ => None,
        })
        .collect();
    assert_eq!(acks, vec![(1, Status::Ok), (2, Status::Ok), (3, Status::Ok)]);
    assert_eq!(last_params(&got).unwrap().entry, 0);

    let got = collect_until(reader(&mut port), Duration::from_secs(6), |g| {
        samples(g).iter().filter(|s| (s.speed_rad_s[0] - 10.0).abs() < 1.0).count() > 20
    });
    let s = samples(&got);
    let near = s.iter().filter(|s| (s.speed_rad_s[0] - 10.0).abs() < 1.0).count();
    assert!(near > 20, "motor 1 never settled near 10 rad/s: last {:?}", s.last());
    assert!(s.iter().all(|s| s.reference_rad_s == [10.0, 10.0]));

    // Out of range: refused, nothing changes.
    port.write_all(&frame(&Downlink::SetReference { seq: 4, motor: Motor::Left, rad_s: 25.0 })).unwrap();
    let got = collect_until(reader(&mut port), Duration::from_secs(3), |g| last_params(g).is_some());
    assert!(got.iter().any(|r| matches!(r, Ok(Uplink::Ack { seq: 4, status: Status::OutOfRange }))));
    assert_eq!(last_params(&got).unwrap().reference_rad_s, [10.0, 10.0]);

    // Garbage and a corrupted frame: the robot logs them and keeps streaming.
    let mut bad = frame(&Downlink::Stream { seq: 5, on: false });
    bad[3] ^= 0x40;
    port.write_all(&[0x12, 0x34, 0xff, 0x00]).unwrap();
    port.write_all(&bad).unwrap();
    let got = collect_until(reader(&mut port), Duration::from_secs(3), |g| {
        g.iter().filter(|r| matches!(r, Ok(Uplink::Log { .. }))).count() >= 2 && samples(g).len() >= 5
    });
    let logs: Vec<_> = got
        .iter()
        .filter_map(|r| match r {
            Ok(Uplink::Log { text }) => Some(text.as_str().to_owned()),
            _ => None,
        })
        .collect();
    assert!(logs.len() >= 2 && logs.iter().all(|t| t.starts_with("bad frame")), "{logs:?}");
    assert!(!samples(&got).is_empty(), "still streaming after garbage");

    // Stream off is acked, then samples stop.
    port.write_all(&frame(&Downlink::Stream { seq: 6, on: false })).unwrap();
    let got = collect_until(reader(&mut port), Duration::from_secs(3), |g| {
        g.iter().any(|r| matches!(r, Ok(Uplink::Ack { seq: 6, .. })))
    });
    assert!(got.iter().any(|r| matches!(r, Ok(Uplink::Ack { seq: 6, status: Status::Ok }))));
    std::thread::sleep(Duration::from_millis(100));
    let mut drain = [0u8; 8192];
    while port.read(&mut drain).unwrap_or(0) > 0 {}
    let got = collect_until(reader(&mut port), Duration::from_millis(500), |_| false);
    assert!(samples(&got).is_empty(), "samples after Stream off");
}

#[test]
fn legacy_mode_is_silent_until_a_and_stops_on_b() {
    let (_shim, path) = shim_on_pty(&["--legacy", "--reference", "8"]);
    let mut port = open_port(&path);
    let mut buf = [0u8; 4096];
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(port.read(&mut buf).unwrap_or(0), 0, "the course firmware is silent until 'A'");

    port.write_all(&[0x41]).unwrap();
    let mut decoder = LegacyDecoder::new(Layout::course());
    let mut frames = Vec::new();
    let mut raw = Vec::new();
    let deadline = std::time::Instant::now() + Duration::from_secs(5);
    while frames.len() < 150 && std::time::Instant::now() < deadline {
        let n = port.read(&mut buf).unwrap_or(0);
        raw.extend_from_slice(&buf[..n]);
        frames.extend(buf[..n].iter().filter_map(|&b| decoder.push(b)));
    }
    assert!(frames.len() >= 150, "{} frames", frames.len());
    assert_eq!(raw.iter().filter(|&&b| b == 0).count(), frames.len());
    assert_eq!(raw.len(), 18 * frames.len(), "every frame is 18 bytes");
    let frames: Vec<_> = frames.into_iter().map(Result::unwrap).collect();
    let last = frames.last().unwrap();
    assert!(last.speed_rad_s[0].unwrap() > 3.0, "the PI drives towards 8 rad/s: {last:?}");
    assert!(last.voltage_v[0].unwrap().abs() <= 6.0);
    assert_eq!(last.reference_rad_s, [None, None]);

    port.write_all(&[0x42]).unwrap();
    std::thread::sleep(Duration::from_millis(100));
    while port.read(&mut buf).unwrap_or(0) > 0 {}
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(port.read(&mut buf).unwrap_or(0), 0, "stopped on 'B'");
}
