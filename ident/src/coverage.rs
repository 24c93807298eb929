//! What the runs cover: their steady levels (open loop and under a PI), where the voltage
//! dwelt, the speeds and voltages reached. Whether the runs can pin a term down is read off
//! this, and an extrapolated breakaway's interval too.

use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;

use super::data::Param;
use super::sim::Series;
/// What the runs cover, for deciding whether they can pin a term down.
#[derive(Debug, Clone, PartialEq)]
pub struct Coverage {
    pub max_speed_rad_s: f64,
    pub max_voltage_v: f64,
    /// Shares of samples moving forward and in reverse (beyond two resolution floors).
    pub forward_share: f64,
    pub reverse_share: f64,
    pub longest_run_s: f64,
    pub dt_s: f64,
    /// Per run, `|v|` of each sample and whether it was held or changed slowly (≤
    /// [`SLOW_V_PER_TICK`] since the last): where the motor had time to show what a voltage does.
    pub held_voltages_v: Vec<Vec<(f64, bool)>>,
    /// Steady levels `(|v|, |ω|)`: half seconds in which the speed had settled and the voltage's
    /// mean held, open loop or under a PI (whose voltage jitters about the mean the motor's
    /// static curve asks for). Levels at several voltages pin the static curve — a dead zone's
    /// threshold by extrapolation, as the lab found it — where no voltage dwells near it.
    pub levels: Vec<Level>,
    /// The measurement's resolution floor (rad/s RMS per sample) the coverage was read with.
    pub resolution_rad_s: f64,
}

/// One steady level: the means of `|v|` and `|ω|` over half a second, and how much the voltage
/// jittered about its mean there (0 for a held step, the PI's swing in closed loop).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Level {
    pub voltage_v: f64,
    pub speed_rad_s: f64,
    pub voltage_sd_v: f64,
    /// A controller held it ([`controlled`]): the speed is its reference.
    pub controlled: bool,
}

/// Whether the half second `v`, `w` is a controller holding a speed: the voltage swings
/// (SD of [`CONTROLLER_SD_V`] or more) and its tick-to-tick changes answer the speed's, the
/// other way (correlation of the first differences at most [`CONTROLLED_CORRELATION`]). A
/// PI feeds each encoder count straight into the voltage (`−kp·0.16 V` the same tick); an
/// open-loop excitation (a PRBS, a chirp) swings the voltage too, but the speed's changes
/// follow the voltage's a delay later, and the encoder's counts never reach the voltage.
pub fn controlled(v: &[f64], w: &[f64], voltage_sd_v: f64) -> bool {
    if voltage_sd_v < CONTROLLER_SD_V {
        return false;
    }
    let (mut vw, mut vv, mut ww) = (0.0, 0.0, 0.0);
    for k in 1..v.len().min(w.len()) {
        let (dv, dw) = (v[k] - v[k - 1], w[k] - w[k - 1]);
        vw += dv * dw;
        vv += dv * dv;
        ww += dw * dw;
    }
    vv > 0.0 && ww > 0.0 && vw / libm::sqrt(vv * ww) <= CONTROLLED_CORRELATION
}

/// The first differences' correlation at or below which a swinging voltage is a controller's
/// answer to the speed: a PI's is −0.9 and below; a chirp's, where the speed lags by more than
/// a quarter period, −0.5 at most, diluted further by the encoder's counts.
pub const CONTROLLED_CORRELATION: f64 = -0.6;

/// A steady level whose voltage swings by more than this (SD over its half second) is a
/// controller holding a reference: a held open-loop step swings by nothing, and a PI reacting
/// to each encoder count by `kp·0.16 V` and more.
pub const CONTROLLER_SD_V: f64 = 0.1;

/// One steady level is the mean over this many samples (0.5 s at 10 ms): a PI holding a
/// reference for a second or two still gives one after its transient.
pub(crate) const LEVEL_SAMPLES: usize = 50;
/// Levels whose voltages differ by less than this are the same level.
const LEVEL_SPACING_V: f64 = 0.3;

