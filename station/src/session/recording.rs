//! Recording the session: starting (into the recordings folder or a named file), its
//! metadata, its status, and how it ended.

use std::path::{Path, PathBuf};

use super::Session;
use crate::record::RecordError;
use crate::record::live::{self, LiveRecorder, Saved};
use crate::recorded::DriveMode;

/// Why a recording did not start.
#[derive(Debug, thiserror::Error)]
pub enum NotStarted {
    #[error("cannot create {}: {source}", dir.display())]
    Folder { dir: PathBuf, source: std::io::Error },
    #[error("connect first: a recording belongs to a session")]
    NotConnected,
    #[error(transparent)]
    Start(RecordError),
}

/// A drive mode changed while a recording ran: a recording is of one mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("a recording is running in {}: stop it before changing the drive mode", .recording_in.map_or("an unknown drive mode", DriveMode::label))]
pub struct DriveModeRefused {
    pub recording_in: Option<DriveMode>,
}

/// What became of the last recording, or of the last attempt to start one: kept once, typed;
/// the face that shows it makes its sentence.
#[derive(Debug)]
pub enum RecordEnd {
    NotStarted(NotStarted),
    Saved(Saved),
    Failed { path: PathBuf, error: RecordError },
}

impl Session {
    /// Adds a named metadata record to the recording (nothing without one).
    pub fn add_metadata(&mut self, name: &str, entries: std::collections::BTreeMap<String, String>) {
        if let Some(r) = &mut self.recorder {
            r.record_station(&crate::recorded::StationRecord::Metadata { name: name.to_owned(), entries });
        }
    }

    /// Saves what a view shows (its PNG, if drawn, and its traces as CSV) into the recordings
    /// folder's `exports/`, named `STEM-` and the time.
    pub fn export_view(
        &self,
        stem: &str,
        png: Option<&[u8]>,
        table: &crate::export::Table,
    ) -> Result<crate::export::Saved, crate::export::ExportError> {
        crate::export::save(&self.recordings_dir.join("exports"), stem, png, table)
    }

    /// The file being recorded to, if any.
    pub fn recording(&self) -> Option<&Path> {
        self.recorder.as_ref().map(LiveRecorder::path)
    }

    /// The recording in progress: file, time since it started, size on disk.
    pub fn recording_status(&mut self) -> Option<crate::record::live::RecordingStatus> {
        self.recorder.as_mut().map(LiveRecorder::status)
    }

    /// Sets the motor driver's mode the recordings are labelled with (the lab's Forward&Coast
    /// or Forward&Brake; `None`: not known). A recording is of one mode: while one runs, the
    /// change is refused and the mode in force is given back.
    pub fn set_drive_mode(&mut self, mode: Option<DriveMode>) -> Result<(), DriveModeRefused> {
        if self.recorder.is_some() && mode != self.drive_mode() {
            return Err(DriveModeRefused { recording_in: self.drive_mode() });
        }
        self.drive_mode = mode;
        Ok(())
    }

    /// The driver's mode the next recording is labelled with: as set, else the built-in
    /// robot's own (it brakes unless its effects make it coast); `None` for a robot that was
    /// not told.
    pub fn drive_mode(&self) -> Option<DriveMode> {
        self.drive_mode.or_else(|| match &self.config.as_ref()?.source {
            crate::link::Source::Sim { effects, .. } => {
                Some(if effects.is_on(model::Effect::Coast) { DriveMode::Coast } else { DriveMode::Brake })
            }
            _ => None,
        })
    }

    /// Starts recording the session into `recordings_dir`, named by the UTC time (a second
    /// recording within the same second gets `-2`, never the first one's file).
    pub fn start_recording(&mut self) {
        if let Err(source) = std::fs::create_dir_all(&self.recordings_dir) {
            let dir = self.recordings_dir.clone();
            self.record_end = Some(RecordEnd::NotStarted(NotStarted::Folder { dir, source }));
            return;
        }
        let path = live::free_path(&self.recordings_dir, jiff::Timestamp::now());
        self.start_recording_to(&path);
    }

