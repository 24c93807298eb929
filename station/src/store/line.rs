//! The line follower's ticks (protocol v3), beside the samples: the sensor byte, the yaw error
//! and the yaw command, each at the session time of the sample with the same `seq`.

use protocol::{LineParams, LineSample};

/// The line follower's ticks as columns.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LineSeries {
    pub t_s: Vec<f64>,
    pub line: Vec<u8>,
    pub yaw_error: Vec<f32>,
    pub yaw_command: Vec<f32>,
}

impl LineSeries {
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    pub(crate) fn push(&mut self, t_s: f64, l: &LineSample) {
        self.t_s.push(t_s);
        self.line.push(l.line);
        self.yaw_error.push(l.yaw_error);
        self.yaw_command.push(l.yaw_command);
    }

    /// The last tick at or before `t_s`: what the sensor cells show at that moment.
    pub fn at(&self, t_s: f64) -> Option<LineSample> {
        let i = self.t_s.partition_point(|&t| t <= t_s).checked_sub(1)?;
        Some(LineSample { seq: 0, line: self.line[i], yaw_error: self.yaw_error[i], yaw_command: self.yaw_command[i] })
    }

    /// The ticks at or before `t_s` (a replay's cursor).
    pub fn until(&self, t_s: f64) -> LineSeries {
        let j = self.t_s.partition_point(|&t| t <= t_s);
        LineSeries {
            t_s: self.t_s[..j].to_vec(),
            line: self.line[..j].to_vec(),
            yaw_error: self.yaw_error[..j].to_vec(),
            yaw_command: self.yaw_command[..j].to_vec(),
        }
    }

    /// The ticks at or after `t_s`.
    pub fn since(&self, t_s: f64) -> LineSeries {
        let i = self.t_s.partition_point(|&t| t < t_s);
        LineSeries {
            t_s: self.t_s[i..].to_vec(),
            line: self.line[i..].to_vec(),
            yaw_error: self.yaw_error[i..].to_vec(),
            yaw_command: self.yaw_command[i..].to_vec(),
        }
    }

    pub fn memory_bytes(&self) -> usize {
        self.t_s.capacity() * 8 + self.line.capacity() + (self.yaw_error.capacity() + self.yaw_command.capacity()) * 4
    }
}

/// What the session knows of the line follower: its ticks and its last read-back.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LineState {
    pub series: LineSeries,
    pub params: Option<LineParams>,
}
