//! `groundstation compare`: runs laid over each other at an event, their step metrics side by
//! side, each difference from the first run with its interval; as a table or JSON, the aligned
//! traces as CSV.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use station::analysis::LoadOptions;
use station::compare::{self, Align, Comparison, MAX_RUNS};

use crate::words::{DIFFERENCE_CAVEAT, interval, metric_digits, value as opt};

use super::args::CompareArgs;

/// `FILE@ALIGN` → the file and its own alignment; a name that exists as it is stays whole
/// (a file may have an `@` in its name).
fn split_spec(spec: &str) -> Result<(PathBuf, Option<Align>), String> {
    if Path::new(spec).exists() {
        return Ok((spec.into(), None));
    }
    match spec.rsplit_once('@') {
        Some((file, align)) if !file.is_empty() => {
            let a = align.parse::<Align>().map_err(|e| format!("{file}: {e}"))?;
            Ok((file.into(), Some(a)))
        }
        _ => Ok((spec.into(), None)),
    }
}

pub fn run(args: &CompareArgs) -> anyhow::Result<ExitCode> {
    if args.files.len() > MAX_RUNS {
        anyhow::bail!("{} runs given: a comparison lays at most {MAX_RUNS} over each other", args.files.len());
    }
    let mut paths = Vec::new();
    let mut own = Vec::new();
    for spec in &args.files {
        let (p, a) = split_spec(spec).map_err(anyhow::Error::msg)?;
        paths.push(p);
        own.push(a);
    }
    let options = LoadOptions { mat_layout: args.mat.layout.clone(), ..LoadOptions::default() };
    let mut inputs = Vec::new();
    let mut kept_align = Vec::new();
    let mut unreadable = Vec::new();
    for (p, a) in paths.iter().zip(own) {
        match compare::Input::load_with(p, &options) {
            Ok(i) => {
                inputs.push(i);
                kept_align.push(a);
            }
            Err(e) => unreadable.push((p.display().to_string(), e.to_string())),
        }
    }
    let models = if args.predict && !inputs.is_empty() {
        match compare::predict::fitted_on_runs(&inputs, args.motor) {
            Ok(m) => m,
            Err(why) => {
                eprintln!("no predictions: {why}");
                Vec::new()
            }
        }
    } else {
        Vec::new()
    };
    let c = compare::compare_predicted(&inputs, &kept_align, &args.align, args.motor, &models);
    if let Some(path) = &args.csv {
        let traces = compare::export::aligned_predicted(&inputs, &c.runs, args.motor, &models);
        let mut f = std::io::BufWriter::new(
            std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?,
        );
        compare::export::write_csv(&mut f, &traces, args.motor, model::PERIOD_S)
            .and_then(|()| std::io::Write::flush(&mut f))
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(dir) = &args.report {
        let traces = compare::export::aligned_predicted(&inputs, &c.runs, args.motor, &models);
        write_report(dir, &c, &traces)?;
    }
    if args.json {
        print_json(&c, &unreadable)?;
    } else {
        print!("{}", table_text(&c));
        for (file, why) in &unreadable {
            eprintln!("{file}: not compared: {why}");
        }
    }
    if inputs.is_empty() {
        anyhow::bail!("no run could be read");
    }
    Ok(if unreadable.is_empty() { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

/// `--report DIR`: the table in Markdown with the figure beside it, the PNG, and the CSV of
/// what the figure shows.
fn write_report(dir: &Path, c: &Comparison, traces: &[compare::export::Aligned]) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let span = compare::export::first_view(traces.iter().filter_map(|a| Some((*a.x().first()?, *a.x().last()?))));
    let (figure, table) = compare::export::figure(c, traces, span, true);
    let write = |name: &str, bytes: &[u8]| {
        let path = dir.join(name);
        std::fs::write(&path, bytes).with_context(|| format!("writing {}", path.display()))
    };
    let png = figure.png(1600, 900);
    if let Some(png) = &png {
        write("compare.png", png)?;
    }
    let mut csv = Vec::new();
    station::export::write_csv(&mut csv, &table).context("writing the CSV")?;
    write("compare.csv", &csv)?;
    let mut md = format!("# Runs compared at {} (motor {})\n\n", c.align.spec, c.align.motor);
    for r in &c.runs {
        _ = writeln!(md, "- **{}**: `{}`", r.label, r.file);
    }
    _ = write!(md, "\n```text\n{}```\n\n", table_text(c));
    let (unit, lo, hi) =
        if c.align.axis == "distance_m" { ("m from the lap's start", span.0, span.1) } else { ("s", span.0, span.1) };
    match png {
        Some(_) => _ = writeln!(md, "![Every run from {lo:.2} to {hi:.2} {unit}](compare.png)\n"),
        None => _ = writeln!(md, "(The figure could not be drawn.)\n"),
    }
    _ = writeln!(md, "`compare.csv` holds each run's samples over that span, one column per trace with its unit.");
    write("compare.md", md.as_bytes())?;
    eprintln!("wrote compare.md, compare.png and compare.csv in {}", dir.display());
    Ok(())
}

fn print_json(c: &Comparison, unreadable: &[(String, String)]) -> anyhow::Result<()> {
    let mut v = serde_json::to_value(c)?;
    v["unreadable"] = unreadable
        .iter()
        .map(|(file, reason)| serde_json::json!({ "file": file, "reason": reason }))
        .collect::<Vec<_>>()
        .into();
    println!("{v}");
    Ok(())
}

/// The comparison as the table prints it.
fn table_text(c: &Comparison) -> String {
    let mut out = String::new();
    _ = writeln!(&mut out, "Aligned at {} of motor {}.", c.align.spec, c.align.motor);
    if c.align.kind == "lap" {
        laps_text(&mut out, c);
        return out;
    }
    _ = writeln!(
        &mut out,
        "run  t0 s     from → to rad/s   rise s  over %  settle s  steady err   IAE    peak cmd V  file"
    );
    let mut models = Vec::new();
    for r in &c.runs {
        let Some(m) = &r.metrics else {
            let why = r.missing.as_deref().unwrap_or("no step measured after the alignment point");
            _ = writeln!(&mut out, "{:<3}  {:>7}  {why}  {}", r.label, opt(r.t0_s, 2), r.file);
            continue;
        };
        let own = r.align.as_ref().map(|a| format!(" @{a}")).unwrap_or_default();
        _ = writeln!(
            &mut out,
            "{:<3}  {:>7.2}  {}  {}{own}",
            r.label,
            r.t0_s.unwrap_or(f64::NAN),
            metric_cells(m),
            r.file
        );
        if let Some(p) = &r.prediction {
            _ = writeln!(&mut out, "{:<3}  {:>7}  {}  predicted", format!("{}'", r.label), "", metric_cells(p));
        } else if let Some(why) = &r.prediction_missing {
            _ = writeln!(&mut out, "{:<3}  {:>7}  not predicted: {why}", format!("{}'", r.label), "");
        }
        if let Some(pm) = &r.prediction_model {
            let said = format!("{} fitted on {}", pm.model, pm.fitted_on);
            if !models.contains(&said) {
                models.push(said);
            }
        }
    }
    for said in &models {
        _ = writeln!(&mut out, "Predicted (rows marked ') by {said}.");
    }
    differences_text(&mut out, c, "a step measured at the alignment");
    out
}

/// Each run's lap at the alignment: `laps`' figures side by side, and the differences.
fn laps_text(out: &mut String, c: &Comparison) {
    _ = writeln!(
        out,
        "run  lap  start s   time s (interval)        mean speed m/s (interval)   ω̄ rad/s  distance m  file"
    );
    for r in &c.runs {
        let Some(l) = &r.lap else {
            let why = r.missing.as_deref().unwrap_or("no lap there");
            _ = writeln!(out, "{:<3}  {why}  {}", r.label, r.file);
            continue;
        };
        let [t0, t1] = l.time_interval_s;
        let [v0, v1] = l.mean_speed_interval_m_s;
        _ = writeln!(
            out,
            "{:<3}  {:>3}  {:>7.2}  {:>7.2} ({t0:.2} … {t1:.2})  {:>9.4} ({v0:.4} … {v1:.4})  {:>7.2}  {:>10.3}  {}",
            r.label, l.lap, l.start_s, l.time_s, l.mean_speed_m_s, l.mean_wheel_speed_rad_s, l.distance_m, r.file
        );
    }
    differences_text(out, c, "a lap at the alignment");
}

fn differences_text(out: &mut String, c: &Comparison, what: &str) {
    if let Some(s) = crate::words::drive_modes(c) {
        _ = writeln!(out, "{s}");
    }
    let Some(first) = c.differences.first() else {
        _ = writeln!(out, "No differences: fewer than two runs have {what}.");
        return;
    };
    _ = writeln!(out, "Differences from {} ({DIFFERENCE_CAVEAT}):", first.against);
    for d in &c.differences {
        let digits = metric_digits(d.metric);
        _ = writeln!(out, "  {}  {:<19} {:+.digits$}  {}", d.run, d.metric, d.value, interval(&d.interval, digits));
    }
}

/// One step's metrics as the table's columns, from `from → to` to the peak command.
fn metric_cells(m: &station::recorded::StepMetrics) -> String {
    format!(
        "{:>6.2} → {:<6.2}  {:>7}  {:>6}  {:>8}  {:>10}  {:>6.3}  {:>10}",
        m.from_rad_s,
        m.to_rad_s,
        opt(m.rise_s, 3),
        opt(m.overshoot_percent, 1),
        if m.settled { opt(m.settling_s, 3) } else { "never".to_owned() },
        opt(m.steady_error_rad_s, 3),
        m.iae,
        opt(m.peak_command_v, 1),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_names_its_own_alignment_after_an_at() {
        assert_eq!(split_spec("a.mcap").unwrap(), (PathBuf::from("a.mcap"), None));
        assert_eq!(split_spec("a.mcap@step:2").unwrap(), (PathBuf::from("a.mcap"), Some(Align::Step { index: 2 })));
        assert!(split_spec("a.mcap@wobble").unwrap_err().contains("not an alignment"));
    }
}
