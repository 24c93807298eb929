//! The firmware's command handler, keypad, watchdog and line follower, tested through
//! `handle`, `press_key` and `tick` as the wire and the robot's keypad drive them.

use super::*;

fn no_events(_: Event) {}

fn status_of(r: &Replies) -> Option<Status> {
    r.iter().find_map(|m| match m {
        Uplink::Ack { status, .. } => Some(*status),
        _ => None,
    })
}

fn params_of(r: &Replies) -> Option<Params> {
    r.iter().find_map(|m| match m {
        Uplink::Params(p) => Some(*p),
        _ => None,
    })
}

#[test]
fn hello_answers_hello_then_params() {
    let mut fw = Firmware::new();
    let r: Vec<_> = fw.handle(Downlink::Hello { protocol: 1 }, &mut no_events).into_iter().collect();
    assert!(
        matches!(&r[0], Uplink::Hello { protocol: 1, period_us: 10_000, firmware } if firmware.starts_with("turtlebot"))
    );
    assert_eq!(r[1], Uplink::Params(fw.params()));
    assert_eq!(fw.params().kp, LAB_KP);
}

#[test]
fn writes_are_acked_then_read_back_and_limits_refuse() {
    let mut fw = Firmware::new();
    let r = fw.handle(Downlink::SetReference { seq: 1, motor: Motor::Right, rad_s: -7.5 }, &mut no_events);
    assert_eq!(status_of(&r), Some(Status::Ok));
    assert_eq!(params_of(&r).unwrap().reference_rad_s, [0.0, -7.5]);

    for (seq, cmd) in [
        (2, Downlink::SetReference { seq: 2, motor: Motor::Both, rad_s: 20.5 }),
        (3, Downlink::SetReference { seq: 3, motor: Motor::Both, rad_s: f32::NAN }),
        (4, Downlink::SetGains { seq: 4, motor: Motor::Left, kp: 51.0, ki: 1.0 }),
        (5, Downlink::SetGains { seq: 5, motor: Motor::Left, kp: 1.0, ki: 201.0 }),
        (6, Downlink::SetGains { seq: 6, motor: Motor::Left, kp: -0.1, ki: 1.0 }),
        (7, Downlink::SetGains { seq: 7, motor: Motor::Left, kp: 1.0, ki: f32::INFINITY }),
    ] {
        let r = fw.handle(cmd, &mut no_events);
        assert_eq!(status_of(&r), Some(Status::OutOfRange), "seq {seq}");
        let p = params_of(&r).unwrap();
        assert_eq!(p.reference_rad_s, [0.0, -7.5]);
        assert_eq!(p.kp, LAB_KP);
        assert_eq!(p.ki, LAB_KI);
    }
    let r = fw.handle(Downlink::SetGains { seq: 8, motor: Motor::Both, kp: 50.0, ki: 200.0 }, &mut no_events);
    assert_eq!(status_of(&r), Some(Status::Ok));
    assert_eq!(params_of(&r).unwrap().ki, [200.0, 200.0]);
    let r = fw.handle(Downlink::SetAntiWindup { seq: 9, on: false }, &mut no_events);
    assert!(!params_of(&r).unwrap().anti_windup);
    let r = fw.handle(Downlink::Stream { seq: 10, on: false }, &mut no_events);
    assert_eq!(r.iter().count(), 1, "Stream is acked only");
    assert!(fw.tick(0, [0.0; 2]).sample.is_none());
}