/// Each half second of `s` in which the speed had settled (its mean within three floors, or
/// 2 %, of the half second before, and the wheel turning) and the voltage's mean held (within
/// 0.15 V or 3 %). Either may also move by half its own spread inside the half second: under a
/// PI the voltage jumps with every encoder count and swings against the wheel's ripple (±1 V
/// at 1–2 Hz), so half-second means wander by that much while the level holds; a step or a
/// ramp moves the mean by more than it spreads.
pub fn steady_levels(s: &Series, floor_rad_s: f64) -> Vec<Level> {
    steady_halves(s, floor_rad_s).into_iter().map(|(_, l)| l).collect()
}

/// As [`steady_levels`], each with its half second's index `k` (samples `k·50..(k+1)·50`).
pub(crate) fn steady_halves(s: &Series, floor_rad_s: f64) -> Vec<(usize, Level)> {
    let n = s.len() / LEVEL_SAMPLES;
    let stats = |x: &[f64], k: usize| {
        let part = &x[k * LEVEL_SAMPLES..(k + 1) * LEVEL_SAMPLES];
        let m = part.iter().sum::<f64>() / LEVEL_SAMPLES as f64;
        let sd = libm::sqrt(part.iter().map(|y| (y - m) * (y - m)).sum::<f64>() / LEVEL_SAMPLES as f64);
        (m, sd)
    };
    let v: Vec<(f64, f64)> = (0..n).map(|k| stats(&s.voltage_v, k)).collect();
    let w: Vec<(f64, f64)> = (0..n).map(|k| stats(&s.speed_rad_s, k)).collect();
    (1..n)
        .filter(|&k| {
            let (wk, wj, vk, vj) = (w[k].0, w[k - 1].0, v[k].0, v[k - 1].0);
            let w_tol = (3.0 * floor_rad_s).max(0.02 * wk.abs()).max(0.5 * w[k].1.max(w[k - 1].1));
            let v_tol = (0.15f64).max(0.03 * vk.abs()).max(0.5 * v[k].1.max(v[k - 1].1));
            (wk - wj).abs() <= w_tol && (vk - vj).abs() <= v_tol && wk.abs() > 4.0 * floor_rad_s.max(0.05)
        })
        .map(|k| {
            let part = k * LEVEL_SAMPLES..(k + 1) * LEVEL_SAMPLES;
            let level = Level {
                voltage_v: v[k].0.abs(),
                speed_rad_s: w[k].0.abs(),
                voltage_sd_v: v[k].1,
                controlled: controlled(&s.voltage_v[part.clone()], &s.speed_rad_s[part], v[k].1),
            };
            (k, level)
        })
        .collect()
}

/// A voltage changing by at most this per sample counts as held (a slow ramp included; a PI
/// reacting to each encoder count jumps by `kp·0.16 V`, more than this).
pub const SLOW_V_PER_TICK: f64 = 0.25;
/// Held samples needed on each side of a fitted threshold to pin it: a fifth of a second, as
/// a slow ramp (1 V/s) gives in passing.
const NEAR_THRESHOLD_SAMPLES: usize = 20;
/// Only stretches of this many consecutive held samples count: a PI's voltage passes through
/// the band in closed loop too, but never dwells there long enough to show the breakaway.
const DWELL_SAMPLES: usize = 15;
/// Each side of the threshold spans half of it, and at least this much.
pub(crate) const MIN_BAND_V: f64 = 0.3;

impl Coverage {
    pub fn of(runs: &[Series], floor_rad_s: f64) -> Self {
        let speeds = || runs.iter().flat_map(|s| s.speed_rad_s.iter().copied());
        let n = speeds().count().max(1) as f64;
        let moving = 2.0 * floor_rad_s.max(0.05);
        Coverage {
            max_speed_rad_s: speeds().fold(0.0, |a, w| a.max(w.abs())),
            max_voltage_v: runs.iter().flat_map(|s| s.voltage_v.iter()).fold(0.0, |a: f64, v| a.max(v.abs())),
            forward_share: speeds().filter(|w| *w > moving).count() as f64 / n,
            reverse_share: speeds().filter(|w| *w < -moving).count() as f64 / n,
            longest_run_s: runs.iter().map(|s| s.len() as f64 * s.dt_s).fold(0.0, f64::max),
            dt_s: runs.first().map_or(0.01, |s| s.dt_s),
            held_voltages_v: runs
                .iter()
                .map(|s| {
                    let v = &s.voltage_v;
                    (0..v.len()).map(|k| (v[k].abs(), k > 0 && (v[k] - v[k - 1]).abs() <= SLOW_V_PER_TICK)).collect()
                })
                .collect(),
            levels: runs.iter().flat_map(|s| steady_levels(s, floor_rad_s)).collect(),
            resolution_rad_s: floor_rad_s,
        }
    }