    /// Starts recording the session into `path`.
    pub fn start_recording_to(&mut self, path: &Path) {
        let Some(config) = &self.config else {
            self.record_end = Some(RecordEnd::NotStarted(NotStarted::NotConnected));
            return;
        };
        // A recording started mid-run begins where odometry had the robot, so its replay is
        // drawn from there (on the track, not rotated about where the file began).
        let pose = crate::odometry::of_store(&self.store, None).last().copied();
        let mut extra: std::collections::BTreeMap<String, String> =
            pose.map(crate::odometry::start_entries).into_iter().flatten().collect();
        if let Some(mode) = self.drive_mode() {
            extra.insert(DriveMode::METADATA_KEY.to_owned(), mode.name().to_owned());
        }
        match LiveRecorder::start(path, config, extra) {
            Ok(mut r) => {
                // Stamped at the last event taken in, not now: samples still queued in the link
                // were received before now, and in log-time order (Foxglove, the MCAP readers)
                // they would come before what was in force.
                let at = match self.store.last_host_time_ns {
                    0 => crate::link::host_time_ns(),
                    t => t,
                };
                for msg in self.in_force() {
                    r.record(&crate::link::Inbound::at(at, crate::link::Event::Uplink(msg)));
                }
                self.recorder = Some(r);
                self.record_end = None;
            }
            Err(e) => self.record_end = Some(RecordEnd::NotStarted(NotStarted::Start(e))),
        }
    }

    /// What is in force, as the robot last said it: its Hello, its Params, its mode (v2 on) and
    /// its line follower's parameters. A recording starts with these, as if they had just
    /// come, so that a file says which firmware, gains and mode it ran under even when it
    /// began long after the robot said so; every later change is recorded as it comes.
    fn in_force(&self) -> Vec<protocol::Uplink> {
        let mut out = Vec::new();
        let Some(robot) = &self.store.robot else { return out };
        let mut firmware = protocol::FirmwareName::new();
        let _ = firmware.push_str(&robot.firmware);
        out.push(protocol::Uplink::Hello { protocol: robot.protocol, firmware, period_us: robot.period_us });
        if let Some(p) = self.store.params {
            out.push(protocol::Uplink::Params(p));
        }
        if robot.protocol >= 2 {
            out.push(protocol::Uplink::Mode { open_loop: self.store.open_loop });
        }
        if let Some(l) = self.store.line.params {
            out.push(protocol::Uplink::LineParams(l));
        }
        out
    }

    /// Stops recording: how it ended goes into [`Session::record_end`].
    pub fn stop_recording(&mut self) {
        let Some(r) = self.recorder.take() else { return };
        let path = r.path().to_owned();
        let dropped = r.dropped;
        self.record_end = Some(match r.stop() {
            Ok(messages) => {
                self.saved.push(path.clone());
                RecordEnd::Saved(Saved { path, messages, dropped })
            }
            Err(error) => RecordEnd::Failed { path, error },
        });
    }

    /// What became of the last recording, or of the last attempt to start one.
    pub fn record_end(&self) -> Option<&RecordEnd> {
        self.record_end.as_ref()
    }

    /// How the last recording ended, once one has: saved, or why not.
    pub fn last_recording(&self) -> Option<Result<&Saved, &RecordError>> {
        match &self.record_end {
            Some(RecordEnd::Saved(s)) => Some(Ok(s)),
            Some(RecordEnd::Failed { error, .. }) => Some(Err(error)),
            _ => None,
        }
    }

    /// Takes how the last recording ended, to hand its error on (the command line's end).
    pub fn take_last_recording(&mut self) -> Option<Result<Saved, RecordError>> {
        match self.record_end.take() {
            Some(RecordEnd::Saved(s)) => Some(Ok(s)),
            Some(RecordEnd::Failed { error, .. }) => Some(Err(error)),
            other => {
                self.record_end = other;
                None
            }
        }
    }

    /// Every recording saved since the station started, oldest first: what "compare the runs
    /// just recorded" takes.
    pub fn saved_recordings(&self) -> &[PathBuf] {
        &self.saved
    }

    /// The file the last recording was saved to, if it was.
    pub fn last_saved(&self) -> Option<&Path> {
        match &self.record_end {
            Some(RecordEnd::Saved(saved)) => Some(&saved.path),
            _ => None,
        }
    }
}