#[test]
fn a_retried_seq_is_acked_again_but_applied_once() {
    let mut fw = Firmware::new();
    let mut events = Vec::new();
    for _ in 0..3 {
        let r = fw.handle(Downlink::Key { seq: 41, key: Key::Digit1 }, &mut |e| events.push(e));
        assert_eq!(status_of(&r), Some(Status::Ok));
    }
    assert_eq!(fw.params().entry, 1);
    assert_eq!(events, vec![Event::Key(Key::Digit1)]);
    // A refused set key, retried, stays refused (it must not turn into "set 0").
    fw.handle(Downlink::Key { seq: 42, key: Key::Digit9 }, &mut no_events);
    fw.handle(Downlink::Key { seq: 43, key: Key::Digit9 }, &mut no_events);
    for _ in 0..2 {
        let r = fw.handle(Downlink::Key { seq: 44, key: Key::Hash }, &mut no_events);
        assert_eq!(status_of(&r), Some(Status::OutOfRange));
    }
    assert_eq!(fw.params().reference_rad_s, [0.0, 0.0]);
    // Hello starts a new session: the same seq is a new command again.
    fw.handle(Downlink::Hello { protocol: 1 }, &mut no_events);
    fw.handle(Downlink::Key { seq: 41, key: Key::Digit1 }, &mut no_events);
    assert_eq!(fw.params().entry, 1);
}

#[test]
fn keypad_over_the_link() {
    let mut fw = Firmware::new();
    let mut seq = 0;
    let mut press = |fw: &mut Firmware, keys: &str| {
        let mut last = None;
        for c in keys.chars() {
            seq += 1;
            last = status_of(&fw.handle(Downlink::Key { seq, key: Key::from_char(c).unwrap() }, &mut no_events));
        }
        last
    };
    press(&mut fw, "10#");
    assert_eq!(fw.params().reference_rad_s, [10.0, 10.0]);
    press(&mut fw, "5B");
    assert_eq!(fw.params().reference_rad_s, [5.0, 10.0]);
    press(&mut fw, "7DC");
    assert_eq!(fw.params().reference_rad_s, [5.0, -7.0]);
    assert_eq!(press(&mut fw, "25#"), Some(Status::OutOfRange));
    assert_eq!(fw.params().reference_rad_s, [5.0, -7.0]);
    assert_eq!(fw.params().entry, 0);
}

#[test]
fn undecodable_frames_are_logged_and_refused_by_seq() {
    let mut fw = Firmware::new();
    let r: Vec<_> = fw.frame_error(FrameError::UnknownVariant { tag: 7, seq: Some(3) }).into_iter().collect();
    assert!(matches!(&r[0], Uplink::Log { text } if text.contains("unknown")));
    assert_eq!(r[1], Uplink::Ack { seq: 3, status: Status::Unsupported });
    let r: Vec<_> = fw.frame_error(FrameError::BadCrc).into_iter().collect();
    assert_eq!(r.len(), 1);
}

#[test]
fn hello_agrees_on_the_lower_version_and_a_v1_station_never_gets_a_mode() {
    let mut fw = Firmware::new();
    let r: Vec<_> = fw.handle(Downlink::Hello { protocol: 1 }, &mut no_events).into_iter().collect();
    assert!(matches!(r[0], Uplink::Hello { protocol: 1, .. }) && r.len() == 2, "{r:?}");
    let r: Vec<_> = fw.handle(Downlink::Key { seq: 1, key: Key::Digit1 }, &mut no_events).into_iter().collect();
    assert!(r.iter().all(|m| m.since_version() == 1), "{r:?}");
    let r: Vec<_> = fw.handle(Downlink::Hello { protocol: 2 }, &mut no_events).into_iter().collect();
    assert!(matches!(r[0], Uplink::Hello { protocol: 2, .. }));
    assert_eq!(r[2], Uplink::Mode { open_loop: [false, false] });
    // A newer station gets this firmware's own version.
    let r: Vec<_> = fw.handle(Downlink::Hello { protocol: 9 }, &mut no_events).into_iter().collect();
    assert!(matches!(r[0], Uplink::Hello { protocol: PROTOCOL_VERSION, .. }));
}

