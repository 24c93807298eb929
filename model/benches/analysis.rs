//! Analysis budget: 16 runs of 1500 samples (both motors, the lab's effects) ≤ 2 s, release.

use criterion::{Criterion, criterion_group, criterion_main};
use model::RobotConfig;
use model::ident::experiment::{excitation, open_loop};
use model::ident::{Series, analyse_motor};

fn analysis(c: &mut Criterion) {
    let runs: Vec<_> = (0..16u64)
        .map(|r| {
            let v = [excitation(r, 1500, 6.0), excitation(r + 50, 1500, 6.0)];
            open_loop(RobotConfig::lab(r), &v)
        })
        .collect();
    let per_motor: [Vec<Series>; 2] = [0, 1].map(|m| runs.iter().map(|r| r.measured[m].clone()).collect());
    let mut g = c.benchmark_group("analyze");
    g.sample_size(10);
    g.bench_function("16_runs_1500_samples_both_motors", |b| {
        b.iter(|| per_motor.iter().enumerate().filter_map(|(m, s)| analyse_motor(m, s)).count())
    });
    g.finish();
}

criterion_group!(benches, analysis);
criterion_main!(benches);
