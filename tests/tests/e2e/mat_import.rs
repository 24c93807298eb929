//! The lab's MATLAB recordings, end to end: files written by SciPy's `savemat` in exactly the
//! DataLogTest layout (a `data` struct, `time`, a 2×1 `signals` cell, NaN padding to 100 000),
//! from runs of the simulated robot, opened by `info`, `export`, `analyze` and `import`; and
//! the files that go wrong: truncated, not MAT at all, v7.3.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use e2e_tests::binary;
use serde_json::Value;

fn station() -> Command {
    Command::new(binary("groundstation", "groundstation"))
}

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("gs-mat-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ok(out: Output) -> Output {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    out
}

/// A closed-loop `step-response` run of the built-in robot, recorded and exported as CSV
/// (made once for every test here).
fn steps_csv() -> &'static (PathBuf, PathBuf) {
    static RUN: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    RUN.get_or_init(|| {
        let (mcap, csv) = (dir().join("steps.mcap"), dir().join("steps.csv"));
        ok(station()
            .args(["experiment", "--sim", "--seed", "5", "--plan", "step-response", "--out"])
            .arg(&mcap)
            .output()
            .unwrap());
        ok(station().arg("export").arg(&mcap).arg("--csv").arg(&csv).output().unwrap());
        (mcap, csv)
    })
}

/// Writes `out` with SciPy from `csvs`, the second pair being voltages (`u`) or references (`r`).
fn write_mat(out: &Path, csvs: &[&Path], second: &str, numbered: bool) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("python/write_mat.py");
    let mut cmd = Command::new("python3");
    cmd.arg(script).arg(out).args(csvs).args(["--second", second]);
    if numbered {
        cmd.args(["--names", "numbered"]);
    }
    ok(cmd.output().expect("python3 with scipy (scripts/install-deps installs it)"));
}

fn info(file: &Path, extra: &[&str]) -> Value {
    let out = ok(station().arg("info").arg(file).arg("--json").args(extra).output().unwrap());
    serde_json::from_slice(&out.stdout).unwrap()
}

fn csv_rows(path: &Path) -> usize {
    std::fs::read_to_string(path).unwrap().lines().count() - 1
}

#[test]
fn both_layouts_are_read_the_padding_dropped_and_the_layout_said() {
    let (_, csv) = steps_csv();
    let n = csv_rows(csv) as u64;
    for (second, layout) in [("u", "w1,w2,u1,u2"), ("r", "w1,w2,r1,r2")] {
        let mat = dir().join(format!("steps_{second}.mat"));
        write_mat(&mat, &[csv], second, false);
        let i = info(&mat, &[]);
        assert_eq!(i["samples"], n, "the NaN padding after the run is not data: {i}");
        let how = i["imported"].as_str().unwrap();
        assert!(how.contains(&format!("layout {layout}")), "guessed {layout}: {how}");
        // --layout overrides the guess, and says so.
        let other = if second == "u" { "w1,w2,r1,r2" } else { "w1,w2,u1,u2" };
        let forced = info(&mat, &["--layout", other]);
        assert!(forced["imported"].as_str().unwrap().contains(&format!("layout {other}, as given")), "{forced}");
    }
}

#[test]
fn export_of_a_mat_file_gives_back_the_run_it_was_made_from() {
    let (_, csv) = steps_csv();
    let mat = dir().join("export_u.mat");
    write_mat(&mat, &[csv], "u", false);
    let back = dir().join("export_back.csv");
    ok(station().arg("export").arg(&mat).arg("--csv").arg(&back).output().unwrap());
    let (a, b) = (std::fs::read_to_string(csv).unwrap(), std::fs::read_to_string(&back).unwrap());
    assert_eq!(a.lines().count(), b.lines().count());
    let col = |text: &str, name: &str| -> Vec<f64> {
        let mut lines = text.lines();
        let i = lines.next().unwrap().split(',').position(|c| c == name).unwrap();
        lines.map(|l| l.split(',').nth(i).unwrap().parse().unwrap_or(f64::NAN)).collect()
    };
    for name in ["speed1_rad_s", "speed2_rad_s", "voltage1_v", "voltage2_v"] {
        let (x, y) = (col(&a, name), col(&b, name));
        assert!(x.iter().zip(&y).all(|(p, q)| (p - q).abs() < 1e-4), "{name} differs");
    }
}

