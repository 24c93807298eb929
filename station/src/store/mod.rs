//! Everything the session has seen, kept for the whole session, with no egui in it.
//!
//! Samples go into columns (time, seq, eight traces: 44 B a sample plus ~4 B of decimation
//! pyramid), so an hour at 100 Hz is ~17 MB. The store is fed only through [`Store::ingest`],
//! live or replayed alike.

mod answers;
pub mod decimate;
mod history;
pub mod line;
mod pose;
mod series;
mod status;
mod user;

use std::collections::VecDeque;

use protocol::legacy::LegacySample;
use protocol::{Params, Sample, Status, Uplink};

use crate::link::{Command, CommandEvent, Event, Failure, Inbound, Lifecycle};
pub use answers::{Answers, Awaited};
pub use decimate::{Columns, Trace, columns, decimate, decimate_columns, plan};
pub use history::{CommandRecord, CommandState, History, Marker, MarkerKind, Moment};
pub use line::{LineSeries, LineState};
pub use pose::Pose;
pub use series::{Series, Signal, TraceStats};
pub use status::{ExciteState, Jitter, LinkState, QuietGaps, RobotInfo};
pub use user::UserSignals;

const MAX_LOG: usize = 500;
const MAX_COMMANDS: usize = 200;

/// The session.
#[derive(Debug, Default)]
pub struct Store {
    pub series: Series,
    pub robot: Option<RobotInfo>,
    pub params: Option<Params>,
    /// Protocol v2: which motors the robot last said run open loop.
    pub open_loop: [bool; 2],
    /// Where odometry starts: the origin for a live session, the pose the station had
    /// integrated when a replayed recording began (a recording started mid-run).
    pub start_pose: Pose,
    /// What the station's model predicted for steps of this session (live or replayed).
    pub predictions: Vec<crate::recorded::Prediction>,
    /// The frequency responses measured as excitation experiments ended (live or replayed).
    pub frequency_responses: Vec<crate::recorded::MotorFrf>,
    /// Gains the gate judged (session time, the judgement and what was done with it).
    pub gate: Vec<(f64, crate::recorded::GateRecord)>,
    /// The course stream's signals of the student's own (`name[unit]` in its layout).
    pub user: UserSignals,
    /// Protocol v3: the line follower's ticks and read-back.
    pub line: LineState,
    /// Protocol v4: the robot's excitation generator, as its ticks report it.
    pub excite: ExciteState,
    pub markers: Vec<Marker>,
    /// Robot `Log` messages, bad frames and link notes, newest last.
    pub log: VecDeque<(f64, String)>,
    pub commands: VecDeque<CommandRecord>,
    pub last_ack: Option<(u16, Status)>,
    /// Commands that ended, each counted once (the list above keeps only the latest): a
    /// caller that sent N commands knows they are all answered when these grew by N.
    pub commands_confirmed: u64,
    pub commands_failed: u64,
    pub last_failure: Option<(Command, Failure)>,
    pub link: LinkState,
    pub lost_samples: u64,
    pub bad_frames: u64,
    /// Events waiting in the link's channel, and samples it dropped because the station did
    /// not keep up (not lost on the link: see `link::Backlog`).
    pub link_queued: u64,
    pub link_dropped: u64,
    /// Breaks in the traces (ten periods or more between two samples) that no lost sample
    /// explains: the robot sent nothing for that long, or (the course stream, which has no
    /// seq) the link was quiet. How many, the longest, and what they were.
    pub quiet_gaps: QuietGaps,
    pub jitter: Jitter,
    /// Every read-back, sent frame and ack with its session time, so a replay can show the
    /// panels as they were at any moment (a few per user action: small).
    pub history: History,
    /// Robot time ↔ session time: `t_s = anchor.1 + (t_us − anchor.0)/1e6`.
    anchor: Option<(u64, f64)>,
    last: Option<(u64, u32, u64)>,
    gap_pending: bool,
    /// The host time of the last event taken in (0 before any): a recording that starts now
    /// stamps what is in force no later than what is still queued behind it.
    pub last_host_time_ns: u64,
}

impl Store {
    pub fn new() -> Self {
        Self::default()
    }

    /// Session time of the last sample (0 before any).
    pub fn last_t_s(&self) -> f64 {
        self.series.t_s.last().copied().unwrap_or(0.0)
    }

    /// Session time for an event that is not a sample: the time of the last sample. The robot
    /// answers between two ticks, so this is exact to 10 ms, keeps markers in order, and does
    /// not depend on when the host happened to read the bytes (replays and tests repeat).
    fn event_t_s(&self, _host_time_ns: u64) -> f64 {
        self.last_t_s()
    }

