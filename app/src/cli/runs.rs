//! `groundstation runs`: the runs of a recordings folder, as a table or JSON.

use station::runs::{self, RunEntry};

use super::args::RunsArgs;

/// "4.0, 8.0" of a motor's references, or "—".
fn references(r: &[f32]) -> String {
    if r.is_empty() { "—".into() } else { r.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(", ") }
}

fn line(e: &RunEntry) -> String {
    if let Some(why) = &e.unreadable {
        return format!("{:<32} {:<4}  not readable: {why}", e.file, e.format);
    }
    let gains = e.gains.map_or_else(
        || "—".to_owned(),
        |g| {
            format!(
                "kp {}/{} ki {}/{}{}",
                g.kp[0],
                g.kp[1],
                g.ki[0],
                g.ki[1],
                if g.anti_windup { "" } else { " windup" }
            )
        },
    );
    let plan = match (&e.plan, &e.plan_motor) {
        (Some(p), Some(m)) => format!("{p} ({m})"),
        (Some(p), None) => p.clone(),
        _ => "—".into(),
    };
    let laps = if e.line_ticks > 0 || e.lap_marks > 0 {
        format!("  laps: {} marks, {} line ticks", e.lap_marks, e.line_ticks)
    } else {
        String::new()
    };
    let mode = e.drive_mode.as_ref().map_or_else(String::new, |m| format!("  {m}"));
    let found =
        if e.findings.is_empty() { String::new() } else { format!("\n    found {}", e.findings.join("\n    found ")) };
    format!(
        "{:<32} {:<4}  {:<20} {:>7.1} s  {:<9}  {}  plan {plan}  gains {gains}  references m1 [{}] m2 [{}]{mode}{laps}{found}",
        e.file,
        e.format,
        e.start.as_deref().unwrap_or("no clock"),
        e.duration_s,
        e.source,
        match (&e.firmware, e.protocol) {
            (Some(f), Some(p)) => format!("{f} v{p}"),
            _ => "firmware unknown".into(),
        },
        references(&e.references_rad_s[0]),
        references(&e.references_rad_s[1]),
    )
}

pub fn run(args: &RunsArgs) -> anyhow::Result<()> {
    let listing = runs::list(&args.dir)?;
    if args.json {
        println!("{}", serde_json::to_string(&listing)?);
        return Ok(());
    }
    println!("{}: {} runs", listing.dir.display(), listing.runs.len());
    for e in &listing.runs {
        println!("{}", line(e));
    }
    if let Some(why) = &listing.index.not_written {
        eprintln!("the index was not kept ({why}): the next listing reads every file again");
    }
    Ok(())
}
