//! Pumping a session from the calling thread, as the command line does: connect for a run,
//! wait for the robot's Hello, a round of the link at a time, and an experiment run to its
//! end. The window pumps once a frame instead; both poll the same experiment.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::Session;
use crate::experiment::{Outcome, Progress};
use crate::link::{Clock, LinkConfig, LinkHandle, Source};
use crate::store::LinkState;

/// How the run advances: a threaded link in real time, or a stepped simulated robot as fast
/// as it computes (robot time is the clock either way).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pace {
    Live,
    Stepped,
}

impl Session {
    /// Connects for a run from the command line: the built-in robot without its demo script,
    /// stepped (as fast as it computes) unless `realtime`; any other source live.
    pub fn connect_for_run(&mut self, mut config: LinkConfig, realtime: bool) -> std::io::Result<Pace> {
        if let Source::Sim { demo, .. } = &mut config.source {
            *demo = false;
        }
        if realtime {
            self.connect(config);
            return Ok(Pace::Live);
        }
        self.connect_stepped(config)
    }

    /// Connects the built-in robot stepped, as fast as it computes, its demo script as
    /// `config` says (it plays on the robot's ticks); any other source live.
    pub fn connect_stepped(&mut self, mut config: LinkConfig) -> std::io::Result<Pace> {
        Ok(match &mut config.source {
            Source::Sim { clock, .. } => {
                *clock = Clock::Stepped;
                self.attach(LinkHandle::stepped(config.clone())?, config);
                Pace::Stepped
            }
            _ => {
                self.connect(config);
                Pace::Live
            }
        })
    }

    /// One round of the link: a few ticks of a stepped robot, or up to 10 ms of waiting.
    pub fn pump(&mut self, pace: Pace) {
        match pace {
            Pace::Stepped => {
                if let Some(l) = self.link_mut() {
                    l.pump(5);
                }
                self.drain(Duration::from_millis(50));
            }
            Pace::Live => {
                self.wait_and_drain(Duration::from_millis(10), Duration::from_millis(50));
            }
        }
    }

    /// Pumps until the robot has answered `Hello` (or the link failed, or the course stream
    /// is flowing, which never answers), up to `timeout`.
    pub fn wait_for_robot(&mut self, pace: Pace, timeout: Duration) {
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            self.pump(pace);
            let answered = self.link().is_some_and(|l| l.robot_protocol().is_some());
            let dead = matches!(self.store().link, LinkState::Failed(_) | LinkState::Mismatch { .. });
            let legacy = self.link().is_some_and(|l| l.is_legacy());
            if (answered && self.store().params.is_some()) || dead || self.store().robot.is_none() && legacy {
                return;
            }
        }
    }

    /// Runs the session's experiment to its end on the calling thread: a round of the link,
    /// then a poll, until it ends; `abort` stops it; `progress` hears each round.
    pub fn run_experiment_to_end(
        &mut self,
        pace: Pace,
        abort: &AtomicBool,
        mut progress: impl FnMut(&Progress),
    ) -> Option<Outcome> {
        loop {
            self.pump(pace);
            if abort.load(Ordering::SeqCst) {
                self.abort_experiment();
            }
            self.poll_experiment();
            match self.experiment() {
                Some(run) => progress(&run.progress()),
                None => return self.last_experiment().cloned(),
            }
        }
    }
}
