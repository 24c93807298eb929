//! From the model to gains (`groundstation tune`): search kp and ki on the *nonlinear*
//! closed-loop simulation — the extended model (dead zone, ceiling, …) behind the firmware's
//! PI with its ±6 V clamp and back-calculation anti-windup, fed the speed as the encoder
//! measures it — for a target step, and predict what the gains in use and a linear
//! first-order-plus-delay design (SIMC rules) would do on the same model. Then replay the
//! recording's own references through the model: predicted against recorded, per step.

use ident::{MotorAnalysis, MotorModel, closed_loop};
use model::Pi;
use protocol::{Limits, SPEED_STEP_RAD_S};
use serde::Serialize;

use super::steps::{StepInput, StepMetrics, steps};

pub use super::target::{Target, TargetError, parse_target};
pub use crate::recorded::{Prediction, Spread};

/// The prediction for `motor` of a step `(t_s, from, to)` (session time, rad/s) with gains
/// `(kp, ki)` on `model`.
pub fn prediction(
    model: &MotorModel,
    terms: Vec<String>,
    motor: protocol::Wheel,
    (t_s, from, to): (f64, f64, f64),
    (kp, ki): (f64, f64),
) -> Prediction {
    let target = Target { from_rad_s: from, to_rad_s: to, ..Target::default() };
    let p = predict_step(model, kp, ki, &target);
    let predicted = p.metrics.map(|m| StepMetrics { motor, t_s, ..m });
    Prediction {
        motor,
        t_s,
        from_rad_s: from,
        to_rad_s: to,
        kp,
        ki,
        terms,
        predicted,
        spread: p.spread,
        trace_t_s: p.trace_t_s,
        trace_speed_rad_s: p.trace_speed_rad_s,
    }
}

/// A pair of gains and what the model predicts for the target step with them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Gains {
    pub kp: f64,
    pub ki: f64,
    pub predicted: Option<StepMetrics>,
    /// What the prediction spans over where the wheel stands at the step (with a ripple).
    pub spread: Option<Spread>,
}

/// One recorded step replayed through the model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tried {
    pub t_s: f64,
    pub from_rad_s: f64,
    pub to_rad_s: f64,
    pub recorded: StepMetrics,
    /// The model with the gains in use: how well it predicts the recording.
    pub current: Option<StepMetrics>,
    pub proposed: Option<StepMetrics>,
}

/// The wheel of an analysed motor (ident numbers its motors by index, 0 = left).
pub fn wheel_of(index: usize) -> protocol::Wheel {
    protocol::Wheel::from_index(index).unwrap_or(protocol::Wheel::Right)
}

/// The design for one motor.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MotorTune {
    /// Printed as its number, 1 or 2.
    pub motor: protocol::Wheel,
    /// The model's terms, an undecided one marked so.
    pub terms: Vec<String>,
    pub proposed: Gains,
    pub current: Gains,
    /// SIMC on the fitted first-order model.
    pub linear: Gains,
    /// What the linear model itself predicts for its own design (what `pidtune` would show).
    pub linear_on_its_model: Option<StepMetrics>,
    /// Ziegler–Nichols open loop (the lab's Eqs 2–3) on the fitted first-order model; `None`
    /// where its delay is under a tick (no finite gain).
    pub zn: Option<Gains>,
    /// The phase-margin design pidtune makes (60°) on the fitted first-order model.
    pub margin: Option<Gains>,
    #[serde(rename = "try")]
    pub tried: Vec<Tried>,
    /// Each design's stability margins on the fitted first-order model, sampled as the robot
    /// runs the loop and continuous as MATLAB's `margin` takes it.
    pub margins: Vec<DesignMargins>,
}

/// One design's margins (see [`super::margins`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignMargins {
    /// `proposed`, `current`, `linear`, `zn` or `margin`.
    pub design: &'static str,
    pub kp: f64,
    pub ki: f64,
    /// The first-order model they are computed on: gain rad/s/V, time constant s, delay s.
    pub model: (f64, f64, f64),
    /// The loop as the robot runs it: discrete PI, the 10 ms hold, the encoder's average.
    pub sampled: super::margins::Margins,
    /// The textbook continuous loop, as MATLAB's `margin` gives it.
    pub continuous: super::margins::Margins,
}

