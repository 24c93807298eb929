//! What the station asks of the robot, and the stop-and-wait tracker that gets it there.
//!
//! One command is in flight at a time: the robot remembers only the `seq` of the last command
//! it handled, so with two in flight a resend of the first (whose `Ack` was lost) would be
//! applied twice. Each command waits up to 200 ms for its `Ack`, is resent with the same `seq`
//! up to 3 times, and then reported as timed out.

use std::collections::VecDeque;
use std::fmt;
use std::time::{Duration, Instant};

use protocol::{Downlink, Status};

/// How long to wait for an `Ack` before resending.
pub const ACK_TIMEOUT: Duration = Duration::from_millis(200);
/// Resends after the first copy before giving up.
pub const MAX_RESENDS: u8 = 3;

pub use protocol::Command;

/// Why a command did not get an `Ok`.
#[derive(Debug, Clone, PartialEq)]
pub enum Failure {
    /// The robot answered with this status.
    Refused(Status),
    /// No `Ack` after all resends.
    TimedOut,
    /// The link went down while it was queued or in flight: whether it was applied is unknown.
    LinkLost,
    /// Never sent: outside the firmware's limits, checked here first.
    OutOfLimits(protocol::OutOfRange),
    /// Never sent: the source takes no commands, or there is no link.
    NotSent(NotSent),
}

/// Why a command never left the station.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NotSent {
    #[error("not connected")]
    NotConnected,
    #[error("not connected: the link is down, reconnecting")]
    LinkDown,
    #[error("a replay takes no commands")]
    Replay,
    #[error("the course firmware takes no commands")]
    CourseFirmware,
    #[error("{cmd} needs protocol v{needs}, and the robot has not yet said which version it speaks")]
    VersionUnknown { cmd: Command, needs: u16 },
    #[error("{cmd} needs protocol v{needs}; the robot's firmware speaks v{robot} (update it)")]
    OldRobot { cmd: Command, needs: u16, robot: u16 },
    #[error("too many commands queued")]
    QueueFull,
    /// A set key (`#`, `A`, `B`, `C`) with no number typed: the robot would set 0.
    #[error("nothing typed: type a number first (`0` then `{key}` sets 0 on purpose)")]
    NothingTyped { key: char },
    #[error("the link has ended")]
    LinkEnded,
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::Refused(Status::OutOfRange) => f.write_str("refused by the robot: out of range"),
            Failure::Refused(Status::Unsupported) => f.write_str("refused by the robot: not supported by its firmware"),
            Failure::Refused(Status::Malformed) => f.write_str("refused by the robot: malformed"),
            Failure::Refused(Status::Ok) => f.write_str("ok"),
            Failure::TimedOut => {
                write!(f, "no answer after {} tries of {} ms", MAX_RESENDS + 1, ACK_TIMEOUT.as_millis())
            }
            Failure::LinkLost => f.write_str("link lost before the robot confirmed it"),
            Failure::OutOfLimits(why) => write!(f, "not sent: {why}"),
            Failure::NotSent(why) => write!(f, "not sent: {why}"),
        }
    }
}

/// What happened to a command, as the UI and the CLI report it.
#[derive(Debug, Clone, PartialEq)]
pub enum CommandEvent {
    /// A copy went out; `attempt` 1 is the first, 2.. are resends.
    Sent {
        seq: u16,
        cmd: Command,
        attempt: u8,
    },
    /// The robot acknowledged with `Ok`.
    Confirmed {
        seq: u16,
        cmd: Command,
        attempts: u8,
    },
    Failed {
        seq: Option<u16>,
        cmd: Command,
        failure: Failure,
    },
}

#[derive(Debug, Clone, Copy)]
struct InFlight {
    seq: u16,
    cmd: Command,
    sent_at: Instant,
    attempts: u8,
}

/// Stop-and-wait delivery of commands. Pure logic: the caller supplies the time.
#[derive(Debug, Default)]
pub struct Tracker {
    next_seq: u16,
    queue: VecDeque<Command>,
    in_flight: Option<InFlight>,
}

/// What the tracker wants done now.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    Send(Downlink, CommandEvent),
    Report(CommandEvent),
}

impl Tracker {
    pub fn new() -> Self {
        Tracker { next_seq: 1, queue: VecDeque::new(), in_flight: None }
    }

    pub fn submit(&mut self, cmd: Command) {
        self.queue.push_back(cmd);
    }

    pub fn is_idle(&self) -> bool {
        self.in_flight.is_none() && self.queue.is_empty()
    }