    /// The distinct voltages (at least [`LEVEL_SPACING_V`] apart) of steady levels above `v`,
    /// lowest first, with the speed held there. A controller holding one reference is one
    /// level, at its mean voltage, however its half seconds wander (the PI answering the
    /// ripple, the battery): they are not points of the static curve at several voltages.
    pub fn levels_above(&self, v: f64) -> Vec<Level> {
        let mut above: Vec<Level> = self.free_levels().copied().filter(|l| l.voltage_v > v).collect();
        above.extend(self.references_held().into_iter().filter(|l| l.voltage_v > v));
        above.sort_by(|a, b| a.voltage_v.total_cmp(&b.voltage_v));
        let mut distinct: Vec<Level> = Vec::new();
        for l in above {
            if distinct.last().is_none_or(|d| l.voltage_v - d.voltage_v >= LEVEL_SPACING_V) {
                distinct.push(l);
            }
        }
        distinct
    }

    /// The steady levels a controller held, one per speed held (within 5 % or three floors):
    /// each the mean of its half seconds.
    fn references_held(&self) -> Vec<Level> {
        let mut groups: Vec<Vec<Level>> = Vec::new();
        for l in self.levels.iter().filter(|l| l.controlled) {
            let tol = |w: f64| (3.0 * self.resolution_rad_s).max(0.05 * w);
            match groups.iter_mut().find(|g| (g[0].speed_rad_s - l.speed_rad_s).abs() <= tol(g[0].speed_rad_s)) {
                Some(g) => g.push(*l),
                None => groups.push(alloc::vec![*l]),
            }
        }
        groups
            .iter()
            .map(|g| {
                let n = g.len() as f64;
                let mean = |f: fn(&Level) -> f64| g.iter().map(f).sum::<f64>() / n;
                Level {
                    voltage_v: mean(|l| l.voltage_v),
                    speed_rad_s: mean(|l| l.speed_rad_s),
                    voltage_sd_v: mean(|l| l.voltage_sd_v),
                    controlled: true,
                }
            })
            .collect()
    }

    /// Why these runs can neither show nor rule out a static curve's bend (a breakaway, a
    /// ceiling): one steady level at most, and no voltage held below it. A line through one
    /// level has no intercept and no knee; `None` where the runs have more to go on.
    pub fn one_level(&self) -> Option<String> {
        let levels = self.levels_above(0.0);
        if levels.len() >= 2 {
            return None;
        }
        let below = levels.first().map_or(0.0, |l| l.voltage_v - LEVEL_SPACING_V);
        if below > 0.05 && self.held_between(0.05, below) >= NEAR_THRESHOLD_SAMPLES {
            return None;
        }
        Some(match levels.first() {
            Some(l) => format!(
                "these runs hold one steady level ({:.1} rad/s at {:.2} V) and no voltage below it: a line through one \
                 level has no intercept and no bend, so this can be neither named nor ruled out",
                l.speed_rad_s, l.voltage_v
            ),
            None => String::from("these runs hold no steady level: nothing to extrapolate a static curve from"),
        })
    }

    /// Whether a threshold at `th` is seen where the voltage dwells on both sides of it (the
    /// wheel stays put below, creeps above), rather than extrapolated from levels above it.
    pub fn dwells_around(&self, th: f64) -> bool {
        let w = (0.5 * th).max(MIN_BAND_V);
        self.held_between(th - w, th) >= NEAR_THRESHOLD_SAMPLES
            && self.held_between(th, th + w) >= NEAR_THRESHOLD_SAMPLES
    }

