//! The link to the robot: one named I/O thread per connection, bounded channels both ways, no
//! egui. Everything the robot says and everything sent to it comes out as [`Inbound`] events —
//! the one door through which live data and replayed recordings (`record::replay` builds the
//! same handle) enter the station.

mod backlog;
pub mod command;
mod event;
pub mod ports;
pub mod transport;
mod worker;

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU16, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use model::EffectsSpec;
use protocol::Limits;
use protocol::legacy::Layout;

pub use backlog::Backlog;
pub use command::{Command, CommandEvent, Failure, NotSent};
pub use event::{BadFrame, Event, Inbound, Lifecycle};
pub use transport::Clock;
use worker::{HungUp, Worker};

/// Called after a batch of events, so the UI repaints (`ctx.request_repaint()`).
pub type Waker = Arc<dyn Fn() + Send + Sync>;

/// Events buffered between the link thread and the station: 160 s of samples at 100 Hz.
const EVENT_CAPACITY: usize = 16_384;
const COMMAND_CAPACITY: usize = 256;
const READ_SLICE: Duration = Duration::from_millis(5);
const REOPEN_EVERY: Duration = Duration::from_millis(500);
const HELLO_EVERY: Duration = Duration::from_secs(1);
const HELLO_TRIES: u32 = 5;

/// Where the robot is.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    /// The firmware logic and plant in process. `demo`: the robot presses its own keypad on a
    /// script (until the station sends a command), so a first look shows it working.
    Sim {
        effects: EffectsSpec,
        seed: u64,
        clock: Clock,
        demo: bool,
        /// A line-following track the simulated robot drives on (its line sensor reads it).
        track: Option<Box<model::track::Track>>,
    },
    Serial {
        path: String,
        baud: u32,
    },
    Udp {
        listen: SocketAddr,
        robot: SocketAddr,
    },
}

impl Source {
    /// The built-in robot with every effect the lab measured.
    pub fn demo() -> Self {
        Source::Sim { effects: EffectsSpec::lab(), seed: 1, clock: Clock::RealTime, demo: true, track: None }
    }
}

/// A source and how to read it.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkConfig {
    pub source: Source,
    /// `Some(layout)`: the course firmware's stream instead of protocol v1.
    pub legacy: Option<Layout>,
}

enum Outbound {
    Command(Command),
    Shutdown,
}

/// Host time in ns since the Unix epoch: what recordings stamp messages with.
pub fn host_time_ns() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// The station's end of a running link. Dropping it ends the thread (legacy: sends `'B'`).
pub struct LinkHandle {
    events: Receiver<Inbound>,
    backlog: Arc<Backlog>,
    commands: SyncSender<Outbound>,
    runner: Runner,
    legacy: bool,
    /// A replay: events come from a file, nothing can be sent.
    read_only: bool,
    /// The protocol version the robot answered `Hello` with; 0 until it has.
    robot_protocol: Arc<AtomicU16>,
}

enum Runner {
    Thread(Option<JoinHandle<()>>),
    /// Driven by [`LinkHandle::pump`] on the caller's thread: deterministic, for tests.
    Stepped(Box<Worker>),
}

impl std::fmt::Debug for LinkHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LinkHandle").field("legacy", &self.legacy).finish_non_exhaustive()
    }
}

impl LinkHandle {
    /// Opens the source on a new thread named `link-<kind>`.
    pub fn spawn(config: LinkConfig, waker: Waker) -> std::io::Result<Self> {
        let (events_tx, events) = sync_channel(EVENT_CAPACITY);
        let (commands, commands_rx) = sync_channel(COMMAND_CAPACITY);
        let kind = match config.source {
            Source::Sim { .. } => "sim",
            Source::Serial { .. } => "serial",
            Source::Udp { .. } => "udp",
        };
        let legacy = config.legacy.is_some();
        let backlog = Arc::new(Backlog::default());
        let robot_protocol = Arc::new(AtomicU16::new(0));
        let shared = (backlog.clone(), robot_protocol.clone());
        let thread = std::thread::Builder::new()
            .name(format!("link-{kind}"))
            .spawn(move || Worker::run(config, events_tx, commands_rx, waker, shared))?;
        Ok(LinkHandle {
            events,
            backlog,
            commands,
            runner: Runner::Thread(Some(thread)),
            legacy,
            read_only: false,
            robot_protocol,
        })
    }

    /// A link with no thread: nothing happens until [`Self::pump`]. With a `Clock::Stepped`
    /// simulated robot every pump step is one 10 ms tick, so a UI test sees the same data
    /// on every run. Pump at most a few thousand steps between drains (the channel is bounded).
    pub fn stepped(config: LinkConfig) -> std::io::Result<Self> {
        let (events_tx, events) = sync_channel(EVENT_CAPACITY);
        let (commands, commands_rx) = sync_channel(COMMAND_CAPACITY);
        let legacy = config.legacy.is_some();
        let backlog = Arc::new(Backlog::default());
        let robot_protocol = Arc::new(AtomicU16::new(0));
        let shared = (backlog.clone(), robot_protocol.clone());
        let mut worker = Worker::new(&config, events_tx, commands_rx, Arc::new(|| {}), shared)?;
        worker.connected().map_err(|HungUp| std::io::Error::other("station hung up"))?;
        Ok(LinkHandle {
            events,
            backlog,
            commands,
            runner: Runner::Stepped(Box::new(worker)),
            legacy,
            read_only: false,
            robot_protocol,
        })
    }