#[test]
fn set_voltage_opens_the_loop_and_a_reference_closes_it_without_a_bump() {
    let mut fw = Firmware::new();
    fw.handle(Downlink::Hello { protocol: 2 }, &mut no_events);
    fw.set_reference(Motor::Both, 8.0);
    for k in 0..30 {
        fw.tick(k * 10_000, [2.0, 2.0]); // winds the integrators up
    }
    let mut events = Vec::new();
    let r: Vec<_> = fw
        .handle(Downlink::SetVoltage { seq: 1, motor: Motor::Left, voltage_v: 2.5 }, &mut |e| events.push(e))
        .into_iter()
        .collect();
    assert_eq!(r[0], Uplink::Ack { seq: 1, status: Status::Ok });
    assert!(matches!(r[1], Uplink::Params(_)));
    assert_eq!(r[2], Uplink::Mode { open_loop: [true, false] });
    assert_eq!(events, vec![Event::SetVoltage { motor: Motor::Left, voltage_v: 2.5 }]);
    let s = fw.tick(400_000, [3.0, 3.0]).sample.unwrap();
    assert_eq!((s.voltage_v[0], s.command_v[0]), (2.5, 2.5));
    assert!(s.voltage_v[1] > 2.5, "motor 2 stays closed loop: {s:?}");
    // Out of range and NaN are refused and change nothing.
    for (seq, v) in [(2, 6.5), (3, f32::NAN), (4, f32::NEG_INFINITY)] {
        let r = fw.handle(Downlink::SetVoltage { seq, motor: Motor::Both, voltage_v: v }, &mut no_events);
        assert_eq!(status_of(&r), Some(Status::OutOfRange));
    }
    assert_eq!(fw.open_loop(), [true, false]);
    // Closing: the integrator was reset, so the first closed-loop output is kp·error alone.
    let r: Vec<_> = fw
        .handle(Downlink::SetReference { seq: 5, motor: Motor::Left, rad_s: 4.0 }, &mut no_events)
        .into_iter()
        .collect();
    assert_eq!(r[2], Uplink::Mode { open_loop: [false, false] });
    let s = fw.tick(410_000, [3.0, 3.0]).sample.unwrap();
    let kp_error = LAB_KP[0] * (4.0 - 3.0);
    assert!((s.command_v[0] - kp_error).abs() < 0.2, "{s:?}");
}

#[test]
fn the_watchdog_stops_an_open_loop_motor_after_500_ms_of_silence() {
    let mut fw = Firmware::new();
    fw.handle(Downlink::Hello { protocol: 2 }, &mut no_events);
    fw.handle(Downlink::SetVoltage { seq: 1, motor: Motor::Right, voltage_v: -3.0 }, &mut no_events);
    let mut t = 0;
    let mut tick = |fw: &mut Firmware| {
        t += 10_000;
        fw.tick(t, [0.0; 2])
    };
    // A frame every 40 ticks keeps it running.
    for k in 1..=120 {
        assert_eq!(tick(&mut fw).voltage_v[1], -3.0, "tick {k}");
        if k % 40 == 0 {
            fw.handle(Downlink::Stream { seq: 100 + k as u16, on: true }, &mut no_events);
        }
    }
    let outs: Vec<TickOutput> = (0..60).map(|_| tick(&mut fw)).collect();
    let stop = outs.iter().position(|o| o.stopped[1]).unwrap();
    assert_eq!(stop, 49, "50 ticks after the last frame");
    assert!(outs[..stop].iter().all(|o| o.voltage_v[1] == -3.0));
    assert!(outs[stop..].iter().all(|o| o.voltage_v[1] == 0.0 && !o.stopped[0]));
    let notes: Vec<_> = outs[stop].notices.iter().cloned().collect();
    assert!(matches!(&notes[0], Uplink::Log { text } if text == "watchdog: no station for 500 ms, motor 2 stopped"));
    assert_eq!(notes[1], Uplink::Mode { open_loop: [false, true] });
    assert_eq!(outs.iter().filter(|o| o.notices.iter().count() > 0).count(), 1, "said once");
    // A closed-loop robot has nothing to stop.
    let mut fw = Firmware::new();
    assert!((0..200).all(|k| !fw.tick(k * 10_000, [0.0; 2]).stopped.iter().any(|s| *s)));
}