/// The margins of each design on `baseline`'s first-order model.
fn design_margins(baseline: &ident::MotorModel, designs: &[(&'static str, f64, f64)]) -> Vec<DesignMargins> {
    use super::margins::{Loop, margins};
    let model = (baseline.gain_rad_s_per_v, baseline.time_constant_s, baseline.delay_s);
    designs
        .iter()
        .map(|&(design, kp, ki)| DesignMargins {
            design,
            kp,
            ki,
            model,
            sampled: margins(&Loop::sampled(model, kp, ki)),
            continuous: margins(&Loop::continuous(model, kp, ki)),
        })
        .collect()
}

const DT_S: f64 = 0.01;
const REST_S: f64 = 0.5;
const HOLD_S: f64 = 3.0;
/// A step from a turning wheel is predicted after this long at its `from` reference first
/// (from rest), so it starts where the measured step starts — settled at `from` — rather than
/// from a wheel still spinning up [`REST_S`] before the step. Cut off the trace shown.
const PREROLL_S: f64 = 3.0;

/// The samples simulated at `from` before the trace shown starts.
fn preroll_samples(target: &Target) -> usize {
    if target.from_rad_s == 0.0 { 0 } else { (PREROLL_S / DT_S) as usize }
}

/// How many places on the wheel a step is predicted from when the model has a ripple. Where
/// the wheel stands at the step is unknown (the robot's own wheel, not the model's, decides),
/// and it moves a ripple peak onto the overshoot or away from it: a prediction that picked one
/// place would be right only by luck.
pub const RIPPLE_PHASES: usize = 8;

/// The target step's reference: a rest at `from` (after the pre-roll at it, for a turning
/// wheel), then `to` for [`HOLD_S`].
fn target_reference(target: &Target) -> Vec<f64> {
    let n0 = preroll_samples(target) + (REST_S / DT_S) as usize;
    let n = n0 + (HOLD_S / DT_S) as usize;
    (0..n).map(|k| if k < n0 { target.from_rad_s } else { target.to_rad_s }).collect()
}

/// The phases a prediction on `model` runs from: one without a ripple, else evenly spaced.
fn phases(model: &MotorModel) -> impl Iterator<Item = f64> {
    let n = if model.ripple.is_some() { RIPPLE_PHASES } else { 1 };
    (0..n).map(move |i| i as f64 * core::f64::consts::TAU / n as f64)
}

/// The target step from one place on the wheel: its metrics and the speed as measured.
struct Phase {
    metrics: Option<StepMetrics>,
    speed_rad_s: Vec<f64>,
    /// The applied voltage's standard deviation over the step's last second, V.
    voltage_sd_v: f64,
}

/// The standard deviation of the last second of `v`.
fn tail_sd(v: &[f64]) -> f64 {
    let tail = &v[v.len().saturating_sub((1.0 / DT_S) as usize)..];
    let n = tail.len().max(1) as f64;
    let mean = tail.iter().sum::<f64>() / n;
    (tail.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt()
}

/// The target step through `model` with `kp`, `ki`, from every phase.
fn predict_phases(model: &MotorModel, kp: f64, ki: f64, target: &Target) -> Vec<Phase> {
    let reference = target_reference(target);
    phases(model)
        .map(|ph| {
            let c = simulate(model, kp, ki, &reference, ph);
            let metrics = metrics_of(&reference, &c).into_iter().find(|m| (m.to_rad_s - target.to_rad_s).abs() < 1e-9);
            Phase { metrics, voltage_sd_v: tail_sd(&c.voltage_v), speed_rad_s: c.speed_rad_s }
        })
        .collect()
}

/// A prediction of the target step: the metrics from the phase whose overshoot is the median,
/// the spread over all phases, and that median phase's speed from [`REST_S`] before the step.
#[derive(Debug, Clone, PartialEq)]
pub struct Predicted {
    pub metrics: Option<StepMetrics>,
    pub spread: Option<Spread>,
    pub trace_t_s: Vec<f64>,
    pub trace_speed_rad_s: Vec<f64>,
}

fn summarise(all: Vec<Phase>, skip: usize) -> Predicted {
    let n = all.len();
    let got: Vec<(StepMetrics, Vec<f64>)> =
        all.into_iter().filter_map(|p| p.metrics.map(|m| (m, p.speed_rad_s))).collect();
    if got.len() < n || got.is_empty() {
        return Predicted { metrics: None, spread: None, trace_t_s: Vec::new(), trace_speed_rad_s: Vec::new() };
    }
    let span = |v: Vec<f64>| -> Option<[f64; 2]> {
        (!v.is_empty()).then(|| {
            [v.iter().copied().fold(f64::INFINITY, f64::min), v.iter().copied().fold(f64::NEG_INFINITY, f64::max)]
        })
    };
    // Over every place, or none where one place has no figure.
    let range = |f: &dyn Fn(&StepMetrics) -> Option<f64>| -> Option<[f64; 2]> {
        got.iter().map(|(m, _)| f(m)).collect::<Option<Vec<f64>>>().and_then(span)
    };
    let spread = Spread {
        phases: n,
        rise_s: range(&|m| m.rise_s),
        overshoot_percent: range(&|m| m.overshoot_percent),
        settling_s: range(&|m| m.settling_s.filter(|_| m.settled)),
        settling_where_settled_s: span(
            got.iter().filter(|(m, _)| m.settled).filter_map(|(m, _)| m.settling_s).collect(),
        ),
        iae: range(&|m| Some(m.iae)).unwrap_or([0.0, 0.0]),
    };
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        let o = |i: usize| got[i].0.overshoot_percent.unwrap_or(f64::INFINITY);
        o(a).total_cmp(&o(b)).then(got[a].0.iae.total_cmp(&got[b].0.iae))
    });
    let mut got = got;
    let (median, mut speed) = got.swap_remove(order[n / 2]);
    speed.drain(..skip.min(speed.len()));
    Predicted {
        metrics: Some(median),
        spread: Some(spread),
        trace_t_s: (0..speed.len()).map(|k| k as f64 * DT_S - REST_S).collect(),
        trace_speed_rad_s: speed,
    }
}

/// The target step through `model` with `kp`, `ki`: metrics, spread and the curve to plot,
/// from one set of simulations.
pub fn predict_step(model: &MotorModel, kp: f64, ki: f64, target: &Target) -> Predicted {
    summarise(predict_phases(model, kp, ki, target), preroll_samples(target))
}

/// The target step through `model` with `kp`, `ki`, from each place on the wheel: its
/// metrics (`None` where the speed made no step to measure) and the standard deviation of the
/// applied voltage over the step's last second, V (what a loop buzzing on the clamp shows
/// where the speed, filtered by the motor, hardly does).
pub(crate) fn phase_metrics(model: &MotorModel, kp: f64, ki: f64, target: &Target) -> Vec<(Option<StepMetrics>, f64)> {
    predict_phases(model, kp, ki, target).into_iter().map(|p| (p.metrics, p.voltage_sd_v)).collect()
}

/// The target step through `model` with `kp`, `ki`: the metrics from the median phase.
pub fn predict(model: &MotorModel, kp: f64, ki: f64, target: &Target) -> Option<StepMetrics> {
    predict_step(model, kp, ki, target).metrics
}

/// The closed loop on `reference` from rest, the wheel at `phase_rad` of its ripple.
fn simulate(model: &MotorModel, kp: f64, ki: f64, reference: &[f64], phase_rad: f64) -> closed_loop::ClosedLoop {
    closed_loop::simulate_measured(
        model,
        Pi::new(kp as f32, ki as f32),
        reference,
        DT_S,
        f64::from(SPEED_STEP_RAD_S),
        phase_rad,
    )
}

/// Every step of `reference` in a simulated run of it.
fn metrics_of(reference: &[f64], c: &closed_loop::ClosedLoop) -> Vec<StepMetrics> {
    let t: Vec<f64> = (0..reference.len()).map(|k| k as f64 * DT_S).collect();
    steps(&StepInput {
        motor: protocol::Wheel::Left,
        t_s: &t,
        speed_rad_s: &c.speed_rad_s,
        reference_rad_s: reference,
        voltage_v: &c.voltage_v,
        command_v: Some(&c.command_v),
    })
}

/// Every step of `reference` through `model` with `kp`, `ki` (from rest at its first value,
/// the wheel at `phase_rad` of its ripple).
fn run(model: &MotorModel, kp: f64, ki: f64, reference: &[f64], phase_rad: f64) -> Vec<StepMetrics> {
    metrics_of(reference, &simulate(model, kp, ki, reference, phase_rad))
}

/// How good a prediction is for `target`: lower is better; gains that overshoot too much or
/// never settle are ranked after every gain that meets the target.
fn score(m: &Option<StepMetrics>, target: &Target) -> (u8, f64) {
    let Some(m) = m else { return (3, f64::INFINITY) };
    let over = m.overshoot_percent.unwrap_or(f64::INFINITY);
    match (m.settled, m.settling_s) {
        (true, Some(s)) if over <= target.overshoot_pct => match target.settle_s {
            Some(limit) if s <= limit => (0, m.iae),
            Some(_) => (1, s),
            None => (0, s + 1e-3 * m.iae),
        },
        _ if over <= target.overshoot_pct => (2, m.iae),
        _ => (3, m.iae + over),
    }
}

fn logspace(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
    (0..n).map(move |i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64))
}

