//! What comes out of a link: the one door through which live data and replays enter the station.

use protocol::legacy::LegacySample;
use protocol::{Downlink, Uplink};

use super::CommandEvent;

/// Why a received frame was rejected: the protocol's typed errors, kept as themselves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum BadFrame {
    #[error(transparent)]
    V1(#[from] protocol::FrameError),
    #[error(transparent)]
    Legacy(#[from] protocol::legacy::LegacyError),
}

/// Everything that comes out of a link, in order, each stamped once with the host time it
/// happened at (ns since the Unix epoch; a replay's log time): the time, then what happened.
#[derive(Debug, Clone, PartialEq)]
pub struct Inbound {
    pub host_time_ns: u64,
    pub event: Event,
}

impl Inbound {
    /// `event`, which happened at `host_time_ns`.
    pub fn at(host_time_ns: u64, event: Event) -> Inbound {
        Inbound { host_time_ns, event }
    }

    /// `event`, happening now.
    pub fn now(event: Event) -> Inbound {
        Inbound::at(super::host_time_ns(), event)
    }
}

/// What came out of a link.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// The link's own state: opened, lost, refused; a replay's start and end.
    Link(Lifecycle),
    Uplink(Uplink),
    /// A course-firmware frame; `seq` is counted by the station, `t_us` is host time since connect.
    /// Boxed: with the student's own signals it is the largest event, and a replay keeps one
    /// per sample for Foxglove.
    Legacy {
        seq: u32,
        t_us: u64,
        sample: Box<LegacySample>,
    },
    /// A frame that did not decode, with the decoder's own error.
    BadFrame(BadFrame),
    /// The decoded bytes of each received frame, exactly as they came (postcard ‖ CRC for v1,
    /// the floats for the course stream), just before what they decoded to.
    RawUplink(Vec<u8>),
    /// A frame the station sent (also `Hello`), for the record.
    Downlink(Downlink),
    Command(CommandEvent),
    /// A record the station made, read back from a recording (a replay only: live, the
    /// station's own records never pass through the link).
    Recorded(crate::recorded::StationRecord),
}

/// What happened to the link itself, in order with its data.
#[derive(Debug, Clone, PartialEq)]
pub enum Lifecycle {
    Connected {
        description: String,
    },
    /// The link went down; the thread keeps trying to reopen it.
    Lost {
        reason: String,
    },
    /// The source could not be opened at all; the thread has ended.
    OpenFailed {
        reason: String,
    },
    /// The robot speaks another protocol version; the thread has stopped talking to it.
    ProtocolMismatch {
        robot: u16,
    },
    /// The robot did not answer `Hello` (the course firmware never does: try legacy).
    NoHello,
    /// A replay began reading `file`; what follows is the recording, in order.
    ReplayStarted {
        file: String,
    },
    /// The whole file is in; `note` says what was wrong with it, if anything.
    ReplayLoaded {
        note: Option<String>,
    },
}