    /// A line in the session's log at `t_s`.
    pub(crate) fn note(&mut self, t_s: f64, text: String) {
        if self.log.len() == MAX_LOG {
            self.log.pop_front();
        }
        self.log.push_back((t_s, text));
    }

    /// Takes one event from a link or a replay.
    pub fn ingest(&mut self, inbound: Inbound) {
        let host_time_ns = inbound.host_time_ns;
        self.last_host_time_ns = self.last_host_time_ns.max(host_time_ns);
        match inbound.event {
            Event::Uplink(msg) => self.uplink(msg, host_time_ns),
            Event::Legacy { seq, t_us, sample } => self.legacy(seq, t_us, &sample, host_time_ns),
            Event::BadFrame(error) => {
                self.bad_frames += 1;
                let t = self.event_t_s(host_time_ns);
                self.note(t, format!("bad frame: {error}"));
            }
            Event::Link(Lifecycle::Connected { description }) => {
                if matches!(self.link, LinkState::Lost(_)) {
                    let t = self.last_t_s();
                    self.markers.push(Marker { t_s: t, kind: MarkerKind::LinkBack });
                    // The log says the gap ended, not only that it began.
                    self.note(t, format!("reconnected: {description}"));
                }
                self.link = LinkState::Connected(description);
            }
            Event::Link(Lifecycle::Lost { reason }) => {
                let t = self.last_t_s();
                self.markers.push(Marker { t_s: t, kind: MarkerKind::LinkLost });
                self.note(t, format!("link lost: {reason}"));
                self.link = LinkState::Lost(reason);
                self.gap_pending = true;
            }
            Event::Link(Lifecycle::OpenFailed { reason }) => self.link = LinkState::Failed(reason),
            Event::Link(Lifecycle::ProtocolMismatch { robot }) => self.link = LinkState::Mismatch { robot },
            Event::Link(Lifecycle::NoHello) => {
                let t = self.last_t_s();
                self.note(
                    t,
                    "the robot does not answer Hello: is it the course firmware? Try the legacy stream.".into(),
                );
            }
            Event::Downlink(msg) => {
                let t = self.event_t_s(host_time_ns);
                self.history.sent.push((t, msg));
            }
            Event::RawUplink(_) => {}
            Event::Recorded(r) => self.ingest_station(r),
            Event::Link(Lifecycle::ReplayStarted { file }) => {
                self.link = LinkState::Replay { file, loading: true, note: None };
            }
            Event::Link(Lifecycle::ReplayLoaded { note }) => {
                if let LinkState::Replay { loading, note: n, .. } = &mut self.link {
                    *loading = false;
                    *n = note;
                }
            }
            Event::Command(e) => self.command(e),
        }
    }

    fn uplink(&mut self, msg: Uplink, host_time_ns: u64) {
        match msg {
            Uplink::Sample(s) => self.sample(&s, host_time_ns),
            Uplink::Hello { protocol, firmware, period_us } => {
                self.robot = Some(RobotInfo { firmware: firmware.as_str().to_owned(), protocol, period_us });
            }
            Uplink::Ack { seq, status } => {
                self.last_ack = Some((seq, status));
                let t = self.event_t_s(host_time_ns);
                self.history.acks.push((t, seq, status));
            }
            Uplink::Params(p) => self.params_changed(p, host_time_ns),
            Uplink::Log { text } => {
                let t = self.event_t_s(host_time_ns);
                self.note(t, format!("robot: {text}"));
            }
            Uplink::Mode { open_loop } => {
                if open_loop != self.open_loop {
                    let t = self.event_t_s(host_time_ns);
                    let changed: Vec<(protocol::Wheel, bool)> = protocol::Wheel::ALL
                        .into_iter()
                        .filter(|w| open_loop[w.index()] != self.open_loop[w.index()])
                        .map(|w| (w, open_loop[w.index()]))
                        .collect();
                    for (w, open) in changed {
                        let how = if open { "open loop (voltage set directly)" } else { "closed loop again" };
                        self.note(t, format!("{}: {how}", w.label()));
                    }
                    self.open_loop = open_loop;
                }
            }
            Uplink::Line(l) => {
                // The sample of the same tick came first; a Line without it (a dropped sample)
                // is placed one period after the last one.
                let t = match self.series.seq.last() {
                    Some(&seq) if seq == l.seq => self.last_t_s(),
                    Some(&seq) => self.last_t_s() + f64::from(l.seq.wrapping_sub(seq)) * 0.01,
                    None => 0.0,
                };
                self.line.series.push(t, &l);
            }
            Uplink::Excite(e) => {
                let t = self.last_t_s();
                for m in (0..2).filter(|&m| e.active[m]) {
                    // Not driven on the tick before (a tick apart): it starts again.
                    if self.excite.last_driven_s[m].is_none_or(|last| t - last >= 0.015) {
                        self.note(t, format!("motor {}: the robot's excitation generator started", m + 1));
                    }
                    self.excite.last_driven_s[m] = Some(t);
                }
            }
            Uplink::LineParams(p) => {
                if self.line.params != Some(p) {
                    let t = self.event_t_s(host_time_ns);
                    let how = if p.following { "on" } else { "off" };
                    self.note(t, format!("line following {how}: base speed {} rad/s, K = {}", p.base_speed_rad_s, p.k));
                }
                self.line.params = Some(p);
            }
        }
    }

