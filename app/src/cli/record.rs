//! `groundstation record`.

use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use station::link::Command;
use station::session::Pace;
use station::session::Session;
use station::store::LinkState;

use super::args::RecordArgs;

/// `groundstation record`.
pub fn record(args: &RecordArgs) -> anyhow::Result<()> {
    use std::sync::atomic::{AtomicBool, Ordering};
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst)).context("installing the Ctrl-C/SIGTERM handler")?;
    let mut session = Session::new(std::sync::Arc::new(|| {}));
    session.set_drive_mode(args.gui.source.drive_mode)?;
    if let Some(addr) = &args.gui.foxglove {
        let at = session.serve_foxglove(addr)?;
        eprintln!("serving Foxglove on ws://{at} (foxglove.websocket.v1)");
    }
    let config = args.gui.config()?;
    let pace = if args.fast && args.line_follow {
        // A lap run: the line follower drives, not the demo's keypad.
        session.connect_for_run(config, false).context("starting the simulated robot")?
    } else if args.fast {
        // Stepped, the demo script (unless --no-demo) presses its keys on the robot's ticks,
        // as it does in real time: a fast recording is not a robot at rest.
        session.connect_stepped(config).context("starting the simulated robot")?
    } else {
        session.connect(config);
        Pace::Live
    };
    session.start_recording_to(&args.out);
    if session.recording().is_none() {
        let why = session.record_end().map_or_else(|| "the recording did not start".into(), crate::words::recording);
        bail!("{why}");
    }
    if args.line_follow {
        start_line_following(&mut session, pace, args)?;
    }
    let end = args.duration.map(|s| Instant::now() + Duration::from_secs_f64(s.max(0.0)));
    let robot_end_s = args.duration.map(|s| session.store().last_t_s() + s.max(0.0));
    eprintln!("recording to {} (Ctrl-C to stop)", args.out.display());
    let mut state = session.store().link.clone();
    let running = |session: &Session| match pace {
        Pace::Live => end.is_none_or(|e| Instant::now() < e),
        Pace::Stepped => robot_end_s.is_none_or(|e| session.store().last_t_s() < e),
    };
    while !stop.load(Ordering::SeqCst) && running(&session) {
        match pace {
            Pace::Live => {
                session.wait_and_drain(Duration::from_millis(50), Duration::from_millis(20));
            }
            Pace::Stepped => session.pump(pace),
        }
        if session.store().link == state {
            continue;
        }
        state = session.store().link.clone();
        match &state {
            LinkState::Failed(reason) => bail!("cannot open the link: {reason}"),
            LinkState::Lost(reason) => eprintln!("link lost ({reason}); reconnecting, still recording"),
            LinkState::Mismatch { robot } => {
                eprintln!("the robot speaks protocol v{robot}, this station v{}", protocol::PROTOCOL_VERSION);
            }
            _ => {}
        }
    }
    session.close();
    if let Some(f) = session.foxglove() {
        for c in f.clients() {
            eprintln!("foxglove client {}: {} messages sent, {} dropped (too slow)", c.peer, c.sent, c.dropped);
        }
        eprintln!("foxglove: {} messages dropped for slow clients in all", f.dropped_total());
    }
    let samples = session.store().series.len();
    match session.take_last_recording() {
        Some(Ok(saved)) => eprintln!("{}, {samples} samples", saved.describe()),
        Some(Err(e)) => return Err(anyhow::Error::new(e).context(format!("recording {}", args.out.display()))),
        None => bail!("the recording ended without a word"),
    }
    Ok(())
}

/// Waits for the robot's `Hello`, then starts its line follower and waits for the answer.
fn start_line_following(session: &mut Session, pace: Pace, args: &RecordArgs) -> anyhow::Result<()> {
    session.wait_for_robot(pace, Duration::from_secs(5));
    let cmd = Command::SetLineFollow {
        following: true,
        base_speed_rad_s: args.base_speed.unwrap_or(station::line::LAB_BASE_SPEED_RAD_S),
        k: args.line_k.unwrap_or(station::line::LAB_K),
    };
    if let Err(e) = cmd.check(&protocol::Limits::FIRMWARE) {
        bail!("{cmd}: {e}; nothing was sent");
    }
    let answers = session.send_and_await(&[cmd], Duration::from_secs(5), |s| s.pump(pace));
    if answers.confirmed != 1 {
        let why = session.store().last_failure.as_ref().map_or_else(|| "no answer".to_owned(), |(_, f)| f.to_string());
        bail!("{cmd}: {why}");
    }
    eprintln!("{cmd}: ok");
    Ok(())
}
