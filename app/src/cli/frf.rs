//! `groundstation frf`: the measured frequency response of each motor, from voltage to speed.

use anyhow::bail;
use serde::Serialize;
use station::analysis::bode::{self, MotorFrf};
use station::analysis::frf::ModelPoint;
use station::analysis::{LoadOptions, analyse, load_with};

use super::args::FrfArgs;

#[derive(Debug, Serialize)]
struct FrfJson<'a> {
    motors: &'a [MotorFrf],
    /// `frf-pair`'s gain shift per motor, where the files hold such a pair.
    pairs: Vec<PairJson<'a>>,
}

#[derive(Debug, Serialize)]
struct PairJson<'a> {
    motor: u8,
    shift_db: Option<f64>,
    sentence: &'a str,
}

/// `groundstation frf`.
pub fn run(args: &FrfArgs) -> anyhow::Result<()> {
    // What the motor got: a voltage the file lacks stays unknown rather than rebuilt.
    let options = LoadOptions { mat_layout: args.mat.layout.clone(), gains: None, recorded_only: true };
    let files = station::labreport::expand(&args.files)?;
    let runs = files.iter().map(|f| load_with(f, &options)).collect::<Result<Vec<_>, _>>()?;
    if !runs.iter().any(|r| r.dt_s().is_some()) {
        bail!("no run has a sample period");
    }
    // The models fitted on the same runs, to lay beside the measurement.
    let report = analyse(runs);
    let motors = bode::measure(&report, |m| args.motor.includes(m), args.segment);
    // An frf-pair experiment recorded its two responses: the gain shift between them.
    let recorded: Vec<MotorFrf> = report.runs.iter().flat_map(|r| r.frequency_responses.iter().cloned()).collect();
    let pairs: Vec<bode::Pair> = bode::pairs(bode::pairs_of(&recorded), &report)
        .into_iter()
        .filter(|p| args.motor.includes(p.small.motor.index()))
        .collect();
    if motors.is_empty() {
        bail!(
            "no motor's recorded voltage varies in these runs: nothing excites a response (record a chirp or PRBS experiment)"
        );
    }
    if let Some(path) = &args.csv {
        bode::write_csv(&motors, path)?;
        eprintln!("wrote {}", path.display());
    }
    if let Some(dir) = &args.report {
        let page = bode::write_html(&motors, &pairs, &report.runs, dir)?;
        eprintln!("wrote {}", page.display());
    }
    if args.json {
        let pairs = pairs
            .iter()
            .map(|p| PairJson { motor: p.small.motor.number(), shift_db: p.shift_db, sentence: &p.sentence })
            .collect();
        println!("{}", serde_json::to_string(&FrfJson { motors: &motors, pairs })?);
        return Ok(());
    }
    for m in &motors {
        print_motor(m);
    }
    for p in &pairs {
        println!("amplitude dependence (frf-pair): {}", p.sentence);
    }
    Ok(())
}

fn print_motor(m: &MotorFrf) {
    let interval =
        |v, i, unit, scale| bode::reading(v, i, unit, scale).unwrap_or_else(|| "not read off these runs".to_owned());
    println!("{} (averaged segments: {})", m.motor.label(), m.averages);
    if let Some(t) = &m.too_short {
        println!("  {}", bode::too_short_sentence(t));
        return;
    }
    println!("  −3 dB bandwidth {}", interval(m.bandwidth_hz, m.bandwidth_interval_hz, "Hz", 1.0));
    println!("  delay from the phase slope {}", interval(m.delay_s, m.delay_interval_s, "ms", 1000.0));
    let model = |list: Option<&Vec<ModelPoint>>, hz: f64| {
        bode::model_at(list, hz).map_or_else(|| "      —".to_owned(), |q| format!("{:>7.2}", q.magnitude_db))
    };
    if let Some(w) = &m.warning {
        println!("  note: {w}");
    }
    if let Some(extended) = bode::extended_name(m) {
        println!("  models: baseline (first order plus delay) and extended ({extended}) at these runs' amplitude");
    }
    println!("      Hz   gain dB   phase °   coherence   baseline dB   extended dB");
    for p in &m.points {
        println!(
            "  {:>6.2}  {:>8.2}  {:>8.1}   {:>8.3}      {}       {}{}",
            p.hz,
            p.magnitude_db,
            p.phase_deg,
            p.coherence,
            model(m.models.as_ref().map(|x| &x.baseline), p.hz),
            model(m.models.as_ref().map(|x| &x.extended), p.hz),
            if p.flagged { "  low coherence: not the input's doing" } else { "" }
        );
    }
}
