//! Framed `Sample` encode and decode on one core. Budget: ≥10 M frames/s each (≤100 ns/frame).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use protocol::{Decoder, MAX_FRAME_LEN, Sample, Uplink, encode};
use std::hint::black_box;

fn sample(seq: u32) -> Uplink {
    Uplink::Sample(Sample {
        seq,
        t_us: u64::from(seq) * 10_000,
        speed_rad_s: [9.817_477, 10.308_35],
        reference_rad_s: [10.0, 10.0],
        voltage_v: [5.12, 3.07],
        command_v: [5.12, 3.07],
    })
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("sample_frame");
    group.throughput(Throughput::Elements(1));
    let msg = sample(123_456);
    let mut out = [0u8; MAX_FRAME_LEN];
    group.bench_function("encode", |b| b.iter(|| encode(black_box(&msg), black_box(&mut out)).unwrap_or(0)));

    // A stream of 1000 distinct frames, decoded as one chunk per iteration.
    let mut stream = Vec::new();
    for seq in 0..1000 {
        let n = encode(&sample(seq), &mut out).unwrap_or(0);
        stream.extend_from_slice(&out[..n]);
    }
    group.throughput(Throughput::Elements(1000));
    let mut decoder = Decoder::<Uplink>::new();
    group.bench_function("decode", |b| b.iter(|| decoder.feed(black_box(&stream)).filter(Result::is_ok).count()));
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
