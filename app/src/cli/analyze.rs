//! `groundstation analyze`.

use super::args::AnalyzeArgs;

/// Fits each motor of the runs and prints what the first-order model misses.
pub fn analyze(args: &AnalyzeArgs) -> anyhow::Result<()> {
    let options = station::analysis::LoadOptions {
        mat_layout: args.mat.layout.clone(),
        gains: args.gains.map(|(kp, ki)| (kp, ki, true)),
        recorded_only: false,
    };
    let files = station::labreport::expand(&args.files)?;
    let mut runs = files.iter().map(|f| station::analysis::load_with(f, &options)).collect::<Result<Vec<_>, _>>()?;
    for r in &mut runs {
        r.interpret_voltage(args.voltage);
    }
    let report = station::analysis::analyse(runs);
    if report.motors.is_empty() {
        anyhow::bail!("no motor's voltage varies in these runs: nothing to identify");
    }
    if args.json {
        println!("{}", report.to_json());
    } else {
        print!("{}", report.to_text());
    }
    if let Some(dir) = &args.report {
        let page = station::analysis::report::write(&report, dir)?;
        eprintln!("report: {}", page.display());
    }
    Ok(())
}
