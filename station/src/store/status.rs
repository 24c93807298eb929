//! The link's and the robot's state as the status bar reports it: who the robot is, the
//! link, breaks in the traces, loop timing and the robot's own excitation.

/// What the robot said about itself.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotInfo {
    pub firmware: String,
    pub protocol: u16,
    pub period_us: u32,
}

/// The state of the link as the status bar shows it.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum LinkState {
    #[default]
    Idle,
    Connected(String),
    Lost(String),
    Failed(String),
    Mismatch {
        robot: u16,
    },
    /// Replaying a recording; `loading` until the whole file is in.
    Replay {
        file: String,
        loading: bool,
        note: Option<String>,
    },
}

/// The traces' breaks that no lost sample explains (see [`Store::quiet_gaps`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct QuietGaps {
    pub count: u64,
    pub longest_s: f64,
    /// Whether the stream numbers its samples (protocol v1/v2): then "none missing by seq"
    /// is known; the course stream cannot tell a quiet link from lost frames.
    pub counted: bool,
}

impl QuietGaps {
    /// For the status bar: "1 gap, longest 0.30 s (none missing by seq)"; `None` without one.
    pub fn short(&self) -> Option<String> {
        (self.count > 0).then(|| {
            let why = if self.counted { "none missing by seq" } else { "link quiet" };
            let s = if self.count == 1 { "" } else { "s" };
            format!("{} gap{s}, longest {:.2} s ({why})", self.count, self.longest_s)
        })
    }

    /// "2 gaps in the traces (longest 0.35 s): no sample missing by seq, the robot sent none".
    pub fn describe(&self) -> Option<String> {
        (self.count > 0).then(|| {
            let why = if self.counted {
                "no sample missing by seq: the robot sent none for that long"
            } else {
                "the link was quiet (the course stream has no seq, so lost frames cannot be told apart)"
            };
            let s = if self.count == 1 { "" } else { "s" };
            format!("{} gap{s} in the traces (longest {:.2} s): {why}", self.count, self.longest_s)
        })
    }
}

/// Protocol v4: what the robot's own excitation generator reported.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ExciteState {
    /// Per motor, the session time of the last tick the generator drove it.
    pub last_driven_s: [Option<f64>; 2],
}

impl ExciteState {
    /// Whether the generator drove motor `m` at or after `t_s`.
    pub fn driven_since(&self, m: usize, t_s: f64) -> bool {
        self.last_driven_s.get(m).copied().flatten().is_some_and(|t| t >= t_s)
    }
}

/// Loop timing from `t_us`: how far each tick's spacing is from the robot's period.
#[derive(Debug, Clone, Default)]
pub struct Jitter {
    /// The last [`Jitter::WINDOW`] deviations, oldest overwritten first (their order does not
    /// matter to an RMS and a maximum): a store per tick on the sample path, no shifting.
    recent_us: Vec<f32>,
    next: usize,
}

impl Jitter {
    const WINDOW: usize = 1000;

    #[inline]
    pub(super) fn push(&mut self, deviation_us: f32) {
        if self.recent_us.len() < Self::WINDOW {
            self.recent_us.push(deviation_us);
        } else {
            self.recent_us[self.next] = deviation_us;
            self.next = (self.next + 1) % Self::WINDOW;
        }
    }

    /// RMS and largest deviation over the last 1000 ticks, µs.
    pub fn rms_max_us(&self) -> Option<(f32, f32)> {
        if self.recent_us.is_empty() {
            return None;
        }
        let n = self.recent_us.len() as f32;
        let rms = (self.recent_us.iter().map(|d| d * d).sum::<f32>() / n).sqrt();
        let max = self.recent_us.iter().fold(0.0f32, |m, d| m.max(d.abs()));
        Some((rms, max))
    }
}