    fn params_changed(&mut self, p: Params, host_time_ns: u64) {
        let t_s = self.event_t_s(host_time_ns);
        if let Some(old) = self.params {
            for w in protocol::Wheel::ALL {
                let m = w.index();
                if old.reference_rad_s[m] != p.reference_rad_s[m] {
                    let kind =
                        MarkerKind::Reference { motor: w, from: old.reference_rad_s[m], to: p.reference_rad_s[m] };
                    self.markers.push(Marker { t_s, kind });
                }
                if old.kp[m] != p.kp[m] || old.ki[m] != p.ki[m] {
                    self.markers.push(Marker { t_s, kind: MarkerKind::Gains { motor: w, kp: p.kp[m], ki: p.ki[m] } });
                }
            }
            if old.anti_windup != p.anti_windup {
                self.markers.push(Marker { t_s, kind: MarkerKind::AntiWindup(p.anti_windup) });
            }
        }
        self.params = Some(p);
        self.history.params.push((t_s, p));
    }

    /// The panels now (`None`) or at a moment of a replay.
    pub fn moment(&self, t_s: Option<f64>) -> Moment {
        match t_s {
            Some(t) => self.history.at(t),
            None => Moment {
                params: self.params,
                last_ack: self.last_ack,
                commands: self.commands.iter().cloned().collect(),
            },
        }
    }

    fn sample(&mut self, s: &Sample, host_time_ns: u64) {
        // An open-loop motor has no reference in force: the firmware still reports the one
        // its PI held before, which drawn (and analysed) would read as a reference the robot
        // ignores. It is kept as missing until a reference closes the loop again.
        let reference = |m: usize| if self.open_loop[m] { f32::NAN } else { s.reference_rad_s[m] };
        let values = [
            s.speed_rad_s[0],
            s.speed_rad_s[1],
            reference(0),
            reference(1),
            s.voltage_v[0],
            s.voltage_v[1],
            s.command_v[0],
            s.command_v[1],
        ];
        self.push_sample(s.seq, s.t_us, values, host_time_ns, true);
    }

    fn legacy(&mut self, seq: u32, t_us: u64, s: &LegacySample, host_time_ns: u64) {
        let v = |o: Option<f32>| o.unwrap_or(f32::NAN);
        // A layout with the PI command and no voltage (a PI-tuning build's log): the motor got
        // the command clamped to ±6 V, as the firmware clamps it.
        let max = protocol::MAX_VOLTAGE_V;
        let applied = |m: usize| s.voltage_v[m].or(s.command_v[m].map(|c| c.clamp(-max, max)));
        let values = [
            v(s.speed_rad_s[0]),
            v(s.speed_rad_s[1]),
            v(s.reference_rad_s[0]),
            v(s.reference_rad_s[1]),
            v(applied(0)),
            v(applied(1)),
            v(s.command_v[0]),
            v(s.command_v[1]),
        ];
        // The station counts legacy seq itself, so gaps cannot be seen; jitter would only
        // measure the host, so neither is tracked.
        self.push_sample(seq, t_us, values, host_time_ns, false);
        if !self.user.is_empty() {
            self.user.push(&s.user, self.series.len() - 1);
        }
    }

