//! `groundstation frf`: the measured frequency response of each motor, from voltage to speed.

use anyhow::bail;
use protocol::Wheel;
use serde::Serialize;
use station::analysis::frf::{self, Frf, FrfPoint, ModelPoint};
use station::analysis::{LoadOptions, analyse, load_with};

use super::args::FrfArgs;

/// Up to the Nyquist limit's fifth: the 10 ms tick resolves no more.
const MAX_HZ: f64 = 10.0;

#[derive(Debug, Serialize)]
struct MotorJson {
    motor: Wheel,
    points: Vec<FrfPoint>,
    averages: usize,
    coherence_limit: f64,
    bandwidth_hz: Option<f64>,
    bandwidth_interval_hz: Option<[f64; 2]>,
    delay_s: Option<f64>,
    delay_interval_s: Option<[f64; 2]>,
    /// The fitted models' responses at the same frequencies, where `analyze` fits the motor.
    models: Option<ModelsJson>,
    /// Some runs were closed loop (references recorded): said, with what it means.
    warning: Option<String>,
}

/// The baseline's response (analytic) and the extended model's at the runs' own amplitude
/// (simulated on their voltages, through the same estimate).
#[derive(Debug, Serialize)]
struct ModelsJson {
    baseline: Vec<ModelPoint>,
    extended: Vec<ModelPoint>,
    /// The extended model's terms.
    terms: Vec<&'static str>,
}

#[derive(Debug, Serialize)]
struct FrfJson {
    motors: Vec<MotorJson>,
}

/// `groundstation frf`.
pub fn run(args: &FrfArgs) -> anyhow::Result<()> {
    // What the motor got: a voltage the file lacks stays unknown rather than rebuilt.
    let options = LoadOptions { mat_layout: args.mat.layout.clone(), gains: None, recorded_only: true };
    let runs = args.files.iter().map(|f| load_with(f, &options)).collect::<Result<Vec<_>, _>>()?;
    let Some(dt_s) = runs.first().and_then(|r| r.dt_s()) else { bail!("no run has a sample period") };
    // The models fitted on the same runs, to lay beside the measurement.
    let report = analyse(runs.clone());
    let mut motors = Vec::new();
    for wheel in Wheel::ALL.into_iter().filter(|w| args.motor.includes(w.index())) {
        let m = wheel.index();
        // Only the stretches where both are known: a missing voltage is no zero volts.
        let pairs: Vec<(Vec<f64>, Vec<f64>)> = runs
            .iter()
            .map(|r| {
                r.voltage_v[m]
                    .iter()
                    .zip(&r.speed_rad_s[m])
                    .filter(|(u, w)| u.is_finite() && w.is_finite())
                    .map(|(u, w)| (*u, *w))
                    .unzip()
            })
            .filter(|(u, _): &(Vec<f64>, Vec<f64>)| u.iter().any(|v| (v - u[0]).abs() > 1e-9))
            .collect();
        if pairs.is_empty() {
            continue;
        }
        let refs: Vec<(&[f64], &[f64])> = pairs.iter().map(|(u, w)| (u.as_slice(), w.as_slice())).collect();
        let f = frf::h1_runs(&refs, dt_s, args.segment, MAX_HZ);
        let hz: Vec<f64> = f.points.iter().map(|p| p.hz).collect();
        let models = report.motors.iter().find(|a| a.motor == m).map(|a| ModelsJson {
            baseline: frf::foptd_response(&a.baseline, &hz),
            extended: frf::simulated_response(&a.extended, &report.runs, m, args.segment, MAX_HZ),
            terms: a.terms.iter().map(|t| t.name()).collect(),
        });
        // References recorded, or a voltage that moves on most samples as a controller's does.
        let moves_each_tick = |r: &station::analysis::RunData| {
            let v = &r.voltage_v[m];
            let changes = v.windows(2).filter(|w| (w[1] - w[0]).abs() > 1e-9).count();
            2 * changes > v.len()
        };
        let closed = runs.iter().any(|r| r.closed_loop() || moves_each_tick(r));
        let warning = closed.then(|| {
            "closed loop (references recorded, or a voltage that moves on most samples as a controller's \
             does): the PI's voltage also answers the speed's own noise and ripple, so the estimate leans \
             away from the motor's response where those, not the references, drive the loop (low coherence); \
             open-loop chirp or PRBS runs measure the motor alone"
                .to_owned()
        });
        motors.push(MotorJson { warning, ..motor_json(wheel, f, models) });
    }
    if motors.is_empty() {
        bail!(
            "no motor's recorded voltage varies in these runs: nothing excites a response (record a chirp or PRBS experiment)"
        );
    }
    if args.json {
        println!("{}", serde_json::to_string(&FrfJson { motors })?);
        return Ok(());
    }
    for m in &motors {
        print_motor(m);
    }
    Ok(())
}

fn motor_json(motor: Wheel, f: Frf, models: Option<ModelsJson>) -> MotorJson {
    MotorJson {
        motor,
        points: f.points,
        averages: f.averages,
        coherence_limit: frf::COHERENCE_LIMIT,
        bandwidth_hz: f.bandwidth_hz,
        bandwidth_interval_hz: f.bandwidth_interval_hz,
        delay_s: f.delay_s,
        delay_interval_s: f.delay_interval_s,
        models,
        warning: None,
    }
}

fn print_motor(m: &MotorJson) {
    let interval = |v: Option<f64>, i: Option<[f64; 2]>, unit: &str, scale: f64| match (v, i) {
        (Some(v), Some([lo, hi])) => format!("{:.2} {unit} ({:.2}–{:.2})", v * scale, lo * scale, hi * scale),
        (Some(v), None) => format!("{:.2} {unit}", v * scale),
        _ => "not read off these runs".to_owned(),
    };
    println!("{} ({} averaged segments)", m.motor.label(), m.averages);
    println!("  −3 dB bandwidth {}", interval(m.bandwidth_hz, m.bandwidth_interval_hz, "Hz", 1.0));
    println!("  delay from the phase slope {}", interval(m.delay_s, m.delay_interval_s, "ms", 1000.0));
    let model = |list: Option<&Vec<ModelPoint>>, hz: f64| {
        list.and_then(|l| l.iter().find(|q| (q.hz - hz).abs() < 1e-9))
            .map_or_else(|| "      —".to_owned(), |q| format!("{:>7.2}", q.magnitude_db))
    };
    if let Some(w) = &m.warning {
        println!("  note: {w}");
    }
    if let Some(ms) = &m.models {
        let extended = if ms.terms.is_empty() {
            "the baseline itself".to_owned()
        } else {
            format!("foptd + {}", ms.terms.join(" + "))
        };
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