/// The best gains for `target` on `model`, within the firmware's limits and the margins the
/// gate asks for (with a little to spare, so the rounded winner passes too): a coarse log
/// grid, then a finer one around the best.
pub fn design(model: &MotorModel, target: &Target) -> Gains {
    let limits = Limits::FIRMWARE;
    let (kp_max, ki_max) = (f64::from(limits.kp.1).min(30.0), f64::from(limits.ki.1).min(120.0));
    // (kp, ki, score): the prediction is made once more for the rounded winner, below.
    let mut best = (0.5, 1.0, (u8::MAX, f64::INFINITY));
    // Only gains the gate lets through unasked: the margins on the model linearised as the
    // gate linearises it.
    use super::margins::{Loop, SAFE_GAIN_MARGIN_DB, SAFE_PHASE_MARGIN_DEG, linearised, margins};
    let plant = linearised(model, target.from_rad_s, target.to_rad_s);
    let safe = |kp: f64, ki: f64| {
        margins(&Loop::sampled(plant, kp, ki)).meets(SAFE_PHASE_MARGIN_DEG + 1.0, SAFE_GAIN_MARGIN_DB + 0.2)
    };
    let consider = |kp: f64, ki: f64, best: &mut (f64, f64, (u8, f64))| {
        if !safe(kp, ki) {
            return;
        }
        let s = score(&worst(&predict_phases(model, kp, ki, target)), target);
        if s.0 < best.2.0 || (s.0 == best.2.0 && s.1 < best.2.1) {
            *best = (kp, ki, s);
        }
    };
    for kp in logspace(0.1, kp_max, 18) {
        for ki in logspace(0.3, ki_max, 18) {
            consider(kp, ki, &mut best);
        }
    }
    let (kp0, ki0) = (best.0, best.1);
    for kp in logspace(kp0 / 1.4, (kp0 * 1.4).min(kp_max), 9) {
        for ki in logspace(ki0 / 1.4, (ki0 * 1.4).min(ki_max), 9) {
            consider(kp, ki, &mut best);
        }
    }
    gains(model, round3(best.0), round3(best.1), target)
}

