//! The station's link layer against the real `firmware-shim` binary: over a pty (protocol v1 and
//! the course's legacy stream), over UDP on loopback, through a pty that vanishes and comes
//! back, and with a robot that ignores the first copy of every command.

use std::net::UdpSocket;
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

use e2e_tests::{Running, binary, shim_on_pty};
use protocol::{Key, Motor, Uplink};
use station::link::Command as Cmd;
use station::link::{CommandEvent, Event, Failure, Inbound, Lifecycle, LinkConfig, LinkHandle, Source};
use station::store::{MarkerKind, Signal, Store};

fn serial(path: &str, legacy: bool) -> LinkConfig {
    LinkConfig {
        source: Source::Serial { path: path.to_owned(), baud: 115_200 },
        legacy: legacy.then(protocol::legacy::Layout::course),
    }
}

/// Feeds the link's events into a store (and a log of them) until `done` or `timeout`.
fn run_until(
    link: &LinkHandle,
    store: &mut Store,
    seen: &mut Vec<Inbound>,
    timeout: Duration,
    mut done: impl FnMut(&Store, &[Inbound]) -> bool,
) -> bool {
    let deadline = Instant::now() + timeout;
    while Instant::now() < deadline {
        if let Some(e) = link.recv_timeout(Duration::from_millis(20)) {
            seen.push(e.clone());
            store.ingest(e);
        }
        if done(store, seen) {
            return true;
        }
    }
    false
}

fn confirmed(seen: &[Inbound]) -> usize {
    seen.iter().filter(|e| matches!(e.event, Event::Command(CommandEvent::Confirmed { .. }))).count()
}

#[test]
fn protocol_v1_over_a_pty_keys_confirmed_and_applied() {
    let (_shim, path) = shim_on_pty(&["--seed", "2"]);
    let link = LinkHandle::spawn(serial(&path, false), Arc::new(|| {})).unwrap();
    let (mut store, mut seen) = (Store::new(), Vec::new());
    assert!(
        run_until(&link, &mut store, &mut seen, Duration::from_secs(5), |s, _| s.robot.is_some() && s.params.is_some())
    );
    assert_eq!(store.robot.as_ref().unwrap().period_us, 10_000);
    for k in [Key::Digit1, Key::Digit0, Key::Hash] {
        link.send(Cmd::Key(k)).unwrap();
    }
    link.send(Cmd::SetGains { motor: Motor::Right, kp: 3.0, ki: 5.0 }).unwrap();
    assert!(run_until(&link, &mut store, &mut seen, Duration::from_secs(5), |_, seen| confirmed(seen) == 4));
    assert!(run_until(&link, &mut store, &mut seen, Duration::from_secs(2), |s, _| s.params.unwrap().ki == [10.0, 5.0]));
    assert_eq!(store.params.unwrap().reference_rad_s, [10.0, 10.0]);
    // The Hello is on record among what the station sent.
    assert!(seen.iter().any(|e| matches!(
        e.event,
        Event::Downlink(protocol::Downlink::Hello { protocol: protocol::PROTOCOL_VERSION })
    )));

    let n = store.series.len();
    assert!(run_until(&link, &mut store, &mut seen, Duration::from_secs(10), |s, _| {
        s.series.value_at(Signal::Speed(0), s.last_t_s()).is_some_and(|w| (w - 10.0).abs() < 1.0)
            && s.series.len() > n + 200
    }));
    assert_eq!(store.lost_samples, 0, "a pty loses nothing");
    // Out of range: refused here, before anything is sent.
    assert!(matches!(link.send(Cmd::SetReference { motor: Motor::Left, rad_s: 25.0 }), Err(Failure::OutOfLimits(_))));
}

