//! The commands on recordings without a robot: `info`, `recover`, `export`, `import`.

use anyhow::{Context, bail};

use super::args::{ExportArgs, ImportArgs, InfoArgs, RecoverArgs};

/// `groundstation info`.
pub fn info(args: &InfoArgs) -> anyhow::Result<()> {
    let (info, _) = station::record::read::info_with(&args.file, args.mat.layout.as_ref())?;
    if args.json {
        println!("{}", serde_json::to_string(&info)?);
        return Ok(());
    }
    println!("{}", args.file.display());
    println!("  duration  {:.2} s", info.duration_s);
    println!("  samples   {} ({} lost)", info.samples, info.lost_samples);
    if let Some(how) = &info.imported {
        println!("  imported  {how}");
    }
    for (topic, n) in &info.topics {
        println!("  {topic:<16} {n}");
    }
    if info.complete {
        println!("  complete");
    } else {
        println!(
            "  INCOMPLETE: {} messages recovered{}; `groundstation recover` writes a clean copy",
            info.recovered_messages,
            info.damage.as_ref().map(|d| format!(" (stopped at: {d})")).unwrap_or_default()
        );
    }
    Ok(())
}

/// `groundstation recover`.
pub fn recover(args: &RecoverArgs) -> anyhow::Result<()> {
    let n = station::record::read::recover(&args.input, &args.output)?;
    eprintln!("wrote {} with {n} messages", args.output.display());
    Ok(())
}

/// `groundstation export --csv`.
pub fn export(args: &ExportArgs) -> anyhow::Result<()> {
    let (info, store) = station::record::read::info_with(&args.file, args.mat.layout.as_ref())?;
    if let Some(how) = &info.imported {
        eprintln!("read {how}");
    }
    if !info.complete {
        eprintln!(
            "{} is incomplete: exporting the {} messages that could be read",
            args.file.display(),
            info.recovered_messages
        );
    }
    let file = std::fs::File::create(&args.csv).with_context(|| format!("creating {}", args.csv.display()))?;
    let n = store.series.len();
    let bar = indicatif::ProgressBar::new(n as u64);
    if n < 100_000 {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let written = station::record::export::csv(&store, std::io::BufWriter::new(file), |i| bar.set_position(i as u64))
        .with_context(|| format!("writing {}", args.csv.display()))?;
    bar.finish_and_clear();
    debug_assert_eq!(written, n);
    eprintln!("wrote {} ({n} samples)", args.csv.display());
    Ok(())
}

/// `groundstation import`: every run converted, or a sentence naming the file that was not.
/// Exits 1 (through the error) when any file failed, after converting the rest.
pub fn import(args: &ImportArgs) -> anyhow::Result<()> {
    let results = station::record::mat::import(&args.files, &args.out, args.mat.layout.as_ref())?;
    let mut failed = 0;
    for r in results {
        match r {
            Ok(i) => eprintln!("{} -> {} ({} samples); {}", i.from.display(), i.to.display(), i.samples, i.note),
            Err(e) => {
                failed += 1;
                eprintln!("{e}");
            }
        }
    }
    if failed > 0 {
        bail!("{failed} of the {} files could not be converted (see above); the others were", args.files.len());
    }
    Ok(())
}
