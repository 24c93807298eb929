//! A student's own floats in the course stream (`integral1[V],error1[rad/s]` after the course's
//! `w1,w2,u1,u2`): a test robot writes the frames to a pty, the station stores them beside the
//! built-in traces (what the plots draw), records them, replays the recording and exports it to
//! CSV, every value the same float as sent, and a NaN kept as missing and counted.

use std::io::{Read, Write};
use std::sync::Arc;
use std::time::{Duration, Instant};

use serialport::{SerialPort, TTYPort};
use station::link::{LinkConfig, Source};
use station::session::Session;

const FRAMES: u32 = 300;

/// The robot's two signals at tick `k`: an integrator, and an error with a NaN every 50 ticks
/// (a student's division by zero).
fn signals(k: u32) -> (f32, f32) {
    let integral = 0.013 * k as f32;
    let error = if k % 50 == 7 { f32::NAN } else { 1.0 / (k as f32 + 3.0) };
    (integral, error)
}

/// Writes the course frames once the station's `'A'` arrives, a tick every 2 ms.
fn robot(mut master: TTYPort) {
    master.set_timeout(Duration::from_millis(20)).unwrap();
    let mut b = [0u8; 64];
    let deadline = Instant::now() + Duration::from_secs(10);
    while !matches!(master.read(&mut b), Ok(n) if b[..n].contains(&protocol::legacy::START)) {
        if Instant::now() > deadline {
            return;
        }
    }
    let mut out = [0u8; 64];
    for k in 0..FRAMES {
        let (integral, error) = signals(k);
        let n = protocol::legacy::encode(&[0.1 * k as f32, 0.0, 1.5, 0.0, integral, error], &mut out).unwrap();
        master.write_all(&out[..n]).unwrap();
        std::thread::sleep(Duration::from_millis(2));
    }
    std::thread::sleep(Duration::from_millis(300));
}

/// The store's user signals, by index, as the floats they hold.
fn stored(s: &Session) -> Vec<Vec<f32>> {
    let user = &s.store().user;
    (0..user.names.len()).map(|i| user.trace(i).unwrap().values().to_vec()).collect()
}

fn same_floats(got: &[f32], want: impl Iterator<Item = f32>) -> bool {
    got.iter().zip(want).all(|(a, b)| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()))
}

#[test]
fn a_students_own_signals_are_stored_recorded_replayed_and_exported() {
    let (master, slave) = TTYPort::pair().unwrap();
    let path = slave.name().unwrap();
    let robot = std::thread::spawn(move || robot(master));
    let layout: protocol::legacy::Layout = "w1,w2,u1,u2,integral1[V],error1[rad/s]".parse().unwrap();
    let dir = std::env::temp_dir().join(format!("gs-user-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mcap = dir.join("user.mcap");

    let mut s = Session::new(Arc::new(|| {}));
    s.connect(LinkConfig { source: Source::Serial { path, baud: 115_200 }, legacy: Some(layout) });
    s.start_recording_to(&mcap);
    let deadline = Instant::now() + Duration::from_secs(15);
    while s.store().series.len() < FRAMES as usize && Instant::now() < deadline {
        s.wait_and_drain(Duration::from_millis(20), Duration::from_millis(20));
    }
    s.close();
    drop(slave);
    robot.join().unwrap();

    // Stored beside the built-in traces, named with their units; a NaN counted as missing.
    let user = &s.store().user;
    let names: Vec<(&str, &str)> = user.names.iter().map(|(n, u)| (n.as_str(), u.as_str())).collect();
    assert_eq!(names, [("integral1", "V"), ("error1", "rad/s")]);
    assert_eq!(s.store().series.len(), FRAMES as usize, "every frame arrived");
    assert_eq!(user.missing, [0, 6], "six NaNs in the error, none in the integrator");
    let live = stored(&s);
    assert!(same_floats(&live[0], (0..FRAMES).map(|k| signals(k).0)));
    assert!(same_floats(&live[1], (0..FRAMES).map(|k| signals(k).1)));

    // Replayed from the recording: the same names, the same floats, the same missing count.
    let mut r = Session::new(Arc::new(|| {}));
    r.open_replay(&mcap, 1e9);
    let deadline = Instant::now() + Duration::from_secs(10);
    while r.store().series.len() < FRAMES as usize && Instant::now() < deadline {
        r.wait_and_drain(Duration::from_millis(20), Duration::from_millis(20));
    }
    assert_eq!(r.store().user.names, s.store().user.names);
    assert_eq!(r.store().user.missing, [0, 6]);
    let replayed = stored(&r);
    for (a, b) in replayed.iter().zip(&live) {
        assert!(same_floats(a, b.iter().copied()), "the replay holds the floats recorded");
    }

    // Exported: a column each, headed as the layout names it, the same floats, empty where
    // missing.
    let mut csv = Vec::new();
    station::record::export::csv(r.store(), &mut csv, |_| {}).unwrap();
    let mut rows = csv::Reader::from_reader(csv.as_slice());
    let headers = rows.headers().unwrap().clone();
    let at = |name: &str| headers.iter().position(|h| h == name).unwrap_or_else(|| panic!("{name} in {headers:?}"));
    let (integral, error) = (at("integral1[V]"), at("error1[rad/s]"));
    for (k, row) in rows.records().enumerate() {
        let row = row.unwrap();
        let (want_i, want_e) = signals(k as u32);
        assert_eq!(row[integral].parse::<f32>().unwrap().to_bits(), want_i.to_bits());
        if want_e.is_nan() {
            assert_eq!(&row[error], "", "row {k}: missing is empty");
        } else {
            assert_eq!(row[error].parse::<f32>().unwrap().to_bits(), want_e.to_bits(), "row {k}");
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}
