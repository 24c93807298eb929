//! Recording alongside the live UI: the file is written on its own named thread, fed through a
//! bounded channel, so a slow disk never stalls a frame.

use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::Duration;

use super::{RecordError, Recorder};
use crate::link::{Inbound, LinkConfig};

/// 160 s of samples at 100 Hz: far more than a disk hiccup.
const CAPACITY: usize = 32_768;

/// A recording in progress.
#[derive(Debug)]
pub struct LiveRecorder {
    path: PathBuf,
    tx: Option<SyncSender<Inbound>>,
    thread: Option<JoinHandle<Result<u64, RecordError>>>,
    /// Events that found the channel full (reported, never silent).
    pub dropped: u64,
}

impl LiveRecorder {
    /// Creates the file and starts the `recorder` thread.
    pub fn start(path: &Path, config: &LinkConfig) -> Result<Self, RecordError> {
        let recorder = Recorder::create(path, config)?;
        let (tx, rx) = sync_channel(CAPACITY);
        let thread = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || run(recorder, rx))
            .map_err(|source| RecordError::Create { path: path.to_owned(), source })?;
        Ok(LiveRecorder { path: path.to_owned(), tx: Some(tx), thread: Some(thread), dropped: 0 })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Hands an event to the recorder thread without waiting.
    pub fn record(&mut self, event: &Inbound) {
        let Some(tx) = &self.tx else { return };
        if let Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) = tx.try_send(event.clone()) {
            self.dropped += 1;
        }
    }

    /// Ends the recording: the thread writes what is queued, the summary and the index.
    /// Returns the number of messages written.
    pub fn stop(mut self) -> Result<u64, RecordError> {
        drop(self.tx.take());
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            _ => Err(RecordError::Unreadable { path: self.path.clone(), reason: "the recorder thread died".into() }),
        }
    }
}

fn run(mut recorder: Recorder<std::io::BufWriter<std::fs::File>>, rx: Receiver<Inbound>) -> Result<u64, RecordError> {
    loop {
        match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(e) => recorder.record(&e)?,
            // Idle links still get their chunk closed every second.
            Err(RecvTimeoutError::Timeout) => recorder.tick()?,
            Err(RecvTimeoutError::Disconnected) => return recorder.finish(),
        }
    }
}

/// `turtlebot-YYYYMMDD-HHMMSS.mcap` in UTC: recording names that sort by time.
pub fn file_name(now: jiff::Timestamp) -> String {
    format!("turtlebot-{}.mcap", now.strftime("%Y%m%d-%H%M%S"))
}

#[cfg(test)]
mod tests {
    #[test]
    fn names_sort_by_utc_time() {
        let t: jiff::Timestamp = "2026-12-14T21:05:09Z".parse().expect("a timestamp");
        assert_eq!(super::file_name(t), "turtlebot-20261214-210509.mcap");
    }
}
