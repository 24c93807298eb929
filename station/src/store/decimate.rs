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

    /// Appends a value: a `Vec` push and one test on the sample path (inlined into the
    /// store's per-sample push), the pyramid's blocks completed out of line every 16th.
    #[inline]
    pub fn push(&mut self, v: f32) {
        self.values.push(v);
        if self.values.len().is_multiple_of(FAN_OUT) {
            self.complete_blocks();
        }
    }

    /// Completes the blocks the last value closed, bottom up.
    #[cold]
    #[inline(never)]
    fn complete_blocks(&mut self) {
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

/// The first index `lo + j·block` whose time is at or past `edge`, `hi` if none: a column's
/// edge moved forward onto a block boundary of the min/max pyramid. Guessed from the span's
/// average sampling rate, which a steady 100 Hz makes exact, then galloped and bisected in
/// blocks from the guess (a gap in the data costs reads, never the answer): two or three reads
/// of the time column per column, where galloping from the last edge read a dozen lines of an
/// array too large for the cache.
fn edge_on_blocks(t_s: &[f64], lo: usize, hi: usize, block: usize, edge: f64, rate: f64) -> usize {
    // Block j starts at lo + j·block; j = last is at or past hi, so always "past".
    let last = (hi - lo).div_ceil(block);
    let past = |j: usize| {
        let i = lo + j * block;
        i >= hi || t_s[i] >= edge
    };
    let guess = ((((edge - t_s[lo]) * rate).max(0.0) as usize) / block).min(last);
    // Gallop from the guess to a bracket: `below` is not past (or -1), `above` is past.
    let (mut below, mut above): (Option<usize>, usize);
    if past(guess) {
        above = guess;
        below = None;
        let mut step = 1;
        while let Some(j) = above.checked_sub(step) {
            if !past(j) {
                below = Some(j);
                break;
            }
            above = j;
            step *= 2;
        }
    } else {
        below = Some(guess);
        let mut step = 1;
        loop {
            let j = (guess + step).min(last);
            if past(j) {
                above = j;
                break;
            }
            below = Some(j);
            step *= 2;
        }
    }
    // The first past block in (below, above].
    let mut first = below.map_or(0, |b| b + 1);
    while first < above {
        let mid = first + (above - first) / 2;
        if past(mid) {
            above = mid;
        } else {
            first = mid + 1;
        }
    }
    (lo + above * block).min(hi)
}

/// The pyramid block a column's edges are moved onto: the largest `16^k` at most a
/// sixteenth of a column, so an edge moves by under a sixteenth of a pixel and every level
/// below `k` is left out of each column's min/max.
fn edge_block(samples_per_column: usize) -> usize {
    let mut block = 1;
    while block * FAN_OUT * FAN_OUT <= samples_per_column {
        block *= FAN_OUT;
    }
    block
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
    let block = edge_block((i1 - i0) / columns);
    let span_s = t_s[i1 - 1] - t_s[i0];
    let rate = if span_s > 0.0 { (i1 - 1 - i0) as f64 / span_s } else { 0.0 };
    let mut bins = Vec::with_capacity(columns);
    let mut start = i0;
    for c in 0..columns {
        let edge = t0 + width * (c + 1) as f64;
        let end = if c + 1 == columns {
            i1
        } else if block == 1 {
            gallop(t_s, start, i1, edge)
        } else {
            // On the blocks counted from a block boundary, so the pyramid's levels line up.
            let base = i0 / block * block;
            edge_on_blocks(t_s, base, i1, block, edge, rate).max(start)
        };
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
    fn an_edge_on_the_blocks_is_the_first_block_at_or_past_it_however_far_the_guess() {
        // Steady 100 Hz, a 3 s gap, then 100 Hz again: the guess is exact, then far off.
        let t_s: Vec<f64> = (0..100_000).map(|i| f64::from(i) * 0.01 + if i > 50_000 { 3.0 } else { 0.0 }).collect();
        let rate = (t_s.len() - 1) as f64 / (t_s[t_s.len() - 1] - t_s[0]);
        for block in [16, 256] {
            for lo in [0, 4096] {
                for edge in [-1.0, 0.0, 0.005, 41.3, 500.0, 500.015, 502.5, 503.01, 700.0, 1003.0, 1e9] {
                    let want = (lo..=t_s.len())
                        .step_by(block)
                        .find(|&i| i >= t_s.len() || t_s[i] >= edge)
                        .map_or(t_s.len(), |i| i.min(t_s.len()));
                    let got = edge_on_blocks(&t_s, lo, t_s.len(), block, edge, rate);
                    assert_eq!(got, want, "block {block} lo {lo} edge {edge}");
                    // A wrong rate only costs reads, never the answer.
                    assert_eq!(edge_on_blocks(&t_s, lo, t_s.len(), block, edge, rate * 7.0), want);
                    assert_eq!(edge_on_blocks(&t_s, lo, t_s.len(), block, edge, 0.0), want);
                }
            }
        }
    }

    #[test]
    fn wide_columns_lie_on_pyramid_blocks_and_cover_every_sample_once() {
        let n = 2_000_000;
        let t_s: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
        let Columns::Bins(bins) = columns(&t_s, 1234.5, t_s[n - 1], 700) else { panic!("many samples") };
        // About 2.7 k samples a column: the edges on blocks of 16 (16·16 ≤ 2.7 k < 16·16·16).
        assert_eq!(edge_block(2700), 16);
        assert!(bins.windows(2).all(|w| w[0].1 == w[1].0), "contiguous");
        assert!(bins[..bins.len() - 1].iter().all(|b| b.1 % 16 == 0), "on the blocks");
        assert_eq!((bins[0].0, bins[bins.len() - 1].1), (123_449, n));
        // Each edge within one block of where the exact time edge falls.
        let width = (t_s[n - 1] - 1234.5) / 700.0;
        for (c, b) in bins[..bins.len() - 1].iter().enumerate() {
            let exact = t_s.partition_point(|&t| t < 1234.5 + width * (c + 1) as f64);
            assert!(b.1 >= exact && b.1 - exact < 16, "column {c}: {} against {exact}", b.1);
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
