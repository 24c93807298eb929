//! The firmware's command handler and logger around two PI loops.
//!
//! Every command with a `seq` is answered with `Ack`; every write (and `Key`) then with
//! `Params`, so the station always sees what the robot now holds. A command repeating the last
//! handled `seq` is a station's retry after a lost `Ack`: it is acknowledged again with the
//! same status but not applied twice (two presses of `1` would make 11).
//!
//! Protocol v2 adds open loop: `SetVoltage` holds a motor's PI and drives it at a voltage until
//! a reference closes the loop again, and a watchdog stops an open-loop motor when the station
//! goes quiet for 500 ms. The firmware speaks the version its station said in `Hello` (at most
//! its own), so a v1 station never receives a `Mode` it cannot decode.
//!
//! Protocol v3 adds the lab's line follower ([`crate::line`]): `SetLineFollow` lets the line
//! sensor set both references every tick, a `Line` message follows each tick's `Sample`, and
//! `LineParams` reads its state back.
//!
//! Protocol v4 adds excitation generated on the robot ([`crate::excite`]): `Excite` drives a
//! motor open loop with a chirp, PRBS or multisine, a new value every tick, under the same
//! watchdog; an `Excite` message follows each tick's `Sample` while it runs.

use core::fmt::Write;

use protocol::{
    Decoder, Downlink, ExciteSample, FrameError, Key, Limits, LineSample, LogText, MAX_VOLTAGE_V, MIN_PROTOCOL_VERSION,
    Motor, PERIOD_S, PERIOD_US, PROTOCOL_VERSION, Params, Sample, Status, Uplink, WATCHDOG_MS, WATCHDOG_TICKS,
};

use crate::excite::Exciter;
use crate::keypad::{KeyOutcome, Keypad};
use crate::line::LineFollower;
use model::pi::Pi;

/// What `Hello` reports as the firmware name.
pub const FIRMWARE_NAME: &str = concat!("turtlebot-shim ", env!("CARGO_PKG_VERSION"));

/// The gains the lab's robot runs (report, Table 6 after final tuning).
pub const LAB_KP: [f32; 2] = [3.98, 3.6];
pub const LAB_KI: [f32; 2] = [10.0, 6.9];

/// Where [`Firmware::receive`] delivers what a command did.
pub trait Port {
    /// Called with each decoded command before it is handled; `false` skips it (a test robot
    /// that ignores first copies to exercise the station's resends).
    fn admit(&mut self, _cmd: &Downlink) -> bool {
        true
    }
    /// A change the command applied.
    fn event(&mut self, _event: Event) {}
    /// A frame that did not decode (it is answered with a `Log`).
    fn bad_frame(&mut self) {}
    /// One encoded reply frame, delimiter included.
    fn frame(&mut self, frame: &[u8]);
}

/// Encodes `msg` as one frame and hands it to `out`. Every `Uplink` the firmware builds fits a
/// frame, so an encode error would be a bug, not input: the frame is then dropped, not sent
/// half-made.
pub fn encode_frame(msg: &Uplink, out: impl FnOnce(&[u8])) {
    let _ = protocol::with_frame(msg, out);
}

/// A change the firmware applied, for a C firmware that keeps state of its own: the
/// (seq-less) command it amounts to, so the firmware and the wire share one vocabulary. A
/// keypad `#` that sets both references yields `Key(Hash)` and then `SetReference`.
pub type Event = protocol::Command;

/// The (at most four) messages a command or a tick is answered with, in order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Replies {
    msgs: [Option<Uplink>; 4],
}

impl Replies {
    fn push(&mut self, m: Uplink) {
        if let Some(slot) = self.msgs.iter_mut().find(|s| s.is_none()) {
            *slot = Some(m);
        }
    }

    pub fn iter(&self) -> impl Iterator<Item = &Uplink> {
        self.msgs.iter().flatten()
    }
}

impl IntoIterator for Replies {
    type Item = Uplink;
    type IntoIter = core::iter::Flatten<core::array::IntoIter<Option<Uplink>, 4>>;

    fn into_iter(self) -> Self::IntoIter {
        self.msgs.into_iter().flatten()
    }
}

/// Result of one control tick.
#[derive(Debug, Clone, PartialEq)]
pub struct TickOutput {
    /// Voltage to apply to each motor until the next tick.
    pub voltage_v: [f32; 2],
    /// The logged sample, when streaming is on.
    pub sample: Option<Sample>,
    /// v3: the line follower's tick, to send right after `sample` (streaming, following, and a
    /// v3 station).
    pub line: Option<LineSample>,
    /// v4: the excitation generator's tick, to send after `sample` (streaming, a motor
    /// excited, and a v4 station).
    pub excite: Option<ExciteSample>,
    /// Motors set to 0 V on this tick, by the watchdog or at their excitation's end (their
    /// loop stays open).
    pub stopped: [bool; 2],
    /// What the tick has to say besides the sample: the watchdog's and the generator's `Log`s
    /// and `Mode`.
    pub notices: Replies,
}