/// A lap recording has speeds and references, no voltage: the voltage is rebuilt with the
/// firmware's PI (course gains by default), the analysis says so, and it finds what it finds on
/// the original recording, since the rebuild is what the firmware computed.
#[test]
fn references_without_voltages_are_rebuilt_with_the_firmware_pi_and_analysed() {
    let (mcap, csv) = steps_csv();
    let mat = dir().join("laps_r.mat");
    write_mat(&mat, &[csv], "r", false);
    let analyze = |f: &Path| -> Value {
        let out = ok(station().arg("analyze").arg(f).arg("--json").output().unwrap());
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let (from_mat, original) = (analyze(&mat), analyze(mcap));
    let note = from_mat["runs"][0]["note"].as_str().unwrap();
    assert!(note.contains("rebuilt from its references and speeds with the firmware's PI"), "{note}");
    assert!(note.contains("kp 3.98, ki 10"), "{note}");
    // `laps --json` gives the layout as its bare code, and how it was read in a field of its own.
    let out = ok(station().arg("laps").arg(&mat).arg("--json").output().unwrap());
    let laps: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(laps["runs"][0]["layout"], "w1,w2,r1,r2", "{laps}");
    let how = laps["runs"][0]["layout_note"].as_str().unwrap();
    assert!(how.contains("layout w1,w2,r1,r2") && how.contains("laps_r.mat"), "{how}");
    let motors = |v: &Value| v["baseline"]["motors"].as_array().unwrap().clone();
    let (a, b) = (motors(&from_mat), motors(&original));
    assert_eq!(a.len(), 2);
    for (a, b) in a.iter().zip(&b) {
        let gain = |m: &Value| m["gain_rad_s_per_v"].as_f64().unwrap();
        assert!((gain(a) / gain(b) - 1.0).abs() < 0.01, "{a} vs {b}");
    }
    // Other gains give another rebuild, and the note says whose gains they were.
    let out = ok(station().arg("analyze").arg(&mat).args(["--json", "--gains", "2,5,2,5"]).output().unwrap());
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["runs"][0]["note"].as_str().unwrap().contains("kp 2, ki 5"), "{v}");
}

/// `data_01`, `data_02`: each run becomes its own recording, with metadata saying where it came
/// from, read back by the PyPI MCAP reader; one `.mcap` for two runs is refused.
#[test]
fn import_converts_every_run_and_the_recordings_say_where_they_came_from() {
    let (_, csv) = steps_csv();
    let mat = dir().join("two_runs.mat");
    write_mat(&mat, &[csv, csv], "u", true);
    let out = dir().join("imported");
    let run = ok(station().arg("import").arg(&mat).arg("--out").arg(&out).output().unwrap());
    let said = String::from_utf8_lossy(&run.stderr);
    assert!(said.contains("(data_01)") && said.contains("(data_02)") && said.contains("layout w1,w2,u1,u2"), "{said}");
    for var in ["data_01", "data_02"] {
        let file = out.join(format!("two_runs_{var}.mcap"));
        let py = Command::new("python3")
            .arg("-c")
            .arg(
                "import sys, json\nfrom mcap.reader import make_reader\nr = make_reader(open(sys.argv[1], 'rb'))\n\
                 meta = {m.name: dict(m.metadata) for m in r.iter_metadata()}\n\
                 n = sum(1 for _ in r.iter_messages(topics=['/uplink/sample']))\nprint(json.dumps({'meta': meta, 'n': n}))",
            )
            .arg(&file)
            .output()
            .unwrap();
        let v: Value = serde_json::from_slice(&ok(py).stdout).unwrap();
        assert_eq!(v["n"], csv_rows(csv) as u64, "{v}");
        let import = &v["meta"]["import"];
        assert_eq!(import["variable"], var, "{v}");
        assert!(import["source_file"].as_str().unwrap().ends_with("two_runs.mat"), "{v}");
        assert_eq!(import["layout"], "w1,w2,u1,u2", "{v}");
    }
    // The lab's name for the driver's mode goes into the recording's session metadata.
    let braked = dir().join("dataM1_10M2_10FB.mat");
    write_mat(&braked, &[csv], "u", false);
    let file = dir().join("braked.mcap");
    ok(station().arg("import").arg(&braked).arg("--out").arg(&file).output().unwrap());
    let py = Command::new("python3")
        .arg("-c")
        .arg(
            "import sys\nfrom mcap.reader import make_reader\nr = make_reader(open(sys.argv[1], 'rb'))\n\
             print({m.name: dict(m.metadata) for m in r.iter_metadata()}['groundstation'].get('drive_mode'))",
        )
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(String::from_utf8_lossy(&ok(py).stdout).trim(), "brake");
    let one = station().arg("import").arg(&mat).arg("--out").arg(dir().join("one.mcap")).output().unwrap();
    assert_eq!(one.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&one.stderr).contains("name a folder"));
}

