//! Recording the session: starting (into the recordings folder or a named file), its
//! metadata, its status, and how it ended.

use std::path::Path;

use super::Session;
use crate::record::live::{self, LiveRecorder};

impl Session {
    /// Adds a named metadata record to the recording (nothing without one).
    pub fn add_metadata(&mut self, name: &str, entries: std::collections::BTreeMap<String, String>) {
        if let Some(r) = &mut self.recorder {
            r.record_station(&crate::recorded::StationRecord::Metadata { name: name.to_owned(), entries });
        }
    }

    /// The file being recorded to, if any.
    pub fn recording(&self) -> Option<&Path> {
        self.recorder.as_ref().map(LiveRecorder::path)
    }

    /// The recording in progress: file, time since it started, size on disk.
    pub fn recording_status(&mut self) -> Option<crate::record::live::RecordingStatus> {
        self.recorder.as_mut().map(LiveRecorder::status)
    }

    /// Starts recording the session into `recordings_dir`, named by the UTC time.
    pub fn start_recording(&mut self) {
        if let Err(e) = std::fs::create_dir_all(&self.recordings_dir) {
            self.record_note = Some(format!("cannot create {}: {e}", self.recordings_dir.display()));
            return;
        }
        let path = self.recordings_dir.join(live::file_name(jiff::Timestamp::now()));
        self.start_recording_to(&path);
    }

    /// Starts recording the session into `path`.
    pub fn start_recording_to(&mut self, path: &Path) {
        let Some(config) = &self.config else {
            self.record_note = Some("connect first: a recording belongs to a session".into());
            return;
        };
        match LiveRecorder::start(path, config) {
            Ok(r) => {
                self.recorder = Some(r);
                self.record_note = None;
            }
            Err(e) => self.record_note = Some(e.to_string()),
        }
    }

    /// Stops recording: how it ended goes into [`Session::last_recording`] (typed) and
    /// `record_note` (in words).
    pub fn stop_recording(&mut self) {
        let Some(r) = self.recorder.take() else { return };
        let path = r.path().to_owned();
        let dropped = r.dropped;
        let result = r.stop().map(|messages| crate::record::live::Saved { path: path.clone(), messages, dropped });
        self.record_note = Some(match &result {
            Ok(saved) => saved.describe(),
            Err(e) => format!("recording {} failed: {e}", path.display()),
        });
        self.last_recording = Some(result);
    }

    /// The file the last recording was saved to, if it was.
    pub fn last_saved(&self) -> Option<&Path> {
        match &self.last_recording {
            Some(Ok(saved)) => Some(&saved.path),
            _ => None,
        }
    }
}
