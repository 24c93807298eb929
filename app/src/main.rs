//! `groundstation`: the TurtleBot ground station.

use std::process::ExitCode;

use anyhow::Context;
use groundstation::cli::{self, Cmd};
use groundstation::ui::StationApp;

fn main() -> ExitCode {
    // A damaged MAT file is an error naming it, not a Rust panic message on stderr.
    station::record::mat::quiet_reader_panics();
    match run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("groundstation: {}", groundstation::cli::describe(&e));
            ExitCode::from(2)
        }
    }
}

fn run() -> anyhow::Result<ExitCode> {
    let (cli, matches) = cli::parse();
    if matches!(
        cli.command,
        Some(
            Cmd::Info(_)
                | Cmd::Analyze(_)
                | Cmd::Steps(_)
                | Cmd::Laps(_)
                | Cmd::Frf(_)
                | Cmd::Compare(_)
                | Cmd::Runs(_)
                | Cmd::Margins(_)
                | Cmd::Send(_)
                | Cmd::Tune(_)
                | Cmd::Report(_)
        )
    ) {
        end_quietly_on_a_closed_pipe();
    }
    match cli.command {
        None => gui(None, None, None, None, None, cli::Renderer::Glow),
        Some(Cmd::Gui(args)) => {
            let mode = args.gui.source.drive_mode;
            gui(Some(args.gui.config()?), args.replay, args.mat.layout, args.gui.foxglove, mode, args.renderer)
        }
        Some(Cmd::Send(args)) => {
            let sub = matches.subcommand_matches("send").context("send arguments")?;
            let code = cli::send::send(&args, sub)?;
            Ok(ExitCode::from(u8::try_from(code).unwrap_or(1)))
        }
        Some(Cmd::Record(args)) => cli::record::record(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Info(args)) => cli::files::info(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Recover(args)) => cli::files::recover(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Export(args)) => cli::files::export(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Import(args)) => cli::files::import(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Analyze(args)) => cli::analyze::analyze(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Tune(args)) => cli::tune::run(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Steps(args)) => cli::steps::run(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Laps(args)) => cli::laps::run(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Frf(args)) => cli::frf::run(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Compare(args)) => cli::compare::run(&args),
        Some(Cmd::Runs(args)) => cli::runs::run(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Report(args)) => cli::report::run(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Margins(args)) => cli::tune::margins(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Experiment(args)) => {
            let code = cli::experiment::run(&args)?;
            Ok(ExitCode::from(u8::try_from(code).unwrap_or(1)))
        }
    }
}

/// `groundstation info run.mcap | head` ends when `head` does, as `cat` would, instead of
/// panicking in `println!` on the broken pipe. Only for the commands that read files and print:
/// the window, the recorder and the robot's commands keep Rust's default (a write to a closed
/// socket or pty is an error they handle).
#[cfg(unix)]
fn end_quietly_on_a_closed_pipe() {
    // SAFETY: restores the default disposition of one signal before any thread starts; it
    // takes plain integers.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(not(unix))]
fn end_quietly_on_a_closed_pipe() {}

/// glibc hands the top of the heap back to the kernel whenever 128 kB of it is free, and the
/// window frees about that much at the end of every frame: the next frame faults the pages back
/// in, zeroed. On a software renderer that was a fifth of the window's CPU (`scripts/window-cpu`:
/// following 49 % → 36 % of a core at the same 9.1 frames/s). Freed memory up to 64 MB now
/// stays with the process, and the heap grows 16 MB at a time.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn keep_freed_heap() {
    // SAFETY: mallopt only sets the allocator's parameters, and runs before the window starts
    // any thread; it takes plain integers.
    unsafe {
        libc::mallopt(libc::M_TRIM_THRESHOLD, 64 << 20);
        libc::mallopt(libc::M_TOP_PAD, 16 << 20);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn keep_freed_heap() {}

fn gui(
    config: Option<station::link::LinkConfig>,
    replay: Option<std::path::PathBuf>,
    mat_layout: Option<protocol::legacy::Layout>,
    foxglove: Option<String>,
    drive_mode: Option<station::recorded::DriveMode>,
    renderer: cli::Renderer,
) -> anyhow::Result<ExitCode> {
    keep_freed_heap();
    if let Some(path) = &replay {
        // Say so here rather than in an empty window.
        anyhow::ensure!(path.is_file(), "cannot replay {}: no such file", path.display());
    }
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1280.0, 800.0])
            .with_title("TurtleBot ground station"),
        persist_window: true,
        // Dithering hides banding in gradients, which this window has none of; on a software
        // renderer it is a fifth of the CPU a frame costs.
        dithering: false,
        renderer: match renderer {
            cli::Renderer::Glow => eframe::Renderer::Glow,
            cli::Renderer::Wgpu => eframe::Renderer::Wgpu,
        },
        ..Default::default()
    };
    eframe::run_native(
        "groundstation",
        options,
        Box::new(move |cc| {
            let mut app = StationApp::from_creation_context(cc, config, replay, mat_layout);
            app.session.set_drive_mode(drive_mode)?;
            // A taken port ends the start here, said once, rather than in a corner of the bar.
            if let Some(addr) = &foxglove {
                app.session.serve_foxglove(addr)?;
            }
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| match e {
        eframe::Error::AppCreation(why) => anyhow::anyhow!("{why}"),
        e => {
            let other = if renderer == cli::Renderer::Glow { "wgpu" } else { "glow" };
            anyhow::anyhow!("the window could not open: {e}; try `groundstation gui --renderer {other}`")
        }
    })?;
    Ok(ExitCode::SUCCESS)
}
