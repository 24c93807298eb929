//! Analyses one motor's runs given as plain text columns `t_s voltage_v speed_rad_s`, one file
//! per run: for measuring the analysis on recordings kept outside the project (a lab's own
//! runs exported from MATLAB) without the station's loaders.
//! `cargo run --release -p ident --example columns -- MOTOR FILE...` (MOTOR 1 or 2).

use std::time::Instant;

use ident::{Series, analyse_motor};

fn read(path: &str) -> Result<Series, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let (mut t, mut u, mut w) = (Vec::new(), Vec::new(), Vec::new());
    for (i, line) in text.lines().enumerate() {
        let cols: Vec<f64> = line.split_whitespace().filter_map(|c| c.parse().ok()).collect();
        let [ts, v, s] = cols[..] else { return Err(format!("{path}:{}: want three numbers", i + 1)) };
        t.push(ts);
        u.push(v);
        w.push(s);
    }
    let dt_s = if t.len() > 1 { (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64 } else { 0.01 };
    Ok(Series::new(dt_s, u, w))
}

fn fit(x: Option<f64>) -> String {
    x.map_or_else(|| "-".into(), |v| format!("{v:.1}"))
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let motor: usize = args.first().and_then(|m| m.parse().ok()).filter(|m| (1..=2).contains(m)).ok_or("MOTOR 1|2")?;
    let runs = args[1..].iter().map(|p| read(p)).collect::<Result<Vec<_>, _>>()?;
    let start = Instant::now();
    let a = analyse_motor(motor - 1, &runs).ok_or("no usable data")?;
    println!(
        "motor {motor}: {} runs, {}; baseline K {:.3} T {:.3} D {:.3} fit {} -> extended {} [{:.1} s]",
        runs.len(),
        a.validation.name(),
        a.baseline.gain_rad_s_per_v,
        a.baseline.time_constant_s,
        a.baseline.delay_s,
        fit(a.baseline_fit_percent),
        fit(a.extended_fit_percent),
        start.elapsed().as_secs_f64()
    );
    println!("  fold fits {:?}", a.fold_fits);
    println!(
        "  in-sample: baseline {} extended {}; {}",
        fit(a.baseline_in_sample_percent),
        fit(a.extended_in_sample_percent),
        a.unscored.as_deref().or(a.fit_gap.as_deref()).unwrap_or("")
    );
    for f in &a.findings {
        println!("  * {} {:?} {:?}\n      {}", f.effect, f.parameters, f.intervals, f.evidence);
    }
    for u in &a.undecided {
        println!("  ? {}: {}", u.effect, u.reason);
    }
    for d in &a.disagreements {
        let names = d.runs.map(|r| args[1 + r].as_str());
        println!("  ! {}", d.sentence(a.motor, names));
    }
    for c in &a.considered {
        println!("  - {} {}: {} {}", c.effect, c.verdict.name(), c.reason, c.suggestion.as_deref().unwrap_or(""));
    }
    Ok(())
}