    fn push_sample(&mut self, seq: u32, t_us: u64, values: [f32; 8], host_time_ns: u64, robot_clock: bool) {
        let period_us = self.robot.as_ref().map_or(10_000, |r| r.period_us);
        let rebooted = self.last.is_some_and(|(last_t, last_seq, _)| t_us < last_t || seq < last_seq);
        if rebooted {
            let t = self.last_t_s();
            self.markers.push(Marker { t_s: t, kind: MarkerKind::Reboot });
        }
        let mut missing = false;
        match (self.last, self.anchor) {
            (Some((last_t, last_seq, _)), Some(_)) if !rebooted => {
                // Across a reconnect the robot's samples went nowhere: that gap is marked, not
                // counted as lost on the link, and counting starts again from this sample.
                missing = seq > last_seq + 1;
                if robot_clock && !self.gap_pending {
                    if seq > last_seq + 1 {
                        self.lost_samples += u64::from(seq - last_seq - 1);
                    } else {
                        self.jitter.push((t_us - last_t) as f32 - period_us as f32);
                    }
                }
            }
            (Some((_, _, last_host)), _) => {
                // New boot: continue the session axis at the host time that passed.
                let t = self.last_t_s() + host_time_ns.saturating_sub(last_host) as f64 * 1e-9;
                self.anchor = Some((t_us, t));
            }
            // The first sample is session time zero.
            (None, _) => self.anchor = Some((t_us, 0.0)),
        }
        let (anchor_us, anchor_s) = self.anchor.unwrap_or((t_us, 0.0));
        let t_s = (anchor_s + t_us.saturating_sub(anchor_us) as f64 * 1e-6).max(self.last_t_s());
        // A break in the traces that neither a lost sample, a reboot nor a marked link gap
        // explains is said in the status bar and the log, so "lost 0" beside a gap is not a
        // riddle.
        let dt_s = t_s - self.last_t_s();
        if !self.series.t_s.is_empty() && dt_s > decimate::RAW_GAP_S && !missing && !rebooted && !self.gap_pending {
            let g = &mut self.quiet_gaps;
            g.count += 1;
            g.longest_s = g.longest_s.max(dt_s);
            g.counted = robot_clock;
            let what = if robot_clock { "none missing by seq" } else { "the link was quiet" };
            let at = self.last_t_s();
            self.note(at, format!("no sample for {dt_s:.2} s ({what})"));
        }
        self.gap_pending = false;
        self.series.push(t_s, seq, values);
        self.last = Some((t_us, seq, host_time_ns));
    }

    fn command(&mut self, e: CommandEvent) {
        let (seq, cmd, state) = match e {
            CommandEvent::Sent { seq, cmd, attempt } => (Some(seq), cmd, CommandState::Sending { attempt }),
            CommandEvent::Confirmed { seq, cmd, attempts } => (Some(seq), cmd, CommandState::Confirmed { attempts }),
            CommandEvent::Failed { seq, cmd, failure } => (seq, cmd, CommandState::Failed(failure)),
        };
        match &state {
            CommandState::Sending { .. } => {}
            CommandState::Confirmed { .. } => self.commands_confirmed += 1,
            CommandState::Failed(f) => {
                self.commands_failed += 1;
                self.last_failure = Some((cmd, f.clone()));
            }
        }
        if let Some(r) = self.commands.iter_mut().rev().find(|r| seq.is_some() && r.seq == seq && r.cmd == cmd) {
            r.state = state;
            return;
        }
        if self.commands.len() == MAX_COMMANDS {
            self.commands.pop_front();
        }
        self.commands.push_back(CommandRecord { cmd, seq, state });
    }

    /// What the station itself adds to the session (live, or read back in a replay).
    pub fn ingest_station(&mut self, record: crate::recorded::StationRecord) {
        match record {
            crate::recorded::StationRecord::Prediction(p) => self.predictions.push(*p),
            crate::recorded::StationRecord::Mark(m) => match m.kind {
                crate::recorded::MarkKind::Lap => {
                    let t_s = self.last_t_s();
                    self.markers.push(Marker { t_s, kind: MarkerKind::Lap });
                    // Said in the log, so a lap marked with `L` and the panel closed is seen.
                    let n = self.markers.iter().filter(|m| m.kind == MarkerKind::Lap).count();
                    self.note(t_s, format!("lap mark {n}"));
                }
            },
            crate::recorded::StationRecord::Frf(f) => self.frequency_responses.push(*f),
            crate::recorded::StationRecord::Gate(g) => {
                let t = self.last_t_s();
                self.gate.push((t, *g));
            }
            crate::recorded::StationRecord::Metadata { .. } => {}
        }
    }

    /// The session times of the student's lap marks.
    pub fn lap_marks(&self) -> Vec<f64> {
        self.markers.iter().filter(|m| m.kind == MarkerKind::Lap).map(|m| m.t_s).collect()
    }

    /// A command refused before it was sent (limits, legacy source), shown like any other.
    pub fn refused_locally(&mut self, cmd: Command, failure: Failure) {
        self.command(CommandEvent::Failed { seq: None, cmd, failure });
    }
}

/// The samples up to `until_t_s` (all of them live): a replay hides what has not happened yet.
pub fn shown_t_s(store: &Store, until_t_s: Option<f64>) -> &[f64] {
    let t_s = &store.series.t_s;
    match until_t_s {
        Some(until) => &t_s[..t_s.partition_point(|&t| t <= until)],
        None => t_s,
    }
}

#[cfg(test)]
mod tests;
