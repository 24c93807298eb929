//! `groundstation record`.

use std::time::{Duration, Instant};

use anyhow::{Context, bail};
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
    if let Some(addr) = &args.gui.foxglove {
        let at = session.serve_foxglove(addr)?;
        eprintln!("serving Foxglove on ws://{at} (foxglove.websocket.v1)");
    }
    session.connect(args.gui.config()?);
    session.start_recording_to(&args.out);
    if session.recording().is_none() {
        bail!("{}", session.record_note().unwrap_or("the recording did not start"));
    }
    let end = args.duration.map(|s| Instant::now() + Duration::from_secs_f64(s.max(0.0)));
    eprintln!("recording to {} (Ctrl-C to stop)", args.out.display());
    let mut state = session.store().link.clone();
    while !stop.load(Ordering::SeqCst) && end.is_none_or(|e| Instant::now() < e) {
        session.wait_and_drain(Duration::from_millis(50), Duration::from_millis(20));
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
