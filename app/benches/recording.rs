//! Recording budget: ≥ 500 k samples/s written to MCAP (JSON topic + raw bytes, zstd chunks).

use std::io::Cursor;

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use groundstation::link::{Inbound, LinkConfig, Source};
use groundstation::record::Recorder;
use protocol::frame::encode_body;
use protocol::{MAX_BODY_LEN, Sample, Uplink};

fn events(n: u32) -> Vec<Inbound> {
    let mut out = Vec::with_capacity(2 * n as usize);
    for seq in 0..n {
        let x = seq as f32 * 1e-3;
        let msg = Uplink::Sample(Sample {
            seq,
            t_us: u64::from(seq) * 10_000,
            speed_rad_s: [x.sin() * 10.0, x.cos() * 10.0],
            reference_rad_s: [10.0, 10.0],
            voltage_v: [x.sin() * 6.0, x.cos() * 6.0],
            command_v: [x.sin() * 8.0, x.cos() * 8.0],
        });
        let mut body = [0u8; MAX_BODY_LEN];
        let len = encode_body(&msg, &mut body).unwrap_or(0);
        let host_time_ns = 1_700_000_000_000_000_000 + u64::from(seq) * 10_000_000;
        out.push(Inbound::RawUplink { body: body[..len].to_vec(), host_time_ns });
        out.push(Inbound::Uplink { msg, host_time_ns });
    }
    out
}

fn record(c: &mut Criterion) {
    const N: u32 = 100_000;
    let config = LinkConfig { source: Source::demo(), legacy: None };
    let mut g = c.benchmark_group("record");
    g.throughput(Throughput::Elements(u64::from(N)));
    g.sample_size(10);
    g.bench_function("100k_samples_to_mcap", |b| {
        b.iter_batched(
            || events(N),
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
