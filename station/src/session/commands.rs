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
        if let Command::Key(key) = cmd
            && let Err(f) = self.typed_first(key)
        {
            self.store.refused_locally(cmd, f);
            return;
        }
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

    /// A set key with nothing typed (here or on the robot's own keypad) would set 0: a click
    /// on `C` to see what it does, or a stray `c` typed, would stop motor 2. It is refused
    /// with what to type instead; `0` then the key still sets 0 on purpose.
    fn typed_first(&mut self, key: protocol::Key) -> Result<(), Failure> {
        use protocol::Key;
        match key {
            Key::Star => self.keys_typed = false,
            Key::D => {}
            Key::Hash | Key::A | Key::B | Key::C => {
                let robot_has_one = self.store.params.is_some_and(|p| p.entry != 0);
                if !self.keys_typed && !robot_has_one {
                    return Err(Failure::NotSent(NotSent::NothingTyped { key: key.as_char() }));
                }
                self.keys_typed = false;
            }
            _ => self.keys_typed = true,
        }
        Ok(())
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
