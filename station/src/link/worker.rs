//! The link's I/O thread: it opens the source, decodes what arrives into [`Inbound`] events,
//! hands them to the station without ever waiting, sends commands and drives their resends,
//! says hello, and reconnects after a vanished port.

use std::cell::{Cell, RefCell};
use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicU16, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, TrySendError};
use std::time::Instant;

use firmware_shim::sim::SimOptions;
use protocol::legacy::LegacyDecoder;
use protocol::{Decoder, Downlink, PROTOCOL_VERSION, Uplink};

use super::backlog::HELD_CAPACITY;
use super::command::{Action, Tracker};
use super::transport::{self, OnStall, Transport};
use super::{
    Backlog, BadFrame, CommandEvent, Event, Failure, HELLO_EVERY, HELLO_TRIES, Inbound, Lifecycle, LinkConfig, NotSent,
    Outbound, READ_SLICE, REOPEN_EVERY, Source, Waker, host_time_ns, ports,
};

enum Codec {
    V1(Decoder<Uplink>),
    // Boxed: a layout names its user signals in place, which makes the decoder large.
    Legacy { decoder: Box<LegacyDecoder>, seq: u32, since: Instant },
}

#[allow(missing_debug_implementations)]
pub(super) struct Worker {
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
    /// A stepped built-in robot's clock; `None` stamps events with the host's.
    robot_clock: Option<RobotClock>,
}

/// The clock of a built-in robot stepped as fast as it computes: its events are stamped with
/// the robot's time since the link began (from each sample's `t_us`), not the host's, so a
/// recording of a minute that took 50 ms to compute reads as the minute it was (in `info`,
/// `runs`, Foxglove's timeline).
#[derive(Debug)]
struct RobotClock {
    start_ns: u64,
    now_ns: Cell<u64>,
}

impl RobotClock {
    /// The stamp of a frame that decoded to `msg`: a sample moves the clock to its own time.
    fn at(&self, msg: Option<&Uplink>) -> u64 {
        if let Some(Uplink::Sample(s)) = msg {
            self.now_ns.set(self.start_ns.saturating_add(s.t_us.saturating_mul(1000)));
        }
        self.now_ns.get()
    }
}

/// The worker stops when the station hangs up.
pub(super) struct HungUp;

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
    pub(super) fn new(
        config: &LinkConfig,
        events: SyncSender<Inbound>,
        commands: Receiver<Outbound>,
        waker: Waker,
        (backlog, robot_protocol): (Arc<Backlog>, Arc<AtomicU16>),
    ) -> std::io::Result<Self> {
        let transport = open(&config.source, config.legacy.is_some())?;
        let codec = match &config.legacy {
            Some(layout) => {
                Codec::Legacy { decoder: Box::new(LegacyDecoder::new(layout.clone())), seq: 0, since: Instant::now() }
            }
            None => Codec::V1(Decoder::new()),
        };
        let stepped = matches!(config.source, Source::Sim { clock: transport::Clock::Stepped, .. });
        let robot_clock = stepped.then(|| {
            let start_ns = host_time_ns();
            RobotClock { start_ns, now_ns: Cell::new(start_ns) }
        });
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
            robot_clock,
        })
    }

    pub(super) fn run(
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

    /// `event`, stamped now: by the robot's clock where it has one, else the host's.
    fn inbound(&self, event: Event) -> Inbound {
        Inbound::at(self.robot_clock.as_ref().map_or_else(host_time_ns, |c| c.now_ns.get()), event)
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
    pub(super) fn step(&mut self) -> Result<bool, HungUp> {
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

    pub(super) fn connected(&mut self) -> Result<(), HungUp> {
        // A reconnected robot may have been reflashed: its version is asked again.
        self.robot_protocol.store(0, Ordering::Release);
        self.emit(self.inbound(Event::Link(Lifecycle::Connected { description: self.transport.describe() })))?;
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
        self.emit(self.inbound(Event::Downlink(msg)))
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
            return self.emit(self.inbound(Event::Link(Lifecycle::NoHello)));
        }
        self.hello = Some((Instant::now() + HELLO_EVERY, tries + 1));
        self.send_frame(Downlink::Hello { protocol: PROTOCOL_VERSION })
    }

    fn drive_tracker(&mut self) -> Result<(), HungUp> {
        while let Some(action) = self.tracker.poll(Instant::now()) {
            match action {
                Action::Send(msg, event) => {
                    self.emit(self.inbound(Event::Command(event)))?;
                    self.send_frame(msg)?;
                }
                Action::Report(event) => self.emit(self.inbound(Event::Command(event)))?,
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
                let clock = self.robot_clock.as_ref();
                decoder.feed_each(bytes, |r, body| {
                    // A frame's bytes and its message share a stamp: the sample's own time on a
                    // stepped robot.
                    let t = clock.map_or(host_time_ns, |c| c.at(r.as_ref().ok()));
                    out.push(Inbound::at(t, Event::RawUplink(body.to_vec())));
                    out.push(match r {
                        Ok(msg) => Inbound::at(t, Event::Uplink(msg)),
                        Err(e) => Inbound::at(t, Event::BadFrame(BadFrame::V1(e))),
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
                            Inbound::at(host_time_ns, Event::Legacy { seq: *seq - 1, t_us, sample: Box::new(sample) })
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
                            self.emit(self.inbound(Event::Link(Lifecycle::ProtocolMismatch { robot: protocol })))?;
                            for f in self.tracker.fail_all() {
                                self.emit(self.inbound(Event::Command(f)))?;
                            }
                            return Ok(true);
                        }
                    }
                    Uplink::Ack { seq, status } => {
                        self.emit(e)?;
                        if let Some(ev) = self.tracker.on_ack(seq, status) {
                            self.emit(self.inbound(Event::Command(ev)))?;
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
        self.emit(self.inbound(Event::Link(Lifecycle::Lost { reason: reason.to_owned() })))?;
        for f in self.tracker.fail_all() {
            self.emit(self.inbound(Event::Command(f)))?;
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
                    self.emit(self.inbound(Event::Command(CommandEvent::Failed { seq: None, cmd, failure })))?;
                    (self.waker)();
                }
                Ok(Outbound::Shutdown) | Err(TryRecvError::Disconnected) => return Ok(true),
                Err(TryRecvError::Empty) => return Ok(false),
            }
        }
    }
}