    /// Held samples with `|v|` in `[lo, hi]`, counted only in stretches of at least
    /// [`DWELL_SAMPLES`] in a row.
    pub fn held_between(&self, lo: f64, hi: f64) -> usize {
        let mut total = 0;
        for run in &self.held_voltages_v {
            let mut stretch = 0;
            for &(v, slow) in run.iter().chain(core::iter::once(&(f64::NAN, false))) {
                if slow && lo <= v && v <= hi {
                    stretch += 1;
                } else {
                    if stretch >= DWELL_SAMPLES {
                        total += stretch;
                    }
                    stretch = 0;
                }
            }
        }
        total
    }

    /// Where the speeds level off, as measured: the mean speed of the steady levels at the
    /// highest voltage held, with a 95 % interval from how those half seconds spread (each
    /// one observation, Student's t). What a reference can get at most, whatever the fitted
    /// knee's asymptote; `None` without a steady level.
    pub fn level_off(&self) -> Option<Param> {
        let top = self.top_held_v()?;
        let at: Vec<f64> =
            self.free_levels().filter(|l| top - l.voltage_v < LEVEL_SPACING_V).map(|l| l.speed_rad_s).collect();
        let n = at.len();
        if n == 0 {
            return None;
        }
        let mean = at.iter().sum::<f64>() / n as f64;
        let sd = if n > 1 {
            libm::sqrt(at.iter().map(|w| (w - mean) * (w - mean)).sum::<f64>() / (n - 1) as f64)
        } else {
            0.0
        };
        // One half second alone says nothing of its spread: then the level is known to the
        // encoder's step.
        let half = if n > 1 { super::stats::t_quantile(n - 1, false) * sd / libm::sqrt(n as f64) } else { 0.16 };
        Some(Param { name: "level_off_rad_s", value: mean, interval: [mean - half, mean + half], neutral: None })
    }

    /// The steady levels whose voltage held by itself: open-loop steps, or a PI pinned at the
    /// clamp. Under a PI that holds its reference the voltage swings with every encoder count
    /// (by `kp·0.16 V`, 0.3 V or more over half a second), and the speed there is the
    /// reference, not what the motor can do.
    pub fn free_levels(&self) -> impl Iterator<Item = &Level> {
        self.levels.iter().filter(|l| !l.controlled)
    }

    /// The highest voltage of a steady level the voltage held by itself ([`Self::free_levels`]),
    /// or the highest voltage applied where the runs hold no steady level at all; `None` where
    /// every steady level is a controller holding its reference.
    pub fn top_held_v(&self) -> Option<f64> {
        let top = self.free_levels().map(|l| l.voltage_v).fold(0.0, f64::max);
        if top > 0.0 {
            Some(top)
        } else if self.levels.is_empty() {
            Some(self.max_voltage_v)
        } else {
            None
        }
    }

    /// How far the voltage swings (SD) over the free levels at the top ([`Self::top_held_v`]):
    /// 0 for held steps, an excitation's swing where the top levels are a PRBS's or a chirp's.
    pub fn top_swing_v(&self) -> f64 {
        let Some(top) = self.top_held_v() else { return 0.0 };
        self.free_levels().filter(|l| top - l.voltage_v < LEVEL_SPACING_V).map(|l| l.voltage_sd_v).fold(0.0, f64::max)
    }

    /// The voltage at which the runs must show a ceiling's bend: the highest applied in open
    /// loop (a step, or the peaks of a PRBS or a chirp, run into the knee). Where a controller
    /// held references, its transients reach the clamp without the speed settling there, so
    /// only what the voltage held by itself counts: an open-loop level, or a PI pinned at the
    /// clamp while the speed goes no further.
    pub fn ceiling_probe_v(&self) -> f64 {
        if self.levels.iter().any(|l| l.controlled) {
            self.top_held_v().unwrap_or(self.max_voltage_v)
        } else {
            self.max_voltage_v
        }
    }

    /// Why the runs' levels cannot show a ceiling though they hold steady speeds: each was a
    /// controller holding its reference below the clamp. A level is a ceiling only where the
    /// voltage holds (open loop, or a PI at the clamp) and the speed goes no further.
    pub fn only_references_held(&self) -> Option<String> {
        if self.top_held_v().is_some() {
            return None;
        }
        let top = self.levels.iter().max_by(|a, b| a.voltage_v.total_cmp(&b.voltage_v))?;
        Some(format!(
            "every steady speed in these runs is a controller holding its reference below the clamp (the highest, \
             {:.1} rad/s at {:.1} V, its voltage swinging by ±{:.1} V): a held reference is not a ceiling, and \
             nothing here shows where the speed would level off",
            top.speed_rad_s, top.voltage_v, top.voltage_sd_v
        ))
    }

