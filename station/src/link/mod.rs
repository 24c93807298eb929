//! The link to the robot: one named I/O thread per connection, bounded channels both ways, no
//! egui. Everything the robot says and everything sent to it comes out as [`Inbound`] events —
//! the one door through which live data and replayed recordings (`record::replay` builds the
//! same handle) enter the station.

mod backlog;
pub mod command;
mod event;
pub mod ports;
pub mod transport;

use std::cell::RefCell;
use std::collections::VecDeque;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU16, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use firmware_shim::sim::SimOptions;
use model::EffectsSpec;
use protocol::Limits;
use protocol::legacy::{Layout, LegacyDecoder};
use protocol::{Decoder, Downlink, PROTOCOL_VERSION, Uplink};

pub use backlog::Backlog;
use backlog::HELD_CAPACITY;
use command::{Action, Tracker};
pub use command::{Command, CommandEvent, Failure, NotSent};
pub use event::{BadFrame, Event, Inbound, Lifecycle};
pub use transport::Clock;
use transport::{OnStall, Transport};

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

enum Codec {
    V1(Decoder<Uplink>),
    Legacy { decoder: LegacyDecoder, seq: u32, since: Instant },
}

#[allow(missing_debug_implementations)]
struct Worker {
    transport: Box<dyn Transport>,
    codec: Codec,
    tracker: Tracker,
    events: SyncSender<Inbound>,
    /// Events waiting for room in `events`, oldest first (see [`Backlog`]).
    held: RefCell<VecDeque<Inbound>>,
    backlog: Arc<Backlog>,
    commands: Receiver<Outbound>,
    waker: Waker,
    /// v1: when to (re)send `Hello` and how often so far; `None` once answered.
    hello: Option<(Instant, u32)>,
    /// What the robot's `Hello` said, for [`LinkHandle::robot_protocol`]; 0 while unknown.
    robot_protocol: Arc<AtomicU16>,
}

/// The worker stops when the station hangs up.
struct HungUp;

fn open(source: &Source, legacy: bool) -> std::io::Result<Box<dyn Transport>> {
    Ok(match source {
        Source::Sim { effects, seed, clock, demo, track } => Box::new(transport::Sim::new(
            SimOptions {
                effects: *effects,
                seed: *seed,
                legacy,
                track: track.as_deref().cloned(),
                ..SimOptions::default()
            },
            *clock,
            *demo,
        )),
        Source::Serial { path, baud } => {
            Box::new(transport::Serial::open(path, *baud, OnStall::Fail).map_err(|e| {
                let here: Vec<String> = ports::list().into_iter().map(|p| p.path).collect();
                let hint = if here.is_empty() {
                    "no serial ports are present: is the robot plugged in?".to_owned()
                } else {
                    format!("ports present: {}", here.join(", "))
                };
                std::io::Error::new(e.kind(), format!("serial port {path}: {e} ({hint})"))
            })?)
        }
        Source::Udp { listen, robot } => {
            Box::new(transport::Udp::bind(*listen, *robot, OnStall::Fail).map_err(|e| {
                std::io::Error::new(e.kind(), format!("UDP {listen}: {e} (is another program listening there?)"))
            })?)
        }
    })
}

impl Worker {
    fn new(
        config: &LinkConfig,
        events: SyncSender<Inbound>,
        commands: Receiver<Outbound>,
        waker: Waker,
        (backlog, robot_protocol): (Arc<Backlog>, Arc<AtomicU16>),
    ) -> std::io::Result<Self> {
        let transport = open(&config.source, config.legacy.is_some())?;
        let codec = match &config.legacy {
            Some(layout) => {
                Codec::Legacy { decoder: LegacyDecoder::new(layout.clone()), seq: 0, since: Instant::now() }
            }
            None => Codec::V1(Decoder::new()),
        };
        Ok(Worker {
            transport,
            codec,
            tracker: Tracker::new(),
            events,
            held: RefCell::new(VecDeque::new()),
            backlog,
            commands,
            waker,
            hello: None,
            robot_protocol,
        })
    }

    fn run(
        config: LinkConfig,
        events: SyncSender<Inbound>,
        commands: Receiver<Outbound>,
        waker: Waker,
        shared: (Arc<Backlog>, Arc<AtomicU16>),
    ) {
        match Worker::new(&config, events.clone(), commands, waker.clone(), shared) {
            Ok(mut w) => {
                let _ = w.serve();
            }
            Err(e) => {
                let _ = events.send(Inbound::now(Event::Link(Lifecycle::OpenFailed { reason: e.to_string() })));
                waker();
            }
        }
    }