/// The firmware's state.
#[derive(Debug, Clone)]
pub struct Firmware {
    pi: [Pi; 2],
    reference_rad_s: [f32; 2],
    keypad: Keypad,
    limits: Limits,
    streaming: bool,
    /// `seq` and status of the last handled command, for safe retries.
    last: Option<(u16, Status)>,
    tick_seq: u32,
    /// Per motor: `Some(voltage)` while it runs open loop.
    open_loop_v: [Option<f32>; 2],
    /// Control ticks since the last valid downlink frame (the watchdog's clock).
    quiet_ticks: u32,
    /// The version agreed in the last `Hello` (v1 until a station says more).
    peer_protocol: u16,
    /// The newest version this firmware speaks: [`PROTOCOL_VERSION`], or less to stand in for
    /// an older robot in tests.
    own_protocol: u16,
    /// v3: the line follower, and the sensor byte of the coming tick.
    line: LineFollower,
    line_byte: u8,
    /// v4: per motor, the excitation it runs (its voltage is then the generator's).
    excite: [Option<Exciter>; 2],
}

impl Default for Firmware {
    fn default() -> Self {
        Self::new()
    }
}

impl Firmware {
    /// The firmware as it boots: lab gains, anti-windup on, references 0, streaming on.
    pub fn new() -> Self {
        let limits = Limits::FIRMWARE;
        Firmware {
            pi: [Pi::new(LAB_KP[0], LAB_KI[0]), Pi::new(LAB_KP[1], LAB_KI[1])],
            reference_rad_s: [0.0; 2],
            keypad: Keypad::new(limits.max_reference_rad_s),
            limits,
            streaming: true,
            last: None,
            tick_seq: 0,
            open_loop_v: [None; 2],
            quiet_ticks: 0,
            peer_protocol: MIN_PROTOCOL_VERSION,
            own_protocol: PROTOCOL_VERSION,
            line: LineFollower::default(),
            line_byte: 0,
            excite: [None, None],
        }
    }

    /// A firmware that speaks at most `version`: a v1 robot answers `Hello` with 1 and refuses
    /// `SetVoltage` as `Unsupported`, as the real v1 firmware's decoder does.
    pub fn speaking(version: u16) -> Self {
        Firmware { own_protocol: version.clamp(MIN_PROTOCOL_VERSION, PROTOCOL_VERSION), ..Self::new() }
    }

    /// Which motors run open loop (index 0 = motor 1).
    pub fn open_loop(&self) -> [bool; 2] {
        self.open_loop_v.map(|v| v.is_some())
    }

    /// The protocol version agreed with the station in its last `Hello`.
    pub fn peer_protocol(&self) -> u16 {
        self.peer_protocol
    }

    /// The `Mode` message, for a station that speaks v2; `None` for a v1 station.
    pub fn mode(&self) -> Option<Uplink> {
        (self.peer_protocol >= 2).then(|| Uplink::Mode { open_loop: self.open_loop() })
    }

    /// The `LineParams` message, for a station that speaks v3; `None` for an older one.
    pub fn line_params(&self) -> Option<Uplink> {
        (self.peer_protocol >= 3).then(|| Uplink::LineParams(self.line.params()))
    }

    /// v4: the excitation each motor runs, if any.
    pub fn excitations(&self) -> [Option<&Exciter>; 2] {
        [self.excite[0].as_ref(), self.excite[1].as_ref()]
    }

    /// The line follower's state.
    pub fn line_follower(&self) -> &LineFollower {
        &self.line
    }

    /// Listing 19's turn when the line stays lost (off at boot; the lab used it on one track).
    pub fn set_lost_turn(&mut self, on: bool) {
        self.line.lost_turn = on;
    }

    /// Starts or stops line following at the follower's current base speed and K: the robot's
    /// own start button (a C firmware's, or the simulated robot's demo).
    pub fn follow_line(&mut self, following: bool) {
        let LineFollower { base_speed_rad_s, k, .. } = self.line;
        self.set_line_follow(following, base_speed_rad_s, k);
    }

    /// The line sensor's byte for the coming tick (bit n = photodiode n, bit 0 the rightmost).
    pub fn sense_line(&mut self, line: u8) {
        self.line_byte = line;
    }

    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    pub fn streaming(&self) -> bool {
        self.streaming
    }