/// `kp`, `ki` with their prediction for `target` on `model`.
pub fn gains(model: &MotorModel, kp: f64, ki: f64, target: &Target) -> Gains {
    let p = predict_step(model, kp, ki, target);
    Gains { kp, ki, predicted: p.metrics, spread: p.spread }
}

/// The step as the design must take it, whatever the phase: the highest overshoot, the
/// latest settling (never, if some phase never settles), the mean IAE.
fn worst(all: &[Phase]) -> Option<StepMetrics> {
    let got: Option<Vec<&StepMetrics>> = all.iter().map(|p| p.metrics.as_ref()).collect();
    let got = got.filter(|g| !g.is_empty())?;
    let mut w = got[0].clone();
    w.overshoot_percent =
        got.iter().map(|m| m.overshoot_percent).try_fold(f64::NEG_INFINITY, |a, o| o.map(|o| a.max(o)));
    w.settled = got.iter().all(|m| m.settled);
    w.settling_s = if w.settled { got.iter().filter_map(|m| m.settling_s).reduce(f64::max) } else { None };
    w.iae = got.iter().map(|m| m.iae).sum::<f64>() / got.len() as f64;
    Some(w)
}

fn round3(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

pub use super::rules::simc;

/// The whole design for one analysed motor. `current` are the gains the recording ran with;
/// `recorded` the recording's own signals for this motor (for try-before-send).
pub fn tune_motor(
    a: &MotorAnalysis,
    current: (f64, f64),
    target: &Target,
    recorded: Option<&StepInput<'_>>,
) -> MotorTune {
    let model = &a.extended;
    let proposed = design(model, target);
    let (lkp, lki) = simc(&a.baseline);
    let mut tried = Vec::new();
    if let Some(rec) = recorded {
        let measured = steps(rec);
        let reference = rec.reference_rad_s;
        let current_run = run(model, current.0, current.1, reference, 0.0);
        let proposed_run = run(model, proposed.kp, proposed.ki, reference, 0.0);
        let near = |ms: &[StepMetrics], t: f64| ms.iter().find(|m| (m.t_s - t).abs() < 0.015).cloned();
        let t0 = rec.t_s.first().copied().unwrap_or(0.0);
        for m in measured {
            tried.push(Tried {
                t_s: m.t_s,
                from_rad_s: m.from_rad_s,
                to_rad_s: m.to_rad_s,
                current: near(&current_run, m.t_s - t0),
                proposed: near(&proposed_run, m.t_s - t0),
                recorded: m,
            });
        }
    }
    // Simulations run one motor as motor index 0; the metrics say which motor they are for.
    let motor = wheel_of(a.motor);
    let mine = |m: Option<StepMetrics>| m.map(|m| StepMetrics { motor, ..m });
    let mine_gains = |g: Gains| Gains { predicted: mine(g.predicted.clone()), ..g };
    let proposed = mine_gains(proposed);
    for t in &mut tried {
        t.current = mine(t.current.take());
        t.proposed = mine(t.proposed.take());
    }
    let b = &a.baseline;
    let fit = (b.gain_rad_s_per_v, b.time_constant_s, b.delay_s);
    let rounded = |(kp, ki): (f64, f64)| (round3(kp), round3(ki));
    let zn = super::rules::ziegler_nichols(fit.0, fit.1, fit.2).map(rounded);
    let margin = super::rules::phase_margin_design(fit, 60.0).map(rounded);
    let mut listed =
        vec![("proposed", proposed.kp, proposed.ki), ("current", current.0, current.1), ("linear", lkp, lki)];
    listed.extend(zn.map(|(kp, ki)| ("zn", kp, ki)));
    listed.extend(margin.map(|(kp, ki)| ("margin", kp, ki)));
    let margins = design_margins(&a.baseline, &listed);
    MotorTune {
        motor,
        margins,
        terms: a.term_labels(),
        current: mine_gains(gains(model, current.0, current.1, target)),
        linear: mine_gains(gains(model, lkp, lki, target)),
        linear_on_its_model: mine(predict(&a.baseline, lkp, lki, target)),
        zn: zn.map(|(kp, ki)| mine_gains(gains(model, kp, ki, target))),
        margin: margin.map(|(kp, ki)| mine_gains(gains(model, kp, ki, target))),
        proposed,
        tried,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_parse_and_bad_ones_say_why() {
        assert_eq!(parse_target("").unwrap(), Target::default());
        let t = parse_target("settle_s=0.8, overshoot_pct=2, step=-4:4").unwrap();
        assert_eq!((t.settle_s, t.overshoot_pct, t.from_rad_s, t.to_rad_s), (Some(0.8), 2.0, -4.0, 4.0));
        assert!(parse_target("speed=3").unwrap_err().to_string().contains("not a target key"));
        assert!(parse_target("step=4:4").is_err());
        assert!(parse_target("overshoot_pct=abc").unwrap_err().to_string().contains("not a number"));
    }

    /// Issue #23 item 6: "Send gains" at 12 rad/s predicts the next step from 12, where the
    /// measured one starts, not from a wheel spinning up from rest half a second before it.
    #[test]
    fn a_step_from_a_turning_wheel_starts_where_the_wheel_is() {
        let mut m = MotorModel::foptd(4.6, 0.6, 0.064);
        m.breakaway_v = 2.02;
        m.max_speed_rad_s = 14.0;
        let target = Target { from_rad_s: 10.0, to_rad_s: 4.0, ..Target::default() };
        let p = predict_step(&m, 3.98, 10.0, &target);
        assert!((p.trace_t_s[0] + REST_S).abs() < 1e-9, "the trace starts {REST_S} s before the step");
        // As measured (in encoder counts, 0.16 rad/s; the PI hunts a few counts about the
        // reference against the dead zone): the half second before the step holds 10 on average
        // and never strays far, where a start from rest would climb from 0.
        let before = &p.trace_speed_rad_s[..(REST_S / DT_S) as usize];
        let mean = before.iter().sum::<f64>() / before.len() as f64;
        assert!((mean - 10.0).abs() < 0.2, "mean {mean} rad/s before the step");
        assert!(before.iter().all(|w| (w - 10.0).abs() < 1.0), "{before:?}");
        let metrics = p.metrics.unwrap();
        assert_eq!((metrics.from_rad_s, metrics.to_rad_s), (10.0, 4.0));
        // From rest the trace still starts at rest.
        let rest = predict_step(&m, 3.98, 10.0, &Target { from_rad_s: 0.0, to_rad_s: 8.0, ..Target::default() });
        assert_eq!(rest.trace_speed_rad_s[0], 0.0);
        assert_eq!(rest.trace_t_s.len(), p.trace_t_s.len());
    }

    #[test]
    fn simc_on_a_known_model() {
        // K = 2, τ = 0.5, θ = 0.1: τc = 0.1, kp = 0.5/(2·0.2) = 1.25, ki = 1.25/min(0.5, 0.8).
        let (kp, ki) = simc(&MotorModel::foptd(2.0, 0.5, 0.1));
        assert_eq!((kp, ki), (1.25, 2.5));
    }

    /// On the lab's motor 1 (dead zone 2.02 V, ceiling 12.6 rad/s), the design meets the
    /// default target, settles faster than the linear design, and the linear design's own
    /// model promises what the nonlinear one does not deliver.
    #[test]
    fn on_a_motor_with_a_dead_zone_the_search_beats_the_linear_rules() {
        let mut m = MotorModel::foptd(4.6, 0.6, 0.064);
        m.breakaway_v = 2.02;
        m.max_speed_rad_s = 12.6;
        let target = Target::default();
        let g = design(&m, &target);
        let p = g.predicted.clone().unwrap();
        assert!(p.settled && p.overshoot_percent.unwrap() <= 5.0, "{g:?}");
        // The linear design on the FOPTD the lab fitted (gain 1.4 rad/s/V, T 0.44 s, 0.2 s).
        let lin = MotorModel::foptd(1.44, 0.436, 0.206);
        let (kp, ki) = simc(&lin);
        let on_robot = predict(&m, kp, ki, &target).unwrap();
        let promised = predict(&lin, kp, ki, &target).unwrap();
        let settle = |x: &StepMetrics| if x.settled { x.settling_s.unwrap() } else { f64::INFINITY };
        assert!(settle(&p) < settle(&on_robot), "proposed {p:?} vs linear on the robot {on_robot:?}");
        assert!(
            (settle(&promised) - settle(&on_robot)).abs() > 0.1 || on_robot.iae > 1.2 * promised.iae,
            "the linear model mispredicts its own design: {promised:?} vs {on_robot:?}"
        );
    }

    /// With a ripple the prediction spans the wheel's starting places, and the design meets
    /// the target from every one of them; without, there is one place and no span.
    #[test]
    fn a_ripple_spreads_the_prediction_and_the_design_holds_over_it() {
        let mut m = MotorModel::foptd(4.6, 0.6, 0.064);
        m.breakaway_v = 2.02;
        m.max_speed_rad_s = 12.6;
        let target = Target::default();
        let flat = predict_step(&m, 3.98, 10.0, &target).spread.unwrap();
        assert_eq!(flat.phases, 1);
        assert_eq!(flat.iae[0], flat.iae[1]);
        m.ripple = Some(ident::Ripple { amplitude_rad_s: 0.3, order: 1.0 });
        let p = predict_step(&m, 3.98, 10.0, &target);
        let (median, spread) = (p.metrics.unwrap(), p.spread.unwrap());
        assert_eq!(p.trace_speed_rad_s.len(), p.trace_t_s.len(), "the median phase's curve comes with it");
        assert_eq!(spread.phases, RIPPLE_PHASES);
        assert!(spread.iae[0] < spread.iae[1], "{spread:?}");
        assert!(spread.holds(&median, 0.0, 0.0), "the median is inside its own span");
        for one in predict_phases(&m, 3.98, 10.0, &target) {
            assert!(spread.holds(&one.metrics.unwrap(), 0.0, 0.0));
        }
        let far = StepMetrics { iae: spread.iae[1] * 1.5, ..median.clone() };
        assert!(!spread.holds(&far, 2.0, 0.2), "a step 50 % worse is outside");
        // One count more overshoot than any place predicted is within; two are not.
        let count_pct = 100.0 * f64::from(SPEED_STEP_RAD_S) / 8.0;
        let top = spread.overshoot_percent.unwrap()[1];
        let one = StepMetrics { overshoot_percent: Some(top + count_pct), ..median.clone() };
        let two = StepMetrics { overshoot_percent: Some(top + 2.0 * count_pct), ..median };
        assert!(spread.holds(&one, 2.0, 0.2) && !spread.holds(&two, 2.0, 0.2));
        // With Table 5's 64 ms of delay the gate's margins bind: the design keeps them rather
        // than the target (no gains with 31° and 6.2 dB hold 5 % over the ripple here).
        use crate::analysis::margins::{Loop, linearised, margins};
        let g = design(&m, &target);
        let kept = margins(&Loop::sampled(linearised(&m, 0.0, 8.0), g.kp, g.ki));
        assert!(kept.meets(30.0, 6.0), "{g:?} {kept:?}");
        // With the 5 ms the recordings show, it holds the target from every place on the wheel.
        m.delay_s = 0.005;
        let g = design(&m, &target);
        let worst_overshoot = g.spread.unwrap().overshoot_percent.unwrap()[1];
        assert!(worst_overshoot <= target.overshoot_pct, "{worst_overshoot}");
        assert!(margins(&Loop::sampled(linearised(&m, 0.0, 8.0), g.kp, g.ki)).meets(30.0, 6.0));
    }

    /// Where the step settles from some places on the wheel and not from others, a measured
    /// step that settles confirms the prediction if it settles as those places do.
    #[test]
    fn a_step_that_settles_from_some_places_confirms_a_settled_measurement_like_theirs() {
        let m = MotorModel::foptd(4.6, 0.6, 0.064);
        let target = Target::default();
        let p = predict_step(&m, 3.98, 10.0, &target);
        let (median, mut spread) = (p.metrics.unwrap(), p.spread.unwrap());
        let settled = StepMetrics { settled: true, settling_s: Some(1.0), ..median };
        spread.settling_s = None;
        spread.settling_where_settled_s = Some([0.9, 1.1]);
        assert!(spread.holds(&settled, 2.0, 0.2));
        let late = StepMetrics { settling_s: Some(2.0), ..settled.clone() };
        assert!(!spread.holds(&late, 2.0, 0.2), "twice as late as any place that settles");
        spread.settling_where_settled_s = None;
        assert!(!spread.holds(&settled, 2.0, 0.2), "no place settles, but the robot did");
    }
}
