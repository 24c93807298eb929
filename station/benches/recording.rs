//! Recording budget: ≥ 500 k samples/s written to MCAP (JSON topic + raw bytes, zstd chunks).

use std::io::Cursor;

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use station::link::{LinkConfig, Source};
use station::record::Recorder;

mod common;

fn record(c: &mut Criterion) {
    const N: u32 = 100_000;
    let config = LinkConfig { source: Source::demo(), legacy: None };
    let mut g = c.benchmark_group("record");
    g.throughput(Throughput::Elements(u64::from(N)));
    g.sample_size(10);
    g.bench_function("100k_samples_to_mcap", |b| {
        b.iter_batched(
            || common::session(N),
            |events| {
                let mut rec =
                    Recorder::new(Cursor::new(Vec::with_capacity(16 << 20)), &config).unwrap_or_else(|e| panic!("{e}"));
                for e in &events {
                    rec.record(e).unwrap_or_else(|e| panic!("{e}"));
                }
                rec.finish().unwrap_or_else(|e| panic!("{e}"))
            },
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

criterion_group!(benches, record);
criterion_main!(benches);