    /// The controller state as `Params` reports it.
    pub fn params(&self) -> Params {
        Params {
            kp: [self.pi[0].kp, self.pi[1].kp],
            ki: [self.pi[0].ki, self.pi[1].ki],
            reference_rad_s: self.reference_rad_s,
            anti_windup: self.pi[0].anti_windup,
            entry: self.keypad.entry(),
        }
    }

    /// The `Hello` this firmware answers with: the version agreed with the station.
    pub fn hello(&self) -> Uplink {
        Uplink::Hello { protocol: self.peer_protocol, firmware: name(FIRMWARE_NAME), period_us: PERIOD_US }
    }

    /// A press on the robot's own keypad: the same state machine as a remote `Key`.
    pub fn press_key(&mut self, key: Key, events: &mut impl FnMut(Event)) -> Status {
        events(Event::Key(key));
        if self.line.following && matches!(key, Key::A | Key::Hash) {
            return self.line_key(key, events);
        }
        match self.keypad.press(key) {
            KeyOutcome::Entry(_) => Status::Ok,
            KeyOutcome::Set { motor, rad_s } => {
                self.set_reference(motor, rad_s);
                events(Event::SetReference { motor, rad_s });
                Status::Ok
            }
            KeyOutcome::Refused { .. } => Status::OutOfRange,
        }
    }

    /// The lab's keypad while line following (report §4.4.4): `A` sets the base speed to the
    /// typed number, `#` sets `K = base speed · number / 10`. Out of the limits: refused, and
    /// the number cleared as a set key clears it.
    fn line_key(&mut self, key: Key, events: &mut impl FnMut(Event)) -> Status {
        let entry = self.keypad.take_entry() as f32;
        let (base, k) = match key {
            Key::A => (entry, self.line.k),
            _ => (self.line.base_speed_rad_s, self.line.base_speed_rad_s * entry / 10.0),
        };
        if !self.limits.line_ok(base, k) {
            return Status::OutOfRange;
        }
        self.line.set(true, base, k);
        events(Event::SetLineFollow { following: true, base_speed_rad_s: base, k });
        Status::Ok
    }

    /// Starts or stops line following. Starting closes both loops (the PI takes over from an
    /// open-loop voltage); stopping sets both references to 0, so the robot stops.
    fn set_line_follow(&mut self, following: bool, base_speed_rad_s: f32, k: f32) {
        self.line.set(following, base_speed_rad_s, k);
        if following {
            self.open_loop_v = [None; 2];
            self.excite = [None, None];
        } else {
            self.reference_rad_s = [0.0; 2];
        }
    }

    /// Sets a reference directly (boot configuration, tests); the caller checks limits. A
    /// reference closes an open loop again: the PI, held with its integrator at 0, takes over.
    /// It also ends line following: the student took the wheels over.
    pub fn set_reference(&mut self, motor: Motor, rad_s: f32) {
        self.line.following = false;
        for (i, r) in self.reference_rad_s.iter_mut().enumerate() {
            if motor.includes(i) {
                *r = rad_s;
                self.open_loop_v[i] = None;
                self.excite[i] = None;
            }
        }
    }

    /// Handles one decoded command; `events` hears what was applied.
    pub fn handle(&mut self, cmd: Downlink, events: &mut impl FnMut(Event)) -> Replies {
        let mut replies = Replies::default();
        self.quiet_ticks = 0;
        let Some(seq) = cmd.seq() else {
            // Hello opens a new session: a new station may start its seq from 1 again, and
            // says which version it speaks.
            if let Downlink::Hello { protocol } = cmd {
                self.peer_protocol = protocol.clamp(MIN_PROTOCOL_VERSION, self.own_protocol);
            }
            self.last = None;
            replies.push(self.hello());
            replies.push(Uplink::Params(self.params()));
            if let Some(m) = self.mode() {
                replies.push(m);
            }
            if let Some(l) = self.line_params() {
                replies.push(l);
            }
            return replies;
        };
        let status = match self.last {
            Some((last_seq, last_status)) if last_seq == seq => last_status,
            _ => {
                let status = self.apply(cmd, events);
                self.last = Some((seq, status));
                status
            }
        };
        replies.push(Uplink::Ack { seq, status });
        if !matches!(cmd, Downlink::Stream { .. }) {
            replies.push(Uplink::Params(self.params()));
            if let Some(m) = self.mode() {
                replies.push(m);
            }
            if let Some(l) = self.line_params() {
                replies.push(l);
            }
        }
        replies
    }