/// Bad files get one sentence naming the file, once, and exit 2 — never a panic.
#[test]
fn bad_files_get_one_clear_sentence_naming_them() {
    let (_, csv) = steps_csv();
    let good = dir().join("good.mat");
    write_mat(&good, &[csv], "u", false);
    let bytes = std::fs::read(&good).unwrap();
    let cut = dir().join("cut.mat");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let header_only = dir().join("header_only.mat");
    std::fs::write(&header_only, &bytes[..60]).unwrap();
    let not_mat = dir().join("notes.mat");
    std::fs::write(&not_mat, "this is a text file\n").unwrap();
    let v73 = dir().join("new.mat");
    let mut h5 =
        b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Dec 14 10:00:00 2026 HDF5 schema 1.00 .".to_vec();
    h5.resize(512, b' ');
    h5.extend_from_slice(b"\x89HDF\r\n\x1a\n");
    std::fs::write(&v73, h5).unwrap();
    let cases: [(&Path, &str); 4] = [
        (&cut, "is damaged or cut short"),
        (&header_only, "is damaged or cut short"),
        (&v73, "save('new.mat', 'data', '-v7')"),
        (&not_mat, "is not a MATLAB MAT-file"),
    ];
    for (file, expect) in cases {
        for cmd in ["info", "analyze"] {
            let out = station().arg(cmd).arg(file).output().unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{cmd} {}: {err}", file.display());
            assert!(err.contains(&file.display().to_string()) && err.contains(expect), "{cmd}: {err}");
            assert_eq!(err.trim().lines().count(), 1, "one sentence: {err}");
            assert!(!err.contains("panicked") && !err.contains("Backtrace"), "{err}");
        }
    }
    // `import` names the bad file and converts the good one.
    let out = station().arg("import").arg(&cut).arg(&good).arg("--out").arg(dir().join("batch")).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(dir().join("batch/good.mcap").exists());
    assert!(String::from_utf8_lossy(&out.stderr).contains("cut.mat is damaged"));
}

/// Writes one of the line-following shapes (`lap` or `line`) with SciPy, under `name`.
fn write_synthetic(out: &Path, kind: &str, name: Option<&str>) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("python/write_mat.py");
    let mut cmd = Command::new("python3");
    cmd.arg(script).arg(out).args(["--synthetic", kind, "--pad", "2500"]);
    if let Some(n) = name {
        cmd.args(["--name", n]);
    }
    ok(cmd.output().expect("python3 with scipy (scripts/install-deps installs it)"));
}

/// The lab's lap files (Lab 4): a struct named `data_02_FB` is a run as any DataLogTest
/// struct is, whatever the name; a second pair that moves on many samples but always adds up
/// to twice the base speed, with the speeds following it, is the yaw controller's
/// references, not a PI command.
#[test]
fn a_lap_file_under_any_name_is_read_as_the_yaw_controllers_references() {
    let mat = dir().join("lap.mat");
    write_synthetic(&mat, "lap", Some("data_02_FB"));
    let i = info(&mat, &[]);
    assert_eq!(i["samples"], 2000, "{i}");
    let how = i["imported"].as_str().unwrap();
    assert!(how.contains("(data_02_FB)"), "the run is the renamed struct: {how}");
    assert!(how.contains("layout w1,w2,r1,r2"), "references: {how}");
    assert!(how.contains("add up to 15.00") && how.contains("base speed of 7.50 rad/s"), "and why: {how}");
    // The stray variable beside it is no run, and a file with no run says what it has.
    let csv = dir().join("lap.csv");
    ok(station().arg("export").arg(&mat).arg("--csv").arg(&csv).output().unwrap());
    assert_eq!(csv_rows(&csv), 2000);
}

/// The line sensor's byte in the second pair is said to be one, not read as references (its
/// values reach 224, which no voltage does) nor as voltages: the speeds are read and the note
/// says why.
#[test]
fn a_line_byte_is_said_not_taken_for_references() {
    let mat = dir().join("line.mat");
    write_synthetic(&mat, "line", None);
    let how = info(&mat, &[])["imported"].as_str().unwrap().to_owned();
    assert!(how.contains("layout w1,w2,_,_"), "{how}");
    assert!(how.contains("line sensor") && how.contains("12, 14, 24"), "{how}");
    assert!(how.contains("read as the line follower's ticks") && how.contains("not in the file"), "{how}");
    // Each sample's byte is a line tick: the cells show it in a replay, laps can time on it.
    let i = info(&mat, &[]);
    let topics = i["topics"].to_string();
    assert!(topics.contains("/uplink/line"), "{topics}");
    // Named, the line layout reads the same.
    let named = info(&mat, &["--layout", "w1,w2,line"]);
    assert!(named["imported"].as_str().unwrap().contains("as given"), "{named}");
    assert!(named["topics"].to_string().contains("/uplink/line"), "{named}");
    // Asked for, another reading is still given.
    let forced = info(&mat, &["--layout", "w1,w2,r1,r2"]);
    assert!(forced["imported"].as_str().unwrap().contains("as given"), "{forced}");
}
