//! The lab's line follower on the simulated tracks: the firmware's controller, driven over the
//! wire as the station drives it, on the lab robot's motors (dead zones, ceilings, ripple).

use firmware_shim::line::{LAB_BASE_SPEED_RAD_S, LAB_K};
use firmware_shim::sim::{SimOptions, SimulatedRobot};
use model::track::Track;
use protocol::{Decoder, Downlink, PERIOD_US, Uplink, encode};

fn send(robot: &mut SimulatedRobot, msg: &Downlink) -> Vec<Uplink> {
    let mut frame = [0u8; protocol::MAX_FRAME_LEN];
    let n = encode(msg, &mut frame).unwrap();
    let mut out = Vec::new();
    robot.receive(&frame[..n], &mut out);
    Decoder::<Uplink>::new().feed(&out).map(Result::unwrap).collect()
}

/// Runs `seconds` of line following at `base`/`k` on `track`; returns the robot, the decoded
/// uplink and the largest distance of the axle from the centreline.
fn follow(track: &str, base: f32, k: f32, seconds: f64) -> (SimulatedRobot, Vec<Uplink>, f64) {
    let mut robot = SimulatedRobot::new(&SimOptions { track: Track::built_in(track), ..SimOptions::default() });
    send(&mut robot, &Downlink::Hello { protocol: 3 });
    let acked = send(&mut robot, &Downlink::SetLineFollow { seq: 1, following: true, base_speed_rad_s: base, k });
    assert!(acked.iter().any(|m| matches!(m, Uplink::Ack { seq: 1, status: protocol::Status::Ok })), "{acked:?}");
    let mut out = Vec::new();
    let mut worst: f64 = 0.0;
    let ticks = (seconds * 100.0) as u64;
    for k in 1..=ticks {
        robot.tick(k * u64::from(PERIOD_US), &mut out);
        worst = worst.max(robot.on_track().unwrap().off_line_m());
    }
    let up = Decoder::<Uplink>::new().feed(&out).map(Result::unwrap).collect();
    (robot, up, worst)
}

#[test]
fn the_labs_controller_laps_every_track() {
    for track in ["oval", "circuit-a", "circuit-b"] {
        let (robot, up, worst) = follow(track, LAB_BASE_SPEED_RAD_S, LAB_K, 60.0);
        let body = robot.on_track().unwrap();
        let laps: Vec<f64> = body.crossings_s.windows(2).map(|w| w[1] - w[0]).collect();
        eprintln!("{track}: worst {:.1} mm off the line, lap times {laps:?}", worst * 1000.0);
        assert!(laps.len() >= 2, "{track}: {laps:?}");
        assert!(worst < 0.03, "{track}: left the line by {worst} m");
        let lines = up.iter().filter(|m| matches!(m, Uplink::Line(_))).count();
        assert_eq!(lines, 6000, "{track}: a Line message every tick");
    }
}