#[test]
fn samples_count_every_tick() {
    let mut fw = Firmware::new();
    fw.set_reference(Motor::Both, 5.0);
    let a = fw.tick(0, [0.0; 2]).sample.unwrap();
    let b = fw.tick(10_000, [1.0; 2]).sample.unwrap();
    assert_eq!((a.seq, b.seq), (0, 1));
    assert_eq!(a.reference_rad_s, [5.0, 5.0]);
    assert!(a.voltage_v[0] > 0.0 && a.voltage_v[0] <= 6.0);
}

fn line_params_of(r: &Replies) -> Option<protocol::LineParams> {
    r.iter().find_map(|m| match m {
        Uplink::LineParams(p) => Some(*p),
        _ => None,
    })
}

fn follow(seq: u16, following: bool, base_speed_rad_s: f32, k: f32) -> Downlink {
    Downlink::SetLineFollow { seq, following, base_speed_rad_s, k }
}

/// A v3 station starts the follower: acked, read back after `Params`; the line sets both
/// references every tick and a `Line` follows the sample; out of the limits nothing changes;
/// off stops the robot.
#[test]
fn the_line_follower_is_a_write_like_gains_and_drives_the_references() {
    let mut fw = Firmware::new();
    let hello: Vec<Uplink> = fw.handle(Downlink::Hello { protocol: 3 }, &mut no_events).into_iter().collect();
    assert!(matches!(hello.last(), Some(Uplink::LineParams(p)) if !p.following));
    let r = fw.handle(follow(1, true, 7.5, 9.0), &mut no_events);
    assert_eq!(status_of(&r), Some(Status::Ok));
    assert_eq!(line_params_of(&r), Some(protocol::LineParams { following: true, base_speed_rad_s: 7.5, k: 9.0 }));
    // The line 16 mm to the right: the left wheel's reference above the right's, mean 7.5.
    fw.sense_line(0b0000_0110);
    let t = fw.tick(0, [0.0; 2]);
    let s = t.sample.unwrap();
    assert!(s.reference_rad_s[0] > s.reference_rad_s[1]);
    assert!(((s.reference_rad_s[0] + s.reference_rad_s[1]) / 2.0 - 7.5).abs() < 1e-4);
    let l = t.line.unwrap();
    assert_eq!((l.seq, l.line), (s.seq, 0b0000_0110));
    assert!((l.yaw_command - 9.0 * l.yaw_error).abs() < 1e-6);
    for (seq, cmd) in
        [(2, follow(2, true, 20.5, 9.0)), (3, follow(3, true, 7.5, -1.0)), (4, follow(4, true, f32::NAN, 9.0))]
    {
        let r = fw.handle(cmd, &mut no_events);
        assert_eq!(status_of(&r), Some(Status::OutOfRange), "seq {seq}");
        assert_eq!(line_params_of(&r).map(|p| p.base_speed_rad_s), Some(7.5), "nothing changed");
    }
    let r = fw.handle(follow(5, false, 7.5, 9.0), &mut no_events);
    assert_eq!(status_of(&r), Some(Status::Ok));
    assert_eq!(params_of(&r).unwrap().reference_rad_s, [0.0, 0.0], "off stops the robot");
    assert!(fw.tick(10_000, [0.0; 2]).line.is_none(), "no Line when not following");
}

/// A v2 station never gets a `Line` or `LineParams`; a v2 robot refuses the command.
#[test]
fn older_peers_are_kept_out_of_the_line_follower() {
    let mut fw = Firmware::new();
    let hello: Vec<Uplink> = fw.handle(Downlink::Hello { protocol: 2 }, &mut no_events).into_iter().collect();
    assert!(hello.iter().all(|m| m.since_version() <= 2), "{hello:?}");
    let r = fw.handle(follow(1, true, 7.5, 9.0), &mut no_events);
    assert!(r.iter().all(|m| m.since_version() <= 2));
    fw.sense_line(0b0001_1000);
    assert!(fw.tick(0, [0.0; 2]).line.is_none(), "a v2 station gets no Line");
    let mut old = Firmware::speaking(2);
    let r = old.handle(follow(1, true, 7.5, 9.0), &mut no_events);
    assert_eq!(status_of(&r), Some(Status::Unsupported));
}

