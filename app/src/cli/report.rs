//! `groundstation report`: the lab report made from the recordings (see
//! [`station::labreport`]), written as Markdown, HTML and CSV, and as JSON on request.

use anyhow::Context;
use station::analysis::LoadOptions;
use station::labreport;

use super::args::ReportArgs;

pub fn run(args: &ReportArgs) -> anyhow::Result<()> {
    let files = labreport::expand(&args.files)?;
    // The command as given, without the program's own path: the same on every machine.
    let command =
        std::iter::once("groundstation".to_owned()).chain(std::env::args().skip(1)).collect::<Vec<_>>().join(" ");
    let options = LoadOptions {
        mat_layout: args.mat.layout.clone(),
        gains: args.gains.map(|(kp, ki)| (kp, ki, true)),
        ..LoadOptions::default()
    };
    let report = labreport::build(&files, command, &options, args.range)?;
    let md = labreport::write::write(&report, &args.out)
        .with_context(|| format!("writing the report into {}", args.out.display()))?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        let unread = report.provenance.files.iter().filter(|f| !f.read).count();
        let n = |count: usize, one: &str, many: &str| format!("{count} {}", if count == 1 { one } else { many });
        println!(
            "wrote {} and report.html beside it: {}, {}, {}, {}, {}; {} left out{}",
            md.display(),
            n(report.steps().count(), "open-loop step", "open-loop steps"),
            n(report.gap.len(), "effect named", "effects named"),
            n(report.pairs.len(), "closed-loop comparison", "closed-loop comparisons"),
            n(report.laps.len(), "lap row", "lap rows"),
            n(report.figures.len(), "figure", "figures"),
            n(report.omitted.len(), "section", "sections"),
            if unread == 0 {
                String::new()
            } else {
                format!("; {} not read (see its provenance)", n(unread, "file", "files"))
            }
        );
    }
    Ok(())
}
