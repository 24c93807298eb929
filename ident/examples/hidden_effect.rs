//! Hides one effect in simulated runs and prints what the analysis finds:
//! `cargo run --release -p ident --example hidden_effect -- speed_ripple 0.07 5`
//! (effect, its value, how many seeded datasets).

use ident::{analyse_motor, experiment};
use model::{MotorParams, RobotConfig};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let effect = args.get(1).map(String::as_str).unwrap_or("none");
    let value: f64 = args.get(2).and_then(|v| v.parse().ok()).unwrap_or(0.0);
    let seeds: u64 = args.get(3).and_then(|v| v.parse().ok()).unwrap_or(3);
    for seed in 0..seeds {
        let mut m = MotorParams::foptd(2.668, 0.6, 0.064);
        match effect {
            "dead_zone" => m.breakaway_v = value,
            "saturation" => m.max_speed_rad_s = value,
            "speed_ripple" => m.ripple_amplitude_rad_s = value,
            "second_pole" => m.second_pole_s = value,
            "gain_drift" => m.gain_drift_percent_per_min = value,
            "direction_asymmetry" => m.reverse_gain_ratio = value,
            "delay" => m.delay_s = value,
            _ => {}
        }
        let config = if effect == "lab" {
            RobotConfig::lab(seed)
        } else {
            RobotConfig { motors: [m, m], noise_rms_rad_s: 0.03, counts_per_rev: Some(3840), seed }
        };
        let runs: Vec<_> = (0..4)
            .map(|r| {
                let v = [
                    experiment::excitation(seed * 100 + r, 1500, 6.0),
                    experiment::excitation(seed * 100 + r + 50, 1500, 6.0),
                ];
                experiment::open_loop(RobotConfig { seed: seed * 1000 + r, ..config }, &v)
            })
            .collect();
        let series: Vec<_> = runs.iter().map(|r| r.measured[0].clone()).collect();
        let t = std::time::Instant::now();
        let Some(a) = analyse_motor(0, &series) else {
            println!("seed {seed}: no usable data");
            continue;
        };
        println!(
            "seed {seed}: {:?} base K {:.3} T {:.3} D {:.3} fit {} -> ext {} floor {:.3} n_eff {:.0}/{} [{:.0} ms]",
            a.terms,
            a.baseline.gain_rad_s_per_v,
            a.baseline.time_constant_s,
            a.baseline.delay_s,
            fit(a.baseline_fit_percent),
            fit(a.extended_fit_percent),
            a.floor_rad_s,
            a.effective_samples,
            a.samples,
            t.elapsed().as_secs_f64() * 1000.0
        );
        for f in &a.findings {
            println!(
                "   {} {:?} {:?} {}->{}",
                f.effect,
                f.parameters,
                f.intervals,
                fit(f.fit_before_percent),
                fit(f.fit_after_percent)
            );
            if let Some(s) = f.statistic {
                println!("      {s:?}");
            }
        }
        for u in &a.undecided {
            println!("   undecided {}: {} ({})", u.effect, u.reason, u.suggestion);
        }
    }
}

fn fit(x: Option<f64>) -> String {
    x.map_or_else(|| "-".into(), |v| format!("{v:.2}"))
}