#[test]
fn legacy_stream_over_a_pty_starts_with_a_and_stops_with_b() {
    let (_shim, path) = shim_on_pty(&["--legacy", "--reference", "8"]);
    let link = LinkHandle::spawn(serial(&path, true), Arc::new(|| {})).unwrap();
    let (mut store, mut seen) = (Store::new(), Vec::new());
    assert!(run_until(&link, &mut store, &mut seen, Duration::from_secs(8), |s, _| {
        s.series.len() > 300 && s.series.value_at(Signal::Speed(0), s.last_t_s()).is_some_and(|w| w > 5.0)
    }));
    assert!(seen.iter().all(|e| !matches!(e.event, Event::BadFrame(_))), "the course frames decode cleanly");
    assert!(store.robot.is_none(), "the course firmware never says Hello");
    assert!(
        store.series.trace(Signal::Reference(0)).values().iter().all(|v| v.is_nan()),
        "w1,w2,u1,u2 carries no reference"
    );
    let v = store.series.value_at(Signal::Voltage(0), store.last_t_s()).unwrap();
    assert!(v.abs() <= 6.0 && v != 0.0);
    assert!(matches!(link.send(Cmd::Key(Key::Digit1)), Err(Failure::NotSent(_))), "no commands to the course firmware");

    // Closing sends 'B': the robot falls silent.
    link.close();
    std::thread::sleep(Duration::from_millis(200));
    let mut port = e2e_tests::open_port(&path);
    let mut buf = [0u8; 4096];
    use std::io::Read;
    while port.read(&mut buf).unwrap_or(0) > 0 {}
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(port.read(&mut buf).unwrap_or(0), 0, "still streaming after 'B'");
}

#[test]
fn protocol_v1_over_udp_loopback() {
    let station_addr = UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap();
    let robot_addr = UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap();
    let child = Command::new(binary("firmware-shim", "firmware-shim"))
        .args(["--udp", &robot_addr.to_string(), "--station", &station_addr.to_string(), "--effects", "none"])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let _robot = Running { child };
    let config = LinkConfig { source: Source::Udp { listen: station_addr, robot: robot_addr }, legacy: None };
    let link = LinkHandle::spawn(config, Arc::new(|| {})).unwrap();
    let (mut store, mut seen) = (Store::new(), Vec::new());
    // Hello may be sent before the robot has bound its socket; the station repeats it.
    assert!(run_until(&link, &mut store, &mut seen, Duration::from_secs(8), |s, _| s.robot.is_some()));
    link.send(Cmd::SetReference { motor: Motor::Both, rad_s: -5.0 }).unwrap();
    assert!(run_until(&link, &mut store, &mut seen, Duration::from_secs(8), |s, seen| {
        confirmed(seen) == 1 && s.series.value_at(Signal::Speed(1), s.last_t_s()).is_some_and(|w| w < -4.0)
    }));
}

