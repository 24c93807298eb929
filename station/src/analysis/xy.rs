//! Any trace against any other over a span: speed against voltage (the static curve), the PI's
//! command against the voltage applied (windup: the command runs off the clamp), one wheel
//! against the other. Over steady speed against voltage, each hold's steady level, and the
//! fitted curve (dead zone, ceiling) with its band beside the
//! baseline's straight line: how far the linear model is off where the robot holds a speed.
//! Pure: the store's samples and an analysis in, plain data out.

use ident::MotorAnalysis;

use crate::store::{Signal, Store};

/// At most this many samples are drawn: every k-th one of a longer span.
pub const MAX_POINTS: usize = 8000;
/// Voltages the curves are drawn at, over the span's range.
const CURVE_POINTS: usize = 121;
/// The parameters whose 95 % intervals widen the fitted curve's band.
const BAND_PARAMETERS: [&str; 4] = ["breakaway_v", "max_speed_rad_s", "knee_sharpness", "reverse_gain_ratio"];

/// One trace against another over a span.
#[derive(Debug, Clone, PartialEq)]
pub struct Xy {
    pub x: Signal,
    pub y: Signal,
    pub span_t_s: [f64; 2],
    /// Samples in the span where both traces have a value.
    pub samples: usize,
    /// What is drawn of them: every sample, or every k-th of more than [`MAX_POINTS`].
    pub points: Vec<[f64; 2]>,
    /// Speed against voltage of one motor: each hold's steady level (mean voltage, mean speed
    /// over its last half second; see [`steady`]).
    pub steady: Vec<[f64; 2]>,
    /// Speed against voltage of one motor, with an analysis of it: the static curves.
    pub curve: Option<StaticCurve>,
}

/// The static curves of one motor's analysis, over the span's voltages.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticCurve {
    /// The extended model's steady speed at each voltage.
    pub fitted: Vec<[f64; 2]>,
    /// Where the fitted curve may lie: `[voltage, lowest, highest]` over its terms' 95 %
    /// intervals (the breakaway, the ceiling and its knee, the reverse gain), one at a time.
    pub band: Vec<[f64; 3]>,
    /// The baseline (first order plus delay): a straight line through 0.
    pub baseline: Vec<[f64; 2]>,
    /// The extended model's terms, as the analysis names them.
    pub terms: Vec<&'static str>,
    /// RMS distance of the steady levels from each curve, rad/s (`None` without levels).
    pub fitted_rms_rad_s: Option<f64>,
    pub baseline_rms_rad_s: Option<f64>,
}

/// The traces XY offers: each motor's speed, reference, voltage and PI command.
pub const TRACES: [Signal; 8] = Signal::ALL;

/// The store's `x` against `y` between `span_t_s`; the static curves from `analysis` when the
/// pair is one motor's voltage and speed and the analysis is of that motor.
pub fn xy(store: &Store, x: Signal, y: Signal, span_t_s: [f64; 2], analysis: &[MotorAnalysis]) -> Xy {
    let s = &store.series;
    let (a, b) = (s.t_s.partition_point(|&t| t < span_t_s[0]), s.t_s.partition_point(|&t| t <= span_t_s[1]));
    let (xs, ys) = (&s.trace(x).values()[a..b], &s.trace(y).values()[a..b]);
    let both: Vec<[f64; 2]> = xs
        .iter()
        .zip(ys)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(x, y)| [f64::from(*x), f64::from(*y)])
        .collect();
    let stride = both.len().div_ceil(MAX_POINTS).max(1);
    let points = both.iter().step_by(stride).copied().collect();
    let mut out = Xy { x, y, span_t_s, samples: both.len(), points, steady: Vec::new(), curve: None };
    let (Signal::Voltage(mv), Signal::Speed(mw)) = (x, y) else { return out };
    if mv != mw {
        return out;
    }
    let motor = analysis.iter().find(|m| m.motor == mv);
    out.steady = steady(&s.t_s[a..b], &s.trace(Signal::Reference(mv)).values()[a..b], xs, ys);
    out.curve = motor.map(|m| static_curve(m, &both, &out.steady));
    out
}

/// A hold counts from this long (s): a staircase level lasts 1.5 s and more.
const MIN_HOLD_S: f64 = 1.0;
/// The steady level of a hold is the mean over its last this many samples (0.5 s).
const TAIL_SAMPLES: usize = 50;
/// A voltage within this of the hold's first value is still the same level (open loop).
const SAME_LEVEL_V: f64 = 0.05;

