//! Commands awaited: the robot's answers counted from the moment a batch's first command went
//! out. Plain data over the store's two counters, so the session and a running experiment
//! count answers the same way without either reaching into the other.

use super::Store;

/// Commands sent together and awaited: a batch is answered when as many answers came as
/// commands left.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Awaited {
    confirmed_before: u64,
    failed_before: u64,
    sent: u64,
}

/// How far the robot has answered an [`Awaited`] batch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Answers {
    pub sent: u64,
    pub confirmed: u64,
    /// Refused by the robot, given up after resends, or refused before leaving.
    pub failed: u64,
}

impl Awaited {
    /// How many commands the batch holds.
    pub fn count(&self) -> u64 {
        self.sent
    }

    /// Counts `n` more commands as sent in this batch.
    pub fn add(&mut self, n: u64) {
        self.sent += n;
    }
}

impl Answers {
    /// Every command answered, one way or the other.
    pub fn done(&self) -> bool {
        self.confirmed + self.failed >= self.sent
    }

    /// Every command confirmed, none failed.
    pub fn all_confirmed(&self) -> bool {
        self.failed == 0 && self.confirmed >= self.sent
    }
}

impl Store {
    /// A batch to count commands into: answers from now on count for it.
    pub fn await_answers(&self) -> Awaited {
        Awaited { confirmed_before: self.commands_confirmed, failed_before: self.commands_failed, sent: 0 }
    }

    /// How far the robot has answered `batch`.
    pub fn answers(&self, batch: &Awaited) -> Answers {
        Answers {
            sent: batch.sent,
            confirmed: self.commands_confirmed - batch.confirmed_before,
            failed: self.commands_failed - batch.failed_before,
        }
    }
}
