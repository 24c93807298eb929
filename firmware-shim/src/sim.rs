//! The firmware logic wired to a simulated robot at the byte level: what a real TurtleBot would
//! put on its serial line. Used by the `firmware-shim` binary and by the station's built-in
//! demo source, so both run exactly the same robot.

use model::track::{Track, TrackRobot};
use model::{EffectsSpec, RobotConfig, SimRobot};
use protocol::legacy;
use protocol::{Decoder, Downlink, MAX_FRAME_LEN, Motor, Uplink};

use crate::firmware::{Firmware, Port, encode_frame};

/// How to build a simulated robot.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOptions {
    pub effects: EffectsSpec,
    pub seed: u64,
    /// Behave like the course firmware: silent until `'A'`, `{w1, w2, u1, u2}` frames, no commands.
    pub legacy: bool,
    /// Reference for both motors at boot (the course firmware cannot be told one).
    pub reference_rad_s: f32,
    /// Ignore the first copy of every new command, to exercise a station's resends.
    pub drop_first_copy: bool,
    /// The newest protocol version the robot speaks (1 stands in for a robot not yet reflashed).
    pub protocol: u16,
    /// A line-following track to put the robot on (its line sensor then reads it), starting
    /// [`START_BEFORE_M`] before the start line.
    pub track: Option<Track>,
}

/// Where a robot on a track starts: this far before the start line, on the centreline.
pub const START_BEFORE_M: f64 = 0.15;

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            effects: EffectsSpec::lab(),
            seed: 1,
            legacy: false,
            reference_rad_s: 0.0,
            drop_first_copy: false,
            protocol: protocol::PROTOCOL_VERSION,
            track: None,
        }
    }
}

/// A TurtleBot in software: bytes in, bytes out, one `tick` per 10 ms.
#[derive(Debug, Clone)]
pub struct SimulatedRobot {
    firmware: Firmware,
    plant: SimRobot,
    voltage_v: [f32; 2],
    decoder: Decoder<Downlink>,
    legacy: bool,
    legacy_streaming: bool,
    drop_first_copy: bool,
    last_dropped_seq: Option<u16>,
    dropped_copies: u32,
    bad_frames: u32,
    commands_handled: u32,
    body: Option<TrackRobot>,
}

impl SimulatedRobot {
    pub fn new(options: &SimOptions) -> Self {
        let mut firmware = Firmware::speaking(options.protocol);
        if firmware.limits().reference_ok(options.reference_rad_s) {
            firmware.set_reference(Motor::Both, options.reference_rad_s);
        }
        SimulatedRobot {
            firmware,
            plant: SimRobot::new(RobotConfig::from_effects(&options.effects, options.seed)),
            voltage_v: [0.0; 2],
            decoder: Decoder::new(),
            legacy: options.legacy,
            legacy_streaming: false,
            drop_first_copy: options.drop_first_copy,
            last_dropped_seq: None,
            dropped_copies: 0,
            bad_frames: 0,
            commands_handled: 0,
            body: options.track.clone().map(|t| TrackRobot::new(t, START_BEFORE_M)),
        }
    }

    /// The robot's body on its track (pose, distance, lap crossings): the ground truth.
    pub fn on_track(&self) -> Option<&TrackRobot> {
        self.body.as_ref()
    }

    /// Mutable access, for a test that sets slip or moves the robot.
    pub fn on_track_mut(&mut self) -> Option<&mut TrackRobot> {
        self.body.as_mut()
    }

    /// The firmware itself, for what the keypad or a C firmware would set (the line-loss turn).
    pub fn firmware_mut(&mut self) -> &mut Firmware {
        &mut self.firmware
    }

    pub fn firmware(&self) -> &Firmware {
        &self.firmware
    }

    /// Commands ignored on purpose (`drop_first_copy`).
    pub fn dropped_copies(&self) -> u32 {
        self.dropped_copies
    }

    /// Commands with a `seq` that were handled (every copy, retries included).
    pub fn commands_handled(&self) -> u32 {
        self.commands_handled
    }

    /// Frames that did not decode.
    pub fn bad_frames(&self) -> u32 {
        self.bad_frames
    }

    /// Bytes received from the station; the answers are appended to `out`.
    pub fn receive(&mut self, bytes: &[u8], out: &mut Vec<u8>) {
        if self.legacy {
            // The course firmware: 'A' starts the stream, any other byte stops it.
            if let Some(&last) = bytes.last() {
                self.legacy_streaming = last == legacy::START;
            }
            return;
        }
        let mut port = SimPort {
            out,
            drop_first_copy: self.drop_first_copy,
            last_dropped_seq: &mut self.last_dropped_seq,
            dropped_copies: &mut self.dropped_copies,
            bad_frames: &mut self.bad_frames,
            commands_handled: &mut self.commands_handled,
        };
        self.firmware.receive(&mut self.decoder, bytes, &mut port);
    }

