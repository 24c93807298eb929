//! Min/max decimation that costs the same whatever the history length.
//!
//! Each trace keeps a pyramid of (min, max) per block of 16, 256, 4096… samples, built as
//! samples arrive. The min/max over any index range is then read from at most ~2·16 entries
//! per level instead of scanning the range, so preparing a frame for 1000 pixel columns is
//! bounded even with millions of samples on screen.

const FAN_OUT: usize = 16;

/// (min, max) ignoring NaN; `(INF, -INF)` for a block with no number in it.
pub type MinMax = (f32, f32);

const EMPTY: MinMax = (f32::INFINITY, f32::NEG_INFINITY);

fn merge(a: MinMax, b: MinMax) -> MinMax {
    (a.0.min(b.0), a.1.max(b.1))
}

fn of(v: f32) -> MinMax {
    if v.is_nan() { EMPTY } else { (v, v) }
}

/// One trace's values and their min/max pyramid.
#[derive(Debug, Clone, Default)]
pub struct Trace {
    values: Vec<f32>,
    /// `levels[k][i]` covers values `[i·16^(k+1), (i+1)·16^(k+1))`; only complete blocks.
    levels: Vec<Vec<MinMax>>,
}

impl Trace {
    pub fn values(&self) -> &[f32] {
        &self.values
    }

