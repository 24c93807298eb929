//! Whether a gain drift the fit names is one drift, said over what was seen. The fit's term is
//! a rate per minute over each run's clock; on runs of 10–15 s that rate is an extrapolation,
//! and a term that lowers the residuals can be lifting one run and sinking another. So the
//! finding is read again off the holds themselves: within each stretch that held one voltage
//! (or one speed, under a PI), how much did the gain `|ω| / |u|` creep from its start to its
//! end? A drift stays named only where every hold that shows a creep shows it the fit's way; it
//! is said over the span seen, and its interval covers each hold's own.

use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;

use crate::coverage::{Coverage, LEVEL_SAMPLES, steady_halves};
use crate::fit::Term;
use crate::sim::Series;
use crate::verdicts::undecided_for;
use crate::{Finding, Undecided};

/// Less creep than this over a hold is not named (see [`Creep::seen`]).
pub const MIN_CREEP_PERCENT: f64 = 1.0;

/// A hold must last this many half seconds once settled: 3 s.
const MIN_HALVES: usize = 6;

/// One hold's creep: the gain's change from its start to its end, through a straight line
/// fitted to its half-second gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Creep {
    pub run: usize,
    pub voltage_v: f64,
    pub speed_rad_s: f64,
    /// From the first half second kept to the end of the last.
    pub span_s: f64,
    /// The change over `span_s`, in percent of the hold's mean gain.
    pub percent: f64,
    /// 95 %, the half seconds' correlation counted.
    pub interval: [f64; 2],
}

impl Creep {
    /// Whether the hold creeps: its interval leaves out zero and it moves by [`MIN_CREEP_PERCENT`]
    /// or more (less is the tail of the step's settling, or nothing a student would act on).
    pub fn seen(&self) -> bool {
        (self.interval[0] > 0.0 || self.interval[1] < 0.0) && self.percent.abs() >= MIN_CREEP_PERCENT
    }

    fn said(&self) -> String {
        format!(
            "{:+.1} % ({:+.1} to {:+.1}) over {:.0} s at {:.1} V ({:.1} rad/s)",
            self.percent, self.interval[0], self.interval[1], self.span_s, self.voltage_v, self.speed_rad_s
        )
    }
}

/// A voltage that stays within this of where it started is held (a logged constant reads
/// back a hair off).
const HELD_V: f64 = 0.02;

/// The stretches of `s` that hold one thing, as sample ranges from after the settling: one
/// voltage (open loop: the lab's held steps), or else one speed under a PI (consecutive
/// steady half seconds, see [`steady_halves`]).
fn holds(s: &Series, floor_rad_s: f64, settle_s: f64) -> Vec<core::ops::Range<usize>> {
    let skip = (settle_s / s.dt_s).ceil() as usize;
    let (u, n) = (&s.voltage_v, s.len());
    let mut out = Vec::new();
    let mut k0 = 0;
    while k0 < n {
        let mut k1 = k0 + 1;
        while k1 < n && (u[k1] - u[k0]).abs() <= HELD_V {
            k1 += 1;
        }
        if u[k0].abs() >= 0.05 && k1 > k0 + skip {
            out.push(k0 + skip..k1);
        }
        k0 = k1;
    }
    if !out.is_empty() {
        return out;
    }
    let halves = steady_halves(s, floor_rad_s);
    let mut i = 0;
    while i < halves.len() {
        let mut j = i + 1;
        while j < halves.len() && halves[j].0 == halves[j - 1].0 + 1 {
            j += 1;
        }
        // The first half second of a chain may still be settling.
        if j > i + 1 {
            out.push((halves[i].0 + 1) * LEVEL_SAMPLES..(halves[j - 1].0 + 1) * LEVEL_SAMPLES);
        }
        i = j;
    }
    out
}

/// Every hold of every run long enough to read a creep off; `settle_s` is skipped at the
/// start of each held voltage (five time constants: the step's tail is not a creep).
pub fn creeps(runs: &[Series], floor_rad_s: f64, settle_s: f64) -> Vec<Creep> {
    let mut out = Vec::new();
    for (run, s) in runs.iter().enumerate() {
        for r in holds(s, floor_rad_s, settle_s) {
            if let Some(c) = creep(run, s, r, floor_rad_s) {
                out.push(c);
            }
        }
    }
    out
}

/// Fewest whole revolutions a hold must span to read a creep off: two degrees of freedom
/// left for the line's scatter.
const MIN_REVOLUTIONS: usize = 4;

