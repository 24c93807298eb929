//! The XY view: one trace against another, and over one motor's speed against its voltage the
//! steady levels with the fitted static curve, its band and the baseline's straight line.

use super::*;
use station::analysis::xy::Xy;

/// The one PNG and CSV saved under `stem` in `exports`.
pub(super) fn saved(exports: &std::path::Path, stem: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let files: Vec<std::path::PathBuf> = std::fs::read_dir(exports)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with(&format!("{stem}-")))
        .collect();
    let pick = |ext: &str| files.iter().find(|p| p.extension().is_some_and(|e| e == ext)).cloned().unwrap();
    assert_eq!(files.len(), 2, "{files:?}");
    (pick("png"), pick("csv"))
}

fn shown(h: &Harness<'static, StationApp>) -> Xy {
    h.state().xy.shown().cloned().expect("the XY view computed what it shows")
}

/// The fitted curve's value at `v`, between its drawn points.
fn at(curve: &[[f64; 2]], v: f64) -> f64 {
    let k = curve.partition_point(|p| p[0] < v).clamp(1, curve.len() - 1);
    let (a, b) = (curve[k - 1], curve[k]);
    a[1] + (b[1] - a[1]) * (v - a[0]) / (b[0] - a[0])
}

/// A staircase on motor 1 (the experiment for the static curve), analysed: speed against
/// voltage over the whole session draws the levels it held and the fitted static curve (dead
/// zone, ceiling) through them, well inside the baseline's straight line's miss; the sentence
/// under the controls says so with the same numbers. Command against voltage is a pair without
/// a curve.
#[test]
fn the_static_curve_is_drawn_over_the_steady_levels() {
    // A fixed file name: the status bar names it, and the figure must be the same every run.
    let dir = std::env::temp_dir().join("gs-ui-xy");
    let _ = std::fs::remove_dir_all(&dir);
    let mut app = app(21);
    app.session.set_recordings_dir(dir.clone());
    let mut h = tall_harness(app, 1300.0);
    advance(&mut h, 20);
    h.get_by_label("Experiment").click();
    h.run_steps(2);
    let plan = station::experiment::plan::Plan::new(station::experiment::plan::PlanKind::Staircase, 6.0);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("staircase.mcap");
    h.state_mut().session.start_experiment(plan, protocol::Motor::Left, None, Some(&file)).unwrap();
    h.run_steps(2);
    for _ in 0..1000 {
        if h.state().session.experiment().is_none() {
            break;
        }
        advance_by(&mut h, 100, 10);
    }
    assert!(h.state().session.experiment().is_none(), "the staircase ended");
    h.get_by_role_and_label(Role::Button, "Analyse the experiment").click();
    h.run_steps(1);
    analysis::wait_for_analysis(&mut h);
    h.get_by_role_and_label(Role::Button, "Analysis").click();
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "XY").click();
    h.run_steps(3);
    h.get_by_label_contains("the whole session").click();
    h.run_steps(3);
    let xy = shown(&h);
    assert_eq!(xy.samples, h.state().session.store().series.len(), "every sample of the session");
    let c = xy.curve.as_ref().expect("the analysed motor's static curve");
    assert!(c.terms.contains(&"dead_zone") && c.terms.contains(&"saturation"), "{:?}", c.terms);
    // Levels both ways, from the dead zone's edge up to the ceiling.
    let (fwd, rev) = (xy.steady.iter().filter(|p| p[0] > 0.0).count(), xy.steady.iter().filter(|p| p[0] < 0.0).count());
    assert!(fwd >= 8 && rev >= 8, "{:?}", xy.steady);
    assert!(xy.steady.iter().any(|p| p[1] > 11.0), "the ceiling is held: {:?}", xy.steady);
    for p in &xy.steady {
        let off = (p[1] - at(&c.fitted, p[0])).abs();
        assert!(off < 1.0, "the curve passes by the level {p:?}: {off} rad/s off");
    }
    for b in &c.band {
        let f = at(&c.fitted, b[0]);
        assert!(b[1] <= f + 1e-9 && f <= b[2] + 1e-9, "the band holds the curve: {b:?} {f}");
    }
    let (f, b) = (c.fitted_rms_rad_s.unwrap(), c.baseline_rms_rad_s.unwrap());
    assert!(f < 0.5 && b > 2.0 * f, "fitted {f} rad/s RMS, baseline {b}");
    h.get_by_label_contains(&format!("the levels lie {f:.2} rad/s RMS from it, {b:.2} rad/s from the baseline"));
    println!("xy: {fwd}+{rev} levels, fitted curve {f:.2} rad/s RMS off them, baseline {b:.2}");
    // The docs' figure. The experiment's commands reach the stepped robot through the link's
    // thread, so a busy machine shifts a level by a tick and the pixels with it: the figure is
    // drawn when asked for (UPDATE_SNAPSHOTS=1), and what it shows is asserted above.
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() {
        h.snapshot("xy_static_curve");
    }

    // Saved as shown: a PNG with the figure, and a CSV of every sample of the span with the
    // levels and curves beside them.
    h.get_by_role_and_label(Role::Button, "Save PNG + CSV").click();
    h.run_steps(2);
    let exports = dir.join("exports");
    let (png, csv) = saved(&exports, "xy");
    let pm = tiny_skia::Pixmap::decode_png(&std::fs::read(&png).unwrap()).unwrap();
    assert_eq!((pm.width(), pm.height()), (1600, 900));
    let mut reader = csv::Reader::from_path(&csv).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(str::to_owned).collect();
    assert_eq!(header[..3], ["t [s]", "voltage 1 [V]", "speed 1 [rad/s]"]);
    assert!(header.contains(&"fitted speed [rad/s]".to_owned()) && header.contains(&"steady speed [rad/s]".to_owned()));
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), xy.samples, "every sample of the span");
    let steady_col = header.iter().position(|h| h == "steady speed [rad/s]").unwrap();
    assert_eq!(rows.iter().filter(|r| !r[steady_col].is_empty()).count(), xy.steady.len());
    h.get_by_label_contains(&format!("saved {}", csv.file_name().unwrap().to_string_lossy()));

    h.get_by_role_and_label(Role::Button, "command against voltage").click();
    h.run_steps(3);
    let windup = shown(&h);
    assert_eq!((windup.x, windup.y), (Signal::Voltage(0), Signal::Command(0)));
    assert!(windup.curve.is_none() && windup.steady.is_empty());
    assert!(h.query_by_label_contains("steady levels (diamonds)").is_none());
    let _ = std::fs::remove_dir_all(dir);
}
