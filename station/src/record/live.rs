//! Recording alongside the live UI: the file is written on its own named thread, fed through a
//! bounded channel, so a slow disk never stalls a frame.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::{RecordError, Recorder};
use crate::link::{Inbound, LinkConfig};
use crate::recorded::StationRecord;

/// 160 s of samples at 100 Hz: far more than a disk hiccup.
const CAPACITY: usize = 32_768;

/// What the recorder thread is handed: a link's event, or a record the station made.
#[derive(Debug)]
enum ToRecorder {
    Event(Inbound),
    Station(StationRecord),
}

/// A recording in progress.
#[derive(Debug)]
pub struct LiveRecorder {
    path: PathBuf,
    tx: Option<SyncSender<ToRecorder>>,
    thread: Option<JoinHandle<Result<u64, RecordError>>>,
    /// Events that found the channel full (reported, never silent).
    pub dropped: u64,
    started: Instant,
    /// The file's size on disk and when it was last read (at most once a second: the recorder
    /// thread writes a chunk a second, and the window asks every frame).
    size: Option<(Instant, u64)>,
}

/// A recording that was finished: where, how many messages, and the events that found the
/// recorder's queue full (reported, never silent).
#[derive(Debug, Clone, PartialEq)]
pub struct Saved {
    pub path: PathBuf,
    pub messages: u64,
    pub dropped: u64,
}

impl Saved {
    /// `saved run.mcap (1200 messages)`, with the dropped events if any.
    pub fn describe(&self) -> String {
        let path = self.path.display();
        match self.dropped {
            0 => format!("saved {path} ({} messages)", self.messages),
            d => format!("saved {path} ({} messages; {d} events could not be queued)", self.messages),
        }
    }
}

/// What the window shows of a recording in progress: which file, for how long, how big.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingStatus {
    pub path: PathBuf,
    pub elapsed_s: f64,
    /// Bytes on disk so far (the chunks written; the last second is still in memory).
    pub bytes: u64,
}

impl RecordingStatus {
    /// `run.mcap · 1:05 · 1.2 MB`.
    pub fn describe(&self) -> String {
        let name =
            self.path.file_name().map_or_else(|| self.path.display().to_string(), |n| n.to_string_lossy().into());
        let secs = self.elapsed_s.max(0.0) as u64;
        format!("{name} · {}:{:02} · {}", secs / 60, secs % 60, human_bytes(self.bytes))
    }
}

/// `512 B`, `12.3 kB`, `4.5 MB`, `1.20 GB` (powers of 1000, as file managers show).
pub fn human_bytes(n: u64) -> String {
    let n = n as f64;
    if n < 1e3 {
        format!("{n} B")
    } else if n < 1e6 {
        format!("{:.1} kB", n / 1e3)
    } else if n < 1e9 {
        format!("{:.1} MB", n / 1e6)
    } else {
        format!("{:.2} GB", n / 1e9)
    }
}

impl LiveRecorder {
    /// Creates the file and starts the `recorder` thread.
    /// Starts recording to `path`, with `extra` entries in the session metadata.
    pub fn start(path: &Path, config: &LinkConfig, extra: BTreeMap<String, String>) -> Result<Self, RecordError> {
        let recorder = Recorder::create_with(path, config, extra)?;
        let (tx, rx) = sync_channel(CAPACITY);
        let thread = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || run(recorder, rx))
            .map_err(|source| RecordError::Create { path: path.to_owned(), source })?;
        Ok(LiveRecorder {
            path: path.to_owned(),
            tx: Some(tx),
            thread: Some(thread),
            dropped: 0,
            started: Instant::now(),
            size: None,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The file, the time since it started and its size on disk (read at most once a second).
    pub fn status(&mut self) -> RecordingStatus {
        let now = Instant::now();
        let stale = self.size.is_none_or(|(at, _)| now.duration_since(at) >= Duration::from_secs(1));
        if stale {
            let bytes = std::fs::metadata(&self.path).map_or(0, |m| m.len());
            self.size = Some((now, bytes));
        }
        RecordingStatus {
            path: self.path.clone(),
            elapsed_s: now.duration_since(self.started).as_secs_f64(),
            bytes: self.size.map_or(0, |(_, b)| b),
        }
    }

    /// Hands an event to the recorder thread without waiting.
    pub fn record(&mut self, event: &Inbound) {
        self.hand(ToRecorder::Event(event.clone()));
    }

    /// Hands a record the station made to the recorder thread without waiting.
    pub fn record_station(&mut self, record: &StationRecord) {
        self.hand(ToRecorder::Station(record.clone()));
    }

    fn hand(&mut self, item: ToRecorder) {
        let Some(tx) = &self.tx else { return };
        if let Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) = tx.try_send(item) {
            self.dropped += 1;
        }
    }

    /// Ends the recording: the thread writes what is queued, the summary and the index.
    /// Returns the number of messages written.
    pub fn stop(mut self) -> Result<u64, RecordError> {
        drop(self.tx.take());
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            _ => Err(RecordError::RecorderDied { path: self.path.clone() }),
        }
    }
}