    fn apply(&mut self, cmd: Downlink, events: &mut impl FnMut(Event)) -> Status {
        match cmd {
            Downlink::Hello { .. } => Status::Ok,
            Downlink::Key { key, .. } => self.press_key(key, events),
            Downlink::SetReference { motor, rad_s, .. } => {
                if !self.limits.reference_ok(rad_s) {
                    return Status::OutOfRange;
                }
                self.set_reference(motor, rad_s);
                events(Event::SetReference { motor, rad_s });
                Status::Ok
            }
            Downlink::SetGains { motor, kp, ki, .. } => {
                if !self.limits.gains_ok(kp, ki) {
                    return Status::OutOfRange;
                }
                for (i, pi) in self.pi.iter_mut().enumerate() {
                    if motor.includes(i) {
                        pi.kp = kp;
                        pi.ki = ki;
                    }
                }
                events(Event::SetGains { motor, kp, ki });
                Status::Ok
            }
            Downlink::Stream { on, .. } => {
                self.streaming = on;
                events(Event::Stream(on));
                Status::Ok
            }
            Downlink::SetAntiWindup { on, .. } => {
                for pi in &mut self.pi {
                    pi.anti_windup = on;
                }
                events(Event::SetAntiWindup(on));
                Status::Ok
            }
            Downlink::SetVoltage { .. } if self.own_protocol < cmd.since_version() => Status::Unsupported,
            Downlink::SetVoltage { motor, voltage_v, .. } => {
                if !self.limits.voltage_ok(voltage_v) {
                    return Status::OutOfRange;
                }
                self.line.following = false;
                for i in 0..2 {
                    if motor.includes(i) {
                        self.pi[i].reset();
                        self.open_loop_v[i] = Some(voltage_v);
                        self.excite[i] = None;
                    }
                }
                events(Event::SetVoltage { motor, voltage_v });
                Status::Ok
            }
            Downlink::Excite { .. } if self.own_protocol < cmd.since_version() => Status::Unsupported,
            Downlink::Excite { motor, excitation, .. } => {
                if !self.limits.excitation_ok(&excitation) {
                    return Status::OutOfRange;
                }
                self.line.following = false;
                for i in 0..2 {
                    if motor.includes(i) {
                        self.pi[i].reset();
                        self.open_loop_v[i] = Some(excitation.offset_v);
                        self.excite[i] = Some(Exciter::new(excitation));
                    }
                }
                events(Event::Excite { motor, excitation });
                Status::Ok
            }
            Downlink::SetLineFollow { .. } if self.own_protocol < cmd.since_version() => Status::Unsupported,
            Downlink::SetLineFollow { following, base_speed_rad_s, k, .. } => {
                if !self.limits.line_ok(base_speed_rad_s, k) {
                    return Status::OutOfRange;
                }
                self.set_line_follow(following, base_speed_rad_s, k);
                events(Event::SetLineFollow { following, base_speed_rad_s, k });
                Status::Ok
            }
        }
    }

    /// Answers a frame that could not be decoded: a `Log` naming the problem and, where the
    /// command's `seq` could be read, an `Ack` refusing it so the station stops retrying.
    pub fn frame_error(&mut self, err: FrameError) -> Replies {
        let mut replies = Replies::default();
        let mut text = LogText::new();
        let _ = write!(text, "bad frame: {err}");
        replies.push(Uplink::Log { text });
        let ack = match err {
            FrameError::UnknownVariant { seq: Some(seq), .. } => Some((seq, Status::Unsupported)),
            FrameError::Malformed { seq: Some(seq), .. } => Some((seq, Status::Malformed)),
            _ => None,
        };
        if let Some((seq, status)) = ack {
            replies.push(Uplink::Ack { seq, status });
        }
        replies
    }

    /// Decode → handle → encode for every byte received: the one path a command takes through
    /// the firmware, for the C API and the simulated robot alike. `port` sees each decoded
    /// command first (and may skip it), hears the applied changes and gets each reply frame.
    pub fn receive(&mut self, decoder: &mut Decoder<Downlink>, bytes: &[u8], port: &mut impl Port) {
        for &b in bytes {
            let Some(result) = decoder.push(b) else {
                continue;
            };
            let replies = match result {
                Ok(cmd) if !port.admit(&cmd) => continue,
                Ok(cmd) => self.handle(cmd, &mut |e| port.event(e)),
                Err(err) => {
                    port.bad_frame();
                    self.frame_error(err)
                }
            };
            for m in replies {
                encode_frame(&m, |frame| port.frame(frame));
            }
        }
    }