/// One point per hold of the span: where the voltage held one level (open loop), or the
/// reference one value while the PI moved the voltage (closed loop), for [`MIN_HOLD_S`] or more
/// and the speed had settled by its end (the last half second's mean within two encoder steps,
/// or 3 %, of the half second before), the last half second's mean voltage and speed. A gap in
/// time (a lost link) ends a hold.
fn steady(t_s: &[f64], r: &[f32], u: &[f32], w: &[f32]) -> Vec<[f64; 2]> {
    let n = t_s.len().min(r.len()).min(u.len()).min(w.len());
    let dt_s = f64::from(protocol::contract::PERIOD_S);
    let joined = |k: usize| u[k].is_finite() && w[k].is_finite() && t_s[k] - t_s[k - 1] < 1.5 * dt_s;
    let mean = |x: &[f32]| x.iter().map(|v| f64::from(*v)).sum::<f64>() / x.len() as f64;
    let step = f64::from(protocol::SPEED_STEP_RAD_S);
    let level = |hold: core::ops::Range<usize>| {
        let end = hold.end;
        if hold.len() < 2 * TAIL_SAMPLES || t_s[end - 1] - t_s[hold.start] < MIN_HOLD_S - 1e-9 {
            return None;
        }
        let (tail, before) = (end - TAIL_SAMPLES..end, end - 2 * TAIL_SAMPLES..end - TAIL_SAMPLES);
        let (w1, w0) = (mean(&w[tail.clone()]), mean(&w[before]));
        ((w1 - w0).abs() <= (2.0 * step).max(0.03 * w1.abs())).then(|| (tail.clone(), [mean(&u[tail.clone()]), w1]))
    };
    let voltage_held = |k: usize, first: usize| (u[k] - u[first]).abs() <= SAME_LEVEL_V as f32;
    let reference_held = |k: usize, first: usize| r[first].is_finite() && r[k] == r[first];
    let mut out: Vec<[f64; 2]> =
        holds(n, |k, f| joined(k) && voltage_held(k, f)).filter_map(|h| level(h).map(|l| l.1)).collect();
    // Closed loop: a held reference whose voltage the PI moved (a still voltage is a level above).
    out.extend(holds(n, |k, f| joined(k) && reference_held(k, f)).filter_map(level).filter_map(|(tail, p)| {
        let (lo, hi) = u[tail].iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
        (hi - lo > SAME_LEVEL_V as f32).then_some(p)
    }));
    out.sort_by(|a, b| a[0].total_cmp(&b[0]));
    out
}

/// The maximal runs of samples `0..n` in which `same(k, first)` holds for every `k` after the
/// run's `first`.
fn holds(n: usize, same: impl Fn(usize, usize) -> bool) -> impl Iterator<Item = core::ops::Range<usize>> {
    let mut first = 0;
    core::iter::from_fn(move || {
        (first < n).then(|| {
            let mut end = first + 1;
            while end < n && same(end, first) {
                end += 1;
            }
            let run = first..end;
            first = end;
            run
        })
    })
}

