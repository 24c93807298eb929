//! What happened along the session's timeline, as the panels show it: markers, and the
//! read-backs, writes and acks a replay needs to show the panels at any moment.

use protocol::{Downlink, Params, Status};

use crate::link::{Command, Failure};

/// Something that happened at a point of the timeline: drawn as a vertical marker.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    pub t_s: f64,
    pub kind: MarkerKind,
}

#[derive(Debug, Clone, PartialEq)]
pub enum MarkerKind {
    Reference {
        motor: protocol::Wheel,
        from: f32,
        to: f32,
    },
    Gains {
        motor: protocol::Wheel,
        kp: f32,
        ki: f32,
    },
    AntiWindup(bool),
    /// The student marked a lap (the `L` key).
    Lap,
    LinkLost,
    LinkBack,
    /// `t_us` or `seq` went backwards: the robot rebooted (or was reflashed).
    Reboot,
}

impl MarkerKind {
    pub fn describe(&self) -> String {
        match self {
            MarkerKind::Reference { motor, from, to } => {
                format!("reference {}: {from} -> {to} rad/s", motor.number())
            }
            MarkerKind::Gains { motor, kp, ki } => format!("gains {}: kp {kp}, ki {ki}", motor.number()),
            MarkerKind::AntiWindup(on) => format!("anti-windup {}", if *on { "on" } else { "off" }),
            MarkerKind::Lap => "lap".into(),
            MarkerKind::LinkLost => "link lost".into(),
            MarkerKind::LinkBack => "link back".into(),
            MarkerKind::Reboot => "robot rebooted".into(),
        }
    }
}

/// What the panels need to show a moment of the session.
#[derive(Debug, Clone, Default)]
pub struct History {
    pub params: Vec<(f64, Params)>,
    pub sent: Vec<(f64, Downlink)>,
    pub acks: Vec<(f64, u16, Status)>,
}

/// The panels' state at one moment: the robot's read-back, its last ack and the writes sent
/// until then, each with what became of it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Moment {
    pub params: Option<Params>,
    pub last_ack: Option<(u16, Status)>,
    pub commands: Vec<CommandRecord>,
}

/// The last entry at or before `t_s` of a time-ordered list.
fn last_until<T>(items: &[T], t_s: f64, time: impl Fn(&T) -> f64) -> usize {
    items.partition_point(|x| time(x) <= t_s)
}

impl History {
    /// The robot's parameters as last reported at or before `t_s`.
    pub fn at_params(&self, t_s: f64) -> Option<Params> {
        self.params[..last_until(&self.params, t_s, |x| x.0)].last().map(|x| x.1)
    }

    /// The panels as they were at `t_s`. Writes are the sent frames (a resend, same `seq`,
    /// counts as another try), confirmed when their ack had come by then.
    pub fn at(&self, t_s: f64) -> Moment {
        let params = self.at_params(t_s);
        let acks = &self.acks[..last_until(&self.acks, t_s, |x| x.0)];
        let mut commands: Vec<CommandRecord> = Vec::new();
        for (_, msg) in &self.sent[..last_until(&self.sent, t_s, |x| x.0)] {
            let Some((seq, cmd)) = Command::from_downlink(msg) else { continue };
            if let Some(r) = commands.iter_mut().rev().find(|r| r.seq == Some(seq) && r.cmd == cmd) {
                if let CommandState::Sending { attempt } = &mut r.state {
                    *attempt += 1;
                }
                continue;
            }
            commands.push(CommandRecord { cmd, seq: Some(seq), state: CommandState::Sending { attempt: 1 } });
        }
        for r in &mut commands {
            let (Some(seq), CommandState::Sending { attempt }) = (r.seq, &r.state) else { continue };
            if let Some((_, _, status)) = acks.iter().rev().find(|a| a.1 == seq) {
                r.state = match status {
                    Status::Ok => CommandState::Confirmed { attempts: *attempt },
                    other => CommandState::Failed(Failure::Refused(*other)),
                };
            }
        }
        let last_ack = acks.last().map(|a| (a.1, a.2));
        Moment { params, last_ack, commands }
    }
}

/// A command as the UI lists it.
#[derive(Debug, Clone, PartialEq)]
pub struct CommandRecord {
    pub cmd: Command,
    pub seq: Option<u16>,
    pub state: CommandState,
}

#[derive(Debug, Clone, PartialEq)]
pub enum CommandState {
    Sending { attempt: u8 },
    Confirmed { attempts: u8 },
    Failed(Failure),
}