/// The creep of one hold: the gain `|ω|/|u|` of each whole wheel revolution in it (so the
/// eccentric wheel's once-per-revolution ripple averages out of every one), fitted by a line
/// in time. Its interval comes from the revolutions' scatter about the line, each revolution
/// counted once (Student's t on what is left): a hold at 3 rad/s turns the wheel three times
/// in 6 s and pins little; one at 9 rad/s turns it ten times.
fn creep(run: usize, s: &Series, r: core::ops::Range<usize>, floor_rad_s: f64) -> Option<Creep> {
    if r.end - r.start < MIN_HALVES * LEVEL_SAMPLES {
        return None;
    }
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let (u, w) = (&s.voltage_v[r.clone()], &s.speed_rad_s[r.clone()]);
    let (v, wm) = (mean(u).abs(), mean(w).abs());
    // A wheel at rest has no gain to creep.
    if v < 0.05 || wm < 4.0 * floor_rad_s.max(0.05) {
        return None;
    }
    let per_rev = ((core::f64::consts::TAU / wm / s.dt_s).round() as usize).max(LEVEL_SAMPLES / 2);
    let blocks = u.len() / per_rev;
    if blocks < MIN_REVOLUTIONS {
        return None;
    }
    let part = |k: usize| k * per_rev..(k + 1) * per_rev;
    let g: Vec<f64> = (0..blocks).map(|k| mean(&w[part(k)]).abs() / mean(&u[part(k)]).abs().max(0.05)).collect();
    let t: Vec<f64> = (0..blocks).map(|k| (k as f64 + 0.5) * per_rev as f64 * s.dt_s).collect();
    let n = blocks as f64;
    let (tm, gm) = (mean(&t), mean(&g));
    let stt: f64 = t.iter().map(|x| (x - tm) * (x - tm)).sum();
    let slope = t.iter().zip(&g).map(|(x, y)| (x - tm) * (y - gm)).sum::<f64>() / stt;
    let e: Vec<f64> = t.iter().zip(&g).map(|(x, y)| y - gm - slope * (x - tm)).collect();
    let s2 = e.iter().map(|x| x * x).sum::<f64>() / (n - 2.0);
    // Neighbouring revolutions may still be alike (a slow load): counted so where there are
    // enough of them to say.
    let rho = if blocks >= 8 {
        crate::stats::autocorrelation(&e, 1).get(1).copied().unwrap_or(0.0).clamp(0.0, 0.9)
    } else {
        0.0
    };
    let se = libm::sqrt(s2 / stt) * libm::sqrt((1.0 + rho) / (1.0 - rho));
    let span_s = n * per_rev as f64 * s.dt_s;
    let scale = span_s / gm * 100.0;
    let q = crate::stats::t_quantile(blocks - 2, false);
    let percent = slope * scale;
    Some(Creep {
        run,
        voltage_v: v,
        speed_rad_s: wm,
        span_s,
        percent,
        interval: [percent - q * se * scale, percent + q * se * scale],
    })
}

/// A run this long gives a rate per minute without carrying a slope past what was seen.
const MINUTE_S: f64 = 60.0;