fn static_curve(m: &MotorAnalysis, points: &[[f64; 2]], steady: &[[f64; 2]]) -> StaticCurve {
    let (lo, hi) = points.iter().fold((0.0f64, 0.0f64), |(lo, hi), p| (lo.min(p[0]), hi.max(p[0])));
    let (lo, hi) = (lo - 0.25, hi + 0.25);
    let voltages: Vec<f64> = (0..CURVE_POINTS).map(|i| lo + (hi - lo) * i as f64 / (CURVE_POINTS - 1) as f64).collect();
    let mut variants: Vec<ident::MotorModel> = Vec::new();
    for f in &m.findings {
        for (name, [a, b]) in f.intervals.iter().filter(|(n, _)| BAND_PARAMETERS.contains(n)) {
            for bound in [*a, *b] {
                let mut v = m.extended.clone();
                match *name {
                    "breakaway_v" => v.breakaway_v = bound.max(0.0),
                    "max_speed_rad_s" => v.max_speed_rad_s = bound,
                    "knee_sharpness" => v.ceiling_sharpness = bound,
                    _ => v.reverse_gain_ratio = bound,
                }
                variants.push(v);
            }
        }
    }
    let target = |model: &ident::MotorModel, v: f64| model.target(v, 0.0);
    let band = voltages
        .iter()
        .map(|&v| {
            let at = target(&m.extended, v);
            let (lo, hi) = variants
                .iter()
                .map(|x| target(x, v))
                .filter(|w| w.is_finite())
                .fold((at, at), |(lo, hi), w| (lo.min(w), hi.max(w)));
            [v, lo, hi]
        })
        .collect();
    let rms = |model: &ident::MotorModel| {
        (!steady.is_empty()).then(|| {
            let sq: f64 = steady.iter().map(|p| (p[1] - target(model, p[0])).powi(2)).sum();
            (sq / steady.len() as f64).sqrt()
        })
    };
    StaticCurve {
        fitted: voltages.iter().map(|&v| [v, target(&m.extended, v)]).collect(),
        band,
        baseline: voltages.iter().map(|&v| [v, target(&m.baseline, v)]).collect(),
        terms: m.terms.iter().map(|t| t.name()).collect(),
        fitted_rms_rad_s: rms(&m.extended),
        baseline_rms_rad_s: rms(&m.baseline),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Open-loop holds at known voltages on a motor with a dead zone at 1.5 V: the steady
    /// points are the holds' own levels, a sample gap does not join two holds, and a pair that
    /// is not one motor's voltage and speed gets points only.
    fn store_of(levels: &[f32], gap_after: usize) -> Store {
        use crate::link::{Event, Inbound};
        use protocol::{Sample, Uplink};
        let mut store = Store::new();
        let mut seq = 0u32;
        for (i, v) in levels.iter().enumerate() {
            let w = if v.abs() > 1.5 { 2.0 * (v.abs() - 1.5) * v.signum() } else { 0.0 };
            for _ in 0..300 {
                let t_us = u64::from(seq) * 10_000;
                let s = Sample {
                    seq,
                    t_us,
                    speed_rad_s: [w, 0.0],
                    reference_rad_s: [f32::NAN; 2],
                    voltage_v: [*v, 0.0],
                    command_v: [*v, 0.0],
                };
                store.ingest(Inbound::at(1_000_000_000 + t_us * 1000, Event::Uplink(Uplink::Sample(s))));
                seq += 1;
            }
            if i == gap_after {
                seq += 200;
            }
        }
        store
    }

    /// Open-loop holds at known voltages on a motor with a dead zone at 1.5 V: the steady
    /// points are the holds' own levels, a gap in time does not join two holds, and a pair
    /// that is not one motor's voltage and speed gets points only.
    #[test]
    fn steady_points_are_the_holds_and_other_pairs_get_points_only() {
        let levels = [2.0f32, 3.0, 4.0, -3.0];
        let store = store_of(&levels, 1);
        let all = [0.0, 100.0];
        let v_w = xy(&store, Signal::Voltage(0), Signal::Speed(0), all, &[]);
        assert_eq!(v_w.samples, 1200);
        assert_eq!(v_w.points.len(), 1200);
        assert!(v_w.curve.is_none(), "no analysis, no curve");
        // One level per hold.
        assert_eq!(v_w.steady.len(), 4, "{:?}", v_w.steady);
        for p in &v_w.steady {
            let level = levels.iter().find(|l| (f64::from(**l) - p[0]).abs() < 1e-6).unwrap();
            let w = 2.0 * (f64::from(level.abs()) - 1.5) * f64::from(level.signum());
            assert!((p[1] - w).abs() < 1e-6, "{p:?}");
        }
        let other = xy(&store, Signal::Voltage(0), Signal::Speed(1), all, &[]);
        assert!(other.steady.is_empty() && other.curve.is_none());
        assert_eq!(other.samples, 1200);
        let part = xy(&store, Signal::Voltage(0), Signal::Speed(0), [0.0, 2.995], &[]);
        assert_eq!(part.samples, 300);
        // A gap in time ends a hold: two holds of one level either side of it are two.
        let joined = store_of(&[3.0, 3.0], 0);
        let j = xy(&joined, Signal::Voltage(0), Signal::Speed(0), all, &[]);
        assert_eq!(j.steady.len(), 2, "{:?}", j.steady);
        // A hold shorter than a second, or one still moving at its end, gives no level.
        assert_eq!(steady(&[0.0, 0.01, 0.02], &[f32::NAN; 3], &[1.0; 3], &[0.0; 3]), Vec::<[f64; 2]>::new());
        let t: Vec<f64> = (0..150).map(|k| f64::from(k) * 0.01).collect();
        let rising: Vec<f32> = (0..150).map(|k| k as f32 * 0.05).collect();
        assert!(steady(&t, &[f32::NAN; 150], &[3.0; 150], &rising).is_empty());
        let flat = steady(&t, &[5.0; 150], &[2.5; 150], &[5.0; 150]);
        assert_eq!(flat, vec![[2.5, 5.0]], "a reference held: closed loop");
    }
}
