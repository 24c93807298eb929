//! The samples as columns, and the eight signals plotted from them: plain data the store
//! fills and the plots, the analysis and the recorder read.

use super::Trace;

/// The eight plotted signals. Index order is the column order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Signal {
    Speed(usize),
    Reference(usize),
    Voltage(usize),
    Command(usize),
}

impl Signal {
    pub const ALL: [Signal; 8] = [
        Signal::Speed(0),
        Signal::Speed(1),
        Signal::Reference(0),
        Signal::Reference(1),
        Signal::Voltage(0),
        Signal::Voltage(1),
        Signal::Command(0),
        Signal::Command(1),
    ];

    fn column(self) -> usize {
        match self {
            Signal::Speed(m) => m,
            Signal::Reference(m) => 2 + m,
            Signal::Voltage(m) => 4 + m,
            Signal::Command(m) => 6 + m,
        }
    }

    /// The motor the signal is of (0 = motor 1).
    pub fn motor(self) -> usize {
        match self {
            Signal::Speed(m) | Signal::Reference(m) | Signal::Voltage(m) | Signal::Command(m) => m,
        }
    }

    pub fn label(self) -> String {
        match self {
            Signal::Speed(m) => format!("speed {} [rad/s]", m + 1),
            Signal::Reference(m) => format!("reference {} [rad/s]", m + 1),
            Signal::Voltage(m) => format!("voltage {} [V]", m + 1),
            Signal::Command(m) => format!("PI command {} [V]", m + 1),
        }
    }
}

/// Samples as columns; absent values (a legacy layout without them) are NaN.
#[derive(Debug, Clone, Default)]
pub struct Series {
    pub t_s: Vec<f64>,
    pub seq: Vec<u32>,
    traces: [Trace; 8],
}

impl Series {
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    pub fn trace(&self, s: Signal) -> &Trace {
        &self.traces[s.column()]
    }

    pub fn reserve(&mut self, n: usize) {
        self.t_s.reserve(n);
        self.seq.reserve(n);
        for t in &mut self.traces {
            t.reserve(n);
        }
    }

    pub fn memory_bytes(&self) -> usize {
        self.t_s.capacity() * 8 + self.seq.capacity() * 4 + self.traces.iter().map(Trace::memory_bytes).sum::<usize>()
    }

    // Inlined into the store's per-sample path: in a file of its own it landed in another
    // codegen unit and stayed a call (ingest 6.6 → 7.5 ms per 100 k samples).
    #[inline]
    pub(super) fn push(&mut self, t_s: f64, seq: u32, values: [f32; 8]) {
        self.t_s.push(t_s);
        self.seq.push(seq);
        for (t, v) in self.traces.iter_mut().zip(values) {
            t.push(v);
        }
    }

    /// The value of `s` at the last sample at or before `t_s`.
    pub fn value_at(&self, s: Signal, t_s: f64) -> Option<f32> {
        let i = self.t_s.partition_point(|&t| t <= t_s).checked_sub(1)?;
        self.trace(s).values().get(i).copied()
    }

    /// What a signal did between two moments (either order), over the samples that hold it:
    /// what the plots' A/B cursors report. `None` when no sample in between has a value.
    pub fn stats_between(&self, s: Signal, a_t_s: f64, b_t_s: f64) -> Option<TraceStats> {
        let (lo, hi) = if a_t_s <= b_t_s { (a_t_s, b_t_s) } else { (b_t_s, a_t_s) };
        let (i, j) = (self.t_s.partition_point(|&t| t < lo), self.t_s.partition_point(|&t| t <= hi));
        let values = self.trace(s).values().get(i..j)?;
        let (mut n, mut sum, mut sq, mut min, mut max) = (0usize, 0.0f64, 0.0f64, f64::INFINITY, f64::NEG_INFINITY);
        for v in values.iter().map(|v| f64::from(*v)).filter(|v| v.is_finite()) {
            n += 1;
            sum += v;
            sq += v * v;
            min = min.min(v);
            max = max.max(v);
        }
        (n > 0).then(|| TraceStats { samples: n, mean: sum / n as f64, rms: (sq / n as f64).sqrt(), min, max })
    }
}

/// Mean, RMS, min and max of a signal over a stretch of samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceStats {
    pub samples: usize,
    pub mean: f64,
    pub rms: f64,
    pub min: f64,
    pub max: f64,
}