#[test]
fn a_port_that_vanishes_and_comes_back_is_reopened_and_the_gap_marked() {
    // Like /dev/serial/by-id: a stable name that points at whatever device is there now.
    let dir = std::env::temp_dir().join(format!("gs-reconnect-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let stable = dir.join("robot");
    let _ = std::fs::remove_file(&stable);

    let (shim1, path1) = shim_on_pty(&["--seed", "1"]);
    std::os::unix::fs::symlink(&path1, &stable).unwrap();
    let link = LinkHandle::spawn(serial(stable.to_str().unwrap(), false), Arc::new(|| {})).unwrap();
    let (mut store, mut seen) = (Store::new(), Vec::new());
    assert!(run_until(&link, &mut store, &mut seen, Duration::from_secs(5), |s, _| s.series.len() > 100));

    drop(shim1); // USB unplugged: the pty's other end is gone.
    assert!(
        run_until(&link, &mut store, &mut seen, Duration::from_secs(5), |_, seen| {
            seen.iter().any(|e| matches!(e.event, Event::Link(Lifecycle::Lost { .. })))
        }),
        "the station notices the port is gone"
    );
    let before = store.series.len();

    let (_shim2, path2) = shim_on_pty(&["--seed", "2"]); // replugged (reflashed: seq restarts)
    std::fs::remove_file(&stable).unwrap();
    std::os::unix::fs::symlink(&path2, &stable).unwrap();
    assert!(
        run_until(&link, &mut store, &mut seen, Duration::from_secs(8), |s, _| s.series.len() > before + 100),
        "samples resume"
    );
    let connects = seen.iter().filter(|e| matches!(e.event, Event::Link(Lifecycle::Connected { .. }))).count();
    assert_eq!(connects, 2);
    let hellos = seen.iter().filter(|e| matches!(e.event, Event::Uplink(Uplink::Hello { .. }))).count();
    assert!(hellos >= 2, "Hello again after reconnecting");
    let kinds: Vec<_> = store.markers.iter().map(|m| m.kind.clone()).collect();
    assert!(
        kinds.contains(&MarkerKind::LinkLost)
            && kinds.contains(&MarkerKind::LinkBack)
            && kinds.contains(&MarkerKind::Reboot),
        "{kinds:?}"
    );
    assert!(store.series.t_s.windows(2).all(|w| w[1] >= w[0]));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_lost_first_copy_is_resent_and_applied_once() {
    let (_shim, path) = shim_on_pty(&["--drop-first-copy"]);
    let link = LinkHandle::spawn(serial(&path, false), Arc::new(|| {})).unwrap();
    let (mut store, mut seen) = (Store::new(), Vec::new());
    assert!(run_until(&link, &mut store, &mut seen, Duration::from_secs(5), |s, _| s.params.is_some()));
    link.send(Cmd::Key(Key::Digit1)).unwrap();
    link.send(Cmd::Key(Key::Digit2)).unwrap();
    assert!(run_until(&link, &mut store, &mut seen, Duration::from_secs(5), |_, seen| confirmed(seen) == 2));
    let resends =
        seen.iter().filter(|e| matches!(e.event, Event::Command(CommandEvent::Sent { attempt: 2, .. }))).count();
    assert_eq!(resends, 2, "each command's first copy was lost and resent");
    assert!(seen.iter().all(|e| !matches!(e.event, Event::Command(CommandEvent::Confirmed { attempts: 1, .. }))));
    assert!(run_until(&link, &mut store, &mut seen, Duration::from_secs(2), |s, _| s.params.unwrap().entry == 12));
    assert_eq!(store.params.unwrap().entry, 12, "1 then 2, each applied once");
}

#[test]
fn a_robot_speaking_another_protocol_is_refused_with_a_clear_message() {
    // A hand-made robot on loopback that answers Hello with a version newer than it was asked
    // for (a firmware one version ahead that ignores the rule of answering the lower one).
    let robot = UdpSocket::bind("127.0.0.1:0").unwrap();
    robot.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let station_addr = UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap();
    let config =
        LinkConfig { source: Source::Udp { listen: station_addr, robot: robot.local_addr().unwrap() }, legacy: None };
    let link = LinkHandle::spawn(config, Arc::new(|| {})).unwrap();
    let mut buf = [0u8; 256];
    let (n, from) = robot.recv_from(&mut buf).unwrap();
    let mut d = protocol::Decoder::<protocol::Downlink>::new();
    let ahead = protocol::PROTOCOL_VERSION + 1;
    assert_eq!(d.feed(&buf[..n]).next(), Some(Ok(protocol::Downlink::Hello { protocol: protocol::PROTOCOL_VERSION })));
    let hello = Uplink::Hello { protocol: ahead, firmware: "turtlebot 9.0".try_into().unwrap(), period_us: 10_000 };
    let mut frame = [0u8; protocol::MAX_FRAME_LEN];
    let len = protocol::encode(&hello, &mut frame).unwrap();
    robot.send_to(&frame[..len], from).unwrap();

    let (mut store, mut seen) = (Store::new(), Vec::new());
    assert!(run_until(&link, &mut store, &mut seen, Duration::from_secs(5), |_, seen| {
        seen.iter().any(|e| e.event == Event::Link(Lifecycle::ProtocolMismatch { robot: ahead }))
    }));
    assert_eq!(store.link, station::store::LinkState::Mismatch { robot: ahead });
    // The station stops talking to it: a command is not delivered.
    let _ = link.send(Cmd::Key(Key::Digit1));
    robot.set_read_timeout(Some(Duration::from_millis(500))).unwrap();
    assert!(robot.recv_from(&mut buf).is_err(), "nothing is sent to a robot of another protocol");
}
