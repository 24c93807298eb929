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
    print_in_force(&info.in_force);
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

/// What was in force at the recording's start, and what changed during it.
fn print_in_force(f: &station::record::read::InForce) {
    if f.firmware.is_none() && f.params.is_none() && f.line.is_none() {
        println!("  in force  not recorded (no read-back from the robot: a course stream or a lab file)");
        return;
    }
    println!("  in force at the start");
    if let Some(firmware) = &f.firmware {
        println!("    firmware   {firmware} (protocol v{})", f.protocol.unwrap_or(1));
    }
    if let Some(p) = &f.params {
        for wheel in protocol::Wheel::ALL {
            let m = wheel.index();
            let open = f.open_loop.is_some_and(|o| o[m]);
            let loop_ =
                if open { "open loop".to_owned() } else { format!("reference {:.2} rad/s", p.reference_rad_s[m]) };
            println!("    {:<10} kp {:.3}  ki {:.3}  {loop_}", wheel.label(), p.kp[m], p.ki[m]);
        }
        println!("    anti-windup {}", if p.anti_windup { "on" } else { "off" });
    }
    if let Some(l) = &f.line {
        println!(
            "    line follower {}, base speed {:.2} rad/s, K {:.3}",
            if l.following { "following" } else { "off" },
            l.base_speed_rad_s,
            l.k
        );
    }
    let times = |n: usize| if n == 1 { "once".to_owned() } else { format!("{n} times") };
    let changes: Vec<String> = [
        ("gains, references or anti-windup", f.params_changes),
        ("mode", f.mode_changes),
        ("line follower", f.line_changes),
    ]
    .into_iter()
    .filter(|(_, n)| *n > 0)
    .map(|(what, n)| format!("{what} {}", times(n)))
    .collect();
    if !changes.is_empty() {
        println!("    changed during the run: {}", changes.join(", "));
    }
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
