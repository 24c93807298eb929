//! The lab's line follower on the simulated tracks, seen by the station: its lap times from the
//! start line in the line byte against the simulator's ground truth, and odometry's distance
//! against the track's length.

use firmware_shim::sim::{SimOptions, SimulatedRobot};
use model::track::Track;
use protocol::{Decoder, Downlink, PERIOD_US, Uplink, encode};
use station::analysis::RunData;
use station::analysis::laps::{self, LapSource};
use station::link::{Event, Inbound};
use station::store::Store;

/// `seconds` of the lab's line follower on `track`, every frame into a store as the link hands
/// them over; returns the store and the simulator's body on the track.
fn run(track: &str, seconds: f64) -> (Store, SimulatedRobot) {
    let mut robot = SimulatedRobot::new(&SimOptions { track: Track::built_in(track), ..SimOptions::default() });
    // The lab's Lab 5 recovery for a track with a missing stretch (report, Listing 19).
    robot.firmware_mut().set_lost_turn(track == "oval-dashed");
    run_robot(robot, seconds)
}

/// [`run`] on a robot made by the caller.
fn run_robot(mut robot: SimulatedRobot, seconds: f64) -> (Store, SimulatedRobot) {
    let mut store = Store::new();
    let mut bytes = Vec::new();
    let mut decoder = Decoder::<Uplink>::new();
    let mut feed = |store: &mut Store, bytes: &mut Vec<u8>, k: u64| {
        for m in decoder.feed(bytes) {
            store.ingest(Inbound::at(k * 10_000_000, Event::Uplink(m.unwrap())));
        }
        bytes.clear();
    };
    for msg in [
        Downlink::Hello { protocol: protocol::PROTOCOL_VERSION },
        Downlink::SetLineFollow {
            seq: 1,
            following: true,
            base_speed_rad_s: station::line::LAB_BASE_SPEED_RAD_S,
            k: station::line::LAB_K,
        },
    ] {
        let mut frame = [0u8; protocol::MAX_FRAME_LEN];
        let n = encode(&msg, &mut frame).unwrap();
        robot.receive(&frame[..n], &mut bytes);
    }
    feed(&mut store, &mut bytes, 0);
    for k in 1..=(seconds * 100.0) as u64 {
        robot.tick(k * u64::from(PERIOD_US), &mut bytes);
        feed(&mut store, &mut bytes, k);
    }
    (store, robot)
}

#[test]
fn lap_times_from_the_line_byte_are_the_ground_truths_within_a_tick_and_a_half() {
    for track in ["oval", "circuit-a", "circuit-b"] {
        let (store, robot) = run(track, 75.0);
        let body = robot.on_track().unwrap();
        let truth: Vec<f64> = body.crossings_s.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(truth.len() >= 2, "{track}: the lab's controller completes laps ({truth:?})");
        let data = RunData::from_store(&store, track.into(), 0, None);
        assert_eq!(data.line.len(), data.t_s.len(), "{track}: a Line message beside every sample");
        let w = [data.speed_rad_s[0].as_slice(), data.speed_rad_s[1].as_slice()];
        let v = [data.voltage_v[0].as_slice(), data.voltage_v[1].as_slice()];
        let (source, found) = laps::laps_of(&data.t_s, w, Some(v), &data.line, &[]);
        assert_eq!(source, LapSource::StartLine, "{track}");
        let times: Vec<f64> = found.iter().map(|l| l.time_s).collect();
        eprintln!("{track}: laps {times:?}, ground truth {truth:?}, track {:.3} m", body.track.length_m());
        assert_eq!(times.len(), truth.len(), "{track}: {times:?} against {truth:?}");
        for (got, want) in times.iter().zip(&truth) {
            // Each end is placed on the tick grid, half a tick either way, plus what the
            // sensor's 8 mm pitch adds at the crossing's speed.
            assert!((got - want).abs() <= 0.015, "{track}: lap of {got} s, ground truth {want} s");
        }
        // With no slip, odometry's path is the body's: within 3 % of the track per lap.
        for l in &found {
            let off = (l.odometry_distance_m - body.track.length_m()).abs() / body.track.length_m();
            assert!(
                off < 0.03,
                "{track}: lap {} odometry {} m on a {} m track",
                l.lap,
                l.odometry_distance_m,
                body.track.length_m()
            );
            assert_eq!(l.line_lost, Some(0), "{track}: the line is never lost on a solid track");
            assert!(l.yaw_error_rms.unwrap() > 0.0);
        }
        assert_eq!(found.iter().filter(|l| l.best).count(), 1);
    }
}

#[test]
fn a_dashed_track_loses_the_line_and_says_how_often() {
    let (store, _robot) = run("oval-dashed", 60.0);
    let data = RunData::from_store(&store, "dashed".into(), 0, None);
    let w = [data.speed_rad_s[0].as_slice(), data.speed_rad_s[1].as_slice()];
    let (source, found) = laps::laps_of(&data.t_s, w, None, &data.line, &[]);
    assert_eq!(source, LapSource::StartLine);
    assert!(!found.is_empty());
    // Each lap crosses 8 gaps of the dashed straight and the missing stretch of the curve.
    for l in &found {
        assert!(l.line_lost.unwrap() >= 5, "lap {}: lost {:?}", l.lap, l.line_lost);
        assert!(l.line_lost_s.unwrap() > 0.2, "lap {}: lost for {:?} s", l.lap, l.line_lost_s);
    }
}

#[test]
fn slipping_wheels_turn_odometry_short_and_the_effective_track_width_says_by_how_much() {
    // Without slip the laps turn 360° and the width holds the nominal 0.165 m.
    let (store, _) = run("oval", 75.0);
    let data = RunData::from_store(&store, "oval".into(), 0, None);
    let w = [data.speed_rad_s[0].as_slice(), data.speed_rad_s[1].as_slice()];
    let (source, found) = laps::laps_of(&data.t_s, w, None, &data.line, &[]);
    let t = laps::effective_track_width(&found, source).unwrap();
    assert!(!t.differs && (t.effective_m - 0.165).abs() < 0.003, "{t:?}");
    // The wheels turning the robot as if 0.165 · 310/360 m apart: odometry, with the nominal
    // width, turns a lap by 310° as the lab's did, and the width comes out at that, its
    // interval excluding the nominal.
    let narrow = 0.165 * 310.0 / 360.0;
    let mut robot = SimulatedRobot::new(&SimOptions { track: Track::built_in("oval"), ..SimOptions::default() });
    robot.on_track_mut().unwrap().track_width_m = narrow;
    let (store, _) = run_robot(robot, 75.0);
    let data = RunData::from_store(&store, "wide".into(), 0, None);
    let w = [data.speed_rad_s[0].as_slice(), data.speed_rad_s[1].as_slice()];
    let (source, found) = laps::laps_of(&data.t_s, w, None, &data.line, &[]);
    assert_eq!(source, LapSource::StartLine);
    let t = laps::effective_track_width(&found, source).unwrap();
    eprintln!("{t:?}");
    assert!(t.differs, "{t:?}");
    let [lo, hi] = t.interval_m.unwrap();
    assert!(lo <= narrow + 0.003 && hi >= narrow - 0.003, "{t:?}");
    assert!((t.turned_deg - 310.0).abs() < 5.0, "{t:?}");
}
