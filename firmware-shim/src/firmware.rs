//! The firmware's command handler and logger around two PI loops.
//!
//! Every command with a `seq` is answered with `Ack`; every write (and `Key`) then with
//! `Params`, so the station always sees what the robot now holds. A command repeating the last
//! handled `seq` is a station's retry after a lost `Ack`: it is acknowledged again with the
//! same status but not applied twice (two presses of `1` would make 11).

use core::fmt::Write;

use protocol::{
    Decoder, Downlink, FrameError, Key, Limits, LogText, Motor, PERIOD_S, PERIOD_US, PROTOCOL_VERSION, Params, Sample,
    Status, Uplink,
};

use crate::keypad::{KeyOutcome, Keypad};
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

/// The (at most two) messages a command is answered with, in order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Replies {
    msgs: [Option<Uplink>; 2],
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
    type IntoIter = core::iter::Flatten<core::array::IntoIter<Option<Uplink>, 2>>;

    fn into_iter(self) -> Self::IntoIter {
        self.msgs.into_iter().flatten()
    }
}

/// Result of one control tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickOutput {
    /// Voltage to apply to each motor until the next tick.
    pub voltage_v: [f32; 2],
    /// The logged sample, when streaming is on.
    pub sample: Option<Sample>,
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
        }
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

    /// The `Hello` this firmware answers with.
    pub fn hello(&self) -> Uplink {
        Uplink::Hello { protocol: PROTOCOL_VERSION, firmware: name(FIRMWARE_NAME), period_us: PERIOD_US }
    }

    /// A press on the robot's own keypad: the same state machine as a remote `Key`.
    pub fn press_key(&mut self, key: Key, events: &mut impl FnMut(Event)) -> Status {
        events(Event::Key(key));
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

    /// Sets a reference directly (boot configuration, tests); the caller checks limits.
    pub fn set_reference(&mut self, motor: Motor, rad_s: f32) {
        for (i, r) in self.reference_rad_s.iter_mut().enumerate() {
            if motor.includes(i) {
                *r = rad_s;
            }
        }
    }

    /// Handles one decoded command; `events` hears what was applied.
    pub fn handle(&mut self, cmd: Downlink, events: &mut impl FnMut(Event)) -> Replies {
        let mut replies = Replies::default();
        let Some(seq) = cmd.seq() else {
            // Hello opens a new session: a new station may start its seq from 1 again.
            self.last = None;
            replies.push(self.hello());
            replies.push(Uplink::Params(self.params()));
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

    /// One 10 ms control tick: PI on the measured speeds, and the logged sample.
    pub fn tick(&mut self, t_us: u64, speed_rad_s: [f32; 2]) -> TickOutput {
        let out = [0, 1].map(|i| self.pi[i].step(self.reference_rad_s[i], speed_rad_s[i], PERIOD_S));
        let voltage_v = out.map(|o| o.voltage_v);
        let sample = Sample {
            seq: self.tick_seq,
            t_us,
            speed_rad_s,
            reference_rad_s: self.reference_rad_s,
            voltage_v,
            command_v: out.map(|o| o.command_v),
        };
        self.tick_seq = self.tick_seq.wrapping_add(1);
        TickOutput { voltage_v, sample: self.streaming.then_some(sample) }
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
mod tests {
    use super::*;

    fn no_events(_: Event) {}

    fn status_of(r: &Replies) -> Option<Status> {
        r.iter().find_map(|m| match m {
            Uplink::Ack { status, .. } => Some(*status),
            _ => None,
        })
    }

    fn params_of(r: &Replies) -> Option<Params> {
        r.iter().find_map(|m| match m {
            Uplink::Params(p) => Some(*p),
            _ => None,
        })
    }

    #[test]
    fn hello_answers_hello_then_params() {
        let mut fw = Firmware::new();
        let r: Vec<_> = fw.handle(Downlink::Hello { protocol: 1 }, &mut no_events).into_iter().collect();
        assert!(
            matches!(&r[0], Uplink::Hello { protocol: 1, period_us: 10_000, firmware } if firmware.starts_with("turtlebot"))
        );
        assert_eq!(r[1], Uplink::Params(fw.params()));
        assert_eq!(fw.params().kp, LAB_KP);
    }

    #[test]
    fn writes_are_acked_then_read_back_and_limits_refuse() {
        let mut fw = Firmware::new();
        let r = fw.handle(Downlink::SetReference { seq: 1, motor: Motor::Right, rad_s: -7.5 }, &mut no_events);
        assert_eq!(status_of(&r), Some(Status::Ok));
        assert_eq!(params_of(&r).unwrap().reference_rad_s, [0.0, -7.5]);

        for (seq, cmd) in [
            (2, Downlink::SetReference { seq: 2, motor: Motor::Both, rad_s: 20.5 }),
            (3, Downlink::SetReference { seq: 3, motor: Motor::Both, rad_s: f32::NAN }),
            (4, Downlink::SetGains { seq: 4, motor: Motor::Left, kp: 51.0, ki: 1.0 }),
            (5, Downlink::SetGains { seq: 5, motor: Motor::Left, kp: 1.0, ki: 201.0 }),
            (6, Downlink::SetGains { seq: 6, motor: Motor::Left, kp: -0.1, ki: 1.0 }),
            (7, Downlink::SetGains { seq: 7, motor: Motor::Left, kp: 1.0, ki: f32::INFINITY }),
        ] {
            let r = fw.handle(cmd, &mut no_events);
            assert_eq!(status_of(&r), Some(Status::OutOfRange), "seq {seq}");
            let p = params_of(&r).unwrap();
            assert_eq!(p.reference_rad_s, [0.0, -7.5]);
            assert_eq!(p.kp, LAB_KP);
            assert_eq!(p.ki, LAB_KI);
        }
        let r = fw.handle(Downlink::SetGains { seq: 8, motor: Motor::Both, kp: 50.0, ki: 200.0 }, &mut no_events);
        assert_eq!(status_of(&r), Some(Status::Ok));
        assert_eq!(params_of(&r).unwrap().ki, [200.0, 200.0]);
        let r = fw.handle(Downlink::SetAntiWindup { seq: 9, on: false }, &mut no_events);
        assert!(!params_of(&r).unwrap().anti_windup);
        let r = fw.handle(Downlink::Stream { seq: 10, on: false }, &mut no_events);
        assert_eq!(r.iter().count(), 1, "Stream is acked only");
        assert!(fw.tick(0, [0.0; 2]).sample.is_none());
    }

    #[test]
    fn a_retried_seq_is_acked_again_but_applied_once() {
        let mut fw = Firmware::new();
        let mut events = Vec::new();
        for _ in 0..3 {
            let r = fw.handle(Downlink::Key { seq: 41, key: Key::Digit1 }, &mut |e| events.push(e));
            assert_eq!(status_of(&r), Some(Status::Ok));
        }
        assert_eq!(fw.params().entry, 1);
        assert_eq!(events, vec![Event::Key(Key::Digit1)]);
        // A refused set key, retried, stays refused (it must not turn into "set 0").
        fw.handle(Downlink::Key { seq: 42, key: Key::Digit9 }, &mut no_events);
        fw.handle(Downlink::Key { seq: 43, key: Key::Digit9 }, &mut no_events);
        for _ in 0..2 {
            let r = fw.handle(Downlink::Key { seq: 44, key: Key::Hash }, &mut no_events);
            assert_eq!(status_of(&r), Some(Status::OutOfRange));
        }
        assert_eq!(fw.params().reference_rad_s, [0.0, 0.0]);
        // Hello starts a new session: the same seq is a new command again.
        fw.handle(Downlink::Hello { protocol: 1 }, &mut no_events);
        fw.handle(Downlink::Key { seq: 41, key: Key::Digit1 }, &mut no_events);
        assert_eq!(fw.params().entry, 1);
    }

    #[test]
    fn keypad_over_the_link() {
        let mut fw = Firmware::new();
        let mut seq = 0;
        let mut press = |fw: &mut Firmware, keys: &str| {
            let mut last = None;
            for c in keys.chars() {
                seq += 1;
                last = status_of(&fw.handle(Downlink::Key { seq, key: Key::from_char(c).unwrap() }, &mut no_events));
            }
            last
        };
        press(&mut fw, "10#");
        assert_eq!(fw.params().reference_rad_s, [10.0, 10.0]);
        press(&mut fw, "5B");
        assert_eq!(fw.params().reference_rad_s, [5.0, 10.0]);
        press(&mut fw, "7DC");
        assert_eq!(fw.params().reference_rad_s, [5.0, -7.0]);
        assert_eq!(press(&mut fw, "25#"), Some(Status::OutOfRange));
        assert_eq!(fw.params().reference_rad_s, [5.0, -7.0]);
        assert_eq!(fw.params().entry, 0);
    }

    #[test]
    fn undecodable_frames_are_logged_and_refused_by_seq() {
        let mut fw = Firmware::new();
        let r: Vec<_> = fw.frame_error(FrameError::UnknownVariant { tag: 7, seq: Some(3) }).into_iter().collect();
        assert!(matches!(&r[0], Uplink::Log { text } if text.contains("unknown")));
        assert_eq!(r[1], Uplink::Ack { seq: 3, status: Status::Unsupported });
        let r: Vec<_> = fw.frame_error(FrameError::BadCrc).into_iter().collect();
        assert_eq!(r.len(), 1);
    }

    #[test]
    fn samples_count_every_tick() {
        let mut fw = Firmware::new();
        fw.set_reference(Motor::Both, 5.0);
        let a = fw.tick(0, [0.0; 2]).sample.unwrap();
        let b = fw.tick(10_000, [1.0; 2]).sample.unwrap();
        assert_eq!((a.seq, b.seq), (0, 1));
        assert_eq!(a.reference_rad_s, [5.0, 5.0]);
        assert!(a.voltage_v[0] > 0.0 && a.voltage_v[0] <= 6.0);
    }
}