/// Reads a named `gain_drift` again off the holds (see the module). It becomes undecided,
/// saying why, where the holds that creep do so both ways, or all against the fit's sign.
/// Where no hold is long enough to read a creep off, the fit's evidence stands alone (rich
/// excitation pins a drift without holds), said over the run's span.
/// Otherwise it is kept: its rate's interval widened to hold each creeping hold's own, and its
/// sentence says what was seen over the span seen (a rate per minute only from runs of a
/// minute or more).
pub(crate) fn one_drift(
    motor: usize,
    runs: &[Series],
    (floor_rad_s, settle_s): (f64, f64),
    findings: &mut Vec<Finding>,
    undecided: &mut Vec<Undecided>,
    c: &Coverage,
) {
    let Some(at) = findings.iter().position(|f| f.effect == Term::GainDrift.name()) else { return };
    let Some(&(_, rate)) = findings[at].parameters.first() else { return };
    let all = creeps(runs, floor_rad_s, settle_s);
    let seen: Vec<&Creep> = all.iter().filter(|k| k.seen()).collect();
    let (up, down) = (seen.iter().filter(|k| k.percent > 0.0).count(), seen.iter().filter(|k| k.percent < 0.0).count());
    let said = || seen.iter().map(|k| k.said()).collect::<Vec<String>>().join("; ");
    let why = if up > 0 && down > 0 {
        Some(format!(
            "the holds creep both ways ({}): not one drift; a warm-up or a recovering supply would raise every \
             hold, a sagging battery lower every one",
            said()
        ))
    } else if !seen.is_empty() && (up > 0) != (rate > 0.0) {
        Some(format!(
            "the fit's drift goes {} but every hold that creeps goes the other way ({}): the term is fitting \
             something else",
            if rate > 0.0 { "up" } else { "down" },
            said()
        ))
    } else {
        None
    };
    if let Some(reason) = why {
        findings.remove(at);
        undecided.retain(|u| u.effect != Term::GainDrift.name());
        undecided.push(undecided_for(Term::GainDrift, motor, reason, c));
        return;
    }
    let f = &mut findings[at];
    // Never narrower than the holds' own: each creeping hold's rate lies inside.
    if let Some((_, iv)) = f.intervals.iter_mut().find(|(n, _)| *n == "percent_per_min") {
        for k in &seen {
            let per_min = |x: f64| x / k.span_s * MINUTE_S;
            iv[0] = iv[0].min(per_min(k.interval[0]));
            iv[1] = iv[1].max(per_min(k.interval[1]));
        }
    }
    let shortest_run_s = runs.iter().map(|s| s.len() as f64 * s.dt_s).fold(f64::INFINITY, f64::min);
    let rising = rate > 0.0;
    let seen_over = if seen.is_empty() {
        let [lo, hi] = f.intervals.first().map_or([rate, rate], |i| i.1);
        let (span_s, how) = match all.iter().map(|k| k.span_s).reduce(f64::max) {
            Some(hold_s) => (
                hold_s,
                format!(
                    "over a hold of {hold_s:.1} s by the fit's slope, though none of the {} holds long enough to read \
                     shows a creep beyond its noise",
                    all.len()
                ),
            ),
            None => {
                let run_s = runs.iter().map(|s| s.len() as f64 * s.dt_s).fold(0.0, f64::max);
                (
                    run_s,
                    format!("over a {run_s:.0}-s run by the fit's slope; no hold is long enough to read a creep off"),
                )
            }
        };
        let over = |x: f64| x * span_s / MINUTE_S;
        format!("{:+.1} % ({:+.1} to {:+.1}) {how}", over(rate), over(lo), over(hi))
    } else {
        let mean = seen.iter().map(|k| k.percent).sum::<f64>() / seen.len() as f64;
        let lo = seen.iter().map(|k| k.interval[0]).fold(f64::INFINITY, f64::min);
        let hi = seen.iter().map(|k| k.interval[1]).fold(f64::NEG_INFINITY, f64::max);
        let (short, long) = seen.iter().fold((f64::INFINITY, 0.0f64), |(a, b), k| (a.min(k.span_s), b.max(k.span_s)));
        f.parameters.push(("creep_percent", mean));
        f.intervals.push(("creep_percent", [lo, hi]));
        let holds =
            if (long - short).abs() < 0.05 { format!("{long:.1} s") } else { format!("{short:.1}–{long:.1} s") };
        let which = match (seen.len(), all.len()) {
            (1, 1) => String::from("the one hold long enough to read"),
            (k, of) if k == of => format!("all {of} holds long enough to read"),
            (k, of) => format!("{k} of {of} holds; the others within their noise"),
        };
        format!(
            "{mean:+.1} % ({lo:+.1} to {hi:+.1}) over {} of {holds} ({which})",
            if seen.len() == 1 { "a hold" } else { "holds" }
        )
    };
    let rate_said = if shortest_run_s >= MINUTE_S {
        let [lo, hi] = f.intervals.first().map_or([rate, rate], |i| i.1);
        format!(", {rate:+.1} % per minute ({lo:+.1} to {hi:+.1})")
    } else {
        String::from(". Said over what was seen: runs this short do not give a rate per minute")
    };
    f.evidence = format!(
        "Motor {}'s gain {} within a run: {seen_over}, so the same voltage gives {} speed later ({}){rate_said}.",
        motor + 1,
        if rising { "rises" } else { "falls" },
        if rising { "more" } else { "less" },
        if rising {
            "friction easing as the gearbox warms up, or a supply recovering"
        } else {
            "a sagging battery or a supply mismatch"
        }
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rest, then `v` held for `hold_s`, the speed settling to `w` and creeping by `creep`
    /// (a fraction) over the hold, on the encoder's lattice with a ripple.
    fn hold(v: f64, w: f64, creep: f64, hold_s: f64) -> Series {
        let n = (100.0 * (hold_s + 1.0)) as usize;
        let q = 0.1636;
        let (mut volts, mut speed) = (Vec::new(), Vec::new());
        for k in 0..n {
            let t = k as f64 * 0.01;
            let on = t >= 1.0;
            let settle = 1.0 - libm::exp(-(t - 1.0).max(0.0) / 0.3);
            let x = w * settle * (1.0 + creep * (t - 1.0).max(0.0) / hold_s) + 0.25 * libm::sin(w * t);
            volts.push(if on { v } else { 0.0 });
            speed.push(if on { q * libm::round(x / q) } else { 0.0 });
        }
        Series::new(0.01, volts, speed)
    }

    #[test]
    fn a_hold_that_creeps_three_percent_reads_so_and_a_level_one_reads_nothing() {
        let k = creeps(&[hold(2.5, 9.0, 0.03, 8.0)], 0.047, 1.5);
        assert_eq!(k.len(), 1, "{k:?}");
        // 3 % over the 8-s hold is this much over the span read once settled.
        let truth = 3.0 * k[0].span_s / 8.0;
        assert!(k[0].seen() && k[0].interval[0] < truth && truth < k[0].interval[1], "{k:?} vs {truth}");
        let flat = creeps(&[hold(2.5, 9.0, 0.0, 8.0)], 0.047, 1.5);
        assert_eq!(flat.len(), 1);
        assert!(!flat[0].seen(), "{flat:?}");
        // Too short to read: nothing.
        assert!(creeps(&[hold(2.5, 9.0, 0.03, 4.0)], 0.047, 1.5).is_empty());
    }

    fn drift_finding() -> Finding {
        Finding {
            effect: "gain_drift",
            parameters: alloc::vec![("percent_per_min", 45.0)],
            intervals: alloc::vec![("percent_per_min", [23.0, 67.0])],
            evidence: String::new(),
            fit_before_percent: None,
            fit_after_percent: None,
            statistic: None,
        }
    }

    #[test]
    fn holds_creeping_both_ways_leave_the_drift_undecided_and_one_way_restate_it() {
        let floor = 0.047;
        let both = [hold(2.5, 9.0, 0.03, 8.0), hold(1.5, 6.0, -0.05, 8.0)];
        let c = Coverage::of(&both, floor);
        let (mut f, mut u) = (alloc::vec![drift_finding()], alloc::vec![]);
        one_drift(1, &both, (floor, 1.5), &mut f, &mut u, &c);
        assert!(f.is_empty(), "{f:?}");
        assert_eq!(u.len(), 1);
        assert!(u[0].reason.contains("both ways") && u[0].reason.contains("at 1.5 V"), "{}", u[0].reason);

        let same = [hold(2.5, 9.0, 0.03, 8.0), hold(3.5, 11.0, 0.02, 6.0)];
        let c = Coverage::of(&same, floor);
        let (mut f, mut u) = (alloc::vec![drift_finding()], alloc::vec![]);
        one_drift(1, &same, (floor, 1.5), &mut f, &mut u, &c);
        assert!(u.is_empty(), "{u:?}");
        assert_eq!(f[0].parameters[1].0, "creep_percent");
        let [lo, hi] = f[0].intervals[1].1;
        let k = creeps(&same, floor, 1.5);
        // The creep's interval holds each hold's own, and so does the rate's, per minute.
        assert!(k.iter().all(|k| lo <= k.interval[0] && k.interval[1] <= hi), "{k:?} vs {lo}..{hi}");
        let [rlo, rhi] = f[0].intervals[0].1;
        assert!(k.iter().all(|k| rlo <= k.interval[0] / k.span_s * 60.0 && k.interval[1] / k.span_s * 60.0 <= rhi));
        let e = &f[0].evidence;
        assert!(e.contains("rises within a run") && e.contains("over holds of") && !e.contains("% per minute"), "{e}");

        // Every hold that creeps goes against the fit's sign: the term fits something else.
        let (mut f, mut u) = (alloc::vec![drift_finding()], alloc::vec![]);
        let down = [hold(2.5, 9.0, -0.04, 8.0)];
        one_drift(1, &down, (floor, 1.5), &mut f, &mut u, &Coverage::of(&down, floor));
        assert!(f.is_empty() && u[0].reason.contains("the other way"), "{u:?}");

        // No hold shows a creep: kept, said over the run by the fit's slope.
        let flat = [hold(2.5, 9.0, 0.0, 8.0)];
        let (mut f, mut u) = (alloc::vec![drift_finding()], alloc::vec![]);
        one_drift(1, &flat, (floor, 1.5), &mut f, &mut u, &Coverage::of(&flat, floor));
        assert!(u.is_empty(), "{u:?}");
        assert!(f[0].evidence.contains("by the fit's slope, though none of the 1 holds"), "{}", f[0].evidence);

        // Too short a hold to read: the fit's evidence stands, said over the run.
        let short = [hold(2.5, 9.0, 0.03, 3.0)];
        let (mut f, mut u) = (alloc::vec![drift_finding()], alloc::vec![]);
        one_drift(1, &short, (floor, 1.5), &mut f, &mut u, &Coverage::of(&short, floor));
        assert!(u.is_empty() && f[0].evidence.contains("over a 4-s run by the fit's slope; no hold"), "{f:?}");
    }
}