fn run(
    mut recorder: Recorder<std::io::BufWriter<std::fs::File>>,
    rx: Receiver<ToRecorder>,
) -> Result<u64, RecordError> {
    loop {
        match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(ToRecorder::Event(e)) => recorder.record(&e)?,
            Ok(ToRecorder::Station(r)) => recorder.record_station(&r)?,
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

/// Where a recording started at `now` goes in `dir`: [`file_name`], or with `-2`, `-3`… when
/// a recording of the same second is already there, so a quick Stop and Record loses nothing.
pub fn free_path(dir: &Path, now: jiff::Timestamp) -> PathBuf {
    let first = dir.join(file_name(now));
    let stem = format!("turtlebot-{}", now.strftime("%Y%m%d-%H%M%S"));
    // Claimed by creating it (empty) where nothing is: two recorders starting in the same
    // second, in two windows or two threads, cannot both find one name free and write it.
    let claim = |p: &Path| match std::fs::OpenOptions::new().write(true).create_new(true).open(p) {
        Ok(_) => Some(true),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => None,
        // Not creatable at all (a read-only folder): the recorder says why when it opens it.
        Err(_) => Some(false),
    };
    std::iter::once(first.clone())
        .chain((2..10_000).map(|n| dir.join(format!("{stem}-{n}.mcap"))))
        .find(|p| claim(p).is_some())
        .unwrap_or(first)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_recording_in_the_same_second_gets_a_name_of_its_own() {
        let dir = std::env::temp_dir().join(format!("gs-free-path-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let t: jiff::Timestamp = "2026-12-14T21:05:09Z".parse().expect("a timestamp");
        let a = free_path(&dir, t);
        std::fs::write(&a, b"x").unwrap();
        let b = free_path(&dir, t);
        std::fs::write(&b, b"y").unwrap();
        assert_eq!(b.file_name().unwrap(), "turtlebot-20261214-210509-2.mcap");
        assert_eq!(free_path(&dir, t).file_name().unwrap(), "turtlebot-20261214-210509-3.mcap");
        let _ = std::fs::remove_dir_all(dir);
    }

    /// Eight recorders starting in the same second, side by side, get eight files.
    #[test]
    fn recorders_starting_together_never_share_a_file() {
        let dir = std::env::temp_dir().join(format!("gs-free-path-race-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let t: jiff::Timestamp = "2026-12-14T21:05:09Z".parse().expect("a timestamp");
        let names: std::collections::BTreeSet<PathBuf> = std::thread::scope(|sc| {
            let all: Vec<_> = (0..8).map(|_| sc.spawn(|| free_path(&dir, t))).collect();
            all.into_iter().map(|h| h.join().unwrap()).collect()
        });
        assert_eq!(names.len(), 8, "{names:?}");
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn sizes_and_times_read_as_a_file_manager_shows_them() {
        assert_eq!(human_bytes(512), "512 B");
        assert_eq!(human_bytes(12_345), "12.3 kB");
        assert_eq!(human_bytes(4_500_000), "4.5 MB");
        assert_eq!(human_bytes(1_200_000_000), "1.20 GB");
        let s = RecordingStatus { path: PathBuf::from("/tmp/rec/run.mcap"), elapsed_s: 65.7, bytes: 1_234_567 };
        assert_eq!(s.describe(), "run.mcap · 1:05 · 1.2 MB");
    }

    #[test]
    fn names_sort_by_utc_time() {
        let t: jiff::Timestamp = "2026-12-14T21:05:09Z".parse().expect("a timestamp");
        assert_eq!(super::file_name(t), "turtlebot-20261214-210509.mcap");
    }
}