    /// Keys pressed on the robot's own keypad (a student at the robot, or a demo script):
    /// like the real firmware, the robot then volunteers its `Params`.
    pub fn press_keys(&mut self, keys: &[protocol::Key], out: &mut Vec<u8>) {
        if self.legacy {
            for &k in keys {
                self.firmware.press_key(k, &mut |_| {});
            }
            return;
        }
        for &k in keys {
            self.firmware.press_key(k, &mut |_| {});
            push_frame(&Uplink::Params(self.firmware.params()), out);
            if let Some(mode) = self.firmware.mode() {
                push_frame(&mode, out);
            }
            if let Some(line) = self.firmware.line_params() {
                push_frame(&line, out);
            }
        }
    }

    /// A `Log` from the robot (not in the legacy stream, which has no room for one).
    pub fn log(&mut self, text: &str, out: &mut Vec<u8>) {
        if self.legacy {
            return;
        }
        let mut t = protocol::LogText::new();
        for c in text.chars() {
            if t.push(c).is_err() {
                break;
            }
        }
        push_frame(&Uplink::Log { text: t }, out);
    }

    /// The robot's own start button for line following (a student starting it on the track):
    /// like a keypad press, the robot then volunteers its read-back.
    pub fn start_line_following(&mut self, out: &mut Vec<u8>) {
        self.firmware.follow_line(true);
        if self.legacy {
            return;
        }
        push_frame(&Uplink::Params(self.firmware.params()), out);
        if let Some(mode) = self.firmware.mode() {
            push_frame(&mode, out);
        }
        if let Some(line) = self.firmware.line_params() {
            push_frame(&line, out);
        }
    }

    /// One 10 ms control tick at firmware time `t_us`; the logged frame is appended to `out`.
    pub fn tick(&mut self, t_us: u64, out: &mut Vec<u8>) {
        let speed = self.plant.step(self.voltage_v);
        if let Some(body) = &mut self.body {
            let line = body.step(self.plant.true_angle_rad());
            self.firmware.sense_line(line);
        }
        let tick = self.firmware.tick(t_us, speed);
        self.voltage_v = tick.voltage_v;
        if self.legacy {
            if self.legacy_streaming {
                let mut frame = [0u8; MAX_FRAME_LEN];
                let values = [speed[0], speed[1], tick.voltage_v[0], tick.voltage_v[1]];
                if let Some(n) = legacy::encode(&values, &mut frame) {
                    out.extend_from_slice(&frame[..n]);
                }
            }
        } else {
            for notice in tick.notices.iter() {
                push_frame(notice, out);
            }
            if let Some(sample) = tick.sample {
                push_frame(&Uplink::Sample(sample), out);
            }
            if let Some(line) = tick.line {
                push_frame(&Uplink::Line(line), out);
            }
            if let Some(excite) = tick.excite {
                push_frame(&Uplink::Excite(excite), out);
            }
        }
    }
}

fn push_frame(msg: &Uplink, out: &mut Vec<u8>) {
    encode_frame(msg, |f| out.extend_from_slice(f));
}

/// The simulated robot's counters and its resend test hook, around the firmware's one
/// receive path.
struct SimPort<'a> {
    out: &'a mut Vec<u8>,
    drop_first_copy: bool,
    last_dropped_seq: &'a mut Option<u16>,
    dropped_copies: &'a mut u32,
    bad_frames: &'a mut u32,
    commands_handled: &'a mut u32,
}

impl Port for SimPort<'_> {
    fn admit(&mut self, cmd: &Downlink) -> bool {
        let Some(seq) = cmd.seq() else { return true };
        if self.drop_first_copy && Some(seq) != *self.last_dropped_seq {
            *self.last_dropped_seq = Some(seq);
            *self.dropped_copies += 1;
            return false;
        }
        *self.commands_handled += 1;
        true
    }

    fn bad_frame(&mut self) {
        *self.bad_frames += 1;
    }

    fn frame(&mut self, frame: &[u8]) {
        self.out.extend_from_slice(frame);
    }
}

/// A `--track` argument that names no built-in track and no readable, valid track file.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackArgError(pub String);

impl std::fmt::Display for TrackArgError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for TrackArgError {}

/// The track `arg` names: a built-in one (`oval`, `circuit-a`, `circuit-b`, `oval-dashed`) or a
/// track file (see [`Track::parse`]).
pub fn track_from_arg(arg: &str) -> Result<Track, TrackArgError> {
    if let Some(t) = Track::built_in(arg) {
        return Ok(t);
    }
    let path = std::path::Path::new(arg);
    let text = std::fs::read_to_string(path).map_err(|e| {
        TrackArgError(format!(
            "track `{arg}` is neither a built-in track ({}) nor a readable file: {e}",
            model::track::BUILT_IN.join(", ")
        ))
    })?;
    let name = path.file_stem().map_or_else(|| arg.to_owned(), |s| s.to_string_lossy().into_owned());
    Track::parse(&name, &text).map_err(|e| TrackArgError(format!("track file {arg}: {e}")))
}
