//! `groundstation`: the TurtleBot ground station.

use std::process::ExitCode;

use anyhow::Context;
use groundstation::cli::{self, Cmd};
use groundstation::ui::StationApp;

fn main() -> ExitCode {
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
    match cli.command {
        None => gui(None, None, None, None, cli::Renderer::Glow),
        Some(Cmd::Gui(args)) => {
            gui(Some(args.gui.config()?), args.replay, args.mat.layout, args.gui.foxglove, args.renderer)
        }
        Some(Cmd::Send(args)) => {
            let sub = matches.subcommand_matches("send").context("send arguments")?;
            let code = cli::send(&args, sub)?;
            Ok(ExitCode::from(u8::try_from(code).unwrap_or(1)))
        }
        Some(Cmd::Record(args)) => cli::record(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Info(args)) => cli::info(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Recover(args)) => cli::recover(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Export(args)) => cli::export(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Import(args)) => cli::import(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Analyze(args)) => cli::analyze(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Tune(args)) => groundstation::tune_cli::run(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Steps(args)) => groundstation::steps_cli::run(&args).map(|()| ExitCode::SUCCESS),
        Some(Cmd::Experiment(args)) => {
            let code = groundstation::experiment_cli::run(&args)?;
            Ok(ExitCode::from(u8::try_from(code).unwrap_or(1)))
        }
    }
}

fn gui(
    config: Option<station::link::LinkConfig>,
    replay: Option<std::path::PathBuf>,
    mat_layout: Option<protocol::legacy::Layout>,
    foxglove: Option<String>,
    renderer: cli::Renderer,
) -> anyhow::Result<ExitCode> {
    if let Some(path) = &replay {
        // Say so here rather than in an empty window.
        anyhow::ensure!(path.is_file(), "cannot replay {}: no such file", path.display());
    }
    // Bind before the window opens, so a taken port is said here, once.
    let server = foxglove.map(|a| station::foxglove::FoxgloveServer::start(&a)).transpose()?;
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
            app.session.foxglove = server;
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| {
        let other = if renderer == cli::Renderer::Glow { "wgpu" } else { "glow" };
        anyhow::anyhow!("the window could not open: {e}; try `groundstation gui --renderer {other}`")
    })?;
    Ok(ExitCode::SUCCESS)
}
