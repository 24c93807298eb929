//! Sending commands and awaiting the robot's answers: one way for the window, the command
//! line, the experiments and verification.

use std::time::{Duration, Instant};

use super::Session;
use crate::link::{Command, Failure, NotSent};
use crate::store::{Answers, Awaited, LinkState};

impl Session {
    /// Sends a command; a refusal before it leaves (no link, out of limits, a replay) goes
    /// into the store's command list at once, as the robot's answers do.
    pub fn send(&mut self, cmd: Command) {
        let result = match (&self.link, &self.store.link) {
            // A link still opening (`Idle` with a link) takes commands: they wait for it.
            (None, _) | (Some(_), LinkState::Failed(_)) => Err(Failure::NotSent(NotSent::NotConnected)),
            (Some(_), LinkState::Lost(_)) => Err(Failure::NotSent(NotSent::LinkDown)),
            (Some(l), _) => l.send(cmd),
        };
        if let Err(f) = result {
            self.store.refused_locally(cmd, f);
        }
    }

    /// A batch to send into with [`send_awaited`](Self::send_awaited): answers from now on
    /// count for it.
    pub fn await_answers(&self) -> Awaited {
        self.store.await_answers()
    }

    /// Sends `cmd` as part of `batch`.
    pub fn send_awaited(&mut self, batch: &mut Awaited, cmd: Command) {
        self.send(cmd);
        batch.add(1);
    }

    /// How far the robot has answered `batch`.
    pub fn answers(&self, batch: &Awaited) -> Answers {
        self.store.answers(batch)
    }

    /// Sends `cmds` as one batch and returns it, to await with [`answers`](Self::answers).
    pub fn send_all(&mut self, cmds: &[Command]) -> Awaited {
        let mut batch = self.await_answers();
        for c in cmds {
            self.send_awaited(&mut batch, *c);
        }
        batch
    }

    /// Sends `cmds` and runs `round` (a round of the link: a drain, a stepped robot's ticks)
    /// until each is answered or `timeout` passes; how far they were answered. The one way
    /// the command line, the experiments and verification wait for the robot.
    pub fn send_and_await(
        &mut self,
        cmds: &[Command],
        timeout: Duration,
        mut round: impl FnMut(&mut Session),
    ) -> Answers {
        let batch = self.send_all(cmds);
        let deadline = Instant::now() + timeout;
        loop {
            let answers = self.answers(&batch);
            if answers.done() || Instant::now() >= deadline {
                return answers;
            }
            round(self);
        }
    }
}