    /// A source that only produces events (a replay), on a thread named `name`. `produce`
    /// sends into the bounded channel and should stop when a send fails (the station hung up).
    pub fn produce(
        name: &str,
        produce: impl FnOnce(&SyncSender<Inbound>, &Waker) + Send + 'static,
        waker: Waker,
    ) -> std::io::Result<Self> {
        let (events_tx, events) = sync_channel(EVENT_CAPACITY);
        let (commands, _) = sync_channel(1);
        let thread = std::thread::Builder::new().name(name.to_owned()).spawn(move || {
            produce(&events_tx, &waker);
            waker();
        })?;
        // A replay blocks on a full channel (a file loses nothing by waiting): no backlog to count.
        let backlog = Arc::new(Backlog::default());
        Ok(LinkHandle {
            events,
            backlog,
            commands,
            runner: Runner::Thread(Some(thread)),
            legacy: false,
            read_only: true,
            robot_protocol: Arc::new(AtomicU16::new(0)),
        })
    }

    /// Whether this is a replay, which takes no commands.
    pub fn is_read_only(&self) -> bool {
        self.read_only
    }

    /// Runs `steps` rounds of a stepped link (no-op for a threaded one).
    pub fn pump(&mut self, steps: usize) {
        if let Runner::Stepped(w) = &mut self.runner {
            for _ in 0..steps {
                if !matches!(w.step(), Ok(false)) {
                    break;
                }
            }
        }
    }

    /// Whether the source is the course firmware, which takes no commands.
    pub fn is_legacy(&self) -> bool {
        self.legacy
    }

    /// The protocol version the robot agreed in its `Hello`; `None` until it has answered
    /// (and for the course firmware and a replay).
    pub fn robot_protocol(&self) -> Option<u16> {
        Some(self.robot_protocol.load(Ordering::Acquire)).filter(|v| *v != 0)
    }

    /// Queues a command. Values outside the firmware's limits, any command to the course
    /// firmware, and a command newer than the robot's protocol are refused here with the
    /// reason, before anything is sent.
    pub fn send(&self, cmd: Command) -> Result<(), Failure> {
        if self.read_only {
            return Err(Failure::NotSent(NotSent::Replay));
        }
        if self.legacy {
            return Err(Failure::NotSent(NotSent::CourseFirmware));
        }
        let needs = cmd.since_version();
        if needs > protocol::MIN_PROTOCOL_VERSION {
            match self.robot_protocol() {
                None => {
                    return Err(Failure::NotSent(NotSent::VersionUnknown { cmd, needs }));
                }
                Some(v) if v < needs => {
                    return Err(Failure::NotSent(NotSent::OldRobot { cmd, needs, robot: v }));
                }
                Some(_) => {}
            }
        }
        cmd.check(&Limits::FIRMWARE).map_err(Failure::OutOfLimits)?;
        self.commands.try_send(Outbound::Command(cmd)).map_err(|e| match e {
            TrySendError::Full(_) => Failure::NotSent(NotSent::QueueFull),
            TrySendError::Disconnected(_) => Failure::NotSent(NotSent::LinkEnded),
        })
    }

    /// The next event, if one is waiting.
    pub fn try_recv(&self) -> Option<Inbound> {
        let e = self.events.try_recv().ok()?;
        self.backlog.received.fetch_add(1, Ordering::Relaxed);
        Some(e)
    }

    /// Waits up to `timeout` for the next event (CLI use; never on the UI thread).
    pub fn recv_timeout(&self, timeout: Duration) -> Option<Inbound> {
        let e = self.events.recv_timeout(timeout).ok()?;
        self.backlog.received.fetch_add(1, Ordering::Relaxed);
        Some(e)
    }

    /// What is queued for the station and what a slow station cost.
    pub fn backlog(&self) -> &Backlog {
        &self.backlog
    }
}

impl LinkHandle {
    /// Ends the link and waits (up to 1 s) until the thread has said goodbye — the course
    /// firmware gets its `'B'`. For command-line use; the UI just drops the handle.
    pub fn close(mut self) {
        let _ = self.commands.try_send(Outbound::Shutdown);
        if let Runner::Thread(slot) = &mut self.runner
            && let Some(t) = slot.take()
        {
            let deadline = Instant::now() + Duration::from_secs(1);
            while !t.is_finished() && Instant::now() < deadline {
                // Drain so the worker is never stuck on a full channel.
                while self.events.try_recv().is_ok() {}
                std::thread::sleep(Duration::from_millis(2));
            }
            if t.is_finished() {
                let _ = t.join();
            }
        }
    }
}

impl LinkHandle {
    /// Ends the link and returns the events it produced up to its end (waiting up to 1 s), so
    /// a recorder stops on a whole message, never between a raw body and its decoding.
    pub fn finish(self) -> Vec<Inbound> {
        let _ = self.commands.try_send(Outbound::Shutdown);
        let deadline = Instant::now() + Duration::from_secs(1);
        let mut out = Vec::new();
        while let Ok(e) = self.events.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
            out.push(e);
        }
        out
    }
}

impl Drop for LinkHandle {
    /// Never blocks: the worker sees the shutdown (or the closed channels) within a few ms,
    /// says goodbye and ends by itself.
    fn drop(&mut self) {
        let _ = self.commands.try_send(Outbound::Shutdown);
    }
}

#[cfg(test)]
mod tests;