    /// Hands an event to the station without ever waiting (see [`Backlog`]).
    fn emit(&self, e: Inbound) -> Result<(), HungUp> {
        let mut held = self.held.borrow_mut();
        self.flush(&mut held)?;
        let e = if held.is_empty() {
            match self.deliver(e)? {
                None => return Ok(()),
                Some(e) => e,
            }
        } else {
            e
        };
        let droppable =
            matches!(e.event, Event::Uplink(Uplink::Sample(_)) | Event::Legacy { .. } | Event::RawUplink(_));
        if droppable || held.len() >= HELD_CAPACITY {
            self.backlog.dropped.fetch_add(1, Ordering::Relaxed);
        } else {
            held.push_back(e);
        }
        Ok(())
    }

    /// Moves held-back events into the channel while there is room.
    fn flush(&self, held: &mut VecDeque<Inbound>) -> Result<(), HungUp> {
        while let Some(h) = held.pop_front() {
            if let Some(h) = self.deliver(h)? {
                held.push_front(h);
                break;
            }
        }
        Ok(())
    }

    /// One event into the channel without waiting, counted; the event back when it is full.
    fn deliver(&self, e: Inbound) -> Result<Option<Inbound>, HungUp> {
        match self.events.try_send(e) {
            Ok(()) => {
                self.backlog.sent.fetch_add(1, Ordering::Relaxed);
                Ok(None)
            }
            Err(TrySendError::Full(e)) => Ok(Some(e)),
            Err(TrySendError::Disconnected(_)) => Err(HungUp),
        }
    }

    fn serve(&mut self) -> Result<(), HungUp> {
        self.connected()?;
        while !self.step()? {}
        Ok(())
    }

    /// One round: queued commands, resend and Hello timers, one read. True when done.
    fn step(&mut self) -> Result<bool, HungUp> {
        self.flush(&mut self.held.borrow_mut())?;
        if self.take_commands()? {
            self.goodbye();
            return Ok(true);
        }
        self.drive_tracker()?;
        self.drive_hello()?;
        let mut buf = [0u8; 4096];
        match self.transport.read(&mut buf, READ_SLICE) {
            Ok(0) => Ok(false),
            Ok(n) => {
                let stop = self.decode(&buf[..n])?;
                (self.waker)();
                Ok(stop)
            }
            Err(e) => self.reconnect(&e.to_string()).map(|()| false),
        }
    }

    /// Drains queued commands; true when the station asked to stop.
    fn take_commands(&mut self) -> Result<bool, HungUp> {
        loop {
            match self.commands.try_recv() {
                Ok(Outbound::Command(c)) => self.tracker.submit(c),
                Ok(Outbound::Shutdown) | Err(TryRecvError::Disconnected) => return Ok(true),
                Err(TryRecvError::Empty) => return Ok(false),
            }
        }
    }

    fn connected(&mut self) -> Result<(), HungUp> {
        // A reconnected robot may have been reflashed: its version is asked again.
        self.robot_protocol.store(0, Ordering::Release);
        self.emit(Inbound::now(Event::Link(Lifecycle::Connected { description: self.transport.describe() })))?;
        match &mut self.codec {
            Codec::V1(d) => {
                d.reset();
                self.hello = Some((Instant::now(), 0));
            }
            Codec::Legacy { decoder, since, .. } => {
                decoder.reset();
                *since = Instant::now();
                // The course firmware starts streaming on 'A'.
                let _ = self.transport.write(&[protocol::legacy::START]);
            }
        }
        (self.waker)();
        Ok(())
    }

    fn goodbye(&mut self) {
        if matches!(self.codec, Codec::Legacy { .. }) {
            let _ = self.transport.write(&[protocol::legacy::STOP]);
        }
    }

    fn send_frame(&mut self, msg: Downlink) -> Result<(), HungUp> {
        // A Downlink always fits a frame; one that did not would be dropped, not sent half-made.
        let Ok(written) = protocol::with_frame(&msg, |frame| self.transport.write(frame)) else {
            return Ok(());
        };
        if let Err(e) = written {
            return self.reconnect(&e.to_string());
        }
        self.emit(Inbound::now(Event::Downlink(msg)))
    }

    fn drive_hello(&mut self) -> Result<(), HungUp> {
        let Some((due, tries)) = self.hello else {
            return Ok(());
        };
        if Instant::now() < due {
            return Ok(());
        }
        if tries >= HELLO_TRIES {
            self.hello = None;
            return self.emit(Inbound::now(Event::Link(Lifecycle::NoHello)));
        }
        self.hello = Some((Instant::now() + HELLO_EVERY, tries + 1));
        self.send_frame(Downlink::Hello { protocol: PROTOCOL_VERSION })
    }

