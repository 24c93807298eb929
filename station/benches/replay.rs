//! Replay budgets: opening a 1-hour 100 Hz recording and preparing the first frame ≤ 150 ms;
//! seeking ≤ 5 ms. The file is written once by the real recorder; the replay is the real
//! one (its thread, its channel, `Store::ingest`).

use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use station::link::{Event, Inbound, Lifecycle, LinkConfig, LinkHandle, Source};
use station::record::Recorder;
use station::record::replay::{self, Timeline};
use station::store::{Signal, Store, decimate_columns, plan, shown_t_s};

mod common;

const HOUR_SAMPLES: u32 = 360_000;
const WINDOW_S: f64 = 10.0;

fn write_hour(path: &Path) {
    let config = LinkConfig { source: Source::demo(), legacy: None };
    let file = std::fs::File::create(path).unwrap_or_else(|e| panic!("{e}"));
    let mut rec = Recorder::new(std::io::BufWriter::new(file), &config).unwrap_or_else(|e| panic!("{e}"));
    for e in common::session(HOUR_SAMPLES) {
        rec.record(&e).unwrap_or_else(|e| panic!("{e}"));
    }
    rec.finish().unwrap_or_else(|e| panic!("{e}"));
}

/// What a frame at `cursor` prepares: the panels' moment and, per plot, its column plan and
/// the lines of its traces (two plots wide, as the window has).
fn frame(store: &Store, cursor: f64) -> usize {
    let moment = store.moment(Some(cursor));
    let t_s = shown_t_s(store, Some(cursor));
    let range = (cursor - WINDOW_S, cursor);
    let mut n = moment.commands.len();
    for motor in 0..2 {
        let plan = plan(450.0, t_s, range);
        for s in [Signal::Speed(motor), Signal::Reference(motor), Signal::Voltage(motor), Signal::Command(motor)] {
            n += decimate_columns(t_s, store.series.trace(s), &plan).len();
        }
    }
    n
}

/// Drains the replay into `store` until `done(store)` or the file is in.
fn drain_until(link: &LinkHandle, store: &mut Store, done: impl Fn(&Store) -> bool) {
    while !done(store) {
        match link.recv_timeout(Duration::from_secs(5)) {
            Some(Inbound { event: Event::Link(Lifecycle::ReplayLoaded { note }), .. }) => {
                assert!(note.is_none(), "{note:?}");
                return;
            }
            Some(e) => store.ingest(e),
            None => panic!("replay stalled"),
        }
    }
}

fn replay(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("gs-bench-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    let path = dir.join("hour.mcap");
    write_hour(&path);
    let waker: station::link::Waker = Arc::new(|| {});
    let mut g = c.benchmark_group("replay_1h_100hz");
    g.sample_size(20);
    g.bench_function("open_and_first_frame", |b| {
        b.iter(|| {
            let link = replay::open(&path, waker.clone()).unwrap_or_else(|e| panic!("{e}"));
            let mut store = Store::new();
            drain_until(&link, &mut store, |s| s.last_t_s() >= WINDOW_S);
            frame(&store, Timeline::default().cursor_t_s.max(WINDOW_S))
        })
    });
    g.sample_size(10);
    g.bench_function("load_whole_file", |b| {
        b.iter(|| {
            let link = replay::open(&path, waker.clone()).unwrap_or_else(|e| panic!("{e}"));
            let mut store = Store::new();
            drain_until(&link, &mut store, |_| false);
            store.series.len()
        })
    });
    let link = replay::open(&path, waker.clone()).unwrap_or_else(|e| panic!("{e}"));
    let mut store = Store::new();
    drain_until(&link, &mut store, |_| false);
    assert_eq!(store.series.len(), HOUR_SAMPLES as usize);
    let end = store.last_t_s();
    g.sample_size(100);
    let mut timeline = Timeline::default();
    let mut k = 0u64;
    g.bench_function("seek_and_frame", |b| {
        b.iter(|| {
            // Jump around the hour the way a scrubbing hand does.
            k = k.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            timeline.seek((k >> 11) as f64 / (1u64 << 53) as f64 * end, end);
            frame(black_box(&store), timeline.cursor_t_s)
        })
    });
    g.finish();
    compare_hours(c, &path);
    eprintln!(
        "1 h recording: {:.1} MB on disk, {} markers",
        std::fs::metadata(&path).map_or(0, |m| m.len()) as f64 / 1e6,
        store.markers.len()
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// Comparing 8 one-hour runs: reading and aligning them (the Compare view's thread), and a
/// frame of the view (8 runs × speed, reference, voltage decimated to 800 columns) over the
/// whole hour and over 10 s around the alignment point.
fn compare_hours(c: &mut Criterion, hour: &Path) {
    use station::compare::job::{Request, run};
    // The synthetic hour holds its reference: every run is aligned half an hour in.
    let request = Request {
        files: vec![hour.to_owned(); station::compare::MAX_RUNS],
        align: station::compare::Align::Offset { offset_s: 1800.0 },
        motor: protocol::Wheel::Left,
        options: Default::default(),
        model: None,
    };
    let mut g = c.benchmark_group("compare_8x1h");
    g.sample_size(10);
    // The first comparison of a run decodes it (and keeps its columns beside it); every later
    // one reads the kept columns. One run the first time: eight distinct ones take four times
    // that on two cores.
    let kept = station::compare::cache::path_for(hour).unwrap_or_else(|| panic!("no cache path"));
    let one = Request { files: vec![hour.to_owned()], ..request.clone() };
    g.bench_function("read_one_first_time", |b| {
        b.iter(|| {
            let _ = std::fs::remove_file(&kept);
            run(one.clone()).map(|o| o.traces.len())
        })
    });
    g.bench_function("read_and_align", |b| b.iter(|| run(request.clone()).map(|o| o.traces.len())));
    let outcome = run(request).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(outcome.traces.len(), station::compare::MAX_RUNS, "{:?}", outcome.comparison.runs[0].missing);
    let end = outcome.traces[0].span_s().map_or(0.0, |s| s.1);
    g.sample_size(100);
    for (name, range) in [("frame_whole_hour", (-end, end)), ("frame_10s", (-2.0, 8.0))] {
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut n = 0;
                for d in &outcome.traces {
                    let plan = plan(800.0, &d.t_rel_s, range);
                    for t in [&d.speed_rad_s, &d.reference_rad_s, &d.voltage_v] {
                        n += decimate_columns(&d.t_rel_s, t, &plan).len();
                    }
                }
                black_box(n)
            })
        });
    }
    g.finish();
}

criterion_group!(benches, replay);
criterion_main!(benches);