    /// The next thing to do at `now`, if any; call until `None`.
    pub fn poll(&mut self, now: Instant) -> Option<Action> {
        if let Some(f) = self.in_flight.as_mut() {
            if now.duration_since(f.sent_at) < ACK_TIMEOUT {
                return None;
            }
            if f.attempts > MAX_RESENDS {
                let f = *f;
                self.in_flight = None;
                return Some(Action::Report(CommandEvent::Failed {
                    seq: Some(f.seq),
                    cmd: f.cmd,
                    failure: Failure::TimedOut,
                }));
            }
            f.attempts += 1;
            f.sent_at = now;
            let event = CommandEvent::Sent { seq: f.seq, cmd: f.cmd, attempt: f.attempts };
            return Some(Action::Send(f.cmd.with_seq(f.seq), event));
        }
        let cmd = self.queue.pop_front()?;
        let seq = self.next_seq;
        self.next_seq = self.next_seq.wrapping_add(1);
        self.in_flight = Some(InFlight { seq, cmd, sent_at: now, attempts: 1 });
        Some(Action::Send(cmd.with_seq(seq), CommandEvent::Sent { seq, cmd, attempt: 1 }))
    }

    /// An `Ack` arrived; returns the event if it answers the command in flight.
    pub fn on_ack(&mut self, seq: u16, status: Status) -> Option<CommandEvent> {
        let f = self.in_flight.filter(|f| f.seq == seq)?;
        self.in_flight = None;
        Some(match status {
            Status::Ok => CommandEvent::Confirmed { seq, cmd: f.cmd, attempts: f.attempts },
            other => CommandEvent::Failed { seq: Some(seq), cmd: f.cmd, failure: Failure::Refused(other) },
        })
    }

    /// The link went down: everything pending fails, since nobody can tell whether it arrived.
    pub fn fail_all(&mut self) -> Vec<CommandEvent> {
        let mut out: Vec<CommandEvent> = self
            .in_flight
            .take()
            .map(|f| CommandEvent::Failed { seq: Some(f.seq), cmd: f.cmd, failure: Failure::LinkLost })
            .into_iter()
            .collect();
        out.extend(self.queue.drain(..).map(|cmd| CommandEvent::Failed { seq: None, cmd, failure: Failure::LinkLost }));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::{Key, Motor};

    #[test]
    fn one_in_flight_resent_three_times_then_timed_out() {
        let mut t = Tracker::new();
        let t0 = Instant::now();
        t.submit(Command::Key(Key::Digit1));
        t.submit(Command::Key(Key::Digit0));
        let Some(Action::Send(Downlink::Key { seq: 1, key: Key::Digit1 }, _)) = t.poll(t0) else { panic!() };
        assert_eq!(t.poll(t0), None, "the second waits for the first's Ack");
        assert_eq!(t.poll(t0 + Duration::from_millis(199)), None);
        for attempt in 2..=4 {
            let at = t0 + ACK_TIMEOUT * u32::from(attempt - 1);
            match t.poll(at) {
                Some(Action::Send(Downlink::Key { seq: 1, .. }, CommandEvent::Sent { attempt: a, .. })) => {
                    assert_eq!(a, attempt)
                }
                other => panic!("expected resend {attempt}, got {other:?}"),
            }
        }
        let gave_up = t.poll(t0 + ACK_TIMEOUT * 4);
        assert!(matches!(
            gave_up,
            Some(Action::Report(CommandEvent::Failed { seq: Some(1), failure: Failure::TimedOut, .. }))
        ));
        let Some(Action::Send(Downlink::Key { seq: 2, key: Key::Digit0 }, _)) = t.poll(t0 + ACK_TIMEOUT * 4) else {
            panic!()
        };
    }

    #[test]
    fn acks_confirm_or_refuse_only_the_command_in_flight() {
        let mut t = Tracker::new();
        let now = Instant::now();
        t.submit(Command::SetReference { motor: Motor::Left, rad_s: 5.0 });
        t.poll(now);
        assert_eq!(t.on_ack(9, Status::Ok), None, "a stray Ack is ignored");
        let e = t.on_ack(1, Status::OutOfRange);
        assert!(matches!(e, Some(CommandEvent::Failed { failure: Failure::Refused(Status::OutOfRange), .. })));
        assert!(t.is_idle());
        t.submit(Command::Stream(true));
        t.submit(Command::Stream(false));
        t.poll(now);
        let lost = t.fail_all();
        assert_eq!(lost.len(), 2);
        assert!(lost.iter().all(|e| matches!(e, CommandEvent::Failed { failure: Failure::LinkLost, .. })));
    }
}