/// While following, the keypad is the lab's (report §4.4.4): `A` sets the base speed, `#` sets
/// K = base · entry / 10; `B` takes a wheel over and ends following.
#[test]
fn the_keypad_tunes_the_line_follower_as_the_lab_did() {
    let mut fw = Firmware::new();
    fw.handle(Downlink::Hello { protocol: 3 }, &mut no_events);
    fw.handle(follow(1, true, 7.5, 9.0), &mut no_events);
    let press = |fw: &mut Firmware, keys: &str| {
        keys.chars().map(|c| fw.press_key(Key::from_char(c).unwrap(), &mut no_events)).last().unwrap()
    };
    assert_eq!(press(&mut fw, "6A"), Status::Ok);
    assert_eq!(fw.line_follower().base_speed_rad_s, 6.0);
    assert_eq!(press(&mut fw, "13#"), Status::Ok);
    assert!((fw.line_follower().k - 6.0 * 13.0 / 10.0).abs() < 1e-5);
    assert_eq!(press(&mut fw, "25A"), Status::OutOfRange, "beyond 20 rad/s");
    assert_eq!(fw.line_follower().base_speed_rad_s, 6.0);
    assert_eq!(fw.params().entry, 0, "a refused number is cleared, as a set key clears it");
    assert_eq!(press(&mut fw, "4B"), Status::Ok);
    assert!(!fw.line_follower().following, "a wheel taken over ends following");
    assert_eq!(fw.params().reference_rad_s[0], 4.0);
    // Not following, `A` is the lab's motor keypad again: both references to minus the number.
    assert_eq!(press(&mut fw, "3A"), Status::Ok);
    assert_eq!(fw.params().reference_rad_s, [-3.0, -3.0]);
}

fn excite(seq: u16, motor: Motor, waveform: protocol::Waveform) -> Downlink {
    Downlink::Excite { seq, motor, excitation: protocol::Excitation { waveform, offset_v: 3.0, amplitude_v: 1.5 } }
}

const CHIRP_2S: protocol::Waveform = protocol::Waveform::Chirp { f0_hz: 0.5, f1_hz: 10.0, duration_s: 2.0 };

/// v4: the generator drives the motor every tick with exactly the signal `excite` computes,
/// each tick's `Excite` names the chirp's frequency, and at its end the motor goes to 0 V,
/// logged, its loop still open; the other motor keeps its PI.
#[test]
fn an_excitation_runs_its_length_on_the_robot_and_ends_at_zero_volts() {
    let mut fw = Firmware::new();
    fw.handle(Downlink::Hello { protocol: 4 }, &mut no_events);
    fw.handle(Downlink::SetReference { seq: 1, motor: Motor::Right, rad_s: 5.0 }, &mut no_events);
    let mut events = Vec::new();
    let r = fw.handle(excite(2, Motor::Left, CHIRP_2S), &mut |e| events.push(e));
    assert_eq!(status_of(&r), Some(Status::Ok));
    assert!(r.iter().any(|m| *m == Uplink::Mode { open_loop: [true, false] }));
    assert!(matches!(events[..], [Event::Excite { motor: Motor::Left, .. }]));
    let mut reference =
        crate::excite::Exciter::new(protocol::Excitation { waveform: CHIRP_2S, offset_v: 3.0, amplitude_v: 1.5 });
    for k in 0..200u32 {
        // A station keeps the watchdog fed, as `experiment` does.
        if k % 20 == 0 {
            fw.handle(Downlink::Stream { seq: 3 + k as u16, on: true }, &mut no_events);
        }
        let out = fw.tick(u64::from(k) * 10_000, [1.0, 4.0]);
        let want = reference.next().unwrap();
        assert_eq!(out.voltage_v[0], want.voltage_v, "tick {k}");
        let ex = out.excite.unwrap();
        assert_eq!((ex.active, ex.tick[0], ex.frequency_hz[0]), ([true, false], k, want.frequency_hz));
        assert_eq!(ex.seq, out.sample.unwrap().seq);
        assert!(out.voltage_v[1] > 0.0, "motor 2 stays on its PI");
    }
    let out = fw.tick(2_000_000, [1.0, 4.0]);
    assert_eq!(out.voltage_v[0], 0.0);
    assert_eq!(out.excite, None);
    assert_eq!(out.stopped, [true, false]);
    let logs: Vec<_> = out.notices.iter().collect();
    assert!(matches!(logs[..], [Uplink::Log { text }] if text == "excitation done on motor 1: chirp ran its length"));
    assert_eq!(fw.open_loop(), [true, false], "the loop stays open at 0 V");
    assert!(fw.excitations()[0].is_none());
}

