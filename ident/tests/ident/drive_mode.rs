//! Forward&Coast against Forward&Brake on the independent generator: the lab's own open-loop
//! run (a step from rest, held, then 0 V while the wheel runs down), with a breakaway, a
//! ceiling, a ripple, a random load and the encoder's counts. A braking driver slows the wheel
//! on its own lag, as the first-order model does; a coasting one leaves the winding open and
//! the wheel runs down on `coast_tau_s`. The coast must be named where the driver coasts, with
//! its run-down time, and never where it brakes.

use crate::generator::*;
use ident::analyse_motor;

/// One run: 0.5 s at rest, `level_v` for 6 s, 0 V for 4 s.
fn step_and_run_down(level_v: f64) -> Vec<f64> {
    let mut v = vec![0.0; 50];
    v.extend(std::iter::repeat_n(level_v, 600));
    v.extend(std::iter::repeat_n(0.0, 400));
    v
}

/// The truth the finding reports: the noise-free wheel's time to lose 63 % of its speed after
/// a drop from `level_v` to 0 V, the delay taken off (a geometric mean over the levels, as the
/// analysis averages the steps' log times). Friction and drag slow it too, so this is shorter
/// than the open winding's lag alone.
fn true_run_down_s(m: Motor, levels: &[f64]) -> f64 {
    let logs: Vec<f64> = levels
        .iter()
        .map(|&v| {
            let mut rng = Rng(1);
            let mut st = State::new(m, 0.0, 0.4, &mut rng);
            for _ in 0..600 * SUBSTEPS {
                st.substep(v, &mut rng);
            }
            let from = st.speed_rad_s();
            let h = TICK_S / SUBSTEPS as f64;
            let k = (0..1_000_000).find(|_| {
                st.substep(0.0, &mut rng);
                st.speed_rad_s() <= from * (1.0 - 0.632)
            });
            (k.unwrap() as f64 * h - m.delay_s).ln()
        })
        .collect();
    (logs.iter().sum::<f64>() / logs.len() as f64).exp()
}

#[test]
fn the_coast_is_named_where_the_driver_coasts_and_never_where_it_brakes() {
    const SEEDS: u64 = 8;
    let (mut named_coasting, mut time_ok, mut covered, mut named_braking) = (0, 0, 0, 0);
    let mut failures = Vec::new();
    for seed in 0..SEEDS {
        for coasting in [false, true] {
            let mut m = Motor::lab_like(seed, 1.0, 12.0, 0.2);
            let mut rng = Rng(seed * 31 + u64::from(coasting));
            if coasting {
                m.coast_tau_s = rng.uniform(1.0, 2.0);
            }
            let levels = [2.5, 3.5, 4.5, 5.5];
            let runs: Vec<_> = levels
                .iter()
                .map(|&v| run(m, &Drive::Open(step_and_run_down(v)), 0.5 * MEASUREMENT_RMS, 0.4, &mut rng))
                .collect();
            let a = analyse_motor(0, &runs).expect("analysed");
            let verdict = a.considered.iter().find(|c| c.effect == "coast").expect("the coast has a verdict");
            let found = found(&a, "coast", "stop_time_s");
            if coasting {
                named_coasting += usize::from(found.is_some());
                if let Some((t, [lo, hi])) = found {
                    let truth = true_run_down_s(m, &levels);
                    time_ok += usize::from((t / truth - 1.0).abs() <= 0.2);
                    covered += usize::from(lo <= truth && truth <= hi);
                    eprintln!("seed {seed}: run-down {t:.2} s ({lo:.2}–{hi:.2}) against {truth:.2}");
                }
            } else {
                named_braking += usize::from(found.is_some());
            }
            if found.is_some() != coasting {
                failures.push(format!("seed {seed} coasting {coasting} ({:.2} s): {verdict:?}", m.coast_tau_s));
            }
        }
    }
    let report = format!(
        "coast named {named_coasting}/{SEEDS} where the driver coasts (run-down within 20 % {time_ok}, its interval holding the truth {covered}), \
         {named_braking}/{SEEDS} where it brakes\n{}",
        failures.join("\n")
    );
    eprintln!("{report}");
    assert_eq!(named_coasting, SEEDS as usize, "{report}");
    assert_eq!(named_braking, 0, "{report}");
    assert!(time_ok as u64 >= SEEDS - 1 && covered as u64 >= SEEDS - 1, "{report}");
}
