//! Report budget: `groundstation report` on a lab's worth of runs (16 open-loop steps, 14
//! closed-loop runs, 5 lap runs, as CSV files of the built-in robot), made and written with
//! its figures, in ≤ 5 s, release.

use std::path::{Path, PathBuf};

use criterion::{Criterion, criterion_group, criterion_main};
use model::{Pi, RobotConfig, SimRobot};
use station::analysis::LoadOptions;

/// Writes `t,w1,w2,u1,u2[,r1,r2]` rows of the built-in robot driven by `drive` for `n` ticks.
fn write_run(path: &Path, seed: u64, n: usize, closed: bool, drive: impl Fn(usize, [f32; 2]) -> ([f32; 2], [f32; 2])) {
    let mut robot = SimRobot::new(RobotConfig::lab(seed));
    let mut s = String::from(if closed { "t,w1,w2,u1,u2,r1,r2\n" } else { "t,w1,w2,u1,u2\n" });
    let mut speed = [0.0f32; 2];
    for k in 0..n {
        let (u, r) = drive(k, speed);
        s.push_str(&format!("{:.2},{},{},{},{}", k as f64 * 0.01, speed[0], speed[1], u[0], u[1]));
        if closed {
            s.push_str(&format!(",{},{}", r[0], r[1]));
        }
        s.push('\n');
        speed = robot.step(u);
    }
    std::fs::write(path, s).expect("writing a run");
}

/// The lab's folders: 16 voltage steps (both motors, 8 levels each), 14 PI runs (7 references,
/// with and without anti-windup), 5 runs of both wheels turning the robot round.
fn lab(dir: &Path) -> Vec<PathBuf> {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).expect("the bench folder");
    for i in 0..16 {
        let (m, v) = (i % 2, 1.5 + 0.5 * (i / 2) as f32);
        let name = if m == 0 {
            format!("dataM1_{}M2_0.csv", (v * 10.0) as u32)
        } else {
            format!("dataM1_0M2_{}.csv", (v * 10.0) as u32)
        };
        write_run(&dir.join(name), i as u64, 900, false, |k, _| {
            let mut u = [0.0; 2];
            u[m] = if k >= 100 { v } else { 0.0 };
            (u, [0.0; 2])
        });
    }
    for i in 0..14 {
        let reference = 4.0 + 2.0 * (i / 2) as f32;
        let windup = i % 2 == 1;
        let name = format!("pi{}{}.csv", reference as u32, if windup { "_WINDUP" } else { "" });
        let pi = std::cell::RefCell::new([Pi::new(3.98, 10.0), Pi::new(3.6, 6.9)]);
        for p in pi.borrow_mut().iter_mut() {
            p.anti_windup = !windup;
        }
        write_run(&dir.join(name), 100 + i as u64, 800, true, |k, w| {
            let r = if k < 50 { 0.0 } else { reference };
            let mut pi = pi.borrow_mut();
            let u = [0, 1].map(|m| pi[m].step(r, w[m], 0.01).voltage_v);
            (u, [r, r])
        });
    }
    for i in 0..5 {
        // Both wheels under references, the outer faster: the robot turns round and round.
        let pi = std::cell::RefCell::new([Pi::new(3.98, 10.0), Pi::new(3.6, 6.9)]);
        write_run(&dir.join(format!("track_acq_{i:02}.csv")), 200 + i as u64, 2000, true, |_, w| {
            let r = [7.0, 9.0];
            let mut pi = pi.borrow_mut();
            let u = [0, 1].map(|m| pi[m].step(r[m], w[m], 0.01).voltage_v);
            (u, r)
        });
    }
    station::labreport::expand(&[dir.to_owned()]).expect("the runs")
}

fn report(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("gs-bench-report-{}", std::process::id()));
    let files = lab(&dir);
    assert_eq!(files.len(), 35);
    let mut g = c.benchmark_group("report");
    g.sample_size(10);
    // Made and written, as `groundstation report` does: the tables, the pages and a PNG per run.
    let out = dir.join("out");
    g.bench_function("35_lab_runs", |b| {
        b.iter(|| {
            let r = station::labreport::build(&files, "bench".into(), &LoadOptions::default(), [9.0, 12.0])
                .expect("a report");
            station::labreport::write::write(&r, &out).expect("written");
            r.figures.len()
        })
    });
    g.finish();
    let _ = std::fs::remove_dir_all(dir);
}

criterion_group!(benches, report);
criterion_main!(benches);