/// The station dies mid-chirp: the watchdog stops the excitation after 500 ms, like any
/// open-loop motor, even when the signal passes through 0 V at that moment.
#[test]
fn the_watchdog_stops_an_excitation_when_the_station_goes_quiet() {
    let mut fw = Firmware::new();
    fw.handle(Downlink::Hello { protocol: 4 }, &mut no_events);
    let centred = Downlink::Excite {
        seq: 1,
        motor: Motor::Both,
        excitation: protocol::Excitation { waveform: CHIRP_2S, offset_v: 0.0, amplitude_v: 2.0 },
    };
    fw.handle(centred, &mut no_events);
    let mut stopped_at = None;
    for k in 0..100u32 {
        let out = fw.tick(u64::from(k) * 10_000, [0.0; 2]);
        if out.stopped == [true, true] {
            stopped_at = Some(k);
            assert!(out.notices.iter().any(|m| matches!(m, Uplink::Log { text } if text.starts_with("watchdog"))));
            break;
        }
    }
    assert_eq!(stopped_at, Some(protocol::WATCHDOG_TICKS - 1));
    for k in 0..20 {
        assert_eq!(fw.tick(1_000_000 + k * 10_000, [0.0; 2]).voltage_v, [0.0, 0.0]);
    }
    assert_eq!(fw.excitations(), [None, None]);
}

/// A v3 robot refuses `Excite` as it would any newer command; a v3 station never gets an
/// `Excite` uplink; a reference, a voltage or another excitation ends one at once; limits
/// refuse what the generator cannot do.
#[test]
fn excitation_keeps_to_its_version_its_limits_and_yields_to_other_commands() {
    let mut old = Firmware::speaking(3);
    old.handle(Downlink::Hello { protocol: 4 }, &mut no_events);
    let r = old.handle(excite(1, Motor::Left, CHIRP_2S), &mut no_events);
    assert_eq!(status_of(&r), Some(Status::Unsupported));
    assert_eq!(old.open_loop(), [false, false]);

    let mut fw = Firmware::new();
    fw.handle(Downlink::Hello { protocol: 3 }, &mut no_events);
    fw.handle(excite(1, Motor::Left, CHIRP_2S), &mut no_events);
    let out = fw.tick(0, [0.0; 2]);
    assert!(out.excite.is_none() && out.voltage_v[0] == 3.0, "generated, but not reported to a v3 station");
    fw.handle(Downlink::SetReference { seq: 2, motor: Motor::Left, rad_s: 0.0 }, &mut no_events);
    assert!(fw.excitations()[0].is_none() && fw.open_loop() == [false, false]);
    fw.handle(excite(3, Motor::Both, protocol::Waveform::Prbs { bit_ticks: 5, bits: 100 }), &mut no_events);
    fw.handle(Downlink::SetVoltage { seq: 4, motor: Motor::Right, voltage_v: 1.0 }, &mut no_events);
    assert!(fw.excitations()[0].is_some() && fw.excitations()[1].is_none());
    assert_eq!(fw.tick(10_000, [0.0; 2]).voltage_v[1], 1.0);
    let bad = Downlink::Excite {
        seq: 5,
        motor: Motor::Left,
        excitation: protocol::Excitation { waveform: CHIRP_2S, offset_v: 5.0, amplitude_v: 1.5 },
    };
    assert_eq!(status_of(&fw.handle(bad, &mut no_events)), Some(Status::OutOfRange));
    assert!(fw.excitations()[0].is_some(), "a refused excitation changes nothing");
}