    /// One 10 ms control tick: the watchdog, PI on the measured speeds (or the open-loop
    /// voltage), and the logged sample.
    pub fn tick(&mut self, t_us: u64, speed_rad_s: [f32; 2]) -> TickOutput {
        let (mut stopped, mut notices) = self.watchdog();
        let excite = self.excite_tick(&mut stopped, &mut notices);
        let line = self.line.following.then(|| {
            let step = self.line.step(self.line_byte);
            let max = self.limits.max_reference_rad_s;
            // max/min rather than clamp: clamp's check of its bounds would pull core's float
            // formatting (about 24 KB) into the robot's flash for a panic that cannot happen.
            self.reference_rad_s = step.reference_rad_s.map(|r| r.max(-max).min(max));
            LineFollower::sample(self.tick_seq, self.line_byte, &step)
        });
        let out = [0, 1].map(|i| match self.open_loop_v[i] {
            // Held: the PI does not run (its integrator stays at 0 for a bumpless return).
            Some(v) => (v.clamp(-MAX_VOLTAGE_V, MAX_VOLTAGE_V), v),
            None => {
                let o = self.pi[i].step(self.reference_rad_s[i], speed_rad_s[i], PERIOD_S);
                (o.voltage_v, o.command_v)
            }
        });
        let voltage_v = out.map(|o| o.0);
        let sample = Sample {
            seq: self.tick_seq,
            t_us,
            speed_rad_s,
            reference_rad_s: self.reference_rad_s,
            voltage_v,
            command_v: out.map(|o| o.1),
        };
        self.tick_seq = self.tick_seq.wrapping_add(1);
        let line = line.filter(|_| self.streaming && self.peer_protocol >= 3);
        let excite = excite.filter(|_| self.streaming && self.peer_protocol >= 4);
        TickOutput { voltage_v, sample: self.streaming.then_some(sample), line, excite, stopped, notices }
    }

    /// The generator's value for this tick on every excited motor; at an excitation's end the
    /// motor goes to 0 V (its loop stays open), logged. `None` when no motor is excited.
    fn excite_tick(&mut self, stopped: &mut [bool; 2], notices: &mut Replies) -> Option<ExciteSample> {
        let mut out = ExciteSample { seq: self.tick_seq, ..ExciteSample::default() };
        for (i, stop) in stopped.iter_mut().enumerate() {
            let Some(exciter) = &mut self.excite[i] else { continue };
            let tick = exciter.tick();
            match exciter.next() {
                Some(step) => {
                    self.open_loop_v[i] = Some(step.voltage_v);
                    out.active[i] = true;
                    out.tick[i] = tick;
                    out.frequency_hz[i] = step.frequency_hz;
                }
                None => {
                    let name = exciter.excitation().waveform.name();
                    self.excite[i] = None;
                    self.open_loop_v[i] = Some(0.0);
                    *stop = true;
                    let mut text = LogText::new();
                    let _ = write!(text, "excitation done on motor {}: {name} ran its length", i + 1);
                    notices.push(Uplink::Log { text });
                }
            }
        }
        out.active.iter().any(|a| *a).then_some(out)
    }

    /// Counts a tick without a valid frame; at [`WATCHDOG_TICKS`] every open-loop motor still
    /// driven is set to 0 V (its loop stays open: nothing starts moving on its own), logged,
    /// and the new mode sent.
    fn watchdog(&mut self) -> ([bool; 2], Replies) {
        let mut stopped = [false; 2];
        let mut notices = Replies::default();
        self.quiet_ticks = self.quiet_ticks.saturating_add(1);
        if self.quiet_ticks < WATCHDOG_TICKS {
            return (stopped, notices);
        }
        for (i, v) in self.open_loop_v.iter_mut().enumerate() {
            // An excitation counts even at a value of exactly 0 V: it would move on.
            let excited = self.excite[i].take().is_some();
            if let Some(volts) = v
                && (*volts != 0.0 || excited)
            {
                *volts = 0.0;
                stopped[i] = true;
                let mut text = LogText::new();
                let _ = write!(text, "watchdog: no station for {WATCHDOG_MS} ms, motor {} stopped", i + 1);
                notices.push(Uplink::Log { text });
            }
        }
        if stopped.iter().any(|s| *s)
            && let Some(m) = self.mode()
        {
            notices.push(m);
        }
        (stopped, notices)
    }
}

fn name(s: &str) -> protocol::FirmwareName {
    let mut n = protocol::FirmwareName::new();
    for c in s.chars() {
        if n.push(c).is_err() {
            break;
        }
    }
    n
}

#[cfg(test)]
#[path = "firmware_tests.rs"]
mod tests;
