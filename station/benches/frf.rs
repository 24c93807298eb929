//! Frequency-response budget: the estimate for a 60 s run at 100 Hz (6000 samples, 512-sample
//! segments, up to 10 Hz) in ≤ 50 ms, so the window can show it for a selection at once.

use criterion::{Criterion, criterion_group, criterion_main};
use station::analysis::frf::h1;

fn run() -> (Vec<f64>, Vec<f64>) {
    // The analysis bench's excitation: ramps, holds and steps both ways, 60 s of it.
    let u = ident::experiment::excitation(1, 6000, 6.0);
    let n = u.len();
    let a = (-0.01f64 / 0.4).exp();
    let mut y = vec![0.0; n];
    for j in 1..n {
        y[j] = a * y[j - 1] + (1.0 - a) * 2.0 * u[j - 1];
    }
    (u, y)
}

fn frf(c: &mut Criterion) {
    let (u, y) = run();
    c.bench_function("frf/60_s_at_100_hz", |b| b.iter(|| h1(&u, &y, 0.01, 512, 10.0).points.len()));
}

criterion_group!(benches, frf);
criterion_main!(benches);
