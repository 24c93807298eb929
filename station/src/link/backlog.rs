//! Counting what waits between the link thread and the station, and what a slow station cost.

use std::sync::atomic::{AtomicU64, Ordering};

/// What waits between the link thread and the station, and what a slow station cost. The link
/// thread never blocks on a full channel (it would stop reading the port, and the OS would
/// drop bytes there, silently): when the channel is full, samples and raw frames are dropped
/// and counted here, and every other event waits in the thread's own backlog, in order.
#[derive(Debug, Default)]
pub struct Backlog {
    pub(super) sent: AtomicU64,
    pub(super) received: AtomicU64,
    pub(super) dropped: AtomicU64,
}

impl Backlog {
    /// Events in the channel, not yet taken by the station.
    pub fn queued(&self) -> u64 {
        self.sent.load(Ordering::Relaxed).saturating_sub(self.received.load(Ordering::Relaxed))
    }

    /// Samples and raw frames dropped because the station did not keep up.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

/// Events held back in the link thread while the channel is full (commands' outcomes, link
/// state): more than this and they are dropped too, and counted.
pub(super) const HELD_CAPACITY: usize = 4096;
