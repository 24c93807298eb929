//! The `firmware-shim` binary over UDP on loopback, as through the course's Wi-Fi bridge.

use std::net::UdpSocket;
use std::process::{Command, Stdio};
use std::time::Duration;

use e2e_tests::{Running, binary, collect_until, frame};
use protocol::{Downlink, Motor, Status, Uplink};

#[test]
fn samples_and_commands_over_udp_loopback() {
    let station = UdpSocket::bind("127.0.0.1:0").unwrap();
    station.set_read_timeout(Some(Duration::from_millis(20))).unwrap();
    // Reserve a free port for the robot, then hand it over.
    let robot_addr = UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap();
    let child = Command::new(binary("firmware-shim", "firmware-shim"))
        .args(["--udp", &robot_addr.to_string(), "--station", &station.local_addr().unwrap().to_string()])
        .args(["--effects", "none"])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let _robot = Running { child };

    let read = |buf: &mut [u8]| station.recv_from(buf).map(|(n, _)| n).unwrap_or(0);
    let got = collect_until(read, Duration::from_secs(5), |g| {
        g.iter().filter(|r| matches!(r, Ok(Uplink::Sample(_)))).count() >= 20
    });
    assert!(got.iter().filter(|r| matches!(r, Ok(Uplink::Sample(_)))).count() >= 20);

    let send = |cmd: Downlink| station.send_to(&frame(&cmd), robot_addr).unwrap();
    send(Downlink::Hello { protocol: 1 });
    send(Downlink::SetReference { seq: 1, motor: Motor::Right, rad_s: -6.0 });
    let got = collect_until(read, Duration::from_secs(5), |g| {
        g.iter().any(|r| matches!(r, Ok(Uplink::Params(p)) if p.reference_rad_s == [0.0, -6.0]))
    });
    assert!(got.iter().any(|r| matches!(r, Ok(Uplink::Hello { protocol: 1, .. }))));
    assert!(got.iter().any(|r| matches!(r, Ok(Uplink::Ack { seq: 1, status: Status::Ok }))));
    let got = collect_until(read, Duration::from_secs(5), |g| {
        g.iter().any(|r| matches!(r, Ok(Uplink::Sample(s)) if s.speed_rad_s[1] < -4.0))
    });
    assert!(
        got.iter().any(|r| matches!(r, Ok(Uplink::Sample(s)) if s.speed_rad_s[1] < -4.0)),
        "motor 2 runs backwards"
    );
}
