//! Analysis budget: 16 runs of 1500 samples (both motors, the lab's effects) ≤ 2 s, release —
//! through `analysis::analyse`, as `groundstation analyze` runs it (one thread per motor).

use criterion::{Criterion, criterion_group, criterion_main};
use ident::experiment::{excitation, open_loop};
use model::RobotConfig;
use station::analysis::{RunData, analyse};

fn runs() -> Vec<RunData> {
    (0..16u64)
        .map(|r| {
            let v = [excitation(r, 1500, 6.0), excitation(r + 50, 1500, 6.0)];
            let run = open_loop(RobotConfig::lab(r), &v);
            let n = v[0].len();
            RunData::from_columns(
                format!("run{r}"),
                (0..n).map(|k| k as f64 * 0.01).collect(),
                [run.measured[0].speed_rad_s.clone(), run.measured[1].speed_rad_s.clone()],
                v,
                [vec![f64::NAN; n], vec![f64::NAN; n]],
            )
        })
        .collect()
}

fn analysis(c: &mut Criterion) {
    let runs = runs();
    let mut g = c.benchmark_group("analyze");
    g.sample_size(10);
    g.bench_function("16_runs_1500_samples_both_motors", |b| b.iter(|| analyse(runs.clone()).motors.len()));
    g.finish();
}

criterion_group!(benches, analysis);
criterion_main!(benches);
