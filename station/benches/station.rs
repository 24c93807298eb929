//! Station budgets: store ingest ≥ 1 M samples/s; the per-frame decimation of 8 traces with
//! 10 M samples stored (the part of a frame that grows with the history) ≤ 4 ms.

use std::hint::black_box;

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use station::store::{Signal, Store, decimate_columns, plan};

mod common;

use common::event;

fn ingest(c: &mut Criterion) {
    let mut g = c.benchmark_group("store");
    const N: u32 = 100_000;
    g.throughput(Throughput::Elements(u64::from(N)));
    g.bench_function("ingest_100k_samples", |b| {
        b.iter_batched(
            || (Store::new(), (0..N).map(event).collect::<Vec<_>>()),
            |(mut store, events)| {
                for e in events {
                    store.ingest(e);
                }
                store
            },
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

fn frame(c: &mut Criterion) {
    const N: u32 = 10_000_000;
    let mut store = Store::new();
    store.series.reserve(N as usize);
    for seq in 0..N {
        store.ingest(event(seq));
    }
    let end = store.last_t_s();
    let mut g = c.benchmark_group("frame_8_traces_10M_samples");
    g.sample_size(30);
    for (name, range) in
        [("whole_history", (0.0, end)), ("last_10_s", (end - 10.0, end)), ("middle_hour", (40_000.0, 43_600.0))]
    {
        g.bench_function(name, |b| {
            b.iter(|| {
                // What a frame does: a column plan per plot width, then the lines of each trace.
                let plan = plan(900.0, black_box(&store.series.t_s), range);
                let mut n = 0;
                for s in Signal::ALL {
                    n += decimate_columns(&store.series.t_s, store.series.trace(s), &plan).len();
                }
                n
            })
        });
    }
    g.finish();
    eprintln!("store memory: {:.1} B/sample", store.series.memory_bytes() as f64 / f64::from(N));
}

criterion_group!(benches, ingest, frame);
criterion_main!(benches);
