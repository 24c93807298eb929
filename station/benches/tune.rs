//! Tuning budget: proposing gains for one motor and predicting their step takes ≤ 200 ms, so
//! a panel can follow typing — on the lab's motor-1 model (dead zone, ceiling, and the
//! eccentric wheel's ripple, which makes each prediction sweep the wheel's starting places).

use criterion::{Criterion, criterion_group, criterion_main};
use ident::{MotorModel, Ripple};
use station::analysis::tune::{Target, design, predict};

fn model() -> MotorModel {
    let mut m = MotorModel::foptd(4.6, 0.6, 0.064);
    m.breakaway_v = 2.02;
    m.max_speed_rad_s = 12.6;
    m.ripple = Some(Ripple { amplitude_rad_s: 0.3, order: 1.0 });
    m
}

fn tune(c: &mut Criterion) {
    let m = model();
    let target = Target::default();
    let mut g = c.benchmark_group("tune");
    g.sample_size(10);
    g.bench_function("propose_one_motor", |b| b.iter(|| design(&m, &target).kp));
    g.bench_function("predict_one_step", |b| b.iter(|| predict(&m, 3.98, 10.0, &target).map(|p| p.iae)));
    g.finish();
}

criterion_group!(benches, tune);
criterion_main!(benches);