    /// Enough motion both ways to compare them: 5 % of the samples each.
    pub fn both_directions(&self) -> bool {
        self.forward_share >= 0.05 && self.reverse_share >= 0.05
    }
}

/// How far an extrapolated threshold is trusted: to within this share of the distance the
/// line is extended over (from the lowest steady level down to the threshold). The static
/// curve of a real motor bends near its breakaway (friction falls once the wheel turns), so a
/// line through the levels above says where the threshold is, not how sharp: on the lab's
/// motors the line through the two lowest levels and the one through all of them land about
/// that far apart.
pub const EXTRAPOLATION_SHARE: f64 = 0.5;
/// The most a normal voltage swing of σ moves a threshold read off mean levels, over σ: `φ(0)`.
pub(crate) const JITTER_SHARE: f64 = 0.398_942_280_401_432_7;

/// How far a normal voltage swing of σ about a mean `z·σ` above a threshold pulls the mean
/// speed there below the straight line, over `K·σ`: the part of the swing that dips below
/// the threshold, `E[max(th − v, 0)]/σ = φ(z) − z·(1 − Φ(z))`. `φ(0)` at the threshold, it
/// falls off fast above it (0.08 at z = 1, 0.008 at z = 2): a level a swing seldom takes
/// below the threshold sits on the line.
pub fn swing_shortfall(z: f64) -> f64 {
    let z = z.max(0.0);
    let pdf = JITTER_SHARE * libm::exp(-0.5 * z * z);
    let upper = 0.5 * libm::erfc(z / core::f64::consts::SQRT_2);
    (pdf - z * upper).max(0.0)
}

/// For a threshold `th` the runs only extrapolate to (no dwell around it, two or more steady
/// levels above it): the half-width its interval needs at least, and the lowest voltage of a
/// steady level, where the wheel was seen turning. `None` where the threshold is observed, or
/// cannot be extrapolated.
///
/// Each level bounds the threshold on its own: by half its distance down to it (the bend
/// below it that no level shows) plus what its voltage swing blurs. The interval takes the
/// tightest of those bounds, so a level more never widens it: a PI chattering about a low
/// reference (σ of 2–4 V about a mean of 1 V) used to set the width for every clean level
/// above it, and left low thresholds on `model`'s plant undecided.
pub fn extrapolated_breakaway(th: f64, c: &Coverage) -> Option<(f64, f64)> {
    if c.dwells_around(th) {
        return None;
    }
    let levels = c.levels_above(th);
    if levels.len() < 2 {
        return None;
    }
    let half = levels.iter().map(|l| level_allowance(th, l)).fold(f64::INFINITY, f64::min);
    let cap = levels.iter().map(|l| l.voltage_v + JITTER_SHARE * l.voltage_sd_v).fold(f64::INFINITY, f64::min);
    Some((half, cap))
}

/// How far one steady level `l` above `th` leaves the threshold open.
///
/// Under a PI the voltage swings about its mean (σ), and where a swing dips below the
/// threshold the motor still gets the part above it: the mean speed against the mean voltage
/// bends towards zero near the threshold, so a line through such levels lands low. For a
/// normal swing about a level `z·σ` above the threshold that bend is
/// `σ·(φ(z) − z·(1 − Φ(z)))` ([`swing_shortfall`]). A level bounds the threshold from above
/// only to within `σ·φ(0)`, the most a swing about a mean at or just below the threshold still
/// turns the wheel by (the cap in [`extrapolated_breakaway`]).
fn level_allowance(th: f64, l: &Level) -> f64 {
    let sd = l.voltage_sd_v;
    let z = if sd > 0.0 { (l.voltage_v - th) / sd } else { f64::INFINITY };
    EXTRAPOLATION_SHARE * (l.voltage_v - th) + sd * swing_shortfall(z)
}
