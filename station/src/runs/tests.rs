//! The runs listing on a folder of the station's own recordings, a CSV, a damaged file and a
//! foreign one; the index reused, rebuilt where a file changed, and deleted without loss.

use std::time::Duration;

use super::*;
use crate::experiment::plan::{Plan, PlanKind};
use crate::link::{Clock, LinkConfig, Source};
use crate::session::{Pace, Session};

fn folder(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gs-runs-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A short step-response experiment of the stepped simulated robot, recorded into `dir`.
fn record(dir: &Path, name: &str) -> PathBuf {
    let source =
        Source::Sim { effects: model::EffectsSpec::lab(), seed: 4, clock: Clock::Stepped, demo: false, track: None };
    let mut s = Session::new(std::sync::Arc::new(|| {}));
    let pace = s.connect_for_run(LinkConfig { source, legacy: None }, false).unwrap();
    s.wait_for_robot(pace, Duration::from_secs(5));
    let path = dir.join(name);
    s.start_experiment(Plan::new(PlanKind::StepResponse, 6.0), protocol::Motor::Left, Some(5.5), Some(&path)).unwrap();
    let never = std::sync::atomic::AtomicBool::new(false);
    s.run_experiment_to_end(Pace::Stepped, &never, |_| {}).unwrap();
    s.close();
    path
}

#[test]
fn a_folder_lists_every_run_and_names_what_it_cannot_read() {
    let dir = folder("list");
    record(&dir, "a.mcap");
    let mut csv = String::from("t,w1,w2,u1,u2\n");
    for k in 0..200 {
        csv.push_str(&format!(
            "{},{},0,{},0\n",
            f64::from(k) * 0.01,
            if k > 50 { 3.0 } else { 0.0 },
            if k > 40 { 3.0 } else { 0.0 }
        ));
    }
    std::fs::write(dir.join("b.csv"), csv).unwrap();
    std::fs::write(dir.join("c.mcap"), b"\x89PNG not a recording").unwrap();
    std::fs::write(dir.join("notes.txt"), b"not a run").unwrap();
    let l = list(&dir).unwrap();
    let names: Vec<&str> = l.runs.iter().map(|r| r.file.as_str()).collect();
    assert_eq!(names, ["a.mcap", "b.csv", "c.mcap"]);
    let a = &l.runs[0];
    assert_eq!((a.format.as_str(), a.source.as_str()), ("mcap", "simulated"), "{a:?}");
    assert_eq!(a.plan.as_deref(), Some("step-response"));
    assert!(a.start.as_deref().is_some_and(|s| s.ends_with('Z')), "{a:?}");
    assert!(a.duration_s > 3.0 && a.firmware.is_some() && a.protocol.is_some(), "{a:?}");
    assert!(a.gains.is_some());
    assert_eq!(a.references_rad_s[0], vec![0.0, 4.0], "{a:?}");
    let b = &l.runs[1];
    assert_eq!((b.format.as_str(), b.source.as_str(), b.start.as_deref()), ("csv", "imported", None));
    let c = &l.runs[2];
    assert!(c.unreadable.as_deref().is_some_and(|r| !r.is_empty()), "{c:?}");
    assert_eq!((l.index.reused, l.index.read_again, l.index.not_written.as_deref()), (0, 3, None));

    // Listed again: every entry from the index, the same, and the index not written again.
    let stamp = || std::fs::metadata(dir.join(INDEX_NAME)).unwrap().modified().unwrap();
    let before = stamp();
    let again = list(&dir).unwrap();
    assert_eq!((again.index.reused, again.index.read_again), (3, 0));
    assert_eq!(again.runs, l.runs);
    assert_eq!(stamp(), before, "an unchanged folder's listing writes nothing");
    // A file changed is read again; a file gone leaves the list and the index.
    std::fs::write(dir.join("b.csv"), "t,w1,w2,u1,u2\n0,0,0,0,0\n").unwrap();
    std::fs::remove_file(dir.join("c.mcap")).unwrap();
    let changed = list(&dir).unwrap();
    assert_eq!(changed.runs.len(), 2);
    assert_eq!((changed.index.reused, changed.index.read_again), (1, 1));
    assert!(changed.runs[1].unreadable.is_some(), "one sample is too short: {:?}", changed.runs[1]);
    // Deleting the index loses nothing; a garbled one is rebuilt.
    std::fs::remove_file(dir.join(INDEX_NAME)).unwrap();
    assert_eq!(list(&dir).unwrap().runs, changed.runs);
    std::fs::write(dir.join(INDEX_NAME), b"{garbled").unwrap();
    let rebuilt = list(&dir).unwrap();
    assert_eq!((rebuilt.runs.clone(), rebuilt.index.read_again), (changed.runs, 2));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_missing_folder_is_said_in_one_sentence() {
    let e = list(Path::new("/nonexistent/recordings")).unwrap_err().to_string();
    assert!(e.starts_with("/nonexistent/recordings: not a folder of recordings"), "{e}");
}

#[test]
fn held_references_are_the_levels_held_a_second_or_more() {
    let t: Vec<f64> = (0..500).map(|k| f64::from(k) * 0.01).collect();
    let r: Vec<f64> = (0..500)
        .map(|k| {
            if k < 150 {
                0.0
            } else if k < 155 {
                2.0
            } else if k < 300 {
                8.0
            } else {
                0.0
            }
        })
        .collect();
    assert_eq!(held_references(&t, &r), vec![0.0, 8.0, 0.0]);
    assert!(held_references(&t, &vec![f64::NAN; 500]).is_empty());
}

#[test]
fn the_drive_mode_is_read_off_the_labs_names_and_nothing_else() {
    use crate::recorded::DriveMode;
    assert_eq!(drive_mode_of_name("dataM1_10M2_10FB_WINDUP.mat"), Some(DriveMode::Brake));
    assert_eq!(drive_mode_of_name("dataM1_10M2_10FC.mat"), Some(DriveMode::Coast));
    assert_eq!(drive_mode_of_name("step_coast.mcap"), Some(DriveMode::Coast));
    assert_eq!(drive_mode_of_name("run-Brake-2.csv"), Some(DriveMode::Brake));
    // Letters that only happen to spell it, or both at once, say nothing.
    assert_eq!(drive_mode_of_name("FBIdata.mat"), None);
    assert_eq!(drive_mode_of_name("piM1_10_M2_10.mat"), None);
    assert_eq!(drive_mode_of_name("FB_vs_FC.mat"), None);
}