    fn drive_tracker(&mut self) -> Result<(), HungUp> {
        while let Some(action) = self.tracker.poll(Instant::now()) {
            match action {
                Action::Send(msg, event) => {
                    self.emit(Inbound::now(Event::Command(event)))?;
                    self.send_frame(msg)?;
                }
                Action::Report(event) => self.emit(Inbound::now(Event::Command(event)))?,
            }
        }
        Ok(())
    }

    /// Decodes received bytes into events; true when the worker must stop (protocol mismatch).
    fn decode(&mut self, bytes: &[u8]) -> Result<bool, HungUp> {
        let host_time_ns = host_time_ns();
        let mut out = Vec::new();
        match &mut self.codec {
            Codec::V1(decoder) => {
                decoder.feed_each(bytes, |r, body| {
                    out.push(Inbound::at(host_time_ns, Event::RawUplink(body.to_vec())));
                    out.push(match r {
                        Ok(msg) => Inbound::at(host_time_ns, Event::Uplink(msg)),
                        Err(e) => Inbound::at(host_time_ns, Event::BadFrame(BadFrame::V1(e))),
                    });
                });
            }
            Codec::Legacy { decoder, seq, since } => {
                for &b in bytes {
                    let Some(r) = decoder.push(b) else { continue };
                    out.push(Inbound::at(host_time_ns, Event::RawUplink(decoder.last_body().to_vec())));
                    out.push(match r {
                        Ok(sample) => {
                            let t_us = u64::try_from(since.elapsed().as_micros()).unwrap_or(u64::MAX);
                            *seq = seq.wrapping_add(1);
                            Inbound::at(host_time_ns, Event::Legacy { seq: *seq - 1, t_us, sample })
                        }
                        Err(e) => Inbound::at(host_time_ns, Event::BadFrame(BadFrame::Legacy(e))),
                    });
                }
            }
        }
        for e in out {
            if let Event::Uplink(msg) = &e.event {
                match *msg {
                    Uplink::Hello { protocol, .. } => {
                        self.hello = None;
                        if (protocol::MIN_PROTOCOL_VERSION..=PROTOCOL_VERSION).contains(&protocol) {
                            self.robot_protocol.store(protocol, Ordering::Release);
                        } else {
                            self.emit(e)?;
                            self.emit(Inbound::now(Event::Link(Lifecycle::ProtocolMismatch { robot: protocol })))?;
                            for f in self.tracker.fail_all() {
                                self.emit(Inbound::now(Event::Command(f)))?;
                            }
                            return Ok(true);
                        }
                    }
                    Uplink::Ack { seq, status } => {
                        self.emit(e)?;
                        if let Some(ev) = self.tracker.on_ack(seq, status) {
                            self.emit(Inbound::now(Event::Command(ev)))?;
                        }
                        continue;
                    }
                    _ => {}
                }
            }
            self.emit(e)?;
        }
        Ok(false)
    }

    /// The link is down: fail what was pending, then retry until it is back or the station quits.
    fn reconnect(&mut self, reason: &str) -> Result<(), HungUp> {
        self.emit(Inbound::now(Event::Link(Lifecycle::Lost { reason: reason.to_owned() })))?;
        for f in self.tracker.fail_all() {
            self.emit(Inbound::now(Event::Command(f)))?;
        }
        (self.waker)();
        loop {
            // Commands typed while the link is down were never sent: say so at once (within a
            // slice), not half a second later as if the robot had lost them.
            let retry_at = Instant::now() + REOPEN_EVERY;
            while Instant::now() < retry_at {
                if self.refuse_commands_while_down()? {
                    return Err(HungUp);
                }
                std::thread::sleep(READ_SLICE);
            }
            if self.transport.reopen().is_ok() {
                return self.connected();
            }
        }
    }

    /// Answers every queued command with "not sent: not connected"; true when the station
    /// asked to stop.
    fn refuse_commands_while_down(&mut self) -> Result<bool, HungUp> {
        loop {
            match self.commands.try_recv() {
                Ok(Outbound::Command(cmd)) => {
                    let failure = Failure::NotSent(NotSent::LinkDown);
                    self.emit(Inbound::now(Event::Command(CommandEvent::Failed { seq: None, cmd, failure })))?;
                    (self.waker)();
                }
                Ok(Outbound::Shutdown) | Err(TryRecvError::Disconnected) => return Ok(true),
                Err(TryRecvError::Empty) => return Ok(false),
            }
        }
    }
}

#[cfg(test)]
mod tests;
