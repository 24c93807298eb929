//! `groundstation frf` on a PRBS experiment of the built-in robot: the response, its
//! coherence, and the bandwidth and delay read off it, as JSON a script can take.

use std::process::Command;

use e2e_tests::binary;
use serde_json::Value;

fn station() -> Command {
    Command::new(binary("groundstation", "groundstation"))
}

#[test]
fn a_prbs_run_gives_a_coherent_response_with_its_bandwidth_and_delay() {
    let out = std::env::temp_dir().join(format!("gs-frf-{}.mcap", std::process::id()));
    let run = station()
        .args(["experiment", "--sim", "--seed", "3", "--plan", "prbs", "--motor", "1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let res = station().arg("frf").arg(&out).args(["--motor", "1", "--json"]).output().unwrap();
    assert!(res.status.success(), "{}", String::from_utf8_lossy(&res.stderr));
    let j: Value = serde_json::from_slice(&res.stdout).unwrap();
    let m = &j["motors"][0];
    assert_eq!(m["motor"], 1);
    assert!(m["warning"].is_null(), "an open-loop PRBS needs no closed-loop warning: {}", m["warning"]);
    let points = m["points"].as_array().unwrap();
    assert!(points.len() >= 20, "{}", points.len());
    for key in ["hz", "magnitude_db", "phase_deg", "coherence", "flagged"] {
        assert!(points[0].get(key).is_some(), "{key} in {}", points[0]);
    }
    let coherent = points.iter().filter(|p| p["hz"].as_f64().unwrap() < 3.0 && p["flagged"] == false).count();
    let below_3_hz = points.iter().filter(|p| p["hz"].as_f64().unwrap() < 3.0).count();
    assert!(coherent * 10 >= below_3_hz * 8, "the PRBS excites the motor below 3 Hz: {coherent}/{below_3_hz}");
    // The lab motor's corner (T ≈ 0.3–0.7 s) is near 0.2–0.6 Hz; the delay a few ticks.
    let bw = m["bandwidth_hz"].as_f64().unwrap();
    assert!((0.15..1.5).contains(&bw), "{bw}");
    let [lo, hi] = [m["bandwidth_interval_hz"][0].as_f64().unwrap(), m["bandwidth_interval_hz"][1].as_f64().unwrap()];
    assert!(lo <= bw && bw <= hi);
    let delay = m["delay_s"].as_f64().unwrap();
    assert!((0.0..0.2).contains(&delay), "{delay}");
    // The fitted models beside it, at the same frequencies: the extended one (simulated at
    // this run's amplitude) nearer the measurement than the linear baseline below 2 Hz.
    let (base, ext) = (m["models"]["baseline"].as_array().unwrap(), m["models"]["extended"].as_array().unwrap());
    assert_eq!(base.len(), points.len());
    assert_eq!(ext.len(), points.len());
    let miss = |model: &[Value]| -> f64 {
        points
            .iter()
            .zip(model)
            .filter(|(p, _)| p["hz"].as_f64().unwrap() < 2.0)
            .map(|(p, q)| (p["magnitude_db"].as_f64().unwrap() - q["magnitude_db"].as_f64().unwrap()).abs())
            .sum()
    };
    assert!(miss(ext) < miss(base), "extended {} against baseline {}", miss(ext), miss(base));

    // The experiment recorded what it measured as it ended (`/station/frf`, the estimate
    // without models), valid against its schema for the independent reader, and a replay
    // reads it back: the same frequencies as `frf` on the file, the same gains where coherent.
    recorded_response_matches(&out, points);

    // The same response as CSV and as an HTML page of Bode plots.
    let csv_path = std::env::temp_dir().join(format!("gs-frf-{}.csv", std::process::id()));
    let page_dir = std::env::temp_dir().join(format!("gs-frf-report-{}", std::process::id()));
    let res = station()
        .arg("frf")
        .arg(&out)
        .args(["--motor", "1", "--csv"])
        .arg(&csv_path)
        .arg("--report")
        .arg(&page_dir)
        .output()
        .unwrap();
    assert!(res.status.success(), "{}", String::from_utf8_lossy(&res.stderr));
    exported_csv_matches(&csv_path, points, base, ext);
    bode_page_has_its_plots(&page_dir.join("index.html"), &["motor1_bode_magnitude.png", "motor1_bode_phase.png"]);
    // `analyze --report` on the same run gets the Bode plots too.
    let analysed = std::env::temp_dir().join(format!("gs-frf-analyze-{}", std::process::id()));
    let res = station().arg("analyze").arg(&out).arg("--report").arg(&analysed).output().unwrap();
    assert!(res.status.success(), "{}", String::from_utf8_lossy(&res.stderr));
    bode_page_has_its_plots(&analysed.join("index.html"), &["motor1_bode_magnitude.png", "motor1_coherence.png"]);
    for dir in [&page_dir, &analysed] {
        let _ = std::fs::remove_dir_all(dir);
    }
    let _ = std::fs::remove_file(&csv_path);

    // A run that holds one voltage excites nothing: said, not a table of noise.
    let still = std::env::temp_dir().join(format!("gs-frf-still-{}.csv", std::process::id()));
    let mut text = String::from("t,w1,w2,u1,u2\n");
    for k in 0..1000 {
        text.push_str(&format!("{},5,5,3,3\n", f64::from(k) * 0.01));
    }
    std::fs::write(&still, text).unwrap();
    let res = station().arg("frf").arg(&still).output().unwrap();
    assert!(!res.status.success());
    assert!(
        String::from_utf8_lossy(&res.stderr).contains("nothing excites"),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
}

/// The CSV holds one row per frequency with the JSON's numbers, the models beside them.
fn exported_csv_matches(path: &std::path::Path, points: &[Value], base: &[Value], ext: &[Value]) {
    let mut reader = csv::Reader::from_path(path).unwrap();
    let headers = reader.headers().unwrap().clone();
    for column in [
        "motor",
        "hz",
        "magnitude_db",
        "phase_deg",
        "coherence",
        "flagged",
        "baseline_magnitude_db",
        "extended_phase_deg",
    ] {
        assert!(headers.iter().any(|h| h == column), "{column} in {headers:?}");
    }
    let col = |name: &str| headers.iter().position(|h| h == name).unwrap();
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), points.len(), "one row per frequency");
    let num = |r: &csv::StringRecord, name: &str| r[col(name)].parse::<f64>().unwrap();
    for (((r, p), b), e) in rows.iter().zip(points).zip(base).zip(ext) {
        assert_eq!(&r[col("motor")], "1");
        assert!((num(r, "hz") - p["hz"].as_f64().unwrap()).abs() < 1e-9);
        assert!((num(r, "magnitude_db") - p["magnitude_db"].as_f64().unwrap()).abs() < 1e-9);
        assert!((num(r, "coherence") - p["coherence"].as_f64().unwrap()).abs() < 1e-9);
        assert_eq!(&r[col("flagged")], if p["flagged"] == true { "true" } else { "false" });
        assert!((num(r, "baseline_magnitude_db") - b["magnitude_db"].as_f64().unwrap()).abs() < 1e-9);
        assert!((num(r, "extended_phase_deg") - e["phase_deg"].as_f64().unwrap()).abs() < 1e-9);
        assert!(
            num(r, "magnitude_low_db") <= num(r, "magnitude_db")
                && num(r, "magnitude_db") <= num(r, "magnitude_high_db")
        );
    }
}

/// The page links each plot, and each is a PNG that was written.
fn bode_page_has_its_plots(page: &std::path::Path, plots: &[&str]) {
    let html = std::fs::read_to_string(page).unwrap();
    assert!(html.contains("<h2>Frequency response</h2>"), "{html}");
    assert!(html.contains("−3 dB bandwidth"), "the bandwidth is said");
    for plot in plots {
        assert!(html.contains(&format!("src=\"{plot}\"")), "{plot} linked");
        let png = std::fs::read(page.with_file_name(plot)).unwrap();
        assert_eq!(&png[1..4], b"PNG", "{plot}");
        assert!(png.len() > 5_000, "{plot} has lines drawn: {} bytes", png.len());
    }
}

/// The `/station/frf` message the experiment recorded, against `frf`'s own `points`.
fn recorded_response_matches(file: &std::path::Path, points: &[Value]) {
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("python/check_recording.py");
    let check = Command::new("python3").arg(script).arg(file).output().unwrap();
    assert!(check.status.success(), "{}", String::from_utf8_lossy(&check.stdout));
    let v: Value = serde_json::from_slice(&check.stdout).unwrap();
    assert_eq!(v["schema_errors"], 0, "{v}");
    assert_eq!(v["topics"]["/station/frf"], 1, "one response, motor 1's: {v}");

    use station::link::{Event, Inbound, Lifecycle};
    let link = station::record::replay::open(file, std::sync::Arc::new(|| {})).unwrap();
    let mut store = station::store::Store::new();
    loop {
        match link.recv_timeout(std::time::Duration::from_secs(10)) {
            Some(Inbound { event: Event::Link(Lifecycle::OpenFailed { reason }), .. }) => panic!("{reason}"),
            Some(Inbound { event: Event::Link(Lifecycle::ReplayLoaded { .. }), .. }) => break,
            Some(e) => store.ingest(e),
            None => panic!("the replay ended without saying so"),
        }
    }
    let [f] = store.frequency_responses.as_slice() else { panic!("{:?}", store.frequency_responses) };
    assert_eq!(f.motor, protocol::Wheel::Left);
    assert!(f.models.is_none(), "recorded as the experiment ends: the estimate alone");
    assert_eq!(f.points.len(), points.len());
    let mut compared = 0;
    for (q, p) in f.points.iter().zip(points) {
        assert!((q.hz - p["hz"].as_f64().unwrap()).abs() < 1e-9);
        if q.hz < 3.0 && !q.flagged && p["flagged"] == false {
            let db = p["magnitude_db"].as_f64().unwrap();
            assert!((q.magnitude_db - db).abs() < 1.0, "{} Hz: recorded {} dB, frf {db} dB", q.hz, q.magnitude_db);
            compared += 1;
        }
    }
    assert!(compared >= 10, "{compared} coherent frequencies compared");
}

/// `experiment --plan frf-pair` on the built-in lab robot's motor 1: the same PRBS at ±0.9 V
/// and at ±2.7 V about 3 V. The small swing stays on the straight part of the static curve;
/// the large one dips into the dead zone (the wheel stops at 0.3 V) and reaches the ceiling,
/// so the gain measured there falls — the describing function's view — and the sentence
/// names why. Both responses are recorded, each with its swing.
#[test]
fn the_pair_measures_a_lower_gain_at_the_large_swing_and_says_why() {
    let out = std::env::temp_dir().join(format!("gs-frf-pair-{}.mcap", std::process::id()));
    let run = station()
        .args(["experiment", "--sim", "--seed", "3", "--plan", "frf-pair", "--motor", "1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let text = String::from_utf8_lossy(&run.stdout).into_owned();
    let line = text.lines().find(|l| l.starts_with("motor 1 (left): the gain at ±2.70 V about 3.00 V against ±0.90 V"));
    let line = line.unwrap_or_else(|| panic!("{text}"));
    let after = line.split("up to 1 Hz: ").nth(1).unwrap();
    let shift: f64 = after.split(" dB").next().unwrap().parse().unwrap();
    assert!(shift < -2.0, "the large swing's gain is lower: {line}");
    assert!(line.contains("below the dead zone's"), "{line}");
    assert!(!text.contains("motor 2"), "only motor 1 was driven: {text}");

    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("python/check_recording.py");
    let check = Command::new("python3").arg(script).arg(&out).output().unwrap();
    let v: Value = serde_json::from_slice(&check.stdout).unwrap();
    assert_eq!(v["schema_errors"], 0, "{v}");
    assert_eq!(v["topics"]["/station/frf"], 2, "one response per amplitude: {v}");

    // `frf` on the recording says the same, as JSON, and draws both gains in its report.
    let dir = std::env::temp_dir().join(format!("gs-frf-pair-report-{}", std::process::id()));
    let frf = station().arg("frf").arg(&out).args(["--json", "--report"]).arg(&dir).output().unwrap();
    assert!(frf.status.success(), "{}", String::from_utf8_lossy(&frf.stderr));
    let json: Value = serde_json::from_slice(&frf.stdout).unwrap();
    let pairs = json["pairs"].as_array().unwrap();
    assert_eq!(pairs.len(), 1, "{json}");
    assert_eq!(pairs[0]["motor"], 1);
    assert!((pairs[0]["shift_db"].as_f64().unwrap() - shift).abs() < 0.05, "{} against {shift}", pairs[0]);
    assert_eq!(pairs[0]["sentence"].as_str(), Some(line));
    let png = std::fs::read(dir.join("motor1_frf_pair.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let page = std::fs::read_to_string(dir.join("index.html")).unwrap();
    assert!(page.contains("Amplitude dependence") && page.contains("motor1_frf_pair.png"), "{page}");
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_file(&out);
}