    pub fn len(&self) -> usize {
        self.values.len()
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Bytes held, pyramid included.
    pub fn memory_bytes(&self) -> usize {
        self.values.capacity() * 4 + self.levels.iter().map(|l| l.capacity() * 8).sum::<usize>()
    }

    pub fn reserve(&mut self, n: usize) {
        self.values.reserve(n);
    }

    pub fn push(&mut self, v: f32) {
        self.values.push(v);
        // Complete the blocks this value closes, bottom up.
        let mut len = self.values.len();
        let mut level = 0;
        while len.is_multiple_of(FAN_OUT) {
            let block = len / FAN_OUT - 1;
            let mm = if level == 0 {
                self.values[block * FAN_OUT..len].iter().fold(EMPTY, |acc, &x| merge(acc, of(x)))
            } else {
                self.levels[level - 1][block * FAN_OUT..len].iter().fold(EMPTY, |acc, &x| merge(acc, x))
            };
            if self.levels.len() == level {
                self.levels.push(Vec::new());
            }
            self.levels[level].push(mm);
            len = self.levels[level].len();
            level += 1;
        }
    }

    /// Min and max of `values[start..end]`, ignoring NaN.
    pub fn range_minmax(&self, start: usize, end: usize) -> MinMax {
        let end = end.min(self.values.len());
        if start >= end {
            return EMPTY;
        }
        self.range_at(0, start, end)
    }

    /// Min/max over `[start, end)` in units of level `level` (level 0 = raw values).
    fn range_at(&self, level: usize, start: usize, end: usize) -> MinMax {
        let item = |i: usize| {
            if level == 0 { of(self.values[i]) } else { self.levels[level - 1][i] }
        };
        let coarser_len = self.levels.get(level).map_or(0, Vec::len);
        // Whole coarser blocks inside the range, if any.
        let first_block = start.div_ceil(FAN_OUT);
        let last_block = (end / FAN_OUT).min(coarser_len);
        if first_block >= last_block {
            return (start..end).fold(EMPTY, |acc, i| merge(acc, item(i)));
        }
        let head = (start..first_block * FAN_OUT).fold(EMPTY, |acc, i| merge(acc, item(i)));
        let tail = (last_block * FAN_OUT..end).fold(EMPTY, |acc, i| merge(acc, item(i)));
        merge(merge(head, tail), self.range_at(level + 1, first_block, last_block))
    }
}

/// How a time range falls onto pixel columns. It depends only on the time axis, so one plan
/// serves every trace drawn over the same range and width.
#[derive(Debug, Clone, PartialEq)]
pub enum Columns {
    /// Few enough samples to draw them all: indices `start..end`.
    Raw { start: usize, end: usize },
    /// Per column the index range `start..end` of its samples; an empty one is a gap.
    Bins(Vec<(usize, usize)>),
}

/// First index in `lo..hi` with `t_s[i] >= edge`, searching outward from `lo`: the next
/// column's samples are right after this one's, so this stays in cache, unlike a binary
/// search over the whole history for every column.
fn gallop(t_s: &[f64], lo: usize, hi: usize, edge: f64) -> usize {
    let mut step = 1;
    let mut prev = lo;
    let mut probe = lo;
    while probe < hi && t_s[probe] < edge {
        prev = probe;
        probe = (lo + step).min(hi);
        step *= 2;
    }
    prev + t_s[prev..probe].partition_point(|&t| t < edge)
}

/// Plans `columns` pixel columns over `[t0, t1]`, one sample beyond either edge included so
/// lines run to the border.
pub fn columns(t_s: &[f64], t0: f64, t1: f64, columns: usize) -> Columns {
    let n = t_s.len();
    if n == 0 || t1 <= t0 || columns == 0 {
        return Columns::Raw { start: 0, end: 0 };
    }
    let i0 = t_s.partition_point(|&t| t < t0).saturating_sub(1);
    let i1 = (t_s.partition_point(|&t| t <= t1) + 1).min(n);
    if i1 - i0 <= 2 * columns {
        return Columns::Raw { start: i0, end: i1 };
    }
    let width = (t1 - t0) / columns as f64;
    let mut bins = Vec::with_capacity(columns);
    let mut start = i0;
    for c in 0..columns {
        let end = if c + 1 == columns { i1 } else { gallop(t_s, start, i1, t0 + width * (c + 1) as f64) };
        bins.push((start, end));
        start = end;
    }
    Columns::Bins(bins)
}

/// Points to draw for `trace` on a column plan: the raw samples when they are few, otherwise
/// a min and a max per column, so no spike is averaged away. Empty columns between full ones
/// become one NaN point, which breaks the line (a link gap).
/// Between two samples drawn one by one, more than this is a link gap (ten control periods).
pub(crate) const RAW_GAP_S: f64 = 10.0 * protocol::PERIOD_S as f64;

pub fn decimate_columns(t_s: &[f64], trace: &Trace, plan: &Columns) -> Vec<[f64; 2]> {
    let values = trace.values();
    match plan {
        Columns::Raw { start, end } => {
            let end = (*end).min(values.len()).min(t_s.len());
            let mut out = Vec::with_capacity(end.saturating_sub(*start) + 4);
            for i in *start..end {
                // Ten periods without a sample is a gap, not a slope: break the line there.
                if i > *start && t_s[i] - t_s[i - 1] > RAW_GAP_S {
                    out.push([f64::NAN, f64::NAN]);
                }
                out.push([t_s[i], f64::from(values[i])]);
            }
            out
        }
        Columns::Bins(bins) => {
            let mut out = Vec::with_capacity(2 * bins.len() + 2);
            let mut empty_run = false;
            for &(start, end) in bins {
                if end == start {
                    empty_run = true;
                    continue;
                }
                if empty_run && !out.is_empty() {
                    out.push([f64::NAN, f64::NAN]);
                }
                empty_run = false;
                let (lo, hi) = trace.range_minmax(start, end);
                if lo <= hi {
                    let t_mid = 0.5 * (t_s[start] + t_s[end - 1]);
                    out.push([t_mid, f64::from(lo)]);
                    if hi > lo {
                        out.push([t_mid, f64::from(hi)]);
                    }
                }
            }
            out
        }
    }
}

/// [`columns`] then [`decimate_columns`], for a single trace.
pub fn decimate(t_s: &[f64], trace: &Trace, t0: f64, t1: f64, n: usize) -> Vec<[f64; 2]> {
    let len = t_s.len().min(trace.len());
    decimate_columns(&t_s[..len], trace, &columns(&t_s[..len], t0, t1, n))
}

/// The column plan for a plot `ui_width` pixels wide showing `range`: one per plot width,
/// shared by all its traces.
pub fn plan(ui_width: f32, t_s: &[f64], range: (f64, f64)) -> Columns {
    columns(t_s, range.0, range.1, ui_width.max(50.0) as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trace(values: &[f32]) -> Trace {
        let mut t = Trace::default();
        for &v in values {
            t.push(v);
        }
        t
    }

    #[test]
    fn range_minmax_matches_a_scan_everywhere() {
        let values: Vec<f32> = (0..5000).map(|i| ((i * 7919) % 1000) as f32 - 500.0).collect();
        let t = trace(&values);
        for (s, e) in [(0, 5000), (1, 4999), (15, 17), (255, 257), (100, 4196), (4095, 4097), (3, 3), (4999, 5000)] {
            let scan = values[s..e].iter().fold(EMPTY, |a, &v| merge(a, of(v)));
            assert_eq!(t.range_minmax(s, e), scan, "range {s}..{e}");
        }
    }

    #[test]
    fn nan_is_ignored() {
        let t = trace(&[f32::NAN, 1.0, f32::NAN, -2.0]);
        assert_eq!(t.range_minmax(0, 4), (-2.0, 1.0));
        assert_eq!(t.range_minmax(0, 1), EMPTY);
    }

    #[test]
    fn few_samples_come_back_raw_many_become_two_per_column() {
        let t_s: Vec<f64> = (0..100).map(|i| f64::from(i) * 0.01).collect();
        let tr = trace(&(0..100).map(|i| i as f32).collect::<Vec<_>>());
        assert_eq!(decimate(&t_s, &tr, 0.0, 1.0, 100).len(), 100);

        let t_s: Vec<f64> = (0..100_000).map(|i| f64::from(i) * 0.01).collect();
        let tr = trace(&(0..100_000).map(|i| if i % 2 == 0 { 1.0 } else { -1.0 }).collect::<Vec<_>>());
        let pts = decimate(&t_s, &tr, 0.0, 1000.0, 500);
        assert!(pts.len() <= 2 * 500 + 2);
        // Every column spans both extremes of the square wave: nothing is averaged away.
        assert!(pts.iter().all(|p| p[1] == 1.0 || p[1] == -1.0));
        assert_eq!(pts.iter().filter(|p| p[1] == 1.0).count(), 500);
    }

    #[test]
    fn a_spike_survives_decimation() {
        let n = 1_000_000;
        let t_s: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
        let mut values = vec![0.0f32; n];
        values[654_321] = 42.0;
        let tr = trace(&values);
        let pts = decimate(&t_s, &tr, 0.0, n as f64 * 0.01, 800);
        assert!(pts.iter().any(|p| p[1] == 42.0));
    }

    #[test]
    fn gallop_finds_the_same_index_as_a_binary_search() {
        let t_s: Vec<f64> = (0..10_000).map(|i| f64::from(i) * 0.01 + if i > 5000 { 3.0 } else { 0.0 }).collect();
        for (lo, edge) in [(0, 0.0), (0, 0.005), (10, 20.0), (4990, 52.0), (0, 1e9), (9999, 1e9), (300, 2.0)] {
            let expect = lo + t_s[lo..].partition_point(|&t| t < edge);
            assert_eq!(gallop(&t_s, lo, t_s.len(), edge), expect, "lo {lo} edge {edge}");
        }
    }

    #[test]
    fn a_gap_breaks_the_line_when_samples_are_drawn_one_by_one_too() {
        let t_s = [0.0, 0.01, 0.02, 31.0, 31.01];
        let tr = trace(&[1.0; 5]);
        let pts = decimate_columns(&t_s, &tr, &Columns::Raw { start: 0, end: 5 });
        assert_eq!(pts.len(), 6);
        assert!(pts[3][0].is_nan(), "{pts:?}");
    }

    #[test]
    fn a_gap_breaks_the_line() {
        let mut t_s: Vec<f64> = (0..1000).map(|i| f64::from(i) * 0.01).collect();
        t_s.extend((0..1000).map(|i| 50.0 + f64::from(i) * 0.01));
        let tr = trace(&vec![1.0; 2000]);
        let pts = decimate(&t_s, &tr, 0.0, 60.0, 100);
        assert!(pts.iter().any(|p| p[0].is_nan()));
    }
}
