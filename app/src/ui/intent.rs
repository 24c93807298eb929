//! What a panel asks of the window: each frame's intents, applied by
//! [`StationApp::apply`](super::StationApp::apply) through the session.

use protocol::Key;
use station::link::{Command, LinkConfig};

/// What the user asked for this frame.
// A few a frame, applied at once: a layout naming user signals in place makes `Connect` large,
// and boxing it would buy nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Intent {
    Key(Key),
    Send(Command),
    /// Mark a lap at this moment (the `L` key, the Lap button).
    MarkLap,
    Connect(LinkConfig),
    Disconnect,
    RefreshPorts,
    StartRecording,
    /// Write these gains (per motor index: design, kp, ki) as a C header for the firmware.
    ExportHeader {
        gains: Vec<(usize, String, f64, f64)>,
        target: station::analysis::tune::Target,
    },
    /// Label the recordings with this motor driver's mode (`None`: not set).
    SetDriveMode(Option<station::recorded::DriveMode>),
    StopRecording,
    /// Replay a recording (dialog, drag-and-drop, `gui --replay`); asks first if it would end
    /// a live session.
    OpenReplay(std::path::PathBuf),
    /// Replay it, the user having agreed to end the live session.
    OpenReplayConfirmed(std::path::PathBuf),
    ShowOpenDialog,
    /// Switch the central view between plots and analysis.
    ShowAnalysis(bool),
    /// Analyse the session, the A–B span or the last experiment (on its own thread).
    RunAnalysis(station::analysis::session::Scope),
    /// Run an identification experiment (protocol v2).
    StartExperiment {
        plan: station::experiment::plan::Plan,
        motor: protocol::Motor,
    },
    AbortExperiment,
    /// Send the references held before an experiment that stopped early (it left them 0).
    RestoreReferences,
    /// Measure every reference step of the session.
    MeasureSteps,
    /// Design gains for `motor` (in the background; the Tune panel fills in).
    ProposeGains {
        motor: protocol::Wheel,
        target: station::analysis::tune::Target,
    },
    /// Gains from the Tune panel for `motor`: sent through the gate (or past it, `force`),
    /// and the next step predicted.
    SendTuned {
        motor: protocol::Wheel,
        kp: f64,
        ki: f64,
        target: station::analysis::tune::Target,
        force: bool,
    },
    /// Every gain the gate refused, sent past it, the user having confirmed (recorded as
    /// forced).
    SendRefusedAnyway,
    /// New limits for the gate.
    SetGateLimits(station::analysis::gate::GateLimits),
    /// Leave refused gains unsent.
    DismissGate,
    /// Show this folder (where a recording was saved) in the file manager.
    OpenFolder(std::path::PathBuf),
    /// Serve the session over the Foxglove WebSocket protocol at this address, or stop.
    Foxglove(Option<String>),
    /// Show the Compare view, or leave it.
    ShowCompare(bool),
    /// Add these runs (ticked in the open dialog) to the Compare view, and compare them.
    PickForCompare(Vec<std::path::PathBuf>),
    /// Analyse these files together (ticked in the open dialog, a folder, the Compare view's runs).
    AnalyseFiles(Vec<std::path::PathBuf>),
    /// Lay these runs over each other at `align` on `motor` (on the session's thread).
    Compare {
        files: Vec<std::path::PathBuf>,
        align: station::compare::Align,
        motor: protocol::Wheel,
    },
}
